"""Shear jamming is a result: detection, status ``jammed``, exit code 4, sweeps, progress.

The criterion (framework.jamming): under imposed stress sigma~ a run is jammed when
its strain advanced by less than ``jam_strain`` over the time a fluid of relative
viscosity ``jam_viscosity`` takes to shear that much, T = jam_strain jam_viscosity /
sigma~. The plumbing tests use a threshold just above the solvent's eta_r = 1, which
every dense scene exceeds, so they jam deterministically after one window.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml
from helpers import clm_models

from framework.checkpoint import read_checkpoint
from framework.jamming import JamCriterion, JamDetector
from workflows.cli import main
from workflows.figures.data import load_results
from workflows.progress import RunProgress
from workflows.sweep.driver import run_sweep
from workflows.sweep.spec import parse_sweep

SCENE = {
    "name": "jam",
    "seed": 1,
    "particles": {"n": 40, "area_fraction": 0.7},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=1000.0),
    # every state with eta_r > 1.01 advances less than 0.005 in T = 0.005 * 1.01 / 5
    "run": {"strain": 0.05, "jam_viscosity": 1.01, "jam_strain": 0.005},
    "observers": [{"type": "rheology", "every": 0.005}, {"type": "mcap", "every": 0.005}],
}


def test_window_and_decision():
    detector = JamDetector(JamCriterion(viscosity=1e4, strain=0.01), stress=10.0)
    assert detector.window == pytest.approx(10.0)  # 0.01 * 1e4 / 10
    # flowing at eta_r = 1e3 (rate 0.01): never jammed, over many windows
    assert not any(detector.update(0.1 * k, 1e-3 * k) for k in range(1, 2000))
    # then the rate drops to 1e-5 (eta_r = 1e6): jammed once a full window has passed
    t0, s0 = 0.1 * 1999, 1e-3 * 1999
    verdicts = [detector.update(t0 + 0.1 * k, s0 + 1e-6 * k) for k in range(1, 200)]
    first = verdicts.index(True)
    # the window still holds the last flow while that is more than 0.01 of strain (the
    # last 1 time unit at rate 0.01); the oldest mark lags by at most 1/8 window
    assert 9.0 <= 0.1 * (first + 1) <= 9.0 + 10.0 / 8 + 0.1
    assert detector.mean_viscosity(t0 + 20, s0 + 2e-5, 10.0) > 1e4


def test_back_and_forth_without_net_strain_is_jammed():
    # a transiently negative rate (DST) that comes back: the net strain counts
    detector = JamDetector(JamCriterion(viscosity=100.0, strain=0.01), stress=1.0)
    strain = [0.004 * np.sin(0.5 * k) for k in range(100)]
    assert any(detector.update(0.1 * k, s) for k, s in enumerate(strain))


def test_criterion_is_validated():
    with pytest.raises(ValueError, match="> 1"):
        JamCriterion(viscosity=0.5)
    with pytest.raises(ValueError, match="> 0"):
        JamCriterion(strain=0.0)


def test_a_jammed_run_stops_with_its_status_and_exit_code_4(tmp_path, capsys):
    path = tmp_path / "jam.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 4
    printed = capsys.readouterr().out
    assert "jammed at strain" in printed and "exit code 4" in printed
    rheology = np.atleast_1d(np.genfromtxt(out / "rheology.csv", delimiter=",", names=True))
    final = float(rheology["strain"][-1])
    assert final < 0.05  # stopped before the end
    assert final % 0.005 > 1e-9  # the final sample is off the regular schedule
    assert read_checkpoint(out).header["status"] == "jammed"
    assert main(["info", str(out / "run.mcap")]) == 0
    assert "jammed" in capsys.readouterr().out
    # a jammed folder has nothing to resume
    assert main(["run", "--resume", str(out), "--no-progress"]) == 4
    assert "ended jammed" in capsys.readouterr().out


def test_jam_detection_can_be_switched_off(tmp_path):
    scene = copy.deepcopy(SCENE)
    scene["run"]["jam_viscosity"] = None
    path = tmp_path / "flow.yaml"
    path.write_text(yaml.safe_dump(scene))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0


def test_rate_control_never_jams(tmp_path):
    scene = copy.deepcopy(SCENE)
    scene["control"] = {"type": "rate", "shear_rate": 1.0}
    path = tmp_path / "rate.yaml"
    path.write_text(yaml.safe_dump(scene))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0


def test_a_jammed_sweep_point_is_a_result_marked_in_the_table(tmp_path):
    scene = copy.deepcopy(SCENE)
    scene["observers"] = [{"type": "rheology", "every": 0.005}]
    sweep = parse_sweep(
        {
            "name": "jams",
            "scene": scene,
            "grid": {"run.jam_viscosity": [1.01, None]},
            "analysis": {"transient": 0.0, "blocks": 2},
        }
    )
    result = run_sweep(sweep, tmp_path / "sweep", workers=1, stream=None)
    assert not result.failed
    table = (tmp_path / "sweep" / "results.csv").read_text()
    assert table.count('"jammed"') == 1 and table.count('"completed"') == 1
    data = load_results([tmp_path / "sweep"])
    assert len(data) == 2 and data.jammed.sum() == 1
    done = [json.loads(p.read_text()) for p in (tmp_path / "sweep").glob("points/*/done.json")]
    assert sorted(d["jammed"] for d in done) == [False, True]


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_progress_eta_comes_from_the_recent_strain_rate_and_stalls_are_reported(capsys):
    clock = FakeClock()
    bar = RunProgress(total=1.0, clock=clock)
    # 0.3 strain in the first 10 minutes, then 0.01 per minute
    for _ in range(60):
        clock.now += 10.0
        bar.update(0.005, lambda: (0.01, 500.0))
    for _ in range(60 * 6):
        clock.now += 10.0
        bar.update(0.01 / 6, lambda: (0.001, 5000.0))
    # the rate of the last 3 minutes, not the whole run's average
    assert bar.strain_per_minute() == pytest.approx(0.01, rel=1e-6)
    assert "ETA" in bar.bar.postfix and "strain/min" in bar.bar.postfix
    for _ in range(60):  # the strain stops
        clock.now += 10.0
        bar.update(0.0, lambda: (0.0, float("inf")))
    bar.close()
    assert "stalled" in capsys.readouterr().err


@pytest.mark.slow
def test_a_dense_frictional_state_jams_under_high_stress_with_implicit_springs():
    # phi 0.79 is above the frictional jamming point of the 2D mixture at mu = 1
    # (about 0.78): at sigma~ = 100 the small system stops flowing within one strain
    from pathlib import Path

    from framework.config import load_scene
    from workflows.build import build_simulation

    base = Path(__file__).parents[1] / "configs" / "seed_base.yaml"
    scene = load_scene(
        base,
        {
            "particles.n": 200, "particles.area_fraction": 0.79, "control.stress": 100.0,
            "models.2.kn": 1e4, "models.2.kt": 5e3, "integrator.springs": "implicit",
            "run.strain": 2.0, "observers": [],
        },
    )  # fmt: skip
    sim = build_simulation(scene)
    summary = sim.run(strain=2.0)
    assert summary.status == "jammed"
    assert sim.state.strain < 2.0
