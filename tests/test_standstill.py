"""The standstill jam test (framework.jamming, PHYSICS.md §8.8) and the run budget.

A state is jammed when, over a window W, the strain stays within 1e-5 of its value at
the window's start, every particle's net non-affine displacement within 1e-3 a and
no contact is made or broken. The test must be able to fail: a state that creeps (a
strain rate however small, a particle that drifts, a contact that flickers) is not
jammed, however high its viscosity, while the viscosity threshold of the N = 500
sweeps (1e5) calls a creep at eta_r 1e6 jammed. The numbers are constructed, so the
verdicts are exact (no tolerance).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from helpers import clm_models, make_state

from framework.config import parse_scene
from framework.jamming import (
    JamCriterion,
    JamDetector,
    RunBudget,
    StandstillCriterion,
    StandstillDetector,
    contact_relaxation_time,
    standstill_window,
)
from workflows.build import build_simulation, jam_criterion


def _static_state():
    """Four disks, two of them in contact (key 0 * 4 + 1), in a 20 x 20 box."""
    state = make_state([[5.0, 5.0], [6.9, 5.0], [12.0, 15.0], [15.0, 19.5]], [1.0] * 4)
    state.contacts.keys = np.array([1], dtype=np.int64)
    return state


def _advance(state, dt, strain_rate, drift=None):
    """Move the clocks and the box by one step of affine shear (plus a non-affine drift)."""
    d_strain = strain_rate * dt
    state.time += dt
    state.strain += d_strain
    state.positions[:, 0] += d_strain * state.positions[:, 1]
    state.box.advance(strain_rate, dt)
    if drift is not None:
        state.positions += drift * dt
    state.box.wrap(state.positions)


def test_a_static_state_is_jammed_after_one_window_and_enough_steps():
    state = _static_state()
    detector = StandstillDetector(StandstillCriterion(window=10.0, min_steps=50), state)
    verdicts = []
    for _ in range(200):
        _advance(state, 0.1, strain_rate=0.0)
        verdicts.append(detector.observe(state))
    # 10 time units of standstill after step 100 (0.1 per step, at least 50 steps)
    first = verdicts.index(True)
    assert first in (99, 100)  # 100 additions of 0.1 round to just under or over 10
    assert detector.record.restarts == {"strain": 0, "displacement": 0, "contacts": 0}


def test_the_window_must_span_min_steps():
    state = _static_state()
    detector = StandstillDetector(StandstillCriterion(window=1.0, min_steps=100), state)
    verdicts = []
    for _ in range(150):
        _advance(state, 0.5, strain_rate=0.0)  # two steps fill the time window
        verdicts.append(detector.observe(state))
    assert verdicts.index(True) == 99


def test_a_creeping_state_is_not_jammed_however_viscous():
    # sigma~ = 30, creeping at eta_r = 1e6 (rate 3e-5): the threshold test of the N = 500
    # sweeps (1e5 over 0.01 strain) calls it jammed; the standstill test over the seed's
    # default window at sigma~ = 30 (83 time units, strain 2.5e-3 in it) does not
    stress, rate, dt = 30.0, 3e-5, 0.05
    state = _static_state()
    window = standstill_window(3000.0, 1e-3, 1e-3)
    standstill = StandstillDetector(StandstillCriterion(window), state)
    threshold = JamDetector(JamCriterion(viscosity=1e5, strain=0.01), stress)
    standstill_says, threshold_says = [], []
    for _ in range(int(3 * threshold.window / dt)):
        _advance(state, dt, rate)
        standstill_says.append(standstill.observe(state))
        threshold_says.append(threshold.observe(state))
    assert any(threshold_says)
    assert not any(standstill_says)
    assert standstill.record.restarts["strain"] > 0
    assert standstill.record.longest < window


def test_a_still_strain_with_a_drifting_particle_is_not_jammed():
    # the strain and the contacts stand; one particle drifts 2e-3 a per window
    state = _static_state()
    drift = np.zeros((4, 2))
    drift[3] = [0.0, 2e-4]  # particle 3 sits at y = 19.5 and crosses the top of the box
    detector = StandstillDetector(StandstillCriterion(window=10.0, min_steps=10), state)
    verdicts = []
    for _ in range(2000):
        _advance(state, 0.1, strain_rate=0.0, drift=drift)
        verdicts.append(detector.observe(state))
    assert not any(verdicts)
    assert detector.record.restarts["displacement"] > 0
    assert detector.record.restarts["strain"] == detector.record.restarts["contacts"] == 0
    # after 2e-3 a of drift the window restarts: the longest still span is ~5 time units
    assert detector.record.longest == pytest.approx(1e-3 / 2e-4, abs=0.11)


def test_the_displacement_is_the_true_travel_across_the_sheared_boundary():
    # particle 3 crosses the top while the box shears by 5e-6: the minimal image at the
    # current offset gives its travel (2e-4 a up), not a box length
    state = _static_state()
    detector = StandstillDetector(StandstillCriterion(window=10.0), state)
    drift = np.zeros((4, 2))
    drift[3] = [0.0, 1.0]
    _advance(state, 0.5, strain_rate=1e-5, drift=drift)
    assert state.positions[3, 1] < 1.0  # wrapped to the bottom
    displacement = detector.nonaffine_displacement(state)
    assert displacement[3] == pytest.approx(0.5, rel=1e-9)
    assert np.max(displacement[:3]) < 1e-12  # the others moved affinely only


def test_a_contact_made_and_broken_within_the_window_restarts_it():
    state = _static_state()
    detector = StandstillDetector(StandstillCriterion(window=10.0, min_steps=10), state)
    verdicts = []
    for k in range(400):
        _advance(state, 0.1, strain_rate=0.0)
        # a contact between 2 and 3 flickers on for one step every 60 steps
        on = k % 60 == 30
        state.contacts.keys = np.array([1, 11] if on else [1], dtype=np.int64)
        verdicts.append(detector.observe(state))
    assert not any(verdicts)  # 60 steps = 6 time units between flickers < 10
    assert detector.record.restarts["contacts"] > 0


def _cycling(state, k, period, amplitude=2e-3):
    """One step of a still state seen through a step with a limit cycle of ``period``.

    On one step of each period contact 2-3 (key 11) is made and particle 3 sits
    ``amplitude`` a off its place: the flicker the implicit step shows on near-zero
    gaps (docs/reproduction.md, "The jamming line at N = 1000 and 2000").
    """
    on = k % period == 1
    state.contacts.keys = np.array([1, 11] if on else [1], dtype=np.int64)
    state.positions[3, 1] = 19.5 + (amplitude if on else 0.0)


def test_a_still_state_on_a_cycle_of_the_step_is_jammed_with_its_period():
    for period in (2, 3, 4):
        state = _static_state()
        detector = StandstillDetector(StandstillCriterion(window=10.0, min_steps=50), state)
        verdicts = []
        for k in range(300):
            _advance(state, 0.1, strain_rate=0.0)
            _cycling(state, k, period)
            verdicts.append(detector.observe(state))
        # every step of period 1 restarts on the contact, so only the cycle can pass; its
        # window starts within the first period (where the start state, which is not on
        # the cycle, drops out of its first states) and spans 10 time units
        assert 99 <= verdicts.index(True) <= 100 + period, period
        assert detector.period == period
        assert detector.record.restarts["contacts"] > 0
        assert detector.record.longest_period == period
        assert f"every {period} steps" in detector.describe()


def test_a_cycle_that_drifts_or_is_longer_than_the_limit_is_not_jammed():
    drift = np.zeros((4, 2))
    drift[2] = [2e-4, 0.0]  # particle 2 creeps 1e-3 a in 5 time units, half a window
    cases = [(3, 4, drift), (5, 4, None), (3, 1, None)]  # (period, cycle, drift)
    for period, cycle, creep in cases:
        state = _static_state()
        criterion = StandstillCriterion(window=10.0, min_steps=50, cycle=cycle)
        detector = StandstillDetector(criterion, state)
        verdicts = []
        for k in range(600):
            _advance(state, 0.1, strain_rate=0.0, drift=creep)
            _cycling(state, k, period)
            verdicts.append(detector.observe(state))
        assert not any(verdicts), (period, cycle)
        assert detector.period is None
        assert detector.record.longest < 10.0


def test_criteria_are_validated():
    with pytest.raises(ValueError, match="window must be > 0"):
        StandstillCriterion(window=0.0)
    with pytest.raises(ValueError, match="min_steps"):
        StandstillCriterion(window=1.0, min_steps=0)
    with pytest.raises(ValueError, match="cycle must be >= 1 step"):
        StandstillCriterion(window=1.0, cycle=0)
    with pytest.raises(ValueError, match="budget steps"):
        RunBudget(steps=0)
    with pytest.raises(ValueError, match="kn"):
        contact_relaxation_time(0.0)


def test_default_window_is_1000_contact_relaxations():
    # PHYSICS.md §8.8: tau = max(1 / (4 delta_L), 1, kn tau_n) / kn; the seed's scenes
    assert contact_relaxation_time(3000.0, 1e-3, 1e-3) == pytest.approx(250.0 / 3000.0)
    assert standstill_window(1e4, 1e-3, 1e-3) == pytest.approx(25.0)
    assert standstill_window(1e3, None, 0.0) == pytest.approx(1.0)  # drag only: 1 / kn
    assert standstill_window(1e3, None, 0.1) == pytest.approx(100.0)  # dashpot kn tau_n


SCENE = {
    "name": "still",
    "seed": 1,
    "particles": {"n": 40, "area_fraction": 0.7},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=1000.0),
    "run": {"strain": 0.05, "jam_test": "standstill"},
    "observers": [{"type": "rheology", "every": 0.005}],
}


def test_scene_keys_build_the_test_and_a_flowing_run_completes():
    scene = parse_scene(copy.deepcopy(SCENE))
    criterion = jam_criterion(scene)
    assert isinstance(criterion, StandstillCriterion)
    assert criterion.window == pytest.approx(1.0)  # drag only, kn = 1000
    assert criterion.cycle == 4
    data = copy.deepcopy(SCENE)
    data["run"]["jam_still_cycle"] = 1
    assert jam_criterion(parse_scene(data)).cycle == 1
    sim = build_simulation(scene)
    assert sim.run(until_strain=0.05).status == "completed"


def test_a_run_that_spends_its_budget_is_undecided():
    data = copy.deepcopy(SCENE)
    data["run"]["budget_steps"] = 20
    sim = build_simulation(parse_scene(data))
    summary = sim.run(until_strain=0.05)
    assert summary.status == "undecided"
    assert "undecided (creeping)" in (summary.error or "")
    assert sim.state.step == 20 and sim.state.strain < 0.05
    # a final sample of every observer at the stop
    assert sim.observers[0].columns()["step"][-1] == 20


def test_the_cpu_budget_counts_the_segments_before_a_checkpoint(tmp_path):
    # a point resumed over several sittings: the CPU of the earlier segments travels
    # in the checkpoint and counts against the budget of the next segment
    from framework.checkpoint import read_checkpoint, restore, write_checkpoint

    data = copy.deepcopy(SCENE)
    data["run"]["budget_cpu_minutes"] = 1.0
    first = build_simulation(parse_scene(data))
    assert first.run(until_strain=0.01).status == "completed"
    spent = first.cpu_seconds()
    assert spent > 0.0
    first.cpu_seconds_before += 60.0  # as if the first segment had taken a minute
    write_checkpoint(first, tmp_path)
    resumed = build_simulation(parse_scene(data))
    restore(resumed, read_checkpoint(tmp_path / "checkpoint.npz"))
    assert resumed.cpu_seconds() == pytest.approx(spent + 60.0, abs=1e-9)
    assert resumed.cpu_steps() == first.state.step > 0
    summary = resumed.run(until_strain=0.05)
    assert summary.status == "undecided"
    assert "CPU budget of 1 minutes" in (summary.error or "")
    assert resumed.cpu_steps() == resumed.state.step == first.state.step + 1
    # a checkpoint that recorded no CPU time: its steps are not covered
    # (the header of a checkpoint older than the record has neither entry)
    old = read_checkpoint(tmp_path / "checkpoint.npz")
    old.header.pop("cpu_seconds"), old.header.pop("cpu_steps")
    again = build_simulation(parse_scene(data))
    restore(again, old)
    assert again.cpu_seconds() == 0.0 and again.cpu_steps() == 0
    # a fresh run of the same scene with no earlier segments completes
    assert build_simulation(parse_scene(data)).run(until_strain=0.05).status == "completed"


def test_a_static_state_under_a_vanishing_stress_is_jammed_by_the_engine():
    # stress 1e-9 on 40 separated disks: the strain moves ~1e-9 per time unit, nothing
    # touches, so the run stands still and the engine stops it as jammed (dt_max 0.01
    # so that the window of 2 time units spans 200 steps, more than min_steps)
    data = copy.deepcopy(SCENE)
    data["particles"]["area_fraction"] = 0.3
    data["control"]["stress"] = 1e-9
    data["integrator"] = {"type": "euler", "dt_max": 0.01}
    data["run"].update(jam_window=2.0, time=10.0)
    del data["run"]["strain"]
    sim = build_simulation(parse_scene(data))
    summary = sim.run(time=10.0)
    assert summary.status == "jammed"
    assert "standing still" in (summary.error or "")
    assert 2.0 <= sim.state.time < 2.1 and summary.steps >= 200


def test_an_undecided_sweep_point_is_a_result_with_its_last_numbers(tmp_path):
    from workflows.sweep.driver import run_sweep
    from workflows.sweep.spec import parse_sweep
    from workflows.sweep.table import read_table

    scene = copy.deepcopy(SCENE)
    sweep = parse_sweep(
        {
            "name": "budgets",
            "scene": scene,
            "grid": {"run.budget_steps": [20, None]},
            "analysis": {"transient": 0.0, "blocks": 2},
        }
    )
    result = run_sweep(sweep, tmp_path / "sweep", workers=1, stream=None)
    assert not result.failed
    table = read_table(tmp_path / "sweep" / "results.csv")
    assert sorted(str(s) for s in table["status"]) == ["completed", "undecided (creeping)"]
    k = list(table["status"]).index("undecided (creeping)")
    assert table["steps"][k] == 20 and table["last_strain"][k] < 0.05
    assert table["last_eta_r"][k] > 1 and table["last_interval_eta_r"][k] > 1


def test_the_n2000_sweeps_judge_every_point_with_the_standstill_test_and_a_budget():
    from pathlib import Path

    from workflows.sweep.points import expand
    from workflows.sweep.spec import load_sweep

    folder = Path(__file__).parents[1] / "configs" / "sweeps"
    for name in ("seed_phi-n2000", "seed_mu-n2000"):
        for point in expand(load_sweep(folder / f"{name}.yaml")):
            run = point.scene.run
            assert run.jam_test == "standstill" and run.budget_cpu_minutes == 1440.0
            assert run.jam_window is None  # the derived window, the same rule everywhere
            criterion = jam_criterion(point.scene)
            kn = point.scene.models[2].kn
            assert criterion.window == pytest.approx(2.5e5 / kn)  # 1000 / (4 delta_L kn)


def test_the_jamming_line_sweep_covers_every_cell_with_the_winning_settings():
    # docs/reproduction.md, "The jamming line at N = 1000 and 2000": the nine states at
    # N = 1000 (two seeds) and 2000 (one; two for mu 10, sigma~ 30), the five N = 500
    # jams with three seeds; the settings of the thickened-state winner, the standstill
    # test and a budget everywhere; the slip-reversal bound in every state but the two
    # that ran before it existed, so that each state keeps one step rule
    from collections import Counter
    from pathlib import Path

    from workflows.sweep.points import expand
    from workflows.sweep.spec import load_sweep

    folder = Path(__file__).parents[1] / "configs" / "sweeps"
    points = expand(load_sweep(folder / "jamming-line.yaml"))
    cells: Counter = Counter()
    bounds: dict = {}
    for point in points:
        scene = point.scene
        contact = scene.models[2]
        state = (scene.particles.area_fraction, contact.friction.mu, scene.control.stress)
        cells[state, scene.particles.n] += 1
        bounds.setdefault(state, set())
        assert scene.integrator.springs == "implicit"
        assert scene.integrator.step_rule == "displacement"
        assert scene.integrator.disp_max == 1e-3 and scene.integrator.error_tolerance is None
        assert scene.run.jam_test == "standstill" and scene.run.jam_window is None
        assert scene.run.budget_cpu_minutes == pytest.approx(0.06 * scene.particles.n)
        assert scene.run.strain == (3.0 if scene.particles.n == 2000 else 5.0)
        assert contact.kn == max(1e3, 100 * scene.control.stress) and contact.kt == contact.kn / 2
        bounds[state].add(scene.integrator.reversal_floor)
    jams = {
        (0.78, 10.0, 30.0),
        (0.79, 1.0, 30.0),
        (0.78, 1.0, 100.0),
        (0.79, 1.0, 100.0),
        (0.78, 10.0, 100.0),
    }
    flowing = {(0.78, 1.0, 30.0), (0.79, 1.0, 10.0), (0.78, 10.0, 10.0), (0.78, 0.1, 100.0)}
    expected = {(s, 1000): 2 for s in jams | flowing} | {(s, 2000): 1 for s in jams | flowing}
    expected |= {(s, 500): 3 for s in jams}
    expected[(0.78, 10.0, 30.0), 2000] = 2
    assert dict(cells) == expected
    assert len({p.id for p in points}) == len(points) == 43
    first_two = {(0.78, 10.0, 30.0), (0.79, 1.0, 30.0)}
    assert bounds == {s: ({None} if s in first_two else {1e-4}) for s in jams | flowing}
    # the decisive cells first: the real N = 500 jam (mu 10, sigma~ 30) at every N
    first = [(p.scene.particles.n, p.scene.control.stress) for p in points[:6]]
    assert first == [(500, 30.0)] * 3 + [(1000, 30.0)] * 2 + [(2000, 30.0)]


def test_the_convergence_study_changes_one_setting_per_point():
    # configs/studies/jam_convergence.yaml: per N = 500 jam state (seed 1) the 3x smaller
    # step and the 3x and 10x stiffer springs, plus at sigma~ 30 the capped explicit
    # run from strain 0 (at sigma~ 100 the explicit check continues the jam instead);
    # the slip-reversal bound exactly where the state's jamming-line points have it
    from collections import Counter
    from pathlib import Path

    from workflows.sweep.points import expand
    from workflows.sweep.spec import load_sweep

    study = Path(__file__).parents[1] / "configs" / "studies" / "jam_convergence.yaml"
    settings: Counter = Counter()
    for point in expand(load_sweep(study)):
        scene = point.scene
        contact, integrator = scene.models[2], scene.integrator
        sigma = scene.control.stress
        base_kn = max(1e3, 100 * sigma)
        changed = {
            "explicit": integrator.springs == "explicit",
            "small step": integrator.disp_max < 1e-3,
            "stiffer": contact.kn != base_kn,
        }
        assert sum(changed.values()) == 1 and contact.kt == contact.kn / 2
        assert scene.particles.n == 500 and scene.seed == 1
        assert integrator.reversal_floor == (1e-4 if sigma == 100 else None)
        (name,) = [k for k, v in changed.items() if v]
        settings[sigma, name] += 1
    assert dict(settings) == {
        (30.0, "explicit"): 2, (30.0, "small step"): 2, (30.0, "stiffer"): 4,
        (100.0, "small step"): 3, (100.0, "stiffer"): 6,
    }  # fmt: skip
