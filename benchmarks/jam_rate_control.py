r"""Does a stopped state hold its stress? Shear it at a fixed rate with two spring constants.

A jammed configuration is a solid: sheared at a small fixed rate it answers with a
stress that grows with the strain at a modulus set by the springs, so that the stress
after a given strain scales with kn. A configuration that only flows slowly answers with
a viscous stress eta_r gd, the same for any kn. This script loads a point's checkpoint
(each folder: a stress-controlled run or sweep point), replaces stress control by rate
control at ``--rate`` [gd0], scales kn and kt by each ``--factors`` entry (the overlaps
and tangential stretches of the checkpoint stay: the forces scale with the factor at
the start), shears by ``--strain`` with the jam test off, and prints sigma~_xy at a few
strains, with the ratio of the stiffer runs' stress to the first's and the share of
the imposed stress (the one the run carried under stress control) still held at the
end. At the start every dense state carries its stress in overlaps (x factor at once;
the first reading also holds the implicit spring term of the checkpoint's planned
step). A jammed network keeps them: the stress is held (share ~1 or more, growing with
the strain) and the ratio follows the factor. A state that only crept lets them relax
within a few contact relaxation times: the stress falls to the viscous eta_r gd, the
same for any kn (ratio ~1, share << 1). Run it on a
flowing point as well: that is the run that could refute the reading
(docs/reproduction.md, "The jamming line at N = 1000 and 2000").

Run::

    python -m benchmarks.jam_rate_control runs/jamming-line/points/POINT --rate 1e-4 \
        --strain 0.01 --factors 1 3 --csv docs/figures/jam_rate_control.csv
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path
from typing import Any

from benchmarks.common import POINT_HELP, checkpointed_point
from framework.checkpoint import checkpointed_scene
from workflows.build import build_simulation

#: the strains (fractions of --strain) at which the stress is reported
REPORTED_FRACTIONS = (0.0, 0.1, 0.25, 0.5, 1.0)


def shear(point: Path, rate: float, strain: float, factor: float) -> dict[str, Any]:
    """Shear the checkpointed configuration of ``point`` at ``rate`` with kn, kt x ``factor``.

    ``point`` is a point folder or a stored checkpoint (:func:`checkpointed_point`).

    Returns the stress sigma~_xy [sigma0] at :data:`REPORTED_FRACTIONS` of ``strain``,
    the largest overlap [a] at the end, the steps and the CPU seconds.
    """
    name, scene0, checkpoint = checkpointed_point(point)
    contact = next(m for m in scene0.models if m.type == "linear_spring_contact")
    if contact.kt is None:
        raise SystemExit(f"{point}: the contact model has no kt to scale (frictionless)")
    overrides = {
        "control": {"type": "rate", "shear_rate": rate},
        "models.linear_spring_contact.kn": contact.kn * factor,
        "models.linear_spring_contact.kt": contact.kt * factor,
        "observers": [], "run.checkpoints": False, "run.jam_viscosity": None,
        "run.jam_test": "viscosity", "run.budget_cpu_minutes": None,
    }  # fmt: skip
    sim = build_simulation(checkpointed_scene(checkpoint, overrides))
    sim.load_state_dict(checkpoint.arrays)
    start, cpu = sim.state.strain, time.process_time()
    stresses = []
    for fraction in REPORTED_FRACTIONS:
        if fraction > 0:
            sim.run(until_strain=start + fraction * strain, handle_signals=False)
        stresses.append(sim.viscosity() * sim.motion().shear_rate)
    return {
        "point": name, "factor": factor, "rate": rate, "strain": strain,
        "status_before": checkpoint.header.get("status"), "from_strain": start,
        "imposed_stress": getattr(scene0.control, "stress", float("nan")),
        **{f"sigma_xy_at_{f:g}": s for f, s in zip(REPORTED_FRACTIONS, stresses, strict=True)},
        "max_overlap_end": sim.evaluation().pairs.max_overlap(),
        "steps": sim.state.step - int(checkpoint.arrays["step"]),
        "cpu_s": time.process_time() - cpu,
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", nargs="+", type=Path, help=POINT_HELP)
    parser.add_argument("--rate", type=float, default=1e-4, help="imposed shear rate [gd0]")
    parser.add_argument("--strain", type=float, default=0.01, help="strain to shear by")
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0, 3.0])
    parser.add_argument("--csv", type=Path, help="append the rows to this CSV file")
    args = parser.parse_args()
    for point in args.points:
        rows = [shear(point, args.rate, args.strain, f) for f in args.factors]
        end = f"sigma_xy_at_{REPORTED_FRACTIONS[-1]:g}"
        for row in rows:
            row["ratio_to_first"] = row[end] / rows[0][end]
            row["held"] = row[end] / row["imposed_stress"]
            print(
                f"{row['point']} ({row['status_before']} at {row['from_strain']:.4g}) kn x "
                f"{row['factor']:g}: sigma_xy "
                + " ".join(f"{row[f'sigma_xy_at_{f:g}']:.4g}" for f in REPORTED_FRACTIONS)
                + f"  ratio {row['ratio_to_first']:.3g}  held {row['held']:.3g}"
                f"  overlap {row['max_overlap_end']:.4f}"
                f"  {row['steps']} steps {row['cpu_s']:.0f} s",
                flush=True,
            )
        if args.csv is not None:
            new = not args.csv.exists()
            with open(args.csv, "a", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
                if new:
                    writer.writeheader()
                writer.writerows(rows)


if __name__ == "__main__":
    main()
