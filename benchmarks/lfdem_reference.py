"""loopdem against the reference LF_DEM run, side by side (tests/data/lfdem_phi076).

Runs the reference scene (N = 500, phi = 0.76, sigma~ = 50, CLM mu = 1, kn = 3000,
lubrication at contact) twice — with LF_DEM's conventions
(``rotation_stresslet="lfdem"``) and with loopdem's default (Jeffrey) — and prints
eta_r, Z, Z_f and the minimum gap every 0.01 strain next to LF_DEM's rows, with the
relative difference of eta_r.

Run: ``python -m benchmarks.lfdem_reference [--strain 0.1]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks.common import print_table
from framework.box import LeesEdwardsBox
from framework.configuration_files import read_lfdem_configuration
from framework.control import StressControl
from framework.simulation import Simulation
from framework.state import State
from models.contact import ContactDashpot, LinearSpringContact
from models.friction import CriticalLoad
from models.lubrication import Lubrication
from models.stokes_drag import StokesDrag
from observers.rheology import Rheology

REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "data" / "lfdem_phi076"
DATA = REFERENCE / "data_D2N500VF0.76Bidi1.4_0.5Square_1__clm_kn3000_stress50cl_shear.dat"


def run(rotation_stresslet: str, strain: float) -> dict[str, np.ndarray]:
    packing = read_lfdem_configuration(REFERENCE / "D2N500VF0.76Bidi1.4_0.5Square_1_.dat")
    state = State(packing.positions, np.zeros(len(packing.radii)), packing.radii,
                  LeesEdwardsBox(packing.lx, packing.ly))  # fmt: skip
    contact = LinearSpringContact(kn=3000.0, kt=1500.0, friction=CriticalLoad(1.0),
                                  dashpot=ContactDashpot(relaxation_time=-1.0))  # fmt: skip
    rheology = Rheology(every=0.01, at_start=True)
    sim = Simulation(
        state,
        [StokesDrag(), Lubrication(rotation_stresslet=rotation_stresslet), contact],
        StressControl(50.0),
        observers=[rheology],
    )
    sim.run(strain=strain)
    return rheology.columns()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strain", type=float, default=0.1)
    args = parser.parse_args()
    reference = np.loadtxt(DATA)
    lfdem, jeffrey = run("lfdem", args.strain), run("jeffrey", args.strain)
    rows = []
    for k, strain in enumerate(lfdem["strain"]):
        ref = reference[np.argmin(abs(reference[:, 1] - strain))]
        rows.append([
            f"{strain:.2f}", ref[3], lfdem["eta_r"][k], lfdem["eta_r"][k] / ref[3] - 1,
            jeffrey["eta_r"][k], jeffrey["eta_r"][k] / ref[3] - 1,
            f"{ref[17]:.3f}/{lfdem['Z'][k]:.3f}", f"{ref[18]:.3f}/{lfdem['Z_mu'][k]:.3f}",
            ref[14], lfdem["min_reduced_gap"][k],
        ])  # fmt: skip
    print_table(
        ["strain", "eta LF_DEM", "eta lfdem", "rel", "eta jeffrey", "rel", "Z LF/ours",
         "Zf LF/ours", "min gap LF", "min gap ours"],
        rows,
    )  # fmt: skip


if __name__ == "__main__":
    main()
