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


# The force gauge of Section 3.3 as the thesis states it, in plain Python: (3.9), (3.10) with the printed
# error functions (3.5), (3.8), the inputs and sigmas of Table 3.1 (E 162 +- 14 GPa and Sy 1.56 +- 0.25 GPa
# at 95 %, w and h swapped as the README reads them, Np = 6, Ns = 1) and the deflection reading's
# sigma 0.5 um. The tests hold mechtol's numbers against this derivation, which shares no code with it.
NOMINAL = {"E": 162000.0, "w": 3.5, "h": 3.0, "L": 150.0, "d_err": 0.0}
SIGMA = {"E": 7143.0, "w": 0.06, "h": 0.05, "L": 0.1, "d_err": 0.5}
STRENGTH, STRENGTH_SIGMA, NP, NS = 1560.0, 128.0, 6, 1


def gauge(d, E, w, h, L, d_err):
    """Force (uN) and root stress (MPa) at gauge deflection d (um)."""
    x = (d + d_err) / (2 * NS) / (L / 2)
    eps_P = sum(c * x ** (k + 1) for k, c in enumerate(thesis.EPS_P))
    eps_S = sum(c * x ** (k + 1) for k, c in enumerate(thesis.EPS_S))
    force = NP / NS * 2 * E * w * h**3 * (d + d_err) / L**3 / (1 + eps_P)
    stress = 3 * E * h * (d + d_err) / (NS * L**2) / (1 + eps_S)
    return force, stress


def variance_components(d):
    """(dF/dx sigma_x)^2 and (dS/dx sigma_x)^2 for each input, by central differences (step 1e-4
    sigma: truncation ~1e-9 relative, round-off ~1e-10)."""
    out = {}
    for name, s in SIGMA.items():
        h = 1e-4 * s
        hi = gauge(d, **{**NOMINAL, name: NOMINAL[name] + h})
        lo = gauge(d, **{**NOMINAL, name: NOMINAL[name] - h})
        out[name] = tuple(((a - b) / (2 * h) * s) ** 2 for a, b in zip(hi, lo))
    return out


def fracture_probability(d):
    """P[stress > strength] by stress-strength interference with the first-order sigma of the stress."""
    _, stress = gauge(d, **NOMINAL)
    spread = math.sqrt(sum(v[1] for v in variance_components(d).values()) + STRENGTH_SIGMA**2)
    return 0.5 * math.erfc((STRENGTH - stress) / spread / math.sqrt(2))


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
    linear = 3 * 162000.0 * 3.0 * 20 / 150.0**2      # (3.10)'s linear stress 3 E h d / (Ns L^2) = 1296 MPa
    assert t32["S"][-1] == pytest.approx(linear / (1 + sum(c * (10 / 75) ** (k + 1)
                                                            for k, c in enumerate(thesis.EPS_S))), rel=1e-12)


def test_fracture_probability(t32):
    # thesis Table 3.2: P[fracture] 4.105 % at 20 um is stress-strength interference: with the thesis'
    # own S_max and sigma_S the formula gives it to the printed 3 decimals of a percent
    assert 100 * t32["P_fracture_from_thesis_stress"] == pytest.approx(4.105, abs=5e-4)
    # mechtol's own, with the stress that follows from (3.10): the plain-Python derivation above to
    # its central differences' 1e-6, at every deflection where it is not below 1e-20
    for d, p in zip(thesis.TABLE_3_2["d"], t32["P_fracture"]):
        reference = fracture_probability(d)
        assert p < 1e-20 if reference < 1e-20 else p == pytest.approx(reference, rel=1e-6), d
    assert 0.040 < t32["P_fracture"][-1] < 0.041                  # regression pin of the README's 4.055 %
    assert t32["P_fracture"][2] == pytest.approx(1.5e-5, rel=0.1)      # thesis: 0.002 %
    # and the Monte Carlo through the nonlinear equations brackets it (95 % Wilson interval)
    frac, lo, hi = t32["P_fracture_mc"][-1]
    assert lo <= t32["P_fracture"][-1] <= hi


def test_table_3_3_force(t33):
    # thesis Table 3.3, force column: Var_E, Var_w, Var_h, Var_l and their shares to the printed digits
    for name in ("E", "w", "h", "l"):
        value, share = thesis.TABLE_3_3["F"][name]
        assert agrees(t33["variance_F"][name], value, 2), name
        assert agrees(100 * t33["contribution_F"][name], share, 2), name
    # Var_delta does not follow: the thesis' own equations give 827.52, not 827.33 (the README says so)
    derived = variance_components(20.0)["d_err"][0]
    assert t33["variance_F"]["delta"] == pytest.approx(derived, rel=1e-7)
    assert derived == pytest.approx(827.52, abs=0.005) and not agrees(derived, 827.33, 2)
    assert abs(derived - 827.33) / 827.33 < 3e-4


def test_table_3_3_stress_scaled_by_the_table_3_2_stress(t33):
    # every stress component of the thesis is larger by (S_thesis / S)^2, S the stress (3.10) gives at
    # 20 um (derived above, not mechtol's) and S_thesis Table 3.2's 1306.35
    _, stress = gauge(20.0, **NOMINAL)
    assert t33["S"] == pytest.approx(stress, rel=1e-12)
    ratio = (thesis.TABLE_3_2["S"][-1] / stress) ** 2
    for name in ("E", "h"):
        assert t33["variance_S"][name] * ratio == pytest.approx(thesis.TABLE_3_3["S"][name][0], rel=2e-5)


def test_agreement_to_the_printed_digits():
    # the comparator every thesis table's test uses: half a unit of the last printed digit, or 1e-5
    # of the value where that is wider; a looser one would let the tables' tests pass anything close
    assert chapter3.RELATIVE == 1e-5
    assert agrees(108.884999, 108.88, 2) and not agrees(108.88501, 108.88, 2)
    assert agrees(0.1234999, 0.123, 3) and not agrees(0.12351, 0.123, 3)
    assert agrees(1108.941, 1108.93, 2)             # 1e-5 of 1108.93 = 0.0111 > 0.005
    assert not agrees(1108.9412, 1108.93, 2)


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
