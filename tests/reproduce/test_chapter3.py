"""Chapter 3 reproductions against the thesis (Tables 3.2, 3.3; Figures 3.1, 3.2, 3.5, 3.6).

Agreement "to the printed digits" means within half a unit of the last printed digit, or 1e-5 of
the value where the thesis' own inputs (printed to 5-6 significant digits) allow that much
(mechtol.reproduce.chapter3.agrees). Where a printed number does not follow, the test pins the
documented discrepancy instead, so that it cannot change unnoticed.
"""

import math

import pytest

import mechtol
from mechtol.reproduce import chapter3, thesis
from mechtol.reproduce.chapter3 import agrees


@pytest.fixture(scope="module")
def t32():
    return chapter3.table3_2(samples=50_000)


@pytest.fixture(scope="module")
def t33():
    return chapter3.table3_3()


@pytest.mark.parametrize("key, digits", [("F_elliptic", 2), ("S_elliptic", 2), ("F", 2), ("sigma_F", 2),
                                         ("pct_error_F", 1), ("pct_error_S", 1)])
def test_table_3_2_rows_that_follow(t32, key, digits):
    # thesis Table 3.2
    for value, printed in zip(t32[key], thesis.TABLE_3_2[key]):
        assert agrees(value, printed, digits), (key, value, printed)


def test_table_3_2_stress_does_not_follow_from_the_printed_eps_S(t32):
    # thesis Table 3.2: S_max and sigma_S differ from (3.10) with the printed (3.8) by up to 0.06 %;
    # the exact stresses agree, so the gap is the table's, and it is as the README describes
    for value, printed in zip(t32["S"], thesis.TABLE_3_2["S"]):
        assert abs(value - printed) / printed < 7e-4
    assert not agrees(t32["S"][-1], thesis.TABLE_3_2["S"][-1], 2)
    assert t32["S"][-1] == pytest.approx(1296.0 / (1 + sum(c * (10 / 75) ** (k + 1)
                                                            for k, c in enumerate(thesis.EPS_S))), rel=1e-12)


def test_fracture_probability(t32):
    # thesis Table 3.2: P[fracture] 4.105 % at 20 um is stress-strength interference: with the thesis'
    # own S_max and sigma_S the formula gives it to the printed 3 decimals of a percent
    assert 100 * t32["P_fracture_from_thesis_stress"] == pytest.approx(4.105, abs=5e-4)
    # mechtol's own, with the stress that follows from (3.10), and its Monte Carlo check
    p = t32["P_fracture"][-1]
    frac, lo, hi = t32["P_fracture_mc"][-1]
    assert lo <= p <= hi and 0.040 < p < 0.041
    assert t32["P_fracture"][0] < 1e-20 and t32["P_fracture"][1] < 1e-8
    assert t32["P_fracture"][2] == pytest.approx(1.5e-5, rel=0.1)      # thesis: 0.002 %


def test_table_3_3_force(t33):
    # thesis Table 3.3, force column: Var_E, Var_w, Var_h, Var_l and their shares to the printed digits
    for name in ("E", "w", "h", "l"):
        value, share = thesis.TABLE_3_3["F"][name]
        assert agrees(t33["variance_F"][name], value, 2), name
        assert agrees(100 * t33["contribution_F"][name], share, 2), name
    # Var_delta does not follow (827.52 against 827.33, documented in the README)
    assert t33["variance_F"]["delta"] == pytest.approx(827.52, abs=0.005)
    assert abs(t33["variance_F"]["delta"] - 827.33) / 827.33 < 3e-4


def test_table_3_3_stress_scaled_by_the_table_3_2_stress(t33):
    # every stress component of the thesis is larger by (1306.35/1305.56)^2: the stress of Table 3.2
    ratio = (1306.35 / 1305.559) ** 2
    for name in ("E", "h"):
        assert t33["variance_S"][name] * ratio == pytest.approx(thesis.TABLE_3_3["S"][name][0], rel=2e-5)


def test_explicit_dlm_against_the_thesis_derivatives(problems):
    # equations (3.13)-(3.17): the DLM of the explicit problem (no unknowns) is exactly these
    model = mechtol.load(problems / "force_gauge.toml")
    sol = mechtol.solve(model, at={"d": 20})
    s = mechtol.sensitivity(sol)
    F = sol.outputs["F"]
    E, w, h, l, Np = 162000.0, 3.5, 3.0, 75.0, 6
    delta = 10.0
    c = thesis.EPS_P
    eps = sum(ci * (delta / l) ** (k + 1) for k, ci in enumerate(c))
    de_dd = sum((k + 1) * ci * delta**k / l ** (k + 1) for k, ci in enumerate(c))          # (3.22)
    de_dl = -sum((k + 1) * ci * delta ** (k + 1) / l ** (k + 2) for k, ci in enumerate(c))  # (3.23)
    base = Np * E * w * h**3 / (2 * l**3)
    dF = s.of("F")
    assert dF["E"] == pytest.approx(F / E, rel=1e-12)                                   # (3.13)
    assert dF["w"] == pytest.approx(F / w, rel=1e-12)                                   # (3.14)
    assert dF["h"] == pytest.approx(3 * F / h, rel=1e-12)                               # (3.15)
    # (3.16) per unit delta; d_err moves delta by 1/2 per um
    assert dF["d_err"] == pytest.approx(0.5 * base * ((1 + eps) - delta * de_dd) / (1 + eps) ** 2, rel=1e-12)
    # (3.17) per unit l; L moves l by 1/2 per um
    assert dF["L"] == pytest.approx(0.5 * -base * delta / l * (3 * (1 + eps) + l * de_dl) / (1 + eps) ** 2,
                                    rel=1e-12)


def test_error_function_fits():
    f1, f2 = chapter3.fig3_1(), chapter3.fig3_2()
    # equations (3.5), (3.8): the sampling of the fit is not stated; sampled at equal steps of tip
    # angle the refit lands within 3e-4 of each printed eps_P coefficient and 0.01 of each eps_S one
    # (sampling at equal steps of delta/L instead moves them by up to 0.003 and 0.06)
    assert f1["coefficients"] == pytest.approx(thesis.EPS_P, abs=3e-4)
    assert f2["coefficients"] == pytest.approx(thesis.EPS_S, abs=1e-2)
    # R^2 to the printed 5 decimals
    assert round(f1["r_squared"], 5) == thesis.R_SQUARED_P and round(f2["r_squared"], 5) == thesis.R_SQUARED_S
    # the thesis' accuracy claims for its coefficients over 0 < delta/L < 0.75
    assert f1["thesis_coefficients_max_error_pct"] < thesis.MAX_ERROR_PCT_P
    assert f2["thesis_coefficients_max_error_pct"] < thesis.MAX_ERROR_PCT_S
    # mechtol's own least-squares fit minimises the squares, not the largest error: 0.016 % and
    # 0.325 % (the README states both); the force claim holds for it too
    assert f1["max_error_pct"] < thesis.MAX_ERROR_PCT_P and f2["max_error_pct"] < 0.33
    # "delta/L must be less than about 0.1" for 1 % with the linear formula
    assert 0.09 < f1["linear_limit_1pct"] < 0.105


def test_force_error_without_the_deflection_reading():
    # thesis Section 3.3.4: a constant 6.89 % (two decimals) over the range of d
    r = chapter3.fig3_6()
    lo, hi = r["pct_force_error_without_d"]
    assert round(lo, 2) == round(hi, 2) == thesis.FORCE_ERROR_WITHOUT_D_PCT
    assert r["d"][0] == 2 and r["d"][-1] == 20
    # the deflection reading dominates at small d, h at large d (the thesis' observations)
    assert r["pct_force_error"]["delta"][0] > max(r["pct_force_error"][n][0] for n in ("h", "w", "E"))
    assert r["pct_force_error"]["h"][-1] > r["pct_force_error"]["delta"][-1]
    assert math.isclose(r["force_error_total"][-1], thesis.TABLE_3_2["sigma_F"][-1], abs_tol=0.005)
