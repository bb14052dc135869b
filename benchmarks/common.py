"""Shared helpers of the benchmark scripts: scenes built in code, timing, tables."""

from __future__ import annotations

import time
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from framework.box import LeesEdwardsBox
from framework.checkpoint import Checkpoint, checkpointed_scene, read_checkpoint
from framework.config import SceneConfig
from framework.control import StressControl
from framework.packing import random_packing
from framework.simulation import Simulation
from framework.state import State
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"

#: what a point's help says it may be given (:func:`checkpointed_point`)
POINT_HELP = (
    "a run or sweep-point folder with a checkpoint, or a sweep store's checkpoint file "
    "(STORE/points/<id>.checkpoint.npz, STORE/in-progress/<id>.checkpoint.npz)"
)


def checkpointed_point(
    path: str | Path, overrides: dict[str, Any] | None = None
) -> tuple[str, SceneConfig, Checkpoint]:
    """The name, scene (with dotted ``overrides``) and checkpoint of a point to continue.

    ``path`` is a run or sweep-point folder (its latest intact checkpoint, named by the
    folder) or a checkpoint file, such as the one a sweep store keeps of a jammed,
    undecided or unfinished point (named by the file without ``.checkpoint.npz``), so
    a fresh clone continues a stored point without its run folder. The scene is the
    one the checkpoint was written by (its header).
    """
    path = Path(path)
    checkpoint = read_checkpoint(path)
    name = (
        path.name if path.is_dir() else path.name.removesuffix(".npz").removesuffix(".checkpoint")
    )
    return name, checkpointed_scene(checkpoint, overrides), checkpoint


def packed_state(n: int, area_fraction: float, seed: int = 1) -> State:
    """A relaxed random bidisperse packing as a State."""
    packing = random_packing(n, area_fraction, seed=seed)
    return State(
        packing.positions, np.zeros(n), packing.radii, LeesEdwardsBox(packing.lx, packing.ly)
    )


def seed_scene(
    n: int,
    stress: float = 3.0,
    kn: float = 500.0,
    mu: float = 1.0,
    lubrication: bool = True,
    dashpot: ContactDashpot | None = None,
    solver_backend: str = "auto",
    area_fraction: float = 0.78,
) -> Simulation:
    """The seed's scene (CLM, stress control) with the given pieces switched on."""
    models = [StokesDrag()]
    if lubrication:
        models.append(Lubrication())
    models.append(LinearSpringContact(kn=kn, kt=kn / 2, friction=CriticalLoad(mu), dashpot=dashpot))
    return Simulation(
        packed_state(n, area_fraction), models, StressControl(stress), solver_backend=solver_backend
    )


def time_steps(
    sim: Simulation, steps: int, warmup: int = 20, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, int]:
    """Seconds of ``clock`` per step over ``steps`` steps after a warm-up; also the steps taken."""
    sim.run(max_steps=warmup)
    sim.timers.reset()
    start_step = sim.state.step
    start_strain = sim.state.strain
    started = clock()
    sim.run(max_steps=steps)
    seconds = clock() - started
    taken = sim.state.step - start_step
    sim.strain_per_step = (sim.state.strain - start_strain) / max(taken, 1)
    return seconds / max(taken, 1), taken


#: engine modules whose section timers (``sim.timers``) read ``perf_counter``
TIMED_MODULES = (
    "framework.simulation",
    "framework.dynamics",
    "framework.resistance",
    "framework.integrators",
)


def time_sections_in_process_time() -> None:
    """Make the engine's section timers read process CPU time instead of wall time.

    For benchmarks only (it rebinds ``perf_counter`` in :data:`TIMED_MODULES` for the
    rest of the process): on a shared machine the CPU time of a single-threaded run is
    what an idle core would take, while wall time grows with the load.
    """
    import importlib

    for name in TIMED_MODULES:
        importlib.import_module(name).perf_counter = time.process_time  # type: ignore[attr-defined]


def print_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Print a plain aligned table."""
    cells = [[str(h) for h in headers]] + [
        [f"{v:.4g}" if isinstance(v, float) else str(v) for v in row] for row in rows
    ]
    widths = [max(len(r[k]) for r in cells) for k in range(len(headers))]
    for k, row in enumerate(cells):
        print("  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)))
        if k == 0:
            print("  ".join("-" * w for w in widths))


# --- helpers of the accuracy / stability / model studies (issue 6) ----------------------

#: the seed scene's contact dashpot (LF_DEM's default relaxation time 1e-3)
SEED_DASHPOT = ContactDashpot(relaxation_time=1e-3)


def seed_models(
    kn: float = 2000.0,
    kt: float | None = None,
    mu: float | None = 1.0,
    lubrication: str | None = "tangential",
    rotation_stresslet: str = "jeffrey",
    dashpot: ContactDashpot | None = SEED_DASHPOT,
    bound: str = "mu_(Fn-F0)",
) -> list:
    """The seed's model list with each choice exposed.

    ``mu=None`` drops friction (no tangential springs), ``lubrication=None`` drops
    the lubrication model, ``dashpot=None`` the contact dashpot; ``kt`` defaults
    to ``kn / 2`` with friction and 0 without.
    """
    models: list = [StokesDrag()]
    if lubrication is not None:
        models.append(Lubrication(mode=lubrication, rotation_stresslet=rotation_stresslet))
    friction = CriticalLoad(mu, bound=bound) if mu is not None else None
    if kt is None:
        kt = kn / 2 if friction is not None else 0.0
    models.append(LinearSpringContact(kn=kn, kt=kt, friction=friction, dashpot=dashpot))
    return models


def lees_edwards_difference(a: np.ndarray, b: np.ndarray, box: LeesEdwardsBox) -> np.ndarray:
    """Displacement ``a - b`` of two sets of wrapped positions in the same sheared box.

    A particle that crossed the top/bottom boundary in one run and not in the
    other is compared through the Lees–Edwards image (x shifted by the offset).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    up = d[:, 1] > 0.5 * box.ly
    down = d[:, 1] < -0.5 * box.ly
    d[up, 1] -= box.ly
    d[up, 0] -= box.offset
    d[down, 1] += box.ly
    d[down, 0] += box.offset
    d[:, 0] -= box.lx * np.round(d[:, 0] / box.lx)
    return d


def rms_difference(a: np.ndarray, b: np.ndarray, box: LeesEdwardsBox) -> float:
    """Root-mean-square of :func:`lees_edwards_difference` over particles [a]."""
    d = lees_edwards_difference(a, b, box)
    return float(np.sqrt(np.mean(np.einsum("ij,ij->i", d, d))))


def contact_energy(sim: Simulation) -> tuple[float, int]:
    """Spring energy ``sum (kn a_bar d^2 + kt a_bar |zeta|^2) / 2`` [F0 a] and the contact count."""
    model = sim.contact_model
    if model is None:
        return 0.0, 0
    pairs, state = sim.pairs, sim.state
    index = np.flatnonzero(pairs.gap <= 0.0)
    a_bar = 0.5 * (state.radii[pairs.i[index]] + state.radii[pairs.j[index]])
    energy = 0.5 * model.kn * a_bar * pairs.gap[index] ** 2
    stretch = state.contacts.stretch
    if stretch is not None and len(index):
        energy = energy + 0.5 * model.kt * a_bar * np.einsum("ij,ij->i", stretch, stretch)
    return float(energy.sum()), len(index)


def write_csv(path: Path, headers: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    """Write a header and rows to ``path`` (folders created)."""
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(headers)
        writer.writerows(rows)


def read_csv(path: Path, text: Collection[str] = ()) -> list[dict]:
    """Rows of a CSV from :func:`write_csv`: ``text`` columns as strings, the rest as floats."""
    import csv

    with open(path, newline="") as handle:
        return [{k: (v if k in text else float(v)) for k, v in row.items()}
                for row in csv.DictReader(handle)]  # fmt: skip


def save_figure(fig: Any, name: str, dpi: int = 110) -> Path:
    """Save a matplotlib figure as ``docs/figures/<name>`` (folder created); return the path."""
    path = FIGURES / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def machine_note() -> str:
    """One line on the machine: cores and load average (the cores are shared)."""
    import os

    load = os.getloadavg()
    return (
        f"{os.cpu_count()} cores, shared with other jobs; load average "
        f"{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1 / 5 / 15 min)"
    )


def relaxation_times(kn: float, kt: float, dashpot_time: float = 1e-3) -> tuple[float, float]:
    """Relaxation times (tau_n, tau_t) [1/gd0] of a small–small contact (PHYSICS.md §8.4).

    Normal: the two-body mode with drag and the dashpot in parallel,
    ``tau_n = (1 + beta_n s) / (kn a_bar s)`` with ``s = 1/a_i + 1/a_j = 2``,
    ``a_bar = 1`` and ``beta_n = kn tau`` for a dashpot of relaxation time
    ``tau > 0`` (``1/(4 delta_L) = 250`` for lubrication at contact,
    ``dashpot_time <= 0``), i.e. ``tau_n = 1/(2 kn) + tau``. Tangential: the
    isolated sliding mode with drag and the default tangential dashpot,
    ``tau_t = 1 / (0.70 kt a_bar)``. Explicit Euler is stable for ``dt < 2 tau``.
    """
    beta_n = kn * dashpot_time if dashpot_time > 0 else 250.0
    tau_n = (1.0 + 2.0 * beta_n) / (2.0 * kn)
    tau_t = 1.0 / (0.70 * kt) if kt > 0 else float("inf")
    return tau_n, tau_t


def strain_averaged_viscosity(
    columns: dict[str, np.ndarray], stress: float | None, start: float = 0.0, blocks: int = 8
):
    """Strain average of eta_r over the samples after strain ``start``, with its block error.

    Under stress control (``stress`` = sigma~) the average over each sampling
    interval is exact: ``(1/dgamma) int eta_r dgamma = sigma~ dt / dgamma``
    (since ``dt = dgamma / gd``), so the values averaged are ``sigma~ dt /
    dgamma`` of consecutive samples; their mean is the mean-rate viscosity
    ``sigma~ / <gd>_t`` of PHYSICS.md §9, and it stays meaningful when gd~
    passes through zero. Under rate control (``stress=None``) the instantaneous
    ``eta_r`` samples are averaged.
    """
    from framework.statistics import block_average

    strain = np.asarray(columns["strain"], dtype=float)
    kept = strain > start
    if stress is None:
        return block_average(np.asarray(columns["eta_r"])[kept], blocks)
    time = np.asarray(columns["time"], dtype=float)[kept]
    strain = strain[kept]
    return block_average(stress * np.diff(time) / np.diff(strain), blocks)
