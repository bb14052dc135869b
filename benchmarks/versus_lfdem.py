"""loopdem and LF_DEM side by side: same configuration, parameters and strain window.

For each N a random packing (``framework.packing.random_packing``) is written in
LF_DEM's format (``write_lfdem_configuration``) and read back by loopdem, so both
codes start from the same doubles. Scene (issue 17): stress control at sigma~
(``-s SIGMAcl``), Critical Load Model friction mu, kn (kt = kn/2, in F0/a), tangential
lubrication (cutoff 0.5, delta_L 1e-3), the dashpot of a contact = lubrication at
contact (``contact_relaxation_time = -1``), Euler, ``disp_max`` 1e-3, and LF_DEM's
conventions in loopdem (``rotation_stresslet="lfdem"``, no Einstein term, stress per
unit area; tests/data/lfdem_phi076/README.md).

``--control rate`` imposes the shear rate ``--rate`` (gd/gd0, default 1) instead:
with ``--mu 0`` the contacts are frictionless (LF_DEM's ``-r 1h``, ``friction_model
= 0``, kn in hydrodynamic units F_H/a with F_H = 6 pi eta0 a^2 gd, i.e. ``kn/rate``;
loopdem's ``RateControl`` with ``friction=None``), with ``--mu`` > 0 the CLM (``-r
RATEcl``, kn in F0/a). Under stress control ``--mu 0`` is the CLM with mu 0.

One convention differs and is not changed here: LF_DEM's affine forcing of a
contact dashpot, R_FU^dashpot U_inf, puts the torques a_i n x F on the two particles
(ContactDashpot::getRFU_Uinf), where loopdem applies the dashpot's own R_FU blocks
(lubrication's YB pattern) to U_inf. The two agree for equal radii; for a 1-1.4 pair
they differ, which raises loopdem's eta_r by about 3e-4 in a sheared configuration
with many contacts (docs/accuracy-and-speed.md §9).

Rows per N:

- ``LF_DEM``: the binary given with ``--lfdem`` (not shipped, not built by the
  project), run with ``OMP_THREAD_LIMIT=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1``
  (Debian's CHOLMOD otherwise opens 4 OpenMP threads on 2 cores and runs 3x slower);
- ``loopdem matched``: the same scheme as LF_DEM (explicit Euler, disp_max rule);
- ``loopdem faster``: loopdem's faster settings, implicit springs and the
  error-controlled step (``integrator: {springs: implicit, error_tolerance: 1e-4}``,
  PHYSICS.md §6.6, §8.6): not the same trajectory, the same physics to its tolerance.

The runs alternate (``--repeats`` rounds, the order reversed every round); times are
CPU seconds of the process (``getrusage`` of the LF_DEM child, ``process_time`` for
loopdem), the median over rounds, which on a shared machine is what an idle core
would take; wall seconds are printed too. A step's cost excludes start-up: loopdem
times ``run`` only, LF_DEM the difference between the window and a run of one
output interval. eta_r is the window's mean-rate viscosity sigma~ dt / dgamma (the
strain average under stress control, PHYSICS.md §9), under rate control the mean of
the instantaneous values sampled every interval; ``eta(1st)`` the instantaneous
value at the first sample (``--interval``, default 0.01 strain), where the two
trajectories still agree closely.

The window starts from the packing or, with ``--preshear 1``, from the positions
after one strain unit of shear by loopdem (closer to the steady state; neither code
has a contact history at the start, LF_DEM's file carries none).

Run: ``python -m benchmarks.versus_lfdem [--lfdem PATH] [--sizes 500 1000 4000]
[--strain 0.1] [--preshear 1] [--repeats 2] [--control stress|rate] [--stress 3]
[--rate 1] [--kn 500] [--mu 1] [--tag NAME]``. Without ``--lfdem``
(or with a path that is not an executable) loopdem runs alone and says so. Writes
``docs/figures/versus_lfdem.csv`` and ``versus_lfdem.png`` (``versus_lfdem_NAME.*``
with ``--tag NAME``).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from benchmarks.common import FIGURES, machine_note, print_table, save_figure, write_csv
from framework.box import LeesEdwardsBox
from framework.configuration_files import read_lfdem_configuration, write_lfdem_configuration
from framework.control import Control, RateControl, StressControl
from framework.integrators import Euler, StepRule
from framework.observer import Observer
from framework.packing import Packing, random_packing
from framework.simulation import Simulation
from framework.state import State
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag
from observers.rheology import Rheology

#: LF_DEM's single-thread environment
LFDEM_THREADS = {"OMP_THREAD_LIMIT": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
#: loopdem's faster settings (PHYSICS.md §6.6, §8.6)
FASTER_TOLERANCE = 1e-4


@dataclass(frozen=True)
class Scene:
    """The physical parameters shared by both codes.

    ``control`` is ``"stress"`` (sigma~ = ``stress`` [sigma0]) or ``"rate"`` (gd =
    ``rate`` [gd0]). The contacts carry the CLM with ``mu`` except under rate control
    with ``mu = 0``, where they are frictionless (LF_DEM's ``friction_model = 0``;
    under stress control LF_DEM's ``-s VALUEcl`` always switches the CLM on). kn
    (kt = kn/2) is in F0/a, F0 the critical load; frictionless, F0 is only the unit
    that makes ``rate`` and ``kn`` numbers: F0 = 6 pi eta0 a^2 gd0.
    """

    control: str = "stress"
    stress: float = 3.0
    rate: float = 1.0
    kn: float = 500.0
    mu: float = 1.0
    disp_max: float = 1e-3
    interval: float = 0.01

    def __post_init__(self) -> None:
        if self.control not in ("stress", "rate"):
            raise ValueError(f"control must be 'stress' or 'rate', got {self.control!r}")
        if not (self.stress > 0 and self.rate > 0 and self.kn > 0 and self.mu >= 0):
            raise ValueError(
                f"need stress > 0, rate > 0, kn > 0 and mu >= 0, got stress {self.stress}, "
                f"rate {self.rate}, kn {self.kn}, mu {self.mu}"
            )

    @property
    def frictionless(self) -> bool:
        """Frictionless contacts (rate control with mu = 0)."""
        return self.control == "rate" and self.mu == 0

    @property
    def lfdem_unit(self) -> str:
        """LF_DEM's force-unit suffix of the scene: ``h`` (hydrodynamic) frictionless, else ``cl``.

        The critical load cannot be a unit of a frictionless run: LF_DEM switches to
        the CLM whenever a critical load is defined. Its hydrodynamic force unit is
        F_H = 6 pi eta0 a^2 gd = ``rate`` F0.
        """
        return "h" if self.frictionless else "cl"

    def lfdem_arguments(self) -> list[str]:
        """LF_DEM's control option: ``-s SIGMAcl``, ``-r RATEcl``, or ``-r 1h`` frictionless.

        ``-r Xcl`` sets gd = X F_cl / (6 pi eta0 a^2) = X gd0; ``-r 1h`` runs at the
        unit rate of the hydrodynamic units, and kn in those units carries the rate
        (:meth:`lfdem_parameters`).
        """
        if self.control == "stress":
            return ["-s", f"{self.stress:.12g}cl"]
        return ["-r", "1h" if self.frictionless else f"{self.rate:.12g}cl"]

    def lfdem_parameters(self, strain: float) -> str:
        """LF_DEM parameter file for a run of ``strain`` (times in strain units, suffix h)."""
        unit = self.lfdem_unit
        # kn in F_H/a = (kn/rate) F0/a frictionless
        kn = self.kn / self.rate if self.frictionless else self.kn
        friction = (
            ["friction_model = 0"]
            if self.frictionless
            else ["friction_model = 2", f"mu_static = {self.mu:.12g}"]
        )
        lines = [
            "lubrication_model = tangential", "lub_max_gap = 0.5",
            "lub_reduce_parameter = 1e-3", "sd_coeff = 1", *friction,
            f"kn = {kn:.12g}{unit}", "kt = 0.5kn", "kr = 0kn",
            f"contact_relaxation_time = -1{unit}", f"contact_relaxation_time_tan = -1{unit}",
            "integration_method = 0", "fixed_dt = false", f"disp_max = {self.disp_max:g}",
            f"time_end = {strain:.12g}h", f"time_interval_output_data = {self.interval:g}h",
            f"time_interval_output_config = {strain:.12g}h", "out_data_particle = false",
            "out_data_interaction = false", "origin_zero_flow = true",
        ]  # fmt: skip
        return "".join(f"{line};\n" for line in lines)

    def loopdem_control(self) -> Control:
        """The loopdem control of the scene."""
        if self.control == "stress":
            return StressControl(self.stress)
        return RateControl(self.rate)

    def describe(self) -> str:
        """One line naming the control and the friction."""
        control = (
            f"sigma~ {self.stress:g}" if self.control == "stress" else f"rate {self.rate:g} gd0"
        )
        friction = "frictionless" if self.frictionless else f"CLM mu {self.mu:g}"
        return f"{control}, {friction}, kn {self.kn:g}"


@dataclass
class Result:
    """One run: steps, CPU and wall seconds of the steps, viscosities."""

    steps: int
    cpu: float
    wall: float
    strain: float
    eta_mean: float
    eta_first: float


def window_viscosity(scene: Scene, time: float, strain: float, samples: np.ndarray) -> float:
    """eta_r of a window from its start [dimensionless].

    Under stress control the mean-rate viscosity sigma~ ``time / strain`` (``time``
    in 1/gd0, ``strain`` the window's, PHYSICS.md §9); under rate control (time and
    strain averages coincide) the mean of the instantaneous eta_r ``samples`` at every
    interval after the start, which both codes take at the same strains.
    """
    if scene.control == "stress":
        return scene.stress * time / strain
    return float(np.mean(samples))


def loopdem_simulation(
    packing: Packing, scene: Scene, faster: bool, observers: Sequence[Observer] = ()
) -> Simulation:
    """A loopdem run with LF_DEM's conventions; ``faster``: implicit springs, error control."""
    state = State(packing.positions, np.zeros(len(packing.radii)), packing.radii,
                  LeesEdwardsBox(packing.lx, packing.ly))  # fmt: skip
    contact = LinearSpringContact(
        kn=scene.kn, kt=scene.kn / 2,
        friction=None if scene.frictionless else CriticalLoad(scene.mu),
        dashpot=ContactDashpot(relaxation_time=-1.0),
    )  # fmt: skip
    return Simulation(
        state,
        [StokesDrag(), Lubrication(rotation_stresslet="lfdem"), contact],
        scene.loopdem_control(),
        integrator=Euler(springs="implicit" if faster else "explicit"),
        step_rule=StepRule(
            disp_max=scene.disp_max, error_tolerance=FASTER_TOLERANCE if faster else None
        ),
        observers=observers,
        jamming=None,
    )


def loopdem_run(path: Path, scene: Scene, strain: float, faster: bool) -> Result:
    """Run loopdem from the LF_DEM-format file ``path`` for ``strain``."""
    rheology = Rheology(every=scene.interval, at_start=True)
    sim = loopdem_simulation(read_lfdem_configuration(path), scene, faster, [rheology])
    cpu, wall = time.process_time(), time.perf_counter()
    summary = sim.run(strain=strain)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    eta = rheology.columns()["eta_r"]
    mean = window_viscosity(scene, sim.state.time, sim.state.strain, eta[1:])
    return Result(summary.steps, cpu, wall, sim.state.strain, mean, float(eta[1]))


def presheared(packing: Packing, scene: Scene, strain: float) -> Packing:
    """The packing after ``strain`` of shear (loopdem, matched settings), as a new packing.

    LF_DEM's configuration file has no contact history, so both codes start from the
    positions alone. ``strain * ly / lx`` must be a whole number: the Lees–Edwards
    offset is then back to zero, as the file format assumes.
    """
    turns = strain * packing.ly / packing.lx
    if abs(turns - round(turns)) > 1e-9:
        raise ValueError(
            f"--preshear {strain} leaves a Lees-Edwards offset; use a multiple of lx/ly "
            f"= {packing.lx / packing.ly:.6g}"
        )
    # the explicit scheme ends on the strain target exactly, so the offset is 0 to
    # round-off (an implicit step may pass the target by ~1e-7)
    sim = loopdem_simulation(packing, scene, faster=False)
    sim.run(strain=strain)
    box = sim.state.box
    assert min(box.offset, box.lx - box.offset) < 1e-9 * box.lx
    return Packing(sim.state.positions, packing.radii, packing.lx, packing.ly)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def lfdem_once(binary: Path, folder: Path, config: Path, scene: Scene, strain: float) -> Result:
    """One LF_DEM run of ``strain`` in ``folder`` (CPU from getrusage of the child)."""
    for old in folder.glob("*_shear.dat"):
        old.unlink()
    parameters = folder / "parameters.txt"
    parameters.write_text(scene.lfdem_parameters(strain))
    env = dict(os.environ, **LFDEM_THREADS)
    cpu, wall = _children_cpu(), time.perf_counter()
    subprocess.run(
        [str(binary), *scene.lfdem_arguments(), config.name, parameters.name],
        cwd=folder, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    cpu, wall = _children_cpu() - cpu, time.perf_counter() - wall
    steps = int(np.loadtxt(next(folder.glob("t_*_shear.dat")), ndmin=2)[0, 3])
    data = np.loadtxt(next(folder.glob("data_*_shear.dat")), ndmin=2)
    # columns: 1 time, 2 strain, 4 viscosity (LF_DEM's data header)
    first = data[np.argmin(abs(data[:, 1] - scene.interval)), 3] if len(data) > 1 else np.nan
    eta_mean = window_viscosity(scene, data[-1, 0], data[-1, 1], data[1:, 3])
    return Result(steps, cpu, wall, float(data[-1, 1]), eta_mean, float(first))


def lfdem_run(binary: Path, folder: Path, config: Path, scene: Scene, strain: float) -> Result:
    """LF_DEM over ``strain`` with its start-up taken off.

    A run of one output interval from the same start gives, by difference, the
    seconds per step of the window's steps.
    """
    short = lfdem_once(binary, folder, config, scene, scene.interval)
    full = lfdem_once(binary, folder, config, scene, strain)
    extra = max(full.steps - short.steps, 1)
    full.cpu = (full.cpu - short.cpu) / extra * full.steps
    full.wall = (full.wall - short.wall) / extra * full.steps
    return full


def warm_up(scene: Scene) -> None:
    """Load (or compile) loopdem's numba kernels for ``scene`` before anything is timed."""
    folder = Path(tempfile.mkdtemp(prefix="loopdem-warmup-"))
    # a high stress forms contacts within the short run
    quick = replace(scene, stress=50.0) if scene.control == "stress" else scene
    try:
        path = folder / "warmup.dat"
        write_lfdem_configuration(path, random_packing(200, 0.78, seed=2))
        for faster in (False, True):
            loopdem_run(path, quick, 0.02, faster)
    finally:
        shutil.rmtree(folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lfdem", type=Path, help="path to an LF_DEM binary")
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 4000])
    parser.add_argument("--strain", type=float, default=0.1, help="strain window")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument(
        "--control", choices=["stress", "rate"], default="stress", help="imposed stress or rate"
    )
    parser.add_argument("--stress", type=float, default=3.0, help="sigma~ (LF_DEM -s VALUEcl)")
    parser.add_argument("--rate", type=float, default=1.0, help="gd/gd0 under --control rate")
    parser.add_argument("--kn", type=float, default=500.0, help="kn [F0/a]")
    parser.add_argument(
        "--mu", type=float, default=1.0, help="CLM mu; 0 under --control rate: frictionless"
    )
    parser.add_argument("--area-fraction", type=float, default=0.78)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--interval",
        type=float,
        default=0.01,
        help="strain between samples (LF_DEM's short run is one interval)",
    )
    parser.add_argument(
        "--preshear",
        type=float,
        default=0.0,
        help="strain of shear before the window (a multiple of lx/ly)",
    )
    parser.add_argument("--no-faster", action="store_true", help="skip loopdem's faster row")
    parser.add_argument("--tag", default="", help="suffix of the CSV/PNG names")
    args = parser.parse_args()
    scene = Scene(control=args.control, stress=args.stress, rate=args.rate, kn=args.kn,
                  mu=args.mu, interval=args.interval)  # fmt: skip
    if not args.interval < args.strain:
        raise SystemExit("--interval must be shorter than the --strain window")
    binary = args.lfdem.resolve() if args.lfdem else None
    if binary is not None and not (binary.is_file() and os.access(binary, os.X_OK)):
        print(f"{binary} is not an executable file: running loopdem alone")
        binary = None
    if binary is None:
        print("No LF_DEM binary given (--lfdem PATH): loopdem runs alone.")
    print(machine_note())
    warm_up(scene)
    variants = ["matched"] + ([] if args.no_faster else ["faster"])
    codes = (["LF_DEM"] if binary else []) + [f"loopdem {v}" for v in variants]
    rows, records = [], []
    for n in args.sizes:
        folder = Path(tempfile.mkdtemp(prefix=f"versus-lfdem-{n}-"))
        packing = random_packing(n, args.area_fraction, seed=args.seed)
        if args.preshear:
            packing = presheared(packing, scene, args.preshear)
        config = folder / f"D2N{n}VF{args.area_fraction:g}Bidi1.4_0.5Square_{args.seed}.dat"
        write_lfdem_configuration(config, packing)
        runs: dict[str, list[Result]] = {code: [] for code in codes}
        for repeat in range(args.repeats):
            for code in codes if repeat % 2 == 0 else codes[::-1]:
                if code == "LF_DEM":
                    assert binary is not None
                    result = lfdem_run(binary, folder, config, scene, args.strain)
                else:
                    result = loopdem_run(config, scene, args.strain, code.endswith("faster"))
                runs[code].append(result)
                print(f"  N={n} {code}: {result.steps} steps, {result.cpu:.1f} CPU s, "
                      f"{result.wall:.1f} wall s", flush=True)  # fmt: skip
        reference = runs["LF_DEM"][0] if binary else None
        median_cpu = {code: float(np.median([r.cpu for r in runs[code]])) for code in codes}
        matched_cost = None
        for code in codes:
            first = runs[code][0]
            cpu = median_cpu[code]
            wall = float(np.median([r.wall for r in runs[code]]))
            per_strain = first.steps / first.strain
            seconds_per_strain = cpu / first.strain
            if code == "loopdem matched":
                matched_cost = seconds_per_strain
            ratio = (
                median_cpu["LF_DEM"] / reference.strain / seconds_per_strain if reference else None
            )
            agreement = first.eta_mean / reference.eta_mean - 1 if reference else None
            record = {
                "N": n, "code": code, "steps": first.steps, "steps_per_strain": per_strain,
                "cpu_ms_per_step": 1e3 * cpu / first.steps, "cpu_s_per_strain": seconds_per_strain,
                "wall_s_per_strain": wall / first.strain, "eta_r": first.eta_mean,
                "eta_first": first.eta_first,
                "lfdem_over_this": ratio if ratio is not None else float("nan"),
                "eta_r_vs_lfdem": agreement if agreement is not None else float("nan"),
            }  # fmt: skip
            records.append(record)
            rows.append([n, code, first.steps, per_strain, record["cpu_ms_per_step"],
                         seconds_per_strain, record["wall_s_per_strain"],
                         "-" if ratio is None else f"{ratio:.2f}", first.eta_mean,
                         "-" if agreement is None else f"{agreement:+.2%}",
                         first.eta_first])  # fmt: skip
        if matched_cost is not None and "loopdem faster" in runs:
            faster = float(np.median([r.cpu for r in runs["loopdem faster"]]))
            print(f"  N={n}: faster settings take {matched_cost / (faster / args.strain):.2f}x "
                  "less CPU per strain than the matched ones")  # fmt: skip
        shutil.rmtree(folder)
    print(f"\nphi {args.area_fraction}, {scene.describe()}, Euler, disp_max "
          f"{scene.disp_max:g}, strain window "
          f"{args.strain:g} after {args.preshear:g} of preshear, median of {args.repeats} "
          "alternating runs (CPU time)")  # fmt: skip
    print_table(["N", "code", "steps", "steps/strain", "ms/step", "s/strain", "wall s/strain",
                 "LF_DEM/this", "eta_r", "vs LF_DEM", "eta(1st)"], rows)  # fmt: skip
    tag = f"_{args.tag}" if args.tag else ""
    write_csv(FIGURES / f"versus_lfdem{tag}.csv", list(records[0]), [list(r.values())
              for r in records])  # fmt: skip
    plot(records, f"versus_lfdem{tag}.png")


def plot(records: list[dict], name: str) -> None:
    """Steps per strain and CPU seconds per strain against N, one line per code."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for code in dict.fromkeys(r["code"] for r in records):
        mine = [r for r in records if r["code"] == code]
        sizes = [r["N"] for r in mine]
        axes[0].plot(sizes, [r["steps_per_strain"] for r in mine], "-o", label=code)
        axes[1].plot(sizes, [r["cpu_s_per_strain"] for r in mine], "-o", label=code)
    for ax, label in zip(axes, ["steps per strain", "CPU s per strain"], strict=True):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("N")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.suptitle("loopdem and LF_DEM, same configurations and parameters")
    fig.tight_layout()
    save_figure(fig, name)


if __name__ == "__main__":
    main()
