"""The N = 500 statements of docs/reproduction.md, recomputed from the committed store.

Each test reads ``docs/sweeps/seed-n500`` (tables and per-point records) through
``workflows.figures.checks`` and asserts a number the report prints, at the precision
it prints it (the tolerance is half a unit of the last printed digit), or a verdict it
states (an order, an identity). A change of the data, of the averages or of the fits
that moves a printed number fails here; each statement could have been refuted.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from workflows.figures.checks import (
    collapse_ratio,
    cost,
    edge_order_with_phi,
    friction_ratios,
    identical_series,
    interval_viscosities,
    jamming_fractions,
    point_records,
    series,
    subset,
)
from workflows.figures.data import load_results
from workflows.figures.fits import collapse_measures, fit_jamming_fraction

ROOT = Path(__file__).resolve().parents[1]
STORE = ROOT / "docs" / "sweeps" / "seed-n500"
SMALL = [ROOT / "docs" / "figures" / f"seed_{k}-small_results.csv" for k in ("phi", "mu")]


@pytest.fixture(scope="module")
def data():
    return load_results([STORE / "seed_phi-n500.csv", STORE / "seed_mu-n500.csv"])


@pytest.fixture(scope="module")
def records():
    return point_records(STORE)


def printed(value, text):
    """``value`` rounds to ``text`` (half a unit of its last digit)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(value - float(text)) <= 0.5 * 10.0**-decimals + 1e-12


def test_claim_8_ratio_depends_on_stress_and_n4_is_above_a_doubling(data):
    by_stress = {e["sigma"]: e for e in friction_ratios(data)}
    (n3_10, n3_10_err), (n4_10, n4_10_err) = by_stress[10.0]["n_3"], by_stress[10.0]["n_4"]
    assert printed(n3_10, "7.9") and printed(n3_10_err, "0.7")
    assert printed(n4_10, "2.56") and printed(n4_10_err, "0.13")
    assert printed((n4_10 - 2.0) / n4_10_err, "4.3")  # errors above the seed's doubling
    (n3_5, n3_5_err), (n4_5, n4_5_err) = by_stress[5.0]["n_3"], by_stress[5.0]["n_4"]
    assert printed(n3_5, "10.7") and printed(n3_5_err, "2.0")
    assert printed(n4_5, "3.49") and printed(n4_5_err, "0.26")
    # mu = 10 does not flow at the seed's stress: the claim is untested there
    assert not by_stress[30.0]["flows"] and not by_stress[100.0]["flows"]


def test_claim_4_phi_order_holds_only_from_sigma_5(data):
    order = {e["sigma"]: e for e in edge_order_with_phi(data)}
    for stress in (5.0, 10.0, 30.0, 100.0):
        assert order[stress]["isolated_falls"] and order[stress]["connected_falls"]
    for stress in (1.0, 2.0):  # below the peak the connected edges rise with phi
        assert order[stress]["connected_rises"] and not order[stress]["isolated_falls"]


def test_claim_9_collapse_ratio_with_its_jackknife_error_and_chi2(data):
    everything = collapse_ratio(data)
    assert everything["points"] == 23
    assert printed(everything["rms_ratio"], "1.59")
    assert printed(everything["rms_ratio_err"], "0.20")
    assert printed(everything["scatter_ratio"], "1.62")
    assert printed(everything["scatter_ratio_err"], "0.43")
    friction = collapse_ratio(subset(data, data.column("mu") >= 0.3))
    assert printed(friction["rms_ratio"], "1.52") and printed(friction["rms_ratio_err"], "0.16")
    chi2 = [everything["reduced_chi2_n3_free"], everything["reduced_chi2_n3_alpha2"]]
    chi2 += [friction["reduced_chi2_n3_free"], friction["reduced_chi2_n3_alpha2"]]
    assert 64 <= min(chi2) and max(chi2) <= 103  # "64-102": the block errors miss the scatter


def test_claim_7_low_stress_runs_are_bit_identical_across_mu(records):
    same = []
    for stress in ("0.1", "0.3"):
        ref = next(p for p in records if p.startswith(f"area_fraction0.78_stress{stress}-"))
        for point_id in records:
            if point_id.startswith("mu") and point_id.split("_stress")[1].startswith(stress + "-"):
                assert identical_series(series(STORE, point_id), series(STORE, ref)), point_id
                same.append(point_id)
    assert len(same) == 8
    # at sigma~ = 1 friction engages: no longer identical
    ref = next(p for p in records if p.startswith("area_fraction0.78_stress1-"))
    other = next(p for p in records if p.startswith("mu10_stress1-"))
    assert not identical_series(series(STORE, other), series(STORE, ref))


def test_phi078_sigma100_while_it_flowed(records):
    values = series(STORE, "area_fraction0.78_stress100-da67aa89")
    kept = values["loops/strain"] > 2.0 + 1e-9
    n3 = values["loops/n_3"][kept]
    assert len(n3) == 16
    assert printed(n3.mean(), "24.9") and printed(n3[:-1].mean(), "24.1")  # with, without the stop
    intervals = interval_viscosities(values, 100.0)[values["rheology/strain"][1:] > 2.0 + 1e-9]
    assert printed(intervals[:-1].mean() / 1e3, "4.6")  # the flowing intervals
    assert intervals[-1] > 1e7  # the interval of the stop
    row = records["area_fraction0.78_stress100-da67aa89"]["row"]
    assert printed(row["eta_steady_mean"] / 1e6, "1.24")  # what the table's average holds


def test_claim_10_flowing_snapshots_exceed_n3j(records):
    n3j = 23.4
    found = {}
    for point_id, record in records.items():
        if record["row"]["status"] == "completed":
            values = series(STORE, point_id)
            n3 = values["loops/n_3"][values["loops/strain"] > 2.0 + 1e-9]
            found[point_id] = (n3.max(), np.mean(n3 > n3j))
    assert printed(found["area_fraction0.77_stress100-1a149798"][0], "34.2")
    assert printed(100 * found["area_fraction0.78_stress30-e5d0b55a"][1], "12.7")
    assert sum(m > n3j for m, _ in found.values()) == 6


def test_claim_10_small_runs_without_the_truncated_ones():
    small = load_results(SMALL)  # completed and jammed rows: the truncated ones are out
    assert len(small) == 40  # 48 rows, 8 distinct truncated points (5 + 5, 2 shared)
    everything = collapse_measures(small)["n_3"]["alpha_fixed"]
    assert printed(everything["x_j"] / 200, "0.035") and printed(
        everything["x_j_err"] / 200, "0.006"
    )
    friction = collapse_measures(subset(small, small.column("mu") >= 0.3))["n_3"]["alpha_fixed"]
    assert printed(friction["x_j"] / 200, "0.046") and printed(friction["x_j_err"] / 200, "0.009")


def test_cost_is_measured_apart_from_the_estimate(records):
    spent = cost(records)
    assert spent["points"] == 64
    assert printed(spent["steps"] / 1e7, "1.03")
    assert printed(spent["steps"] * 2.8e-3 / 3600, "8.0")  # the estimate: steps x 2.8 ms
    assert printed(spent["wall_hours"], "12.1")
    assert printed(spent["ms_per_step_median_point"], "3.2")
    assert printed(spent["ms_per_step_overall"], "4.2")


def test_phi_j_per_stress(data):
    table = {e["sigma"]: e for e in jamming_fractions(data)}
    assert printed(table[30.0]["phi_j"], "0.801") and printed(table[30.0]["phi_j_err"], "0.001")
    assert printed(table[100.0]["phi_j"], "0.792") and printed(table[100.0]["phi_j_err"], "0.002")
    assert printed(table[10.0]["phi_j"], "0.811") and printed(table[5.0]["phi_j"], "0.821")
    # phi_J falls with stress from sigma~ = 1 on (friction engages)
    high = [table[s]["phi_j"] for s in (1.0, 2.0, 5.0, 10.0, 30.0, 100.0)]
    assert all(a > b for a, b in zip(high, high[1:], strict=False))
    # the lines predict phi 0.79 sigma~ 30 and phi 0.78 sigma~ 100 flowing (below phi_J)
    assert table[30.0]["jammed_phis"] == [0.79]
    assert printed(table[30.0]["predicted_eta_at_jammed"][0] / 1e3, "6.7")
    assert printed(table[100.0]["predicted_eta_at_jammed"][0] / 1e3, "4.1")
    assert printed(table[100.0]["predicted_eta_at_jammed"][1] / 1e5, "1.1")
    # distances below phi_J in errors: 9 (0.79 at 30), 5 (0.78 at 100), 1 (0.79 at 100)
    distance = {
        (phi, stress): (table[stress]["phi_j"] - phi) / table[stress]["phi_j_err"]
        for phi, stress in ((0.79, 30.0), (0.78, 100.0), (0.79, 100.0))
    }
    assert printed(distance[0.79, 30.0], "9") and printed(distance[0.78, 100.0], "5")
    assert printed(distance[0.79, 100.0], "1")


def test_jamming_fraction_fit_recovers_a_known_divergence():
    """eta = A (1 - phi / phi_J)^-2 has eta^-1/2 linear in phi with its zero at phi_J."""
    rng = np.random.default_rng(3)
    phi = np.array([0.74, 0.75, 0.76, 0.77, 0.78])
    exact = 3.0 * (1 - phi / 0.8) ** -2.0
    fit = fit_jamming_fraction(phi, exact, 0.02 * exact)
    assert fit is not None and fit.phi_j == pytest.approx(0.8, rel=1e-12)
    assert fit.reduced_chi2 == pytest.approx(0.0, abs=1e-20)
    # with 2 % noise, the estimate is within 3 of its errors of 0.8 in 95 % of 200 draws
    # (Gaussian: 99.7 %; the error comes from the covariance, so it must cover the truth)
    hits = 0
    for _ in range(200):
        noisy = exact * (1 + 0.02 * rng.standard_normal(len(phi)))
        estimate = fit_jamming_fraction(phi, noisy, 0.02 * exact)
        assert estimate is not None
        hits += abs(estimate.phi_j - 0.8) < 3 * estimate.phi_j_err
    assert hits >= 190
    # a line that does not fall with phi has no jamming point
    assert fit_jamming_fraction(phi, exact[::-1], 0.02 * exact) is None
    assert fit_jamming_fraction(phi[:1], exact[:1], exact[:1]) is None
    assert math.isnan(fit_jamming_fraction(phi[:2], exact[:2], 0.02 * exact[:2]).reduced_chi2)


def test_the_four_threshold_jams_stop_close_to_the_flowing_viscosities(records):
    """'Jams by threshold': last intervals 2.3e4-4.5e4, 1.6-3 x the largest flowing 1.46e4."""
    largest, last = 0.0, {}
    for point_id, record in records.items():
        stress = record["row"]["sigma"]
        intervals = interval_viscosities(series(STORE, point_id), stress)
        if record["row"]["status"] == "completed":
            largest = max(largest, float(intervals.max()))
        elif not point_id.startswith("area_fraction0.78_stress100"):
            last[point_id] = (float(intervals[-1]), record["done"]["strain"])
    assert printed(largest / 1e4, "1.46")
    assert len(last) == 4
    assert printed(min(v for v, _ in last.values()) / 1e4, "2.3")
    assert printed(max(v for v, _ in last.values()) / 1e4, "4.5")
    assert 1.55 < min(v for v, _ in last.values()) / largest
    assert max(v for v, _ in last.values()) / largest < 3.1
    assert max(s for _, s in last.values()) < 0.63  # inside the discarded transient of 2


def test_the_rejudged_jams_are_what_the_report_says():
    """docs/figures/jam_rejudge-n500.csv: one jam by the state, the others undecided (creeping).

    The jammed row must have stood still for a whole window (strain within 1e-5); an
    undecided row must have spent its budget without a whole still window, while its
    strain moved by more than 1e-5 per window at the mean viscosity of its last sample
    interval (it crept) or its windows ended on contacts and displacements (phi 0.78 at
    sigma~ 100 after its continuation: the strain stood, the contacts did not).
    """
    import csv

    path = ROOT / "docs" / "figures" / "jam_rejudge-n500.csv"
    rows = {r["point_id"].rsplit("-", 1)[0]: r for r in csv.DictReader(path.open())}
    assert len(rows) == 5
    jammed = rows.pop("mu10_stress30")
    assert jammed["outcome"] == "jammed"
    assert printed(float(jammed["jam_strain"]), "0.409")
    assert float(jammed["still_span"]) >= float(jammed["window"]) == pytest.approx(250 / 3)
    assert abs(float(jammed["strain_end"]) - float(jammed["jam_strain"])) < 1e-5
    for name, row in rows.items():
        assert row["outcome"] == "undecided (creeping)", name
        budget = float(row["budget_cpu_minutes"]) + float(row["extra_cpu_minutes"])
        assert budget <= 25.0 and float(row["cpu_s"]) >= 60 * budget - 1.0
        assert float(row["still_span"]) < float(row["window"])
        stress = 100.0 if "stress100" in name else 30.0
        crept = stress * float(row["window"]) / float(row["eta_r_last_interval"]) > 1e-5
        moving = int(row["restarts_contacts"]) + int(row["restarts_displacement"]) > 1000
        assert crept or moving, name
    assert float(rows["area_fraction0.78_stress100"]["extra_cpu_minutes"]) == 10.0
