"""The exact end-loaded cantilever (Bisshopp-Drucker) against an independent elastica integration."""

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from mechtol.compliant import beams
from mechtol.errors import MechtolError


def elastica(P, L=1.0, EI=1.0, *, root_curvature=False):
    """Shooting on the root curvature: EI theta'' = -P cos(theta), theta(0) = 0, theta'(L) = 0.

    Returns (delta, a, theta0): tip deflection, horizontal tip position, tip angle; with
    ``root_curvature`` also theta'(0), the curvature where the beam is clamped.
    """
    def rhs(s, y):
        theta, kappa, x, z = y
        return [kappa, -P / EI * math.cos(theta), math.cos(theta), math.sin(theta)]

    def end_curvature(k0):
        sol = integrate.solve_ivp(rhs, (0, L), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
        return sol.y[1, -1]

    k0 = optimize.brentq(end_curvature, 0.0, P * L / EI * 1.0001 + 1e-12, xtol=1e-15)
    sol = integrate.solve_ivp(rhs, (0, L), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14)
    theta, _, x, z = sol.y[:, -1]
    return (z, x, theta, k0) if root_curvature else (z, x, theta)


@pytest.mark.parametrize("P", [0.05, 0.5, 1.0, 2.0, 5.0, 10.0])
def test_against_the_elastica(P):
    exact = beams.end_loaded(P, 1.0, 1.0)
    delta, a, theta0 = elastica(P)
    # the ODE is integrated to 1e-12 relative: agreement to 1e-8 leaves a wide margin
    assert exact.deflection == pytest.approx(delta, rel=1e-8)
    assert exact.horizontal == pytest.approx(a, rel=1e-8)
    assert exact.tip_angle == pytest.approx(theta0, rel=1e-8)


def test_delta_over_l_03_load():
    # issue 5 validates the FE model against this point: delta/L = 0.3
    c = beams.end_deflected(0.3, 1.0, 1.0)
    delta, _, _ = elastica(c.load)
    assert delta == pytest.approx(0.3, rel=1e-8)


@pytest.mark.parametrize("P", [1e-6, 1e-4, 1e-3])
def test_small_loads_are_linear(P):
    c = beams.end_loaded(P, 2.0, 3.0)
    linear = P * 2.0**3 / (3 * 3.0)                      # delta = P L^3 / (3 EI)
    # the first correction is of relative order (P L^2/EI)^2 ~ 1e-6 .. 1e-12 here
    assert c.deflection == pytest.approx(linear, rel=max(1e-6, 10 * (P * 4 / 3) ** 2))
    assert c.root_moment == pytest.approx(P * 2.0, rel=1e-5)


def test_load_and_deflection_are_inverse():
    for x in (0.01, 0.2, 0.5, 0.74):
        c = beams.end_deflected(x * 150, 150.0, 1234.0)
        assert beams.end_loaded(c.load, 150.0, 1234.0).deflection == pytest.approx(x * 150, rel=1e-11)


@pytest.mark.parametrize("P", [0.5, 2.0, 8.0])
def test_root_stress(P):
    # the bending stress at the clamp is M c / I with M = EI times the root curvature: here the
    # curvature comes from shooting the elastica's ODE (not the moment P a of the elliptic solution),
    # and the section is a w x h rectangle, c = h/2, I = w h^3/12, EI = 1
    c = beams.end_loaded(P, 1.0, 1.0)
    w, h = 0.5, 0.2
    *_, kappa0 = elastica(P, root_curvature=True)
    assert c.root_stress(w, h) == pytest.approx(1.0 * kappa0 * (h / 2) / (w * h**3 / 12), rel=1e-8)


@pytest.mark.parametrize("bad, says", [(dict(delta=-1, L=1, EI=1), "delta"), (dict(delta=2, L=1, EI=1), "deflection"),
                                       (dict(delta=0.1, L=0, EI=1), "L")])
def test_bad_arguments(bad, says):
    with pytest.raises(MechtolError, match=says):
        beams.end_deflected(**bad)


def test_error_functions_fit_the_exact_errors():
    fit = beams.fit_error_functions(0.75)
    assert fit.x.max() <= 0.75
    resid = beams.error_function(fit.coefficients_P, fit.x) - fit.eps_P
    assert np.abs(resid).max() < 3e-4 and fit.r_squared_P > 0.99999
