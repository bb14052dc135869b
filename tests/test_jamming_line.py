"""The jamming-line verdicts (workflows.figures.jamming_line): k of M runs, never a fraction.

Constructed outcomes, so every verdict and number is exact.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from workflows.figures.jamming_line import (
    RECORD_COLUMNS,
    Outcome,
    _outcome,
    apply_rejudged,
    cells,
    n3j_sizes,
    record_verdict,
    store_outcomes,
)


def _run(status, strain, n=1000, seed=1, eta=math.nan, err=math.nan, n_3_last=math.nan):
    return Outcome(f"p{seed}", "test", n, seed, 0.78, 10.0, 30.0, status, strain,
                   eta_r=eta, eta_r_err=err, n_3_last=n_3_last)  # fmt: skip


def test_a_cell_says_how_many_runs_jammed_and_where_the_others_stopped():
    grouped = cells([
        _run("jammed", 0.81, seed=1, n_3_last=50.0),
        _run("completed", 5.0, seed=2, eta=1.0e4, err=3.0e3),
        _run("undecided (creeping)", 1.7, seed=3),
        _run("jammed", 0.41, n=500),
    ])  # fmt: skip
    assert list(grouped) == [(0.78, 10.0, 30.0, 500), (0.78, 10.0, 30.0, 1000)]
    cell = grouped[0.78, 10.0, 30.0, 1000]
    assert cell.verdict == (
        "1 of 3 jammed (at 0.81); 1 flowed to 5; 1 undecided (budget spent at 1.7)"
    )
    assert cell.flowing_mean("eta_r") == (1.0e4, 3.0e3)
    assert cell.n3_at_jam_per_particle() == [0.05]
    assert grouped[0.78, 10.0, 30.0, 500].verdict == "1 of 1 jammed (at 0.41)"


def test_an_undecided_run_rejudged_jammed_counts_as_a_jam_at_most_at_its_strain(tmp_path):
    verdicts = tmp_path / "rejudged.csv"
    blank = dict.fromkeys(RECORD_COLUMNS, "")
    record_verdict(verdicts, {**blank, "point_id": "p3", "strain_from": "1.6", "verdict": "x"})
    record_verdict(verdicts, {**blank, "point_id": "p3", "strain_from": "1.7", "verdict": "jammed"})
    record_verdict(verdicts, {**blank, "point_id": "p2", "strain_from": "2", "verdict": "jammed"})
    record_verdict(
        verdicts, {**blank, "point_id": "p4", "strain_from": "3", "verdict": "not passed"}
    )
    assert verdicts.read_text().count("p3") == 1  # the later row replaced the earlier
    creeping = "undecided (creeping)"
    runs = [_run("jammed", 0.81, seed=1), _run("completed", 5.0, seed=2, eta=1e4, err=1e3),
            _run(creeping, 1.7, seed=3), _run(creeping, 3, seed=4)]  # fmt: skip
    judged = apply_rejudged(runs, verdicts)
    assert [r.status for r in judged] == ["jammed", "completed", "jammed", "undecided (creeping)"]
    assert judged[2].rejudged and judged[2].strain == 1.7 and not judged[0].rejudged
    cell = cells(judged)[0.78, 10.0, 30.0, 1000]
    assert cell.verdict == (
        "2 of 4 jammed (at 0.81, ≤ 1.7 (re-judged)); 1 flowed to 5; 1 undecided (budget spent at 3)"
    )
    assert apply_rejudged(runs, tmp_path / "none.csv") == runs
    # a continuation under the slip-reversal bound says so
    record_verdict(verdicts, {
        **blank, "point_id": "p4", "strain_from": "3", "verdict": "jammed", "reversal_floor": "1e-4"
    })  # fmt: skip
    judged = apply_rejudged(runs, verdicts)
    assert judged[3].rejudged_under_bound and not judged[2].rejudged_under_bound
    assert cells(judged)[0.78, 10.0, 30.0, 1000].verdict == (
        "3 of 4 jammed (at 0.81, ≤ 1.7 (re-judged), ≤ 3 (re-judged, reversal bound)); 1 flowed to 5"
    )


def test_two_flowing_runs_average_with_their_errors_combined():
    runs = [_run("completed", 5, seed=1, eta=100.0, err=3.0),
            _run("completed", 5, seed=2, eta=200.0, err=4.0)]  # fmt: skip
    cell = cells(runs)[0.78, 10.0, 30.0, 1000]
    assert cell.flowing_mean("eta_r") == pytest.approx((150.0, 2.5))


def test_a_run_cut_short_is_truncated_not_flowing():
    row = {"point_id": "x", "n_particles": 200, "phi": 0.78, "mu": 1, "sigma": 30,
           "status": "completed", "strain": 7.0, "strain_reached": 1.9}  # fmt: skip
    assert _outcome(row, "small", math.nan).status == "truncated"
    row["strain_reached"] = 7.0
    assert _outcome(row, "small", math.nan).status == "completed"


def test_the_seed_n3j_as_loops_or_as_edges():
    # n_3 / N = 0.05: 150 loops at N = 3000, 150 edges (50 loops) at N = 1000
    assert n3j_sizes(0.05) == pytest.approx({"loops": 3000.0, "edges": 1000.0})


def test_a_committed_store_reads_as_outcomes_with_the_last_n3():
    # the N = 200 implicit store: the eight points the explicit springs left truncated,
    # every one jammed by its threshold before strain 7
    store = Path(__file__).parents[1] / "docs" / "sweeps" / "seed-small-implicit"
    runs = store_outcomes(store)
    assert len(runs) == 8 and {r.n for r in runs} == {200} and {r.seed for r in runs} == {1}
    jammed = [r for r in runs if r.status == "jammed"]
    assert len(jammed) == 8 and all(r.n_3_last > 0 and r.strain < 7.0 for r in jammed)
    mu10 = cells(jammed)[0.78, 10.0, 30.0, 200]
    assert mu10.verdict == "1 of 1 jammed (at 0.24)"
    # a flowing row's viscosity is the steady one, sigma~ / <gd~>_t, as everywhere in
    # the report, not the mean of the instantaneous eta_r
    row = {"point_id": "p", "n_particles": 1000, "phi": 0.79, "mu": 1, "sigma": 30,
           "status": "completed", "strain": 5, "strain_reached": 5, "eta_r_mean": 5510.0,
           "eta_r_err": 997.0, "eta_steady_mean": 5638.0, "eta_steady_err": 535.0}  # fmt: skip
    flowing = _outcome(row, "test", math.nan)
    assert (flowing.eta_r, flowing.eta_r_err) == (5638.0, 535.0)
