"""Shared helpers of the benchmark scripts: scenes built in code, timing, tables."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from framework.box import LeesEdwardsBox
from framework.control import StressControl
from framework.initial import random_packing
from framework.simulation import Simulation
from framework.state import State
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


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


def time_steps(sim: Simulation, steps: int, warmup: int = 20) -> tuple[float, int]:
    """Wall seconds per step over ``steps`` steps after a warm-up; also the steps taken."""
    sim.run(max_steps=warmup)
    sim.timers.reset()
    start_step = sim.state.step
    start_strain = sim.state.strain
    started = time.perf_counter()
    sim.run(max_steps=steps)
    seconds = time.perf_counter() - started
    taken = sim.state.step - start_step
    sim.strain_per_step = (sim.state.strain - start_strain) / max(taken, 1)
    return seconds / max(taken, 1), taken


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
