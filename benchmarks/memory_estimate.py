"""Peak memory of a run against :func:`workflows.memory_estimate.estimate_bytes`.

Run ``python -m benchmarks.memory_estimate [--quick]``. Each case is a fresh
process that builds a scene (packing at phi = 0.78, the seed's contact model with
CLM friction) and takes 3 steps; its peak resident memory (``VmHWM``) is
compared with the estimate that ``loopdem run`` and ``validate`` check against
the machine's memory. The estimate must bound the measurement from above without
being far above it. Writes ``docs/figures/memory_estimate.csv``.

Measured on this machine (2 cores shared, 24 GiB; numba kernels loaded from the
cache; MiB):

=======  ==========================  =========  =========  =====
N        models                      measured   estimate   ratio
=======  ==========================  =========  =========  =====
2000     drag + contact              210        352        1.67
64000    drag + contact              247        411        1.66
1000000  drag + contact              797        1304       1.64
2000     + lubrication (CHOLMOD)     231        373        1.62
16000    + lubrication (CHOLMOD)     362        533        1.47
64000    + lubrication (CHOLMOD)     862        1082       1.26
256000   + lubrication (CHOLMOD)     2820       3280       1.16
64000    + lubrication (SuperLU)     1355       1754       1.29
2000     + lubrication (PARDISO)     248        373        1.51
16000    + lubrication (PARDISO)     364        533        1.47
64000    + lubrication (PARDISO)     769        1082       1.41
=======  ==========================  =========  =========  =====

The fixed part includes about 100 MiB that numba needs when it compiles the
kernels on a first run; the per-particle parts bound the large-N growth (1.16 at
N = 256000 with the sparse matrix). MKL's libraries add about 40 MiB at small N;
PARDISO's factor is no larger than CHOLMOD's, so the CHOLMOD coefficients bound it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from benchmarks.common import print_table, write_csv
from framework.config import parse_scene
from framework.pardiso import pardiso_available
from workflows.memory_estimate import estimate_bytes

PROBE = """
import json, resource, sys
from numba.core import event
from workflows.build import build_simulation
from framework.config import parse_scene
from framework.pardiso import pardiso_available
with event.install_recorder("numba:compile") as compiles:
    sim = build_simulation(parse_scene(json.loads(sys.argv[1])))
    sim.run(max_steps=3)
try:  # this process's own peak: Linux carries the parent's ru_maxrss across fork and exec
    with open("/proc/self/status") as status:
        peak = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))
except OSError:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(len(compiles.buffer) // 2, peak)
"""


def scene(n: int, lubrication: bool, solver: str) -> dict:
    """The measured scene: the seed's contacts, with or without lubrication."""
    models: list[dict] = [{"type": "stokes_drag"}]
    if lubrication:
        models.append({"type": "lubrication"})
    models.append(
        {"type": "linear_spring_contact", "kn": 2000.0,
         "friction": {"type": "critical_load", "mu": 1.0}}
    )  # fmt: skip
    return {
        "particles": {"n": n, "area_fraction": 0.78},
        "control": {"type": "stress", "stress": 5.0},
        "models": models,
        "run": {"strain": 1.0, "solver": solver},
        "observers": [{"type": "rheology", "every": 0.01}],
    }


def measure(data: dict) -> float:
    """Peak resident memory of a process that builds ``data`` and steps it [MiB].

    The estimate is for kernels loaded from numba's cache: a process that had to
    compile some (a cache miss, counted by numba's compile events) is measured again,
    now with them cached, since compiling takes memory that no later run needs.
    """
    for _ in range(2):
        output = subprocess.run(
            [sys.executable, "-c", PROBE, json.dumps(data)],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        compiled, peak_kib = (int(word) for word in output.stdout.split()[-2:])
        if compiled == 0:
            break
    return peak_kib / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the small cases")
    args = parser.parse_args()
    cases = [(2000, False, "auto"), (64000, False, "auto"), (2000, True, "auto"),
             (16000, True, "auto"), (64000, True, "auto"), (64000, True, "superlu")]  # fmt: skip
    if pardiso_available():
        cases += [(2000, True, "pardiso"), (16000, True, "pardiso"), (64000, True, "pardiso")]
    if not args.quick:
        cases += [(256000, True, "auto"), (1000000, False, "auto")]
    rows = []
    for n, lubrication, solver in cases:
        data = scene(n, lubrication, solver)
        measured = measure(data)
        estimate = estimate_bytes(parse_scene(data)) / 2**20
        label = "+ lubrication" if lubrication else "drag + contact"
        rows.append([n, label, solver, f"{measured:.0f}", f"{estimate:.0f}",
                     f"{estimate / measured:.2f}"])  # fmt: skip
    headers = ["N", "models", "solver", "measured MiB", "estimate MiB", "ratio"]
    print_table(headers, rows)
    out = Path(__file__).resolve().parents[1] / "docs" / "figures" / "memory_estimate.csv"
    write_csv(out, headers, rows)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
