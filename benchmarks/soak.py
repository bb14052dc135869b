"""Soak test: many steps of a small scene with every observer, memory sampled.

Runs ``--steps`` steps (default 1e5) of a 100-particle frictional scene with
lubrication, the Rheology, Loops, MCAP, rerun and Checkpoint observers (sampling
every 0.01 strain), and prints the resident memory every tenth of the run. The
memory should level off once the loggers' buffers are full: growth beyond that
is a leak. Writes ``docs/figures/soak.csv``.

Run: ``python -m benchmarks.soak [--steps 100000]``.
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

from benchmarks.common import FIGURES, print_table
from framework.build import build_simulation
from framework.config import parse_scene

SCENE = {
    "name": "soak",
    "seed": 2,
    "particles": {"n": 100, "area_fraction": 0.78},
    "control": {"type": "stress", "stress": 5.0},
    "models": [
        {"type": "stokes_drag"},
        {"type": "lubrication"},
        {
            "type": "linear_spring_contact",
            "kn": 2000.0,
            "friction": {"type": "critical_load", "mu": 1.0},
            "dashpot": {"relaxation_time": 1e-3},
        },
    ],
    "run": {"strain": 1000.0},
    "observers": [
        {"type": "rheology", "every": 0.01},
        {"type": "loops", "every": 0.01},
        {"type": "mcap", "every": 0.01},
        {"type": "rerun", "every": 0.01},
        {"type": "checkpoint", "every": 0.5},
    ],
}


def resident_mib() -> float:
    """Resident set size of this process [MiB] (from /proc/self/statm)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        sim = build_simulation(parse_scene(SCENE), folder)
        chunk = max(1, args.steps // 10)
        started = time.perf_counter()
        for k in range(10):
            # one run() per chunk: each opens new log segments, like a resumed run
            sim.run(max_steps=chunk)
            samples = len(sim.observers[0].records)
            wall = time.perf_counter() - started
            rows.append([(k + 1) * chunk, sim.state.strain, samples, resident_mib(), wall])
    print_table(["steps", "strain", "samples", "RSS MiB", "wall s"], rows)
    FIGURES.mkdir(parents=True, exist_ok=True)
    with open(FIGURES / "soak.csv", "w", newline="") as handle:
        csv.writer(handle).writerows([["steps", "strain", "samples", "rss_mib", "wall_s"], *rows])


if __name__ == "__main__":
    main()
