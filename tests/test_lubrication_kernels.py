"""Tests of the lubrication pair kernels (models/lubrication_kernels.py).

The specification is /work/shared/PHYSICS.md: §4 (formulas), §10 (reference
numbers), §11 (analytic checks). Every test names the physics it checks, its
source and why its tolerance is what it is. Two kinds of tolerance appear:

- against PRINTED reference numbers: half a unit in the last printed digit
  (the printed value is the exact value rounded to that digit, so a correct
  implementation differs from it by at most that much, plus ~1e-16 of float
  round-off); this is the tightest test the printed digits allow;
- against closed forms or exact identities evaluated here: a relative 1e-12 to
  1e-13, i.e. a few hundred float64 ulps, far below any transcription error (a
  wrong digit in a formula changes a value by >= 1e-3 relative).
"""

import math
from fractions import Fraction

import numpy as np
import pytest

import models.lubrication_kernels as lk

TANGENTIAL = lk.LUBRICATION_TANGENTIAL
NORMAL = lk.LUBRICATION_NORMAL
JEFFREY = lk.ROTATION_STRESSLET_JEFFREY
LFDEM = lk.ROTATION_STRESSLET_LFDEM
DELTA_L = 1e-3  # PHYSICS.md §10 reference regularisation
FAMILIES = ("XA", "YA", "YB", "YC", "XG", "YG", "YH", "XM", "YM")
PAIRS = ("11", "12", "21", "22")
SHEAR = (0.0, 0.5, 0.0)  # E_inf (xx, xy, yy) for gd = 1 (PHYSICS.md §0)

# ---------------------------------------------------------------------------
# helpers: allocate NaN-filled outputs so that an entry a kernel forgets to
# write shows up as NaN and fails every comparison
# ---------------------------------------------------------------------------


def coefficients(a_i, a_j, xi, delta_l=DELTA_L, model=TANGENTIAL):
    out = np.full(lk.N_PAIR_COEFFICIENTS, np.nan)
    return lk.lubrication_coefficients(
        float(a_i), float(a_j), float(xi), float(delta_l), model, out
    )


def dashpot(a_i, a_j, c_n, c_t):
    out = np.full(lk.N_PAIR_COEFFICIENTS, np.nan)
    return lk.dashpot_coefficients(float(a_i), float(a_j), float(c_n), float(c_t), out)


def block(coeffs, n):
    out = np.full((6, 6), np.nan)
    return lk.pair_resistance_block(coeffs, float(n[0]), float(n[1]), out)


def strain_forcing(coeffs, n, strain=SHEAR):
    out = np.full((2, 3), np.nan)
    return lk.strain_forces_torques(coeffs, float(n[0]), float(n[1]), *map(float, strain), out)


def me_stresslets(coeffs, n, strain=SHEAR):
    out = np.full((2, 3), np.nan)
    return lk.strain_stresslets(coeffs, float(n[0]), float(n[1]), *map(float, strain), out)


def gu_stresslets(coeffs, n, velocities, flag=JEFFREY):
    velocities = np.asarray(velocities, dtype=float)
    out = np.full((2, 3), np.nan)
    return lk.velocity_stresslets(
        coeffs, float(n[0]), float(n[1]), velocities[:3].copy(), velocities[3:].copy(), flag, out
    )


def named(coeffs):
    return {name: coeffs[k] for k, name in enumerate(lk.PAIR_COEFFICIENT_NAMES)}


def unit(angle):
    return np.array([math.cos(angle), math.sin(angle)])


def tangent(n):
    return np.array([-n[1], n[0]])


def drag(a_i, a_j):
    # PHYSICS.md §3, sd_coeff = 1: diag(a, a, (4/3) a^3) per particle
    return np.diag([a_i, a_i, 4 / 3 * a_i**3, a_j, a_j, 4 / 3 * a_j**3])


def contract(strain, stresslet):
    # E : S for in-plane symmetric tensors stored as (xx, xy, yy)
    return strain[0] * stresslet[0] + 2 * strain[1] * stresslet[1] + strain[2] * stresslet[2]


def half_unit_last_decimal(text):
    # half a unit in the last printed decimal place of a number printed as text
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0**-decimals


def half_unit_sixth_digit(value):
    # half a unit in the 6th significant digit (PHYSICS.md §10.2 prints %g,
    # 6 significant digits, trailing zeros dropped: "1.398" means 1.39800)
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - 5)


def assert_matches_printed(computed, printed_texts, what):
    printed_texts = np.atleast_1d(printed_texts)
    computed = np.ravel(computed)
    assert computed.size == printed_texts.size
    for value, text in zip(computed, printed_texts, strict=True):
        tolerance = half_unit_last_decimal(text)
        assert abs(value - float(text)) <= tolerance, (what, value, text, tolerance)


def random_pairs(seed, count):
    # radii in [0.5, 2] (size ratios 1/4..4, wider than the 1/2..2 of §4.1),
    # gaps log-uniform in [1e-6, 0.5], the three delta_L values of PHYSICS.md
    rng = np.random.default_rng(seed)
    for _ in range(count):
        a_i, a_j = rng.uniform(0.5, 2.0, size=2)
        xi = 10.0 ** rng.uniform(-6.0, math.log10(0.5))
        delta_l = rng.choice([0.0, 1e-3, 1e-2])
        yield a_i, a_j, xi, delta_l, rng


# ---------------------------------------------------------------------------
# exact closed forms (PHYSICS.md §4.2, §4.3) evaluated with Fractions
# ---------------------------------------------------------------------------

G_EXACT = {
    "g1_xa": lambda lam: 2 * lam**2 / (1 + lam) ** 3,
    "g2_ya": lambda lam: Fraction(4, 15) * lam * (2 + lam + 2 * lam**2) / (1 + lam) ** 3,
    "g2_yb": lambda lam: -Fraction(1, 5) * lam * (4 + lam) / (1 + lam) ** 2,
    "g2_yc": lambda lam: Fraction(2, 5) * lam / (1 + lam),
    "g4_yc": lambda lam: Fraction(4, 5) * lam**2 / (1 + lam) ** 4,
    "g1_xg": lambda lam: 3 * lam**2 / (1 + lam) ** 3,
    "g2_yg": lambda lam: Fraction(1, 10) * lam * (4 - lam + 7 * lam**2) / (1 + lam) ** 3,
    "g2_yh": lambda lam: Fraction(1, 10) * lam * (2 - lam) / (1 + lam) ** 2,
    "g5_yh": lambda lam: Fraction(1, 20) * lam**2 * (1 + 7 * lam) / (1 + lam) ** 2,
    "g1_xm": lambda lam: Fraction(6, 5) * lam**2 / (1 + lam) ** 3,
    "g4_xm": lambda lam: Fraction(6, 5) * lam**3 / (1 + lam) ** 3,
    "g2_ym": lambda lam: Fraction(6, 25) * lam * (1 - lam + 4 * lam**2) / (1 + lam) ** 3,
    "g5_ym": lambda lam: Fraction(3, 50) * lam**2 * (7 - 10 * lam + 7 * lam**2) / (1 + lam) ** 3,
}


def exact_scalar_functions(a_i, a_j, inverse_factor, log_factor):
    """Code-unit functions of §4.3 with exact rational prefactors.

    Uses the simplified bracketed forms of §4.3 where PHYSICS.md gives them
    (XA, YC12, XM12) and the g-products elsewhere.
    """
    a_i, a_j = Fraction(a_i), Fraction(a_j)
    lam, inv = a_j / a_i, a_i / a_j
    g = G_EXACT
    x = {}
    xa = 2 * a_i**2 * a_j**2 / (a_i + a_j) ** 3
    x |= {"XA11": xa, "XA12": -xa, "XA21": -xa, "XA22": xa}
    ya = a_i * g["g2_ya"](lam)
    x |= {"YA11": ya, "YA12": -ya, "YA21": -ya, "YA22": ya}
    yb11 = Fraction(2, 3) * a_i**2 * g["g2_yb"](lam)
    yb22 = -Fraction(2, 3) * a_j**2 * g["g2_yb"](inv)
    x |= {"YB11": yb11, "YB12": -yb11, "YB21": -yb22, "YB22": yb22}
    yc12 = Fraction(2, 15) * a_i**2 * a_j**2 / (a_i + a_j)
    x |= {
        "YC11": Fraction(4, 3) * a_i**3 * g["g2_yc"](lam),
        "YC12": yc12,
        "YC21": yc12,
        "YC22": Fraction(4, 3) * a_j**3 * g["g2_yc"](inv),
    }
    xg11 = Fraction(2, 3) * a_i**2 * g["g1_xg"](lam)
    xg21 = Fraction(2, 3) * a_j**2 * g["g1_xg"](inv)
    x |= {"XG11": xg11, "XG12": -xg11, "XG21": xg21, "XG22": -xg21}
    yg11 = Fraction(2, 3) * a_i**2 * g["g2_yg"](lam)
    yg21 = Fraction(2, 3) * a_j**2 * g["g2_yg"](inv)
    x |= {"YG11": yg11, "YG12": -yg11, "YG21": yg21, "YG22": -yg21}
    x |= {
        "YH11": Fraction(4, 3) * a_i**3 * g["g2_yh"](lam),
        "YH12": Fraction(4, 3) * a_i**3 * g["g5_yh"](lam),
        "YH21": Fraction(4, 3) * a_j**3 * g["g5_yh"](inv),
        "YH22": Fraction(4, 3) * a_j**3 * g["g2_yh"](inv),
    }
    xm12 = Fraction(4, 3) * a_i**3 * a_j**3 / (a_i + a_j) ** 3
    x |= {
        "XM11": Fraction(10, 9) * a_i**3 * g["g1_xm"](lam),
        "XM12": xm12,
        "XM21": xm12,
        "XM22": Fraction(10, 9) * a_j**3 * g["g1_xm"](inv),
    }
    ym12 = Fraction(10, 9) * a_i**3 * g["g5_ym"](lam)
    x |= {
        "YM11": Fraction(10, 9) * a_i**3 * g["g2_ym"](lam),
        "YM12": ym12,
        "YM21": ym12,
        "YM22": Fraction(10, 9) * a_j**3 * g["g2_ym"](inv),
    }
    return {
        name: float(value) * (inverse_factor if name[0] == "X" else log_factor)
        for name, value in x.items()
    }


# ---------------------------------------------------------------------------
# PHYSICS.md §10.1: g-coefficients (printed with 10 decimals)
# ---------------------------------------------------------------------------

G_TABLE = """
| g1_XA | 0.2500000000 | 0.2835648148 | 0.2025462963 |
| g2_YA | 0.1666666667 | 0.1976851852 | 0.1412037037 |
| g2_YB | -0.2500000000 | -0.2625000000 | -0.2291666667 |
| g2_YC | 0.2000000000 | 0.2333333333 | 0.1666666667 |
| g4_YC | 0.0500000000 | 0.0472608025 | 0.0472608025 |
| g1_XG | 0.3750000000 | 0.4253472222 | 0.3038194444 |
| g2_YG | 0.1250000000 | 0.1652777778 | 0.0972222222 |
| g2_YH | 0.0250000000 | 0.0145833333 | 0.0312500000 |
| g5_YH | 0.1000000000 | 0.1837500000 | 0.0520833333 |
| g1_XM | 0.1500000000 | 0.1701388889 | 0.1215277778 |
| g4_XM | 0.1500000000 | 0.2381944444 | 0.0868055556 |
| g2_YM | 0.1200000000 | 0.1808333333 | 0.0791666667 |
| g5_YM | 0.0300000000 | 0.0571666667 | 0.0208333333 |
"""
G_TABLE_RATIOS = (Fraction(1), Fraction(7, 5), Fraction(5, 7))


def parse_markdown_rows(text):
    rows = {}
    for line in text.strip().splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


@pytest.mark.parametrize("column", range(3), ids=["lambda=1", "lambda=1.4", "lambda=1/1.4"])
def test_g_coefficients_match_printed_table(column):
    # §10.1 table, 13 coefficients at one size ratio. The table prints 10
    # decimals, so |computed - printed| <= 5e-11 for a correct implementation
    # (relative <= 3.5e-9 since every entry is >= 0.0146); float round-off of
    # the formulas is ~1e-17 and does not eat into this.
    size_ratio = float(G_TABLE_RATIOS[column])
    for name, printed in parse_markdown_rows(G_TABLE).items():
        kernel = getattr(lk, name.lower())
        assert_matches_printed(kernel(size_ratio), printed[column], name)


@pytest.mark.parametrize("name", sorted(G_EXACT))
def test_g_coefficients_match_exact_rationals(name):
    # §4.2 closed forms evaluated exactly with Fractions at the table's ratios
    # and at random ratios in [1/4, 4]; the kernel evaluates the same rational
    # function in float64, so 1e-13 relative (a few hundred ulps) is ample
    # and any wrong digit in a coefficient (>= 1e-3 relative) is caught.
    kernel = getattr(lk, name)
    ratios = list(G_TABLE_RATIOS)
    ratios += [Fraction(r) for r in np.random.default_rng(7).uniform(0.25, 4.0, 20)]
    for ratio in ratios:
        exact = float(G_EXACT[name](ratio))
        assert kernel(float(ratio)) == pytest.approx(exact, rel=1e-13, abs=0.0), ratio


# ---------------------------------------------------------------------------
# PHYSICS.md §10.2: scalar functions in code units (6 significant digits)
# ---------------------------------------------------------------------------

SCALAR_TABLE = """
| 1/(ξ+δ) | 500 | 90.9091 | 9.90099 | 500 | 90.9091 | 9.90099 | 500 | 90.9091 | 9.90099 |
| ln(1/(ξ+δ)) | 6.21461 | 4.50986 | 2.29263 | 6.21461 | 4.50986 | 2.29263 | 6.21461 | 4.50986 | 2.29263 |
| XA11 | 125 | 22.7273 | 2.47525 | 141.782 | 25.7786 | 2.80757 | 141.782 | 25.7786 | 2.80757 |
| XA12 | -125 | -22.7273 | -2.47525 | -141.782 | -25.7786 | -2.80757 | -141.782 | -25.7786 | -2.80757 |
| XA21 | -125 | -22.7273 | -2.47525 | -141.782 | -25.7786 | -2.80757 | -141.782 | -25.7786 | -2.80757 |
| XA22 | 125 | 22.7273 | 2.47525 | 141.782 | 25.7786 | 2.80757 | 141.782 | 25.7786 | 2.80757 |
| YA11 | 1.03577 | 0.751643 | 0.382106 | 1.22854 | 0.891533 | 0.45322 | 1.22854 | 0.891533 | 0.45322 |
| YA12 | -1.03577 | -0.751643 | -0.382106 | -1.22854 | -0.891533 | -0.45322 | -1.22854 | -0.891533 | -0.45322 |
| YA21 | -1.03577 | -0.751643 | -0.382106 | -1.22854 | -0.891533 | -0.45322 | -1.22854 | -0.891533 | -0.45322 |
| YA22 | 1.03577 | 0.751643 | 0.382106 | 1.22854 | 0.891533 | 0.45322 | 1.22854 | 0.891533 | 0.45322 |
| YB11 | -1.03577 | -0.751643 | -0.382106 | -1.08756 | -0.789226 | -0.401211 | -1.86093 | -1.35045 | -0.686517 |
| YB12 | 1.03577 | 0.751643 | 0.382106 | 1.08756 | 0.789226 | 0.401211 | 1.86093 | 1.35045 | 0.686517 |
| YB21 | -1.03577 | -0.751643 | -0.382106 | -1.86093 | -1.35045 | -0.686517 | -1.08756 | -0.789226 | -0.401211 |
| YB22 | 1.03577 | 0.751643 | 0.382106 | 1.86093 | 1.35045 | 0.686517 | 1.08756 | 0.789226 | 0.401211 |
| YC11 | 1.65723 | 1.20263 | 0.611369 | 1.93343 | 1.40307 | 0.713264 | 3.78953 | 2.75001 | 1.398 |
| YC12 | 0.414307 | 0.300657 | 0.152842 | 0.676702 | 0.491074 | 0.249642 | 0.676702 | 0.491074 | 0.249642 |
| YC21 | 0.414307 | 0.300657 | 0.152842 | 0.676702 | 0.491074 | 0.249642 | 0.676702 | 0.491074 | 0.249642 |
| YC22 | 1.65723 | 1.20263 | 0.611369 | 3.78953 | 2.75001 | 1.398 | 1.93343 | 1.40307 | 0.713264 |
| XG11 | 125 | 22.7273 | 2.47525 | 141.782 | 25.7786 | 2.80757 | 198.495 | 36.0901 | 3.9306 |
| XG12 | -125 | -22.7273 | -2.47525 | -141.782 | -25.7786 | -2.80757 | -198.495 | -36.0901 | -3.9306 |
| XG21 | 125 | 22.7273 | 2.47525 | 198.495 | 36.0901 | 3.9306 | 141.782 | 25.7786 | 2.80757 |
| XG22 | -125 | -22.7273 | -2.47525 | -198.495 | -36.0901 | -3.9306 | -141.782 | -25.7786 | -2.80757 |
| YG11 | 0.517884 | 0.375822 | 0.191053 | 0.684758 | 0.49692 | 0.252614 | 0.789485 | 0.572919 | 0.29125 |
| YG12 | -0.517884 | -0.375822 | -0.191053 | -0.684758 | -0.49692 | -0.252614 | -0.789485 | -0.572919 | -0.29125 |
| YG21 | 0.517884 | 0.375822 | 0.191053 | 0.789485 | 0.572919 | 0.29125 | 0.684758 | 0.49692 | 0.252614 |
| YG22 | -0.517884 | -0.375822 | -0.191053 | -0.789485 | -0.572919 | -0.29125 | -0.684758 | -0.49692 | -0.252614 |
| YH11 | 0.207154 | 0.150329 | 0.0764212 | 0.12084 | 0.0876917 | 0.044579 | 0.710537 | 0.515627 | 0.262125 |
| YH12 | 0.828614 | 0.601315 | 0.305685 | 1.52258 | 1.10492 | 0.561696 | 1.18423 | 0.859379 | 0.436874 |
| YH21 | 0.828614 | 0.601315 | 0.305685 | 1.18423 | 0.859379 | 0.436874 | 1.52258 | 1.10492 | 0.561696 |
| YH22 | 0.207154 | 0.150329 | 0.0764212 | 0.710537 | 0.515627 | 0.262125 | 0.12084 | 0.0876917 | 0.044579 |
| XM11 | 83.3333 | 15.1515 | 1.65017 | 94.5216 | 17.1857 | 1.87171 | 185.262 | 33.6841 | 3.66856 |
| XM12 | 83.3333 | 15.1515 | 1.65017 | 132.33 | 24.06 | 2.6204 | 132.33 | 24.06 | 2.6204 |
| XM21 | 83.3333 | 15.1515 | 1.65017 | 132.33 | 24.06 | 2.6204 | 132.33 | 24.06 | 2.6204 |
| XM22 | 83.3333 | 15.1515 | 1.65017 | 185.262 | 33.6841 | 3.66856 | 94.5216 | 17.1857 | 1.87171 |
| YM11 | 0.828614 | 0.601315 | 0.305685 | 1.24868 | 0.906148 | 0.46065 | 1.50002 | 1.08855 | 0.553374 |
| YM12 | 0.207154 | 0.150329 | 0.0764212 | 0.394743 | 0.28646 | 0.145625 | 0.394743 | 0.28646 | 0.145625 |
| YM21 | 0.207154 | 0.150329 | 0.0764212 | 0.394743 | 0.28646 | 0.145625 | 0.394743 | 0.28646 | 0.145625 |
| YM22 | 0.828614 | 0.601315 | 0.305685 | 1.50002 | 1.08855 | 0.553374 | 1.24868 | 0.906148 | 0.46065 |
"""  # noqa: E501
SCALAR_TABLE_COLUMNS = [
    (a_i, a_j, xi) for a_i, a_j in ((1.0, 1.0), (1.0, 1.4), (1.4, 1.0)) for xi in (0.001, 0.01, 0.1)
]
COLUMN_IDS = [f"a=({a_i},{a_j}),xi={xi}" for a_i, a_j, xi in SCALAR_TABLE_COLUMNS]


@pytest.mark.parametrize("column", range(9), ids=COLUMN_IDS)
def test_scalar_functions_match_printed_table(column):
    # §10.2: the 36 scalar functions and the two gap factors at one
    # (a_i, a_j, xi), delta_L = 1e-3, tangential model. Printed with 6
    # significant digits (%g), so a correct value lies within half a unit of
    # the 6th digit of the printed one: relative 5e-7 (leading digit 9) to 5e-6
    # (leading digit 1). That is the tightest bound the printed digits allow; a
    # uniform 1e-6 relative bound is not implied by them (YA11 = 1.0357680 is
    # printed 1.03577, 1.9e-6 away). The 1e-12 comparison with the closed forms
    # below carries the precision.
    a_i, a_j, xi = SCALAR_TABLE_COLUMNS[column]
    rows = parse_markdown_rows(SCALAR_TABLE)
    values = named(coefficients(a_i, a_j, xi))
    values["1/(ξ+δ)"], values["ln(1/(ξ+δ))"] = lk.regularised_gap_factors(xi, DELTA_L)
    assert set(rows) == set(values)  # every printed row is checked, none is missing
    failures = []
    for name, printed in rows.items():
        expected = float(printed[column])
        if not abs(values[name] - expected) <= half_unit_sixth_digit(expected):
            failures.append((name, values[name], printed[column]))
    assert not failures


@pytest.mark.parametrize("column", range(9), ids=COLUMN_IDS)
def test_scalar_functions_match_exact_closed_forms(column):
    # §4.3 code-unit functions with exact rational prefactors (Fractions of the
    # float radii) times G1, GL computed here with math.log: relative 1e-12
    # covers the float64 evaluation of the rational prefactors (~1e-15) and the
    # log (~1e-16); a wrong prefactor or a swapped g(l)/g(1/l) is >= 1e-3 off.
    a_i, a_j, xi = SCALAR_TABLE_COLUMNS[column]
    eps = xi + DELTA_L
    exact = exact_scalar_functions(a_i, a_j, 1.0 / eps, math.log(1.0 / eps))
    values = named(coefficients(a_i, a_j, xi))
    for name in lk.PAIR_COEFFICIENT_NAMES:
        assert values[name] == pytest.approx(exact[name], rel=1e-12, abs=0.0), name


def test_closed_forms_for_random_pairs_and_both_models():
    # Same closed forms as above for random radii, gaps and delta_L, both
    # lubrication models (§4.1: the normal model has every Y function = 0,
    # exactly, and the same X functions). Tolerance as above.
    for a_i, a_j, xi, delta_l, _ in random_pairs(seed=3, count=60):
        eps = xi + delta_l
        for model, log_factor in ((TANGENTIAL, math.log(1.0 / eps)), (NORMAL, 0.0)):
            exact = exact_scalar_functions(a_i, a_j, 1.0 / eps, log_factor)
            values = named(coefficients(a_i, a_j, xi, delta_l, model))
            for name in lk.PAIR_COEFFICIENT_NAMES:
                assert values[name] == pytest.approx(exact[name], rel=1e-12, abs=0.0), (
                    name,
                    model,
                )


def test_regularisation_rules():
    # §4.1: eps = xi + delta_L, G1 = 1/eps, GL = ln(1/eps) if eps < 1 else 0.
    # Contact values 1/delta_L = 1000 and ln(1/delta_L) = 6.9078 (printed to 4
    # decimals: half-unit tolerance). Exact branches are compared exactly.
    inverse_gap, log_gap = lk.regularised_gap_factors(0.0, 1e-3)
    assert inverse_gap == pytest.approx(1000.0, rel=1e-15)
    assert_matches_printed(log_gap, "6.9078", "ln(1/delta_L)")
    assert lk.regularised_gap_factors(0.999, 0.0)[1] == pytest.approx(-math.log(0.999), rel=1e-14)
    assert lk.regularised_gap_factors(1.0, 0.0) == (1.0, 0.0)  # eps = 1: GL = 0
    inverse_gap, log_gap = lk.regularised_gap_factors(0.995, 0.01)  # eps = 1.005 > 1
    assert log_gap == 0.0 and inverse_gap == pytest.approx(1 / 1.005, rel=1e-15)
    # eps > 1: the Y functions vanish, the X functions do not
    values = named(coefficients(1.0, 1.4, 1.2, 1e-3))
    assert all(values[f + p] == 0.0 for f in FAMILIES if f[0] == "Y" for p in PAIRS)
    assert values["XA11"] == pytest.approx(2 * 1.96 / 2.4**3 / 1.201, rel=1e-13)
    # equal spheres at the cutoff: XA11 = 0.25/(0.5 + 0.001) ~ 0.50 (§4.1)
    assert coefficients(1.0, 1.0, 0.5)[lk.XA11] == pytest.approx(0.25 / 0.501, rel=1e-14)
    with pytest.raises(ValueError):
        lk.regularised_gap_factors(-1e-3, 1e-3)  # eps = 0: undefined
    with pytest.raises(ValueError):
        lk.lubrication_coefficients(1.0, 1.0, -0.5, 1e-3, TANGENTIAL, np.empty(36))


def test_activation_rule():
    # §4.1: lubrication acts only for 0 < xi < xi_max (switched off at contact,
    # zero beyond the cutoff, no smoothing). Boundaries are exclusive.
    xi_max = 0.5
    for xi, active in ((-0.01, False), (0.0, False), (1e-12, True), (0.4999, True), (0.5, False)):
        assert lk.lubrication_is_active(xi, xi_max) is active, xi


def test_flags_and_layout():
    # Module contract used by the assembly loop: flag helpers, unknown flags
    # rejected, and the documented coefficient layout (nine families of four,
    # ordered 11, 12, 21, 22, constants equal to their index).
    assert lk.lubrication_model_flag("tangential") == TANGENTIAL
    assert lk.lubrication_model_flag("normal") == NORMAL
    assert lk.rotation_stresslet_flag("jeffrey") == JEFFREY
    assert lk.rotation_stresslet_flag("lfdem") == LFDEM
    assert len({TANGENTIAL, NORMAL}) == 2 and len({JEFFREY, LFDEM}) == 2
    with pytest.raises(ValueError):
        lk.lubrication_model_flag("squeeze")
    with pytest.raises(ValueError):
        lk.rotation_stresslet_flag("YH")
    with pytest.raises(ValueError):
        lk.lubrication_coefficients(1.0, 1.0, 0.01, 1e-3, 7, np.empty(36))
    coeffs = coefficients(1.0, 1.4, 0.01)
    with pytest.raises(ValueError):
        gu_stresslets(coeffs, (1.0, 0.0), np.ones(6), flag=7)
    expected = [f + p for f in FAMILIES for p in PAIRS]
    assert list(lk.PAIR_COEFFICIENT_NAMES) == expected
    assert lk.N_PAIR_COEFFICIENTS == 36
    for index, name in enumerate(expected):
        assert getattr(lk, name) == index


# ---------------------------------------------------------------------------
# §4.3 symmetry, momentum and reciprocity relations; §11 checks 3 and 7
# ---------------------------------------------------------------------------

SWAP = {"11": "22", "12": "21", "21": "12", "22": "11"}  # ab -> (3-a)(3-b)
# sign of F_ab(a_i, a_j) / F_(3-a)(3-b)(a_j, a_i): -1 for the n-odd B and G families
RELABELLING_SIGN = {family: -1.0 if family in ("YB", "XG", "YG") else 1.0 for family in FAMILIES}


def test_symmetry_momentum_and_reciprocity_relations_for_random_pairs():
    # §4.3 relations, exact in exact arithmetic; here the two sides come from
    # different float evaluations (g(l) vs g(1/l), different prefactors), so
    # they agree to round-off: relative 1e-13 (~500 ulp).
    #  A, C, M: "21" = "12" and F_ab(a_i, a_j) = F_(3-a)(3-b)(a_j, a_i)
    #  B, G:    F_ab(a_i, a_j) = -F_(3-a)(3-b)(a_j, a_i)
    #  H:       F_ab(a_i, a_j) = +F_(3-a)(3-b)(a_j, a_i)
    #  momentum: XA11+XA12 = 0, YA11+YA12 = 0, YB11+YB12 = YB21+YB22 = 0,
    #            XG11+XG12 = XG21+XG22 = 0, same for YG
    #  reciprocity with squeeze: XG11 + XG21 = (a_i + a_j) XA11
    # The normalisations of §4.3 depend on a_i + a_j only, so the Jeffrey
    # relations in l <-> 1/l hold in code units under a_i <-> a_j.
    for a_i, a_j, xi, delta_l, _ in random_pairs(seed=11, count=80):
        c = named(coefficients(a_i, a_j, xi, delta_l))
        s = named(coefficients(a_j, a_i, xi, delta_l))
        for family in ("XA", "YA", "YC", "XM", "YM"):
            assert c[family + "21"] == pytest.approx(c[family + "12"], rel=1e-13)
        for family, sign in RELABELLING_SIGN.items():
            for ab in PAIRS:
                expected = sign * s[family + SWAP[ab]]
                assert c[family + ab] == pytest.approx(expected, rel=1e-13), family + ab
        for first, second in (
            ("XA11", "XA12"),
            ("XA21", "XA22"),
            ("YA11", "YA12"),
            ("YA21", "YA22"),
            ("YB11", "YB12"),
            ("YB21", "YB22"),
            ("XG11", "XG12"),
            ("XG21", "XG22"),
            ("YG11", "YG12"),
            ("YG21", "YG22"),
        ):
            assert abs(c[first] + c[second]) <= 1e-14 * abs(c[first]), (first, second)
        assert c["XG11"] + c["XG21"] == pytest.approx((a_i + a_j) * c["XA11"], rel=1e-13)


def test_momentum_conservation_of_pair_kernels():
    # §11 check 3: for every pair the lubrication forces on i and j are equal
    # and opposite for ANY motion (force rows of i and j of the block sum to
    # zero) and so are the strain forces (F_i^E + F_j^E = 0). Round-off
    # relative to the largest block entry: 1e-14.
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=5, count=40):
        c = coefficients(a_i, a_j, xi, delta_l)
        n = unit(rng.uniform(0, 2 * math.pi))
        pair_block = block(c, n)
        scale = np.abs(pair_block).max()
        assert np.abs(pair_block[0:2] + pair_block[3:5]).max() <= 1e-14 * scale
        forcing = strain_forcing(c, n, rng.normal(size=3))
        assert np.abs(forcing[0, :2] + forcing[1, :2]).max() <= 1e-14 * np.abs(forcing).max()


@pytest.mark.parametrize("flag", [JEFFREY, LFDEM], ids=["jeffrey", "lfdem"])
def test_relabelling_invariance(flag):
    # §11 check 7 / §4.3: swapping i and j (n -> -n, lambda -> 1/lambda) must
    # give the same forces, torques and stresslets on each physical particle:
    # the block permuted by (i <-> j), F^E/T^E, S^ME and S^GU with rows swapped,
    # for random geometry, strain and velocities. Same round-off argument as
    # above: 1e-12 of each quantity's scale.
    permutation = [3, 4, 5, 0, 1, 2]
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=13, count=40):
        n = unit(rng.uniform(0, 2 * math.pi))
        strain = rng.normal(size=3)
        velocities = rng.normal(size=6)
        c = coefficients(a_i, a_j, xi, delta_l)
        s = coefficients(a_j, a_i, xi, delta_l)
        original = block(c, n)
        relabelled = block(s, -n)
        assert np.abs(relabelled - original[np.ix_(permutation, permutation)]).max() <= (
            1e-12 * np.abs(original).max()
        )
        for kernel in (strain_forcing, me_stresslets):
            first, second = kernel(c, n, strain), kernel(s, -n, strain)
            assert np.abs(second - first[::-1]).max() <= 1e-12 * np.abs(first).max()
        first = gu_stresslets(c, n, velocities, flag)
        second = gu_stresslets(s, -n, velocities[permutation], flag)
        assert np.abs(second - first[::-1]).max() <= 1e-12 * np.abs(first).max()


def test_table_columns_are_relabellings_of_each_other():
    # §10.2 "checks visible in the table": the (1.4, 1) column equals the
    # (1, 1.4) column with 11<->22, 12<->21 and sign flips for YB, XG, YG.
    # Identity between two computed values: 1e-13 relative.
    for xi in (0.001, 0.01, 0.1):
        small_first = named(coefficients(1.0, 1.4, xi))
        large_first = named(coefficients(1.4, 1.0, xi))
        for family, sign in RELABELLING_SIGN.items():
            for ab in PAIRS:
                assert large_first[family + ab] == pytest.approx(
                    sign * small_first[family + SWAP[ab]], rel=1e-13
                )


# ---------------------------------------------------------------------------
# §4.4 (3D tensor form) versus the 2D kernels of §4.5
# ---------------------------------------------------------------------------


def levi_civita():
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[j, i, k] = 1.0, -1.0
    return eps


def reference_block_3d(c, n2):
    # §4.4 literally: 12x12 R_FU^pair with A, B, Btilde = (B^ba)^T, C = YC Q
    c = named(c)
    n = np.array([n2[0], n2[1], 0.0])
    p, q = np.outer(n, n), np.eye(3) - np.outer(n, n)
    eps_n = levi_civita() @ n  # eps_klm n_m
    a = {ab: c["XA" + ab] * p + c["YA" + ab] * q for ab in PAIRS}
    b = {ab: c["YB" + ab] * eps_n for ab in PAIRS}
    bt = {ab: b[ab[::-1]].T for ab in PAIRS}
    cc = {ab: c["YC" + ab] * q for ab in PAIRS}
    rows = [
        [a["11"], bt["11"], a["12"], bt["12"]],
        [b["11"], cc["11"], b["12"], cc["12"]],
        [a["21"], bt["21"], a["22"], bt["22"]],
        [b["21"], cc["21"], b["22"], cc["22"]],
    ]
    return np.block(rows)


def reference_forcing_and_stresslets_3d(c, n2, strain2, velocities2, rotation):
    # §4.4 literally in 3D with n_z = 0; returns F^E/T^E (2, 3) in-plane parts,
    # S^ME and S^GU as full 3x3 tensors per particle
    c = named(c)
    n = np.array([n2[0], n2[1], 0.0])
    e = np.array([[strain2[0], strain2[1], 0], [strain2[1], strain2[2], 0], [0, 0, 0]])
    en, nen, nn = e @ n, n @ e @ n, np.outer(n, n)
    forcing = np.zeros((2, 3))
    for row, (first, second) in enumerate((("11", "21"), ("12", "22"))):
        xg = c["XG" + first] + c["XG" + second]
        yg = c["YG" + first] + c["YG" + second]
        yh = c["YH" + first] + c["YH" + second]
        force = (xg - 2 * yg) * nen * n + 2 * yg * en
        torque = 2 * yh * np.cross(n, en)
        assert force[2] == 0 and torque[0] == 0 and torque[1] == 0  # in-plane (§2)
        forcing[row] = force[0], force[1], torque[2]
    sym = np.outer(n, en) + np.outer(en, n) - 2 * nen * nn
    me = [
        1.5 * (c["XM11"] + c["XM12"]) * nen * nn + (c["YM11"] + c["YM12"]) * sym,
        1.5 * (c["XM21"] + c["XM22"]) * nen * nn + (c["YM21"] + c["YM22"]) * sym,
    ]
    v = [np.array([*velocities2[0:2], 0.0]), np.array([*velocities2[3:5], 0.0])]
    w = [np.array([0.0, 0.0, velocities2[2]]), np.array([0.0, 0.0, velocities2[5]])]

    def shear_tensor(u):
        return np.outer(n, u) + np.outer(u, n) - 2 * (n @ u) * nn

    def spin_tensor(omega):
        wn = np.cross(omega, n)
        return np.outer(n, wn) + np.outer(wn, n)

    h = "YH" if rotation == JEFFREY else "YM"
    gu = []
    for a in ("1", "2"):
        gu.append(
            -(c["XG" + a + "1"] * (n @ v[0]) + c["XG" + a + "2"] * (n @ v[1])) * nn
            - c["YG" + a + "1"] * shear_tensor(v[0])
            - c["YG" + a + "2"] * shear_tensor(v[1])
            - c[h + a + "1"] * spin_tensor(w[0])
            - c[h + a + "2"] * spin_tensor(w[1])
        )
    return forcing, me, gu


def in_plane(tensor):
    # (xx, xy, yy) of a 3x3 tensor; the out-of-plane entries must vanish (§4.5)
    assert np.abs(tensor[2, :]).max() == 0 and np.abs(tensor[:, 2]).max() == 0
    return np.array([tensor[0, 0], tensor[0, 1], tensor[1, 1]])


def test_2d_block_is_the_in_plane_part_of_the_3d_block():
    # §4.5 derived from §4.4 and §2: the 3D pair block couples {v_x, v_y, w_z}
    # only among themselves (entries to {v_z, w_x, w_y} carry n_z = 0), and its
    # in-plane part is the 2D block (including the transposed ba index of the
    # upper-right entries and m = (n_y, -n_x)). Both are built from the same
    # coefficients with a handful of products, so 1e-14 of the scale.
    in_plane_dofs = [0, 1, 5, 6, 7, 11]
    out_of_plane_dofs = [2, 3, 4, 8, 9, 10]
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=17, count=30):
        c = coefficients(a_i, a_j, xi, delta_l)
        n = unit(rng.uniform(0, 2 * math.pi))
        full = reference_block_3d(c, n)
        scale = np.abs(full).max()
        assert np.abs(full - full.T).max() <= 1e-14 * scale  # R^ba = (R^ab)^T
        assert np.abs(full[np.ix_(in_plane_dofs, out_of_plane_dofs)]).max() <= 1e-14 * scale
        assert np.abs(block(c, n) - full[np.ix_(in_plane_dofs, in_plane_dofs)]).max() <= (
            1e-14 * scale
        )


@pytest.mark.parametrize("flag", [JEFFREY, LFDEM], ids=["jeffrey", "lfdem"])
def test_2d_forcing_and_stresslets_equal_the_3d_tensor_formulas(flag):
    # §4.5's 2D component forms (nEn, En, (n x En)_z, N(w) = w_z (n t + t n))
    # against §4.4 evaluated with 3D tensors (outer and cross products) for
    # random n, in-plane strain and velocities; the stresslets' out-of-plane
    # components vanish in the LF_DEM trace convention. Round-off: 1e-13.
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=19, count=30):
        c = coefficients(a_i, a_j, xi, delta_l)
        n = unit(rng.uniform(0, 2 * math.pi))
        strain, velocities = rng.normal(size=3), rng.normal(size=6)
        forcing, me, gu = reference_forcing_and_stresslets_3d(c, n, strain, velocities, flag)
        assert np.abs(strain_forcing(c, n, strain) - forcing).max() <= 1e-13 * np.abs(forcing).max()
        expected_me = np.array([in_plane(t) for t in me])
        assert (
            np.abs(me_stresslets(c, n, strain) - expected_me).max()
            <= 1e-13 * np.abs(expected_me).max()
        )
        expected_gu = np.array([in_plane(t) for t in gu])
        assert np.abs(gu_stresslets(c, n, velocities, flag) - expected_gu).max() <= 1e-13 * (
            np.abs(expected_gu).max()
        )


def test_simple_shear_wrappers_and_2d_torque_formula():
    # §4.5: E_inf = (gd/2)(e_x e_y + e_y e_x) gives nEn = gd n_x n_y and
    # T_i^E = (YH11 + YH21) gd (n_x^2 - n_y^2), T_j^E = (YH12 + YH22) gd (...);
    # the shear wrappers equal the general kernels with strain (0, gd/2, 0).
    # Closed forms of a few products: 1e-13.
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=23, count=20):
        c = coefficients(a_i, a_j, xi, delta_l)
        names = named(c)
        n = unit(rng.uniform(0, 2 * math.pi))
        rate = rng.uniform(-3, 3)
        forcing = np.full((2, 3), np.nan)
        lk.shear_forces_torques(c, n[0], n[1], rate, forcing)
        np.testing.assert_array_equal(forcing, strain_forcing(c, n, (0.0, rate / 2, 0.0)))
        stress = np.full((2, 3), np.nan)
        lk.shear_strain_stresslets(c, n[0], n[1], rate, stress)
        np.testing.assert_array_equal(stress, me_stresslets(c, n, (0.0, rate / 2, 0.0)))
        torque_i = (names["YH11"] + names["YH21"]) * rate * (n[0] ** 2 - n[1] ** 2)
        torque_j = (names["YH12"] + names["YH22"]) * rate * (n[0] ** 2 - n[1] ** 2)
        assert forcing[0, 2] == pytest.approx(torque_i, rel=1e-13, abs=1e-15)
        assert forcing[1, 2] == pytest.approx(torque_j, rel=1e-13, abs=1e-15)


def test_sign_conventions_of_physics_4_5_and_5_1():
    # §4.5 sign check: n = e_x, i translates with v_i = e_y, j at rest: the
    # torque on i is -YB11 (m . v_i) = +YB11 < 0 (j's surface drags i's near
    # surface towards -y). §5.1: on the compressional axis the strain force
    # pushes the pair apart (F_i^E along -n), on the extensional axis it pulls
    # them together. Signs only: exact comparisons.
    c = coefficients(1.0, 1.4, 0.01)
    pair_block = block(c, (1.0, 0.0))
    torque_on_i = -(pair_block @ np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))[2]
    assert torque_on_i == pytest.approx(c[lk.YB11], rel=1e-15) and torque_on_i < 0
    compressional, extensional = unit(-math.pi / 4), unit(math.pi / 4)
    assert strain_forcing(c, compressional)[0, :2] @ compressional < 0
    assert strain_forcing(c, extensional)[0, :2] @ extensional > 0


# ---------------------------------------------------------------------------
# §10.3 worked 2D pair example
# ---------------------------------------------------------------------------

WORKED_BLOCK = """
| 19.55685 | 10.77642 | -0.3946128 | -19.55685 | -10.77642 | -0.6752263 |
| 10.77642 | 7.113304 | 0.6834893 | -10.77642 | -7.113304 | 1.169526 |
| -0.3946128 | 0.6834893 | 1.403068 | 0.3946128 | -0.6834893 | 0.4910736 |
| -19.55685 | -10.77642 | 0.3946128 | 19.55685 | 10.77642 | 0.6752263 |
| -10.77642 | -7.113304 | -0.6834893 | 10.77642 | 7.113304 | -1.169526 |
| -0.6752263 | 1.169526 | 0.4910736 | 0.6752263 | -1.169526 | 2.750012 |
"""
WORKED_RADII = (1.0, 1.4)
WORKED_GAP = 0.01
WORKED_NORMAL = (math.cos(math.pi / 6), 0.5)


def worked_pair():
    c = coefficients(*WORKED_RADII, WORKED_GAP)
    return c, block(c, WORKED_NORMAL)


def worked_velocities(c, pair_block):
    # (D + R_pair) v = (F^E, T^E), gd = 1, Stokes drag with sd_coeff = 1
    forcing = strain_forcing(c, WORKED_NORMAL).ravel()
    return np.linalg.solve(drag(*WORKED_RADII) + pair_block, forcing)


def test_worked_example_pair_block():
    # §10.3: the 6x6 pair part of R_FU printed with 7 significant digits:
    # half a unit of the last printed decimal per entry. The block is symmetric
    # (the same products fill both triangles: exact) and annihilates rigid
    # translation (XA11 + XA12 = YA11 + YA12 = 0: exact up to 1e-14 of scale).
    _, pair_block = worked_pair()
    printed = [
        cell.strip() for line in WORKED_BLOCK.strip().splitlines() for cell in line.split("|")[1:-1]
    ]
    assert_matches_printed(pair_block, np.array(printed), "R_FU pair block")
    np.testing.assert_array_equal(pair_block, pair_block.T)
    for translation in ([1, 0, 0, 1, 0, 0], [0, 1, 0, 0, 1, 0]):
        assert np.abs(pair_block @ translation).max() <= 1e-14 * np.abs(pair_block).max()


def test_worked_example_strain_forcing_and_strain_stresslets():
    # §10.3 with gd = 1: F_i^E, T_i^E, F_j^E = -F_i^E, T_j^E and S^ME of both
    # particles, printed with 7 significant digits (half-unit tolerance).
    c, _ = worked_pair()
    forcing = strain_forcing(c, WORKED_NORMAL)
    assert_matches_printed(forcing[0], np.array(["22.93330", "13.85822", "0.4735353"]), "i")
    assert_matches_printed(forcing[1, 2], "0.8102715", "T_j^E")
    np.testing.assert_array_equal(forcing[1, :2], -forcing[0, :2])
    stresslets = me_stresslets(c, WORKED_NORMAL)
    assert_matches_printed(stresslets[0], np.array(["19.83424", "11.74945", "6.955689"]), "S_i")
    assert_matches_printed(stresslets[1], np.array(["27.83173", "16.41241", "9.674172"]), "S_j")


def test_worked_example_solved_velocities_and_pair_stresslet():
    # §10.3: solving (D + R_pair) v = (F^E, T^E): v printed with 7 decimals;
    # the relative normal non-affine velocity -1.016 nearly cancels the affine
    # separation |r| n.E.n = 2.412 x 0.4330 = +1.044 (printed to 3-4 digits);
    # total pair stresslet S^ME + S^GU (both particles) for the two
    # rotation-stresslet variants (7 significant digits), which differ by
    # 0.4 % (in sigma_xy; printed to one decimal of a percent). Tolerances:
    # half a unit of each printed last digit.
    c, pair_block = worked_pair()
    velocities = worked_velocities(c, pair_block)
    printed_v = ["0.4388536", "0.4254902", "0.0875285", "-0.3134669", "-0.3039216", "0.0658808"]
    assert_matches_printed(velocities, np.array(printed_v), "v")
    n = np.array(WORKED_NORMAL)
    distance = (2 + WORKED_GAP) * sum(WORKED_RADII) / 2
    assert_matches_printed(distance, "2.412", "|r|")
    n_strain_n = n @ np.array([[0, 0.5], [0.5, 0]]) @ n
    assert_matches_printed(n_strain_n, "0.4330", "nEn")
    assert_matches_printed(distance * n_strain_n, "1.044", "affine separation rate")
    assert_matches_printed(n @ (velocities[3:5] - velocities[0:2]), "-1.016", "non-affine")
    strain_part = me_stresslets(c, WORKED_NORMAL).sum(axis=0)
    totals = {}
    for flag, printed in (
        (JEFFREY, ["0.9121401", "0.7054946", "0.5105883"]),
        (LFDEM, ["0.9167433", "0.7028369", "0.5059851"]),
    ):
        totals[flag] = strain_part + gu_stresslets(c, WORKED_NORMAL, velocities, flag).sum(axis=0)
        assert_matches_printed(totals[flag], np.array(printed), f"total stresslet {flag}")
    change_percent = 100 * abs(totals[LFDEM][1] / totals[JEFFREY][1] - 1)
    assert_matches_printed(change_percent, "0.4", "sigma_xy change between variants (%)")


# ---------------------------------------------------------------------------
# §11 check 2: squeeze pair
# ---------------------------------------------------------------------------

SQUEEZE_CASES = [
    ((1.0, 1.0), 0.01, "0.04305284"),
    ((1.0, 1.4), 0.01, "0.03793346"),
    ((1.0, 1.0), 1e-3, "0.00796813"),
    ((1.0, 1.4), 1e-3, "0.00702416"),
    ((1.0, 1.0), 0.1, "0.33610649"),
    ((1.0, 1.4), 0.1, "0.29490646"),
]


@pytest.mark.parametrize(("radii", "xi", "printed"), SQUEEZE_CASES)
def test_squeeze_pair_relative_velocity(radii, xi, printed):
    # §11 check 2: two spheres on a line (x axis, and a rotated copy), unit
    # forces pushing them apart, Stokes drag on, full tangential block:
    # relative velocity s/(1 + XA11 s), s = 1/a_i + 1/a_j. Printed with 8
    # decimals: half-unit tolerance; the closed form at 1e-12 (a 6x6 solve of
    # a well-conditioned system, condition number < 1e4). No tangential or
    # rotational response to a force along the line of centres.
    a_i, a_j = radii
    c = coefficients(a_i, a_j, xi)
    s = 1 / a_i + 1 / a_j
    squeeze = 2 * a_i**2 * a_j**2 / (a_i + a_j) ** 3 / (xi + DELTA_L)
    for angle in (0.0, 1.1):
        n = unit(angle)
        forces = np.array([-n[0], -n[1], 0.0, n[0], n[1], 0.0])
        velocities = np.linalg.solve(drag(a_i, a_j) + block(c, n), forces)
        relative = n @ (velocities[3:5] - velocities[0:2])
        assert_matches_printed(relative, printed, "relative squeeze velocity")
        assert relative == pytest.approx(s / (1 + squeeze * s), rel=1e-12)
        assert abs(tangent(n) @ velocities[0:2]) <= 1e-15
        assert abs(tangent(n) @ velocities[3:5]) <= 1e-15
        assert abs(velocities[2]) <= 1e-15 and abs(velocities[5]) <= 1e-15


@pytest.mark.parametrize("radii", [(1.0, 1.0), (1.0, 1.4), (1.4, 1.0)])
def test_squeeze_force_is_reynolds_force_without_regularisation(radii):
    # §11 check 2: without drag and with delta_L = 0 the force is the classical
    # 6 pi eta0 (a_i a_j/(a_i + a_j))^2 v_n / h, i.e. (a_i a_j/(a_i+a_j))^2 v_n/h
    # in code units (equal spheres: (3/2) pi eta0 a^2 v_n / h), h = xi a_bar;
    # it resists the separation (force on j along -n). Closed form: 1e-13.
    a_i, a_j = radii
    n = unit(0.4)
    separation_rate = 0.3
    for xi in (1e-6, 1e-3, 0.1):
        gap = xi * (a_i + a_j) / 2
        reynolds = (a_i * a_j / (a_i + a_j)) ** 2 * separation_rate / gap
        velocities = np.array([0.0, 0.0, 0.0, *(separation_rate * n), 0.0])
        forces = -block(coefficients(a_i, a_j, xi, 0.0), n) @ velocities
        np.testing.assert_allclose(forces[3:5], -reynolds * n, rtol=1e-13, atol=1e-13 * reynolds)
        np.testing.assert_allclose(forces[0:2], reynolds * n, rtol=1e-13, atol=1e-13 * reynolds)
    equal = (1.0 / 4.0) * separation_rate / 0.01  # (3/2) pi eta0 / (6 pi eta0) = 1/4
    forces = -block(coefficients(1.0, 1.0, 0.01, 0.0), n) @ np.array([0, 0, 0, *(0.3 * n), 0])
    assert np.linalg.norm(forces[3:5]) == pytest.approx(equal, rel=1e-13)


# ---------------------------------------------------------------------------
# §11 check 4: pair blocks PSD, null space, rigid rotation
# ---------------------------------------------------------------------------

NAMED_RADII = [(1.0, 1.0), (1.0, 1.4), (1.4, 1.0)]


def rigid_rotation(n, lever, spin=1.0):
    # rotation of the pair about the centre of i: U_j - U_i = w |lever| t,
    # w_i = w_j = w (§11 check 4)
    return np.array([0.0, 0.0, spin, *(spin * lever * tangent(n)), spin])


def psd_cases():
    rng = np.random.default_rng(29)
    for radii in NAMED_RADII + [tuple(rng.uniform(0.5, 2.0, 2)) for _ in range(10)]:
        for xi in (1e-4, 1e-2, 0.3, 0.49):
            for delta_l in (1e-3, 1e-2):
                yield radii, xi, delta_l, unit(rng.uniform(0, 2 * math.pi))


def test_pair_block_is_symmetric_psd_with_exactly_three_zero_modes():
    # §11 check 4: the pair blocks alone are symmetric positive semi-definite
    # with exactly 3 zero eigenvalues: the 2 rigid translations and the rigid
    # rotation with lever arm a_i + a_j. The known null vectors give zero to
    # round-off (1e-13 of the largest eigenvalue); the three other eigenvalues
    # are physical (>= 1.08e-3 of the largest over these cases, xi < 0.5 and
    # delta_L >= 1e-3: the log terms against the 1/eps squeeze), so we require
    # >= 1e-6 of the largest: 10 orders above round-off, 3 below the smallest
    # physical one.
    for (a_i, a_j), xi, delta_l, n in psd_cases():
        pair_block = block(coefficients(a_i, a_j, xi, delta_l), n)
        np.testing.assert_array_equal(pair_block, pair_block.T)
        eigenvalues = np.linalg.eigvalsh(pair_block)
        largest = eigenvalues[-1]
        assert np.abs(eigenvalues[:3]).max() <= 1e-13 * largest, eigenvalues
        assert eigenvalues[3] >= 1e-6 * largest, eigenvalues
        null_vectors = [
            np.array([1.0, 0, 0, 1.0, 0, 0]),
            np.array([0, 1.0, 0, 0, 1.0, 0]),
            rigid_rotation(n, a_i + a_j),
        ]
        for vector in null_vectors:
            assert np.abs(pair_block @ vector).max() <= 1e-13 * largest * np.abs(vector).max()


def test_normal_model_and_frictionless_dashpot_blocks_have_rank_one():
    # Consequence of §4.1/§6.2 for the same block kernel: with only the XA
    # pattern (normal lubrication, or a dashpot with C_t = 0) the pair block is
    # C_n-times the squeeze projector: one positive eigenvalue 2 XA11 along
    # the relative normal motion, five zeros. Round-off 1e-13.
    for (a_i, a_j), xi, delta_l, n in psd_cases():
        for c in (
            coefficients(a_i, a_j, xi, delta_l, NORMAL),
            dashpot(a_i, a_j, 40.0, 0.0),
        ):
            eigenvalues = np.linalg.eigvalsh(block(c, n))
            assert np.abs(eigenvalues[:5]).max() <= 1e-13 * eigenvalues[-1]
            assert eigenvalues[-1] == pytest.approx(2 * c[lk.XA11], rel=1e-13)


@pytest.mark.parametrize("radii", NAMED_RADII + [(0.6, 1.9), (1.7, 0.8)])
def test_rigid_rotation_is_force_and_torque_free_at_contact(radii):
    # §11 check 4: rigid rotation of the pair (U_j - U_i = w r t, w_i = w_j = w)
    # gives zero pair force AND torque when |r| = a_i + a_j, for any lambda,
    # via (a_i + a_j) YA11 + YB11 + YB21 = 0 and the analogous torque identities
    # (a_i + a_j) YB11 + YC11 + YC12 = 0, (a_i + a_j) YB21 + YC21 + YC22 = 0
    # (exact in exact arithmetic: 1e-13 relative to the largest term). At the
    # real lever |r| = (2 + xi) a_bar the residual is O(xi): exactly
    # w xi a_bar x (-YA11 t, YB11, YA11 t, YB21) for B u (checked to 1e-9, the
    # O(1) terms cancel to ~1e-16 of the block scale), and ~1e-9 at xi = 1e-9.
    a_i, a_j = radii
    n = unit(0.9)
    t = tangent(n)
    for xi in (1e-9, 1e-3, 0.05, 0.3):
        c = coefficients(a_i, a_j, xi)
        names = named(c)
        contact_lever = a_i + a_j
        for first, second, third in (
            (contact_lever * names["YA11"], names["YB11"], names["YB21"]),
            (contact_lever * names["YB11"], names["YC11"], names["YC12"]),
            (contact_lever * names["YB21"], names["YC21"], names["YC22"]),
        ):
            largest = max(abs(first), abs(second), abs(third))
            assert abs(first + second + third) <= 1e-13 * largest
        pair_block = block(c, n)
        scale = np.abs(pair_block).max()
        assert np.abs(pair_block @ rigid_rotation(n, contact_lever)).max() <= 1e-13 * scale
        a_bar = (a_i + a_j) / 2
        spin = 0.7
        residual = pair_block @ rigid_rotation(n, (2 + xi) * a_bar, spin)
        expected = (
            spin
            * xi
            * a_bar
            * np.array([*(-names["YA11"] * t), names["YB11"], *(names["YA11"] * t), names["YB21"]])
        )
        np.testing.assert_allclose(residual, expected, rtol=1e-9, atol=1e-15 * scale)
        if xi == 1e-9:
            assert 1e-10 < np.abs(residual).max() < 1e-8


@pytest.mark.parametrize("flag", [JEFFREY, LFDEM], ids=["jeffrey", "lfdem"])
@pytest.mark.parametrize("radii", NAMED_RADII + [(0.6, 1.9)])
def test_rigid_rotation_gives_zero_velocity_stresslets(radii, flag):
    # §11 check 4: the same rigid rotation with lever a_i + a_j gives zero GU
    # stresslets on both particles: (a_i + a_j) YG12 + YH11 + YH12 = 0 and
    # (a_i + a_j) YG22 + YH21 + YH22 = 0; the YM row sums equal the YH row
    # sums (§4.4), so this holds for both variants (it cannot distinguish
    # them; the reciprocity test does). Round-off 1e-13 of the terms. With the
    # real lever the stresslet of i is -YG12 w xi a_bar (n t + t n): O(xi).
    a_i, a_j = radii
    n = unit(-0.6)
    t = tangent(n)
    for xi in (1e-4, 0.02, 0.4):
        c = coefficients(a_i, a_j, xi)
        names = named(c)
        for row in ("1", "2"):
            assert names["YM" + row + "1"] + names["YM" + row + "2"] == pytest.approx(
                names["YH" + row + "1"] + names["YH" + row + "2"], rel=1e-13
            )
        scale = (a_i + a_j) * abs(names["YG12"]) + abs(names["XG11"]) * (a_i + a_j)
        stresslets = gu_stresslets(c, n, rigid_rotation(n, a_i + a_j), flag)
        assert np.abs(stresslets).max() <= 1e-13 * scale
        a_bar = (a_i + a_j) / 2
        stresslets = gu_stresslets(c, n, rigid_rotation(n, (2 + xi) * a_bar), flag)
        nt = np.outer(n, t) + np.outer(t, n)
        expected_i = -names["YG12"] * xi * a_bar * np.array([nt[0, 0], nt[0, 1], nt[1, 1]])
        np.testing.assert_allclose(stresslets[0], expected_i, rtol=1e-8, atol=1e-14 * scale)


# ---------------------------------------------------------------------------
# §11 check 5: free-pair cancellation in the normal model
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("radii", NAMED_RADII + [(0.7, 1.8)])
def test_free_pair_cancellation_in_normal_model(radii):
    # §11 check 5: normal model, no drag, two particles force-free in pure
    # strain: R_pair v = F^E (solvable: F^E is along the relative-normal mode;
    # the block is singular, lstsq picks one solution, and S^GU depends only on
    # the determined relative normal velocity). The 1/eps parts of S^ME and
    # S^GU then cancel on EACH particle, because
    # (3/2)(XM11 + XM12) = (a_i + a_j) XG11 and (3/2)(XM21 + XM22) = (a_i + a_j) XG21.
    # Round-off of a rank-1 solve: 1e-12 of |S^ME|.
    a_i, a_j = radii
    rng = np.random.default_rng(31)
    for xi in (1e-3, 0.01, 0.1, 0.45):
        c = coefficients(a_i, a_j, xi, model=NORMAL)
        for _ in range(4):
            n = unit(rng.uniform(0, 2 * math.pi))
            strain = (rng.normal(), rng.normal(), 0.0)
            pair_block = block(c, n)
            forcing = strain_forcing(c, n, strain).ravel()
            velocities = np.linalg.lstsq(pair_block, forcing, rcond=None)[0]
            assert np.abs(pair_block @ velocities - forcing).max() <= 1e-12 * np.abs(forcing).max()
            strain_part = me_stresslets(c, n, strain)
            total = strain_part + gu_stresslets(c, n, velocities)
            assert np.abs(total).max() <= 1e-12 * np.abs(strain_part).max()


def test_free_pair_cancellation_coefficient_sums():
    # §11 check 5's printed coefficient sums (per unit 1/eps):
    # (3/2)(XM11 + XM12) = (a_i + a_j) XG11 = 0.5 (equal spheres, exact 1/2:
    # 1e-14) and, for (1, 1.4), 0.680556 on i and 0.952778 on j (6 significant
    # digits: half a unit of the 6th digit).
    for radii, printed_i, printed_j in (((1.0, 1.0), None, None), ((1.0, 1.4), 0.680556, 0.952778)):
        a_i, a_j = radii
        xi = 0.01
        inverse_gap = 1 / (xi + DELTA_L)
        c = named(coefficients(a_i, a_j, xi))
        sums = {
            "ME_i": 1.5 * (c["XM11"] + c["XM12"]) / inverse_gap,
            "GU_i": (a_i + a_j) * c["XG11"] / inverse_gap,
            "ME_j": 1.5 * (c["XM21"] + c["XM22"]) / inverse_gap,
            "GU_j": (a_i + a_j) * c["XG21"] / inverse_gap,
        }
        if printed_i is None:
            for value in sums.values():
                assert value == pytest.approx(0.5, rel=1e-14)
        else:
            for key, printed in (("ME_i", printed_i), ("GU_i", printed_i)):
                assert abs(sums[key] - printed) <= half_unit_sixth_digit(printed), key
            for key, printed in (("ME_j", printed_j), ("GU_j", printed_j)):
                assert abs(sums[key] - printed) <= half_unit_sixth_digit(printed), key
            assert sums["ME_i"] == pytest.approx(sums["GU_i"], rel=1e-13)
            assert sums["ME_j"] == pytest.approx(sums["GU_j"], rel=1e-13)


@pytest.mark.parametrize("flag", [JEFFREY, LFDEM], ids=["jeffrey", "lfdem"])
@pytest.mark.parametrize("radii", NAMED_RADII + [(0.7, 1.8)])
def test_free_pair_cancellation_extends_to_log_terms_in_tangential_model(radii, flag):
    # Beyond §11 check 5 (which states the normal model only): the truncated
    # singular terms depend only on the relative surface motion at the gap,
    # which a drag-free force- and torque-free pair annuls, so in the
    # tangential model the ln parts cancel too, on each particle: this ties
    # YM11 + YM12 (and 21 + 22) to YG and YH. The free motion found by lstsq
    # co-rotates (w_i = w_j), where the YM and YH row sums agree, so it holds
    # for both rotation-stresslet variants. Round-off as above (1e-12). With
    # drag it does not cancel (§10.3: total 0.912 against S^ME ~ 47).
    a_i, a_j = radii
    rng = np.random.default_rng(47)
    for xi in (1e-3, 0.05, 0.45):
        c = coefficients(a_i, a_j, xi)
        for _ in range(4):
            n = unit(rng.uniform(0, 2 * math.pi))
            strain = (rng.normal(), rng.normal(), 0.0)
            pair_block = block(c, n)
            forcing = strain_forcing(c, n, strain).ravel()
            velocities = np.linalg.lstsq(pair_block, forcing, rcond=None)[0]
            assert np.abs(pair_block @ velocities - forcing).max() <= 1e-12 * np.abs(forcing).max()
            strain_part = me_stresslets(c, n, strain)
            total = strain_part + gu_stresslets(c, n, velocities, flag)
            assert np.abs(total).max() <= 1e-12 * np.abs(strain_part).max()


# ---------------------------------------------------------------------------
# §11 check 6: reciprocity (R_SU = R_FE^T)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("radii", NAMED_RADII + [(0.6, 1.9)])
def test_reciprocity_bilinear_identity(radii):
    # §11 check 6: for random (v_i, w_i, v_j, w_j) and random traceless E,
    # E:(S_i^GU + S_j^GU) = -(v_i.F_i^E + w_i T_i^E + v_j.F_j^E + w_j T_j^E).
    # Jeffrey/YH: to round-off (1e-12 of the largest term v_k F_k). LF_DEM/YM
    # fails whenever lambda != 1: the mismatch is 2 (n x En)_z D (w_i - w_j)
    # with D = (YM11 + YM21) - (YH11 + YH21) = -[(YM12 + YM22) - (YH12 + YH22)]
    # (equal row sums), so it is probed with one particle spinning at a time,
    # where it is |D| / (YH column sum) = 15-26 % of the power for
    # lambda = 1.4 ("fails" = more than 1 %). For lambda = 1, D = 0 and the
    # LF_DEM variant satisfies the identity too (§4.4).
    a_i, a_j = radii
    rng = np.random.default_rng(37)
    spin_i = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    spin_j = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    for xi in (1e-3, 0.03, 0.3):
        c = coefficients(a_i, a_j, xi)
        for _ in range(5):
            n = unit(rng.uniform(0, 2 * math.pi))
            strain = rng.normal(size=2)
            strain = (strain[0], strain[1], -strain[0])
            forcing = strain_forcing(c, n, strain).ravel()
            for velocities in (rng.normal(size=6), spin_i, spin_j):
                power = velocities @ forcing
                terms = np.abs(velocities * forcing).max()
                for flag in (JEFFREY, LFDEM):
                    stresslets = gu_stresslets(c, n, velocities, flag)
                    mismatch = abs(contract(strain, stresslets[0] + stresslets[1]) + power)
                    if flag == JEFFREY or a_i == a_j:
                        assert mismatch <= 1e-12 * terms
                    elif velocities is spin_i or velocities is spin_j:
                        assert mismatch > 1e-2 * abs(power)
                    # (LF_DEM with random motion: D (w_i - w_j) may be small, no claim)


def grand_resistance_matrix(c, n, flag):
    # Pair grand resistance matrix [[R_FU, R_FE], [R_SU, R_SE]] acting on
    # (v, -E), with E expanded on an orthonormal basis (under ":") of the
    # traceless in-plane strains: E1 = (xx - yy)/sqrt 2, E2 = (xy + yx)/sqrt 2.
    # R_FE E = F^E, R_SU v = -S^GU(v), R_SE E = S^ME (PHYSICS.md §4.4/§5.1).
    basis = [np.array([1.0, 0.0, -1.0]) / math.sqrt(2), np.array([0.0, 1.0, 0.0]) / math.sqrt(2)]
    matrix = np.zeros((8, 8))
    matrix[:6, :6] = block(c, n)
    for k, strain_k in enumerate(basis):
        matrix[:6, 6 + k] = strain_forcing(c, n, strain_k).ravel()
        for column in range(6):
            unit_velocity = np.zeros(6)
            unit_velocity[column] = 1.0
            matrix[6 + k, column] = -contract(
                strain_k, gu_stresslets(c, n, unit_velocity, flag).sum(0)
            )
        for m, strain_m in enumerate(basis):
            matrix[6 + k, 6 + m] = contract(strain_k, me_stresslets(c, n, strain_m).sum(0))
    return matrix


def test_grand_resistance_matrix_symmetric_psd_only_for_jeffrey():
    # §4.4/§5.3: with the Jeffrey (YH) rotation stresslet the pair grand
    # resistance matrix is symmetric (R_SU = R_FE^T) and positive
    # semi-definite (min eigenvalue >= -1e-13 of the largest: round-off);
    # with the LF_DEM (YM) variant and lambda != 1 it is not symmetric and its
    # symmetric part is indefinite (observed min eigenvalue -1e-4 .. -2.4e-2
    # of the largest entry; we require < -1e-8, 8 orders above round-off). For
    # lambda = 1 the two variants coincide in this matrix.
    rng = np.random.default_rng(41)
    for a_i, a_j in NAMED_RADII + [(0.6, 1.9)]:
        for xi in (1e-3, 0.01, 0.1, 0.4):
            n = unit(rng.uniform(0, 2 * math.pi))
            c = coefficients(a_i, a_j, xi)
            for flag in (JEFFREY, LFDEM):
                matrix = grand_resistance_matrix(c, n, flag)
                scale = np.abs(matrix).max()
                asymmetry = np.abs(matrix - matrix.T).max()
                lowest = np.linalg.eigvalsh((matrix + matrix.T) / 2)[0]
                if flag == JEFFREY or a_i == a_j:
                    assert asymmetry <= 1e-13 * scale
                    assert lowest >= -1e-13 * scale
                else:
                    assert asymmetry > 1e-6 * scale
                    assert lowest < -1e-8 * scale


# ---------------------------------------------------------------------------
# §6.2 contact dashpot through the same block kernel
# ---------------------------------------------------------------------------


def test_dashpot_coefficients_follow_the_lubrication_patterns():
    # §6.2: XA pattern x C_n in place of G1, YA/YB/YC patterns x C_t in place
    # of GL, every G, H, M entry zero. Compared with lubrication coefficients
    # rescaled by C_n/G1 and C_t/GL: 1e-13 relative (two float products).
    for a_i, a_j, xi, delta_l, rng in random_pairs(seed=43, count=30):
        normal_coefficient, tangential_coefficient = rng.uniform(0.1, 1e3, 2)
        lubrication = named(coefficients(a_i, a_j, xi, delta_l))
        inverse_gap, log_gap = lk.regularised_gap_factors(xi, delta_l)
        values = named(dashpot(a_i, a_j, normal_coefficient, tangential_coefficient))
        for family in FAMILIES:
            for ab in PAIRS:
                name = family + ab
                if family == "XA":
                    expected = lubrication[name] * normal_coefficient / inverse_gap
                elif family in ("YA", "YB", "YC"):
                    expected = lubrication[name] * tangential_coefficient / log_gap
                else:
                    assert values[name] == 0.0, name
                    continue
                assert values[name] == pytest.approx(expected, rel=1e-13), name


def test_dashpot_numbers_of_physics_6_2():
    # §6.2 examples (kn = 1e4, tau_n = 1e-3, so C_n = 4 kn tau_n = 40):
    # beta_n = XA11 = 10 (small-small; exactly kn tau_n for equal small
    # spheres: 1e-14), 11.34 (small-large, 4 significant digits: half unit), 14
    # (large-large, exactly 1.4 kn tau_n). Lubrication at contact
    # (C_n = 1/delta_L, C_t = ln(1/delta_L), delta_L = 1e-3): XA11 = 250,
    # 283.6, 350 and YA11 = 1.151, 1.366, 1.612 (half a unit of the last
    # printed digit), the same as the lubrication functions at xi = 0.
    pairs = ((1.0, 1.0), (1.0, 1.4), (1.4, 1.4))
    beta = [dashpot(a_i, a_j, 40.0, 0.0)[lk.XA11] for a_i, a_j in pairs]
    assert beta[0] == pytest.approx(10.0, rel=1e-14)
    assert_matches_printed(beta[1], "11.34", "beta_n small-large")
    assert beta[2] == pytest.approx(14.0, rel=1e-14)
    for (a_i, a_j), squeeze, shear in zip(
        pairs, ("250", "283.6", "350"), ("1.151", "1.366", "1.612"), strict=True
    ):
        at_contact = dashpot(a_i, a_j, 1 / DELTA_L, math.log(1 / DELTA_L))
        assert_matches_printed(at_contact[lk.XA11], squeeze, "XA11 at contact")
        assert_matches_printed(at_contact[lk.YA11], shear, "YA11 at contact")
        lubrication = coefficients(a_i, a_j, 0.0)
        np.testing.assert_allclose(at_contact[: lk.XG11], lubrication[: lk.XG11], rtol=1e-14)


@pytest.mark.parametrize("small_first", [True, False])
def test_dashpot_affine_forcing_example_of_physics_6_2(small_first):
    # §6.2: affine forcing -R^dash U_inf of a small-large pair at contact,
    # gd = 1, n at 0.7 rad, lubrication-at-contact dashpot coefficients; the
    # full product gives torques 0.2466 (small) / 0.4219 (large), LF_DEM's
    # a n x F_i approximation 0.2785 / 0.3899 (4 significant digits: half
    # unit). Exercises the dashpot through the shared block kernel, in both
    # labellings of the pair.
    a_i, a_j = (1.0, 1.4) if small_first else (1.4, 1.0)
    angle = 0.7 if small_first else 0.7 + math.pi  # the same physical pair
    n = unit(angle)
    c = dashpot(a_i, a_j, 1 / DELTA_L, math.log(1 / DELTA_L))
    r = (a_i + a_j) * n  # at contact; i at the origin
    omega_inf = -0.5
    affine = np.array([0.0, 0.0, omega_inf, r[1], 0.0, omega_inf])  # u_inf(x) = (y, 0)
    forcing = -block(c, n) @ affine
    torques = {a_i: forcing[2], a_j: forcing[5]}
    assert_matches_printed(torques[1.0], "0.2466", "exact torque, small")
    assert_matches_printed(torques[1.4], "0.4219", "exact torque, large")
    force_on_i = forcing[0:2]
    lfdem = {
        radius: radius * (n[0] * force_on_i[1] - n[1] * force_on_i[0]) for radius in (a_i, a_j)
    }
    assert_matches_printed(lfdem[1.0], "0.2785", "LF_DEM torque, small")
    assert_matches_printed(lfdem[1.4], "0.3899", "LF_DEM torque, large")


@pytest.mark.parametrize("flag", [JEFFREY, LFDEM], ids=["jeffrey", "lfdem"])
@pytest.mark.parametrize("model", [TANGENTIAL, NORMAL], ids=["tangential", "normal"])
def test_velocity_stresslet_map_is_the_linear_map_of_the_pair_stresslets(model, flag):
    # the 6x3 map applied to (v_i, w_i, v_j, w_j) equals S_i + S_j of velocity_stresslets
    # for random pairs, gaps and velocities (round-off 1e-13 of the largest term), and
    # each row is the stresslet of a unit velocity in one unknown
    rng = np.random.default_rng(21)
    out = np.empty((6, 3))
    for _ in range(40):
        a_i, a_j = rng.uniform(0.7, 1.8, 2)
        xi = 10 ** rng.uniform(-5, np.log10(0.5))
        c = coefficients(a_i, a_j, xi, model=model)
        n = unit(rng.uniform(-math.pi, math.pi))
        mapping = lk.velocity_stresslet_map(c, float(n[0]), float(n[1]), flag, out).copy()
        velocities = rng.normal(size=6)
        summed = gu_stresslets(c, n, velocities, flag).sum(axis=0)
        scale = np.abs(mapping * velocities[:, None]).max()
        np.testing.assert_allclose(velocities @ mapping, summed, rtol=0, atol=1e-13 * scale)
        for k in range(6):
            unit_velocity = np.zeros(6)
            unit_velocity[k] = 1.0
            by_kernel = gu_stresslets(c, n, unit_velocity, flag).sum(axis=0)
            np.testing.assert_allclose(mapping[k], by_kernel, rtol=0, atol=1e-13 * scale)
    with pytest.raises(ValueError, match="rotation_stresslet flag"):
        lk.velocity_stresslet_map(c, 1.0, 0.0, 7, out)


@pytest.mark.parametrize("model", [lk.LUBRICATION_TANGENTIAL, lk.LUBRICATION_NORMAL])
@pytest.mark.parametrize("species", [2, 40])
def test_the_pair_loop_gives_the_per_pair_coefficients_bit_for_bit(model, species):
    # the lubrication loop computes the size-ratio functions once per radius pair
    # (models.lubrication_kernels.pair_prefactors) and scales them by the gap factors;
    # that must be the per-pair function exactly: bidisperse (4 radius pairs, all
    # cached) and 40 radii (the cache of 8 overflows into the per-pair path)
    from models.lubrication import _lubrication_system

    rng = np.random.default_rng(species)
    n, m = 60, 400
    radii = rng.choice(np.linspace(1.0, 1.4, species), n)
    i = rng.integers(0, n - 1, m)
    j = rng.integers(i + 1, n)
    angle = rng.uniform(0, 2 * np.pi, m)
    normal = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    xi = rng.uniform(-5e-4, 0.5, m)
    coefficients = _lubrication_system(i, j, normal, xi, radii, 1e-3, model, 0, n)[0]
    for c in range(m):
        expected = lk.lubrication_coefficients(radii[i[c]], radii[j[c]], xi[c], 1e-3, model,
                                               np.empty(36))  # fmt: skip
        assert np.array_equal(coefficients[c], expected), c
