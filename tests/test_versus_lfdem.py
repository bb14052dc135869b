"""The scenes of benchmarks/versus_lfdem.py: LF_DEM's input for them and loopdem's runs.

No LF_DEM binary runs here; what is checked is the translation into LF_DEM's
unit system and that loopdem's frictionless rate-controlled scene depends on the
rate only through kn / rate, which is what LF_DEM's hydrodynamic units assume.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.versus_lfdem import Scene, loopdem_run, loopdem_simulation, window_viscosity
from framework.configuration_files import write_lfdem_configuration
from framework.control import RateControl, StressControl
from framework.packing import random_packing
from models.contact import LinearSpringContact
from models.friction import CriticalLoad


def parameters(scene: Scene) -> dict[str, str]:
    """LF_DEM's parameter text of ``scene`` as keyword -> value."""
    text = scene.lfdem_parameters(0.1)
    lines = [line.rstrip(";") for line in text.splitlines()]
    assert all(" = " in line for line in lines)
    return dict(line.split(" = ") for line in lines)


def test_stress_controlled_scene_is_the_clm_in_critical_load_units() -> None:
    scene = Scene(stress=50.0, kn=3000.0, mu=1.0)
    assert scene.lfdem_arguments() == ["-s", "50cl"]
    values = parameters(scene)
    assert values["friction_model"] == "2"
    assert values["mu_static"] == "1"
    assert values["kn"] == "3000cl"
    assert values["contact_relaxation_time"] == "-1cl"
    assert values["time_end"] == "0.1h"


def test_rate_controlled_frictionless_scene_is_in_hydrodynamic_units() -> None:
    # F_H = 6 pi eta0 a^2 gd = rate F0, so kn = 500 F0/a at rate 2.5 is 200 F_H/a
    scene = Scene(control="rate", rate=2.5, kn=500.0, mu=0.0)
    assert scene.frictionless
    assert scene.lfdem_arguments() == ["-r", "1h"]
    values = parameters(scene)
    assert values["friction_model"] == "0"
    assert "mu_static" not in values
    assert values["kn"] == "200h"
    assert values["kt"] == "0.5kn"
    assert values["contact_relaxation_time"] == "-1h"
    assert values["contact_relaxation_time_tan"] == "-1h"


def test_rate_controlled_frictional_scene_gives_the_rate_in_critical_load_units() -> None:
    scene = Scene(control="rate", rate=0.3, kn=500.0, mu=0.5)
    assert not scene.frictionless
    assert scene.lfdem_arguments() == ["-r", "0.3cl"]
    values = parameters(scene)
    assert values["friction_model"] == "2"
    assert values["mu_static"] == "0.5"
    assert values["kn"] == "500cl"


def test_stress_control_with_mu_zero_stays_the_clm() -> None:
    # LF_DEM's -s VALUEcl switches the CLM on whatever friction_model says
    scene = Scene(stress=3.0, mu=0.0)
    assert not scene.frictionless
    assert parameters(scene)["friction_model"] == "2"


@pytest.mark.parametrize(
    "bad", [{"control": "strain"}, {"rate": 0.0}, {"stress": -1.0}, {"kn": 0.0}, {"mu": -0.1}]
)
def test_bad_scene_is_refused(bad: dict) -> None:
    with pytest.raises(ValueError):
        Scene(**bad)


def test_loopdem_scene_matches_the_control_and_friction() -> None:
    packing = random_packing(40, 0.78, seed=3)
    rate = loopdem_simulation(packing, Scene(control="rate", rate=2.0, mu=0.0), faster=False)
    stress = loopdem_simulation(packing, Scene(stress=3.0, mu=1.0), faster=False)
    assert isinstance(rate.control, RateControl) and rate.control.rate == 2.0
    assert isinstance(stress.control, StressControl) and stress.control.stress == 3.0
    (rate_contact,) = [m for m in rate.models if isinstance(m, LinearSpringContact)]
    (stress_contact,) = [m for m in stress.models if isinstance(m, LinearSpringContact)]
    assert rate_contact.friction is None
    assert isinstance(stress_contact.friction, CriticalLoad)


def test_window_viscosity() -> None:
    samples = np.array([10.0, 12.0, 17.0])
    stress = Scene(stress=3.0)
    assert window_viscosity(stress, time=20.0, strain=0.5, samples=samples) == 120.0
    rate = Scene(control="rate", mu=0.0)
    assert window_viscosity(rate, time=20.0, strain=0.5, samples=samples) == 13.0


def test_frictionless_rate_scene_depends_on_kn_over_rate_only(tmp_path) -> None:
    """Rate 2.5 with kn 1250 is rate 1 with kn 500 in strain: same steps, eta_r, positions.

    Every force is then proportional to the rate (drag, lubrication, the dashpot at
    lubrication's value, springs of kn / rate); LF_DEM's ``-r 1h`` with
    ``kn = (kn/rate)h`` relies on it. Round-off alone separates the two runs (1e-15
    relative here); kn 500 against 200 F_H/a changes the window mean by 3e-4.
    """
    path = tmp_path / "packing.dat"
    write_lfdem_configuration(path, random_packing(60, 0.80, seed=4))
    slow = Scene(control="rate", rate=1.0, kn=500.0, mu=0.0, interval=0.01)
    fast = Scene(control="rate", rate=2.5, kn=1250.0, mu=0.0, interval=0.01)
    assert slow.lfdem_parameters(0.02) == fast.lfdem_parameters(0.02)
    a = loopdem_run(path, slow, 0.02, faster=False)
    b = loopdem_run(path, fast, 0.02, faster=False)
    assert a.steps == b.steps > 10
    assert a.strain == pytest.approx(0.02, rel=1e-12) and b.strain == pytest.approx(0.02, rel=1e-12)
    assert math.isclose(a.eta_first, b.eta_first, rel_tol=1e-10)
    assert math.isclose(a.eta_mean, b.eta_mean, rel_tol=1e-10)
    # a different kn / rate is a different scene: the check can tell
    c = loopdem_run(path, Scene(control="rate", rate=2.5, kn=500.0, mu=0.0), 0.02, faster=False)
    assert not math.isclose(a.eta_mean, c.eta_mean, rel_tol=1e-5)
