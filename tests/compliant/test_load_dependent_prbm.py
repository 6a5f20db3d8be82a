"""gamma(n), K_Theta(n) from the project's own elastica, and the load-dependent PRBM (issue 17)."""

import math

import casadi
import numpy as np
import pytest

import mechtol
from mechtol.compliant import beams, prbm
from mechtol.model.frame import Frame
from mechtol.model import prbm_fits


def test_angled_elastica_is_the_elliptic_solution_for_a_transverse_load():
    t0 = np.radians([5.0, 30.0, 60.0, 85.0])
    alpha2, x, y = beams.angled_tips(t0, 0.0)
    for k, t in enumerate(t0):
        alpha, deflection, horizontal = beams._shape(t)
        # 96-point Gauss-Legendre against scipy's elliptic integrals: round-off
        assert alpha2[k] == pytest.approx(alpha**2, rel=1e-10)
        assert (x[k], y[k]) == pytest.approx((horizontal, deflection), abs=1e-11)


def test_angled_elastica_against_the_fe_cantilever():
    # a compressive-and-transverse tip load (n = 2): the corotational FE beam of 60 elements
    alpha2, x, y = beams.angled_tips(np.array([math.radians(70.0)]), 2.0)
    f = Frame("cantilever")
    f.model.parameter("EI", 1.0)
    f.model.input("P", 0.0)
    f.point("root", "0", "0")
    f.point("tip", "1", "0")
    f.line("root", "tip", 60, E="EI", A="1e4", I="1")
    f.support("root", ux=0, uy=0, rz=0)
    f.load("tip", fx="-2*P", fy="P")
    f.displacement("u", "tip", "x")
    f.displacement("v", "tip", "y")
    model = f.build()
    sol = mechtol.sweep(model, "P", np.linspace(0.0, float(alpha2[0]), 40)).solution(39)
    # discretisation error of 60 elements, and an axial stiffness of 1e4: 1e-3 of the tip position
    assert (1 + sol.outputs["u"], sol.outputs["v"]) == pytest.approx((x[0], y[0]), abs=1e-3)


def test_n0_fit_matches_the_published_values():
    f = prbm.fit_load_ratio(0.0)
    # Howell (2001) Table 5.1: gamma = 0.8517, Theta_max = 64.3 deg (published to these digits)
    assert f.gamma == pytest.approx(prbm.HOWELL["gamma_0"], abs=5e-4)
    assert f.theta_max_deg == pytest.approx(prbm.HOWELL["theta_max_0_deg"], abs=0.2)
    # K_Theta = 2.67617: ours is the slope over the same range, within 1 % (the range it is
    # averaged over moves it: see results/prbm)
    assert f.k_theta == pytest.approx(prbm.HOWELL["k_theta_0"], rel=0.01)
    assert not f.limited_by_load and f.max_error == pytest.approx(prbm.DEFLECTION_ERROR, rel=1e-3)


@pytest.mark.parametrize("n", [-1.5, -1.0, -0.5, 1.0, 2.0, 5.0, 10.0])
def test_gamma_n_matches_howell_and_midhas_fit(n):
    # Howell and Midha (1995), eq. 39: their own piecewise fit through their computed values,
    # discontinuous by 0.005 at n = 0.5; within that of it
    assert prbm.fit_load_ratio(n).gamma == pytest.approx(prbm.howell_gamma(n), abs=0.005)


def test_shipped_smooth_fits_are_the_refit():
    cg, ck, eg, ek = prbm.load_ratio_polynomials()
    np.testing.assert_allclose(prbm_fits.GAMMA_COEFFICIENTS, cg, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(prbm_fits.K_THETA_COEFFICIENTS, ck, rtol=1e-8, atol=1e-10)
    assert eg < 0.0025 and ek < 0.02       # as the module says


def test_smooth_fits_are_differentiable_in_the_graph():
    n = casadi.SX.sym("n")
    f = casadi.Function("g", [n], [prbm_fits.gamma_of_n(n), casadi.jacobian(prbm_fits.gamma_of_n(n), n)])
    for v in (-3.0, 0.0, 4.0):
        value, slope = (float(x) for x in f(v))
        assert value == pytest.approx(prbm_fits.gamma_of_n(v), rel=1e-14)
        h = 1e-6
        assert slope == pytest.approx((prbm_fits.gamma_of_n(v + h) - prbm_fits.gamma_of_n(v - h)) / (2 * h), rel=1e-6)
    assert prbm_fits.gamma_of_n(50.0) == prbm_fits.gamma_of_n(10.0)      # held at the ends


def test_load_dependent_problem_is_consistent(problems):
    model = mechtol.load(problems / "parallel_compliant_n.toml")
    sol = mechtol.solve(model)
    u = sol.unknowns
    # the load ratio at link 2's pin from the solved reaction, by hand, and the gamma it gives
    ax = math.radians(90.0 + 180.0) + math.radians(u["theta3"])
    axial = u["F12x"] * math.cos(ax) + u["F12y"] * math.sin(ax)
    transverse = -u["F12x"] * math.sin(ax) + u["F12y"] * math.cos(ax)
    n2 = -axial / abs(transverse)
    assert sol.outputs["n2"] == pytest.approx(n2, rel=1e-10) and n2 < 0           # link 2 in tension
    assert sol.outputs["gamma2"] == pytest.approx(prbm_fits.gamma_of_n(n2), rel=1e-12)
    assert sol.unknowns["r2"] == pytest.approx(prbm_fits.gamma_of_n(n2) * 200.0, rel=1e-10)
    # the model's constants' sensitivities sit beside the manufacturing ones
    S = mechtol.sensitivity(sol).of("Fx")
    assert abs(S["gamma"]) > 1 and abs(S["Ktheta"]) > 1
    assert mechtol.monte_carlo(sol, samples=2000, seed=1).solved == 2000


def test_model_form_is_kept_apart(problems):
    model = mechtol.load(problems / "parallel_compliant.toml")
    assert model.model_forms == {"gamma": (0.817, 0.877), "Ktheta": (2.61, 2.86)}
    result = mechtol.compare(mechtol.solve(model), methods=["dlm"])
    mf, sens = result.model_form, result.sensitivity
    k = sens.output_names.index("Fx")
    S = sens.of("Fx")
    # the band is |S| half-width summed; the sigma the uniform spread's; the fab's is untouched
    assert mf.band[k] == pytest.approx(abs(S["gamma"]) * 0.030 + abs(S["Ktheta"]) * 0.125, rel=1e-9)
    assert mf.sigma[k] == pytest.approx(math.hypot(S["gamma"] * 0.06, S["Ktheta"] * 0.25) / math.sqrt(12), rel=1e-9)
    assert mf.fab_sigma[k] == sens.rss[k] and "gamma" not in sens.toleranced_names


@pytest.mark.parametrize("text, message", [
    ('[model_form]\nk = [1.8]', "bounds are"),
    ('[model_form]\nk = [2.1, 2.2]', "must hold the nominal"),
    ('[model_form]\nx = [0.5, 1.5]', "toleranced"),
    ('[model_form]\nq = [0.5, 1.5]', "not a declared parameter"),
])
def test_bad_model_form(text, message):
    base = '[parameters]\nk = 2.0\nx = { nominal = 1.0, tol = 0.1 }\n[outputs]\nF = "k*x"\n'
    with pytest.raises(mechtol.ProblemError, match=message):
        mechtol.loads(base + text)


def test_reproduction_prbm():
    # results/prbm: the FE beam is the elastica within 0.2 % everywhere; the load-dependent PRBM is
    # the better at the end of every range, the constant one over the parallel mechanism's range
    from mechtol.reproduce.compliance import prbm_study

    r = prbm_study()
    for c in r["cantilever"]:
        assert max(c["errors"]["FE, 60 elements"]) < 0.002
        assert c["errors"]["load-dependent PRBM"][-1] < c["errors"]["constant PRBM"][-1]
    rows = r["parallel"]["rows"]
    assert max(abs(row["constant"]["Fx"] / row["fe"]["Fx"] - 1) for row in rows) < 0.05
