"""The bivariate normal model (thesis Section 4.4) against a numpy eigendecomposition and chi-square."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import stats

from mechtol.analysis.ellipse import Ellipse, contour_yield, sigma_level_of_probability


def covariance(a, b, rho):
    return np.array([[a * a, rho * a * b], [rho * a * b, b * b]])


covariances = st.builds(covariance, st.floats(0.01, 10), st.floats(0.01, 10), st.floats(-0.95, 0.95))


@settings(max_examples=200, deadline=None)
@given(covariances)
def test_principal_variances_and_axes_against_eigh(V):
    e = Ellipse(np.zeros(2), V)
    w, vecs = np.linalg.eigh(V)
    # (4.21)-(4.22) are the eigenvalues, major first
    assert e.V1 == pytest.approx(w[1], rel=1e-9, abs=1e-12)
    assert e.V2 == pytest.approx(w[0], rel=1e-9, abs=1e-9 * w[1])
    # (4.23) with atan2 lands on the major axis: (sin thR, cos thR) is its eigenvector
    # (defined only when the ellipse is not a circle)
    assume(w[1] - w[0] > 1e-6 * w[1])
    major, minor = e.axes
    assert abs(major @ vecs[:, 1]) == pytest.approx(1.0, abs=1e-9)
    assert abs(minor @ vecs[:, 0]) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(covariances, st.floats(0.5, 7))
def test_contour_points_are_at_sigma_level_n(V, n):
    e = Ellipse(np.array([1.0, -2.0]), V)
    pts = e.contour(n, num=37)
    levels = [e.sigma_level(p) for p in pts]
    assert levels == pytest.approx([n] * len(pts), rel=1e-9)


@settings(max_examples=100, deadline=None)
@given(covariances, st.floats(-math.pi, math.pi), st.floats(0.5, 6))
def test_max_normal_error_equals_n_sqrt_uVu(V, angle, n):
    # DESIGN quirks: the point of (4.26)-(4.27) is at distance n sqrt(u^T V u) from the path line
    e = Ellipse(np.zeros(2), V)
    t = np.array([math.cos(angle), math.sin(angle)])
    u = np.array([-t[1], t[0]])
    distance, point = e.max_normal_error(t, n)
    assert distance == pytest.approx(n * math.sqrt(u @ V @ u), rel=1e-9)
    assert e.sigma_level(point) == pytest.approx(n, rel=1e-9)    # on the contour
    # and it is the farthest contour point from the line
    assert distance >= np.max(np.abs(e.contour(n, 721) @ u)) * (1 - 1e-9)


def test_rotation_examples():
    # Vx > Vy, no correlation: the major axis is x, theta_R = 90 deg from +y
    assert math.degrees(Ellipse(np.zeros(2), np.diag([4.0, 1.0])).theta_R) == pytest.approx(90.0)
    # positive correlation, equal variances: major axis along (1, 1), 45 deg from +y towards +x
    e = Ellipse(np.zeros(2), covariance(1.0, 1.0, 0.5))
    assert math.degrees(e.theta_R) == pytest.approx(45.0)
    assert e.axes[0] == pytest.approx([2**-0.5, 2**-0.5])


@pytest.mark.parametrize("n, printed, digits", [(3.0, 0.98889, 5), (4.5, 0.99996, 5), (6.0, 0.99999998, 8)])
def test_yields_of_figure_4_5(n, printed, digits):
    # thesis Section 4.4.3: yields 98.889 %, 99.996 %, 99.999998 % (chi-square, 2 dof),
    # printed to `digits` decimals of the fraction: half a unit of the last one
    assert contour_yield(n) == pytest.approx(printed, abs=0.5 * 10**-digits)
    assert contour_yield(n) == pytest.approx(stats.chi2.cdf(n * n, 2), rel=1e-15)


def test_one_dimensional_three_sigma():
    # thesis Section 4.4.1: a 3-sigma one-dimensional normal distribution yields 99.73 %
    assert contour_yield(3.0, dof=1) == pytest.approx(0.9973, abs=5e-5)


@pytest.mark.parametrize("n", [1.0, 3.0, 4.5, 6.0])
def test_sigma_level_inverts_the_yield(n):
    assert sigma_level_of_probability(contour_yield(n)) == pytest.approx(n, rel=1e-9)


def test_mahalanobis_of_a_point():
    e = Ellipse(np.zeros(2), np.diag([4.0, 1.0]))
    assert e.sigma_level([6.0, 0.0]) == pytest.approx(3.0)
    assert e.sigma_level([0.0, 3.0]) == pytest.approx(3.0)


def test_an_ellipse_refuses_what_has_no_ellipse():
    # a list covariance failed later in Vxy (TypeError), a singular one with numpy's LinAlgError
    # in sigma_level and inside, and a zero tangent gave NaN quietly
    import mechtol
    from mechtol.errors import ArgumentError
    e = mechtol.Ellipse([2.0, 1.0], [[0.01, 0.0], [0.0, 0.04]])        # lists are taken as arrays
    assert e.Vxy == 0.0 and e.sigma_level([2.3, 1.0]) == pytest.approx(3.0, rel=1e-12)
    for centre, cov, why in (([1.0], [[1.0, 0.0], [0.0, 1.0]], r"finite centre of 2.*shapes \(1,\)"),
                             ([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], "positive semi-definite"),
                             ([0.0, float("nan")], [[1.0, 0.0], [0.0, 1.0]], "finite centre"),
                             ([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]], "symmetric")):
        with pytest.raises(ArgumentError, match=why):
            mechtol.Ellipse(centre, cov)
    line = mechtol.Ellipse([0.0, 0.0], [[1.0, 1.0], [1.0, 1.0]])
    for call in (lambda: line.sigma_level([1.0, 0.0]), lambda: line.inside([[1.0, 0.0]], 3.0)):
        with pytest.raises(ArgumentError, match="singular"):
            call()
    with pytest.raises(ArgumentError, match="nonzero"):
        e.max_normal_error([0.0, 0.0])
