"""The large-deflection cantilever with a vertical end load, exactly (thesis Section 3.2).

A cantilever of length L and bending stiffness EI, clamped at s = 0, carries a
load P at its free end, perpendicular to the undeformed beam. The
Bernoulli-Euler elastica, EI dtheta/ds = M, has the solution of Bisshopp and
Drucker (1945) in elliptic integrals. With the tip angle theta0 and

    k^2 = (1 + sin theta0) / 2,    sin phi1 = 1 / (k sqrt 2),
    alpha = K(k) - F(phi1, k),     alpha^2 = P L^2 / EI,

the tip lies at

    delta / L = 1 - (2 / alpha) [E(k) - E(phi1, k)]    (vertical deflection)
    a / L     = sqrt(2 sin theta0) / alpha              (horizontal position)

and the largest moment, at the root, is P a. Given the load, a root solve on
theta0 gives the deflection; given the deflection, the load. The elliptic
integrals are scipy.special's (``ellipk``, ``ellipkinc``, ``ellipe``,
``ellipeinc``, in the parameter m = k^2).

The thesis makes the linear formulas P = 3 EI delta / L^3 and
S = 6 P L / (w h^2) = 3 E h delta / (2 L^2) explicit for large deflections by
fitted error functions: P = P_linear / (1 + eps_P(delta/L)), the same for S,
with eps a quartic without constant term (3.4)-(3.8). :func:`fit_error_functions`
re-derives them.

Examples
--------
>>> c = end_deflected(0.3, 1.0, 1.0)          # delta/L = 0.3
>>> round(c.load, 6), round(c.deflection, 12)    # 10 % above the linear 3 EI delta / L^3 = 0.9
(0.993098, 0.3)
>>> round(end_loaded(c.load, 1.0, 1.0).deflection, 10)
0.3
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MechtolError
from ..tables import summarized

__all__ = ["Cantilever", "end_loaded", "end_deflected", "linear_load", "linear_stress",
           "ErrorFunctionFit", "fit_error_functions", "error_function", "corrected_errors",
           "linear_limit", "THETA0_MAX", "angled_tips", "load_angle_limit"]

#: tip angles are kept below 90 deg by this margin (the beam hangs vertical as P -> infinity)
THETA0_MAX = math.pi / 2 - 1e-12


def _shape(theta0: float) -> tuple[float, float, float]:
    """(alpha, delta/L, a/L) for the tip angle theta0 (radians, 0 < theta0 < pi/2)."""
    from scipy import special
    m = (1.0 + math.sin(theta0)) / 2.0
    phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
    alpha = special.ellipk(m) - special.ellipkinc(phi1, m)
    deflection = 1.0 - 2.0 / alpha * (special.ellipe(m) - special.ellipeinc(phi1, m))
    horizontal = math.sqrt(2.0 * math.sin(theta0)) / alpha
    return float(alpha), float(deflection), float(horizontal)


def _tip_angle(residual, what: str) -> float:
    lo, hi = 1e-10, THETA0_MAX
    if residual(lo) > 0 or residual(hi) < 0:
        raise MechtolError(f"{what} is outside what an end-loaded cantilever can reach")
    from scipy import optimize       # on first use: a quarter of a second of import

    return optimize.brentq(residual, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


@summarized
@dataclass(frozen=True)
class Cantilever:
    """The deflected end-loaded cantilever.

    Attributes
    ----------
    load : float
        The end load P.
    length, EI : float
    tip_angle : float
        theta0, radians.
    deflection : float
        delta, vertical displacement of the tip.
    horizontal : float
        a, horizontal distance from the root to the tip (less than L).
    """

    load: float
    length: float
    EI: float
    tip_angle: float
    deflection: float
    horizontal: float

    @property
    def root_moment(self) -> float:
        """The largest bending moment, P a, at the root."""
        return self.load * self.horizontal

    def root_stress(self, w: float, h: float) -> float:
        """The largest bending stress, M c / I = 6 P a / (w h^2), of a w x h rectangle (h in the plane)."""
        return 6.0 * self.root_moment / (w * h * h)


def _state(theta0, L, EI) -> Cantilever:
    alpha, dl, al = _shape(theta0)
    return Cantilever(alpha * alpha * EI / (L * L), L, EI, theta0, dl * L, al * L)


def _positive(**values):
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ArgumentError(f"{name} must be a positive number, got {v!r}")


def end_loaded(P: float, L: float, EI: float) -> Cantilever:
    """The cantilever under end load P (exact, elliptic integrals)."""
    _positive(P=P, L=L, EI=EI)
    target = math.sqrt(P * L * L / EI)
    return _state(_tip_angle(lambda t: _shape(t)[0] - target, f"the load P = {P:g}"), L, EI)


def _tip_angle_at(x: float, what: str | None = None) -> float:
    """The tip angle at which the tip deflects by x = delta/L."""
    return _tip_angle(lambda t: _shape(t)[1] - x, what or f"delta/L = {x:g}")


def end_deflected(delta: float, L: float, EI: float) -> Cantilever:
    """The cantilever whose tip deflects by delta (exact): the load it takes, and the rest."""
    _positive(delta=delta, L=L, EI=EI)
    if delta >= L:
        raise ArgumentError(f"a tip deflection of {delta:g} is not below the length {L:g}")
    x = delta / L
    return _state(_tip_angle_at(x, f"the deflection {delta:g}"), L, EI)


def linear_load(delta: float, L: float, EI: float) -> float:
    """Small-deflection load for a tip deflection delta, 3 EI delta / L^3 (3.2)."""
    return 3.0 * EI * delta / L**3


def linear_stress(delta: float, L: float, E: float, h: float) -> float:
    """Small-deflection root stress for a tip deflection delta, 3 E h delta / (2 L^2) (3.6 with 3.2)."""
    return 1.5 * E * h * delta / L**2


def error_function(coefficients, x):
    """eps(x) = c1 x + c2 x^2 + c3 x^3 + c4 x^4, the form of (3.5) and (3.8)."""
    x = np.asarray(x, dtype=float)
    return sum(c * x ** (k + 1) for k, c in enumerate(coefficients))


def _exact_errors(theta0s):
    """(x, eps_P, eps_S) of the linear formulas against the exact solution, at the tip angles given.

    eps_P = P_linear / P_exact - 1 and eps_S = S_linear / S_exact - 1 at the same
    deflection; both are dimensionless functions of x = delta/L alone.
    """
    rows = np.array([_shape(t) for t in theta0s])
    alpha, x, a = rows[:, 0], rows[:, 1], rows[:, 2]
    eps_p = 3.0 * x / alpha**2 - 1.0            # (3 EI delta/L^3) / (alpha^2 EI / L^2)
    eps_s = 3.0 * x / (alpha**2 * a) - 1.0       # (6 P_lin L) / (6 P a)
    return x, eps_p, eps_s


@summarized
@dataclass(frozen=True)
class ErrorFunctionFit:
    """The fitted error functions of thesis (3.5) and (3.8).

    Attributes
    ----------
    coefficients_P, coefficients_S : ndarray (4,)
        c1..c4 of eps_P and eps_S.
    r_squared_P, r_squared_S : float
    x, eps_P, eps_S : ndarray
        The exact errors the fit was made to.
    sampling : str
    """

    coefficients_P: np.ndarray
    coefficients_S: np.ndarray
    r_squared_P: float
    r_squared_S: float
    x: np.ndarray
    eps_P: np.ndarray
    eps_S: np.ndarray
    sampling: str


def _lstsq(x, y):
    A = np.vstack([x**k for k in (1, 2, 3, 4)]).T
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    r2 = 1.0 - np.sum((A @ c - y) ** 2) / np.sum((y - y.mean()) ** 2)
    return c, float(r2)


def fit_error_functions(x_max: float = 0.75, *, sampling: str = "tip angle",
                        step: float | None = None) -> ErrorFunctionFit:
    """Fit eps_P and eps_S (quartics without constant term) to the exact solution on 0 < x <= x_max.

    Parameters
    ----------
    x_max : float
        Largest delta/L (0.75 in the thesis).
    sampling : {"tip angle", "deflection"}
        Where the exact solution is sampled: at equal steps of the tip angle
        theta0 (``step`` in degrees, default 1), the natural parameter of the
        elliptic-integral solution, or at equal steps of x = delta/L (``step``,
        default 0.001). The thesis does not say which it used; its coefficients
        are closest to equal steps of 1 deg in tip angle.
    """
    if not 0 < x_max < 1:
        raise ArgumentError(f"x_max = delta/L must lie between 0 and 1, got {x_max}")
    theta_max = _tip_angle_at(x_max)
    if sampling == "tip angle":
        thetas = np.radians(np.arange(step or 1.0, math.degrees(theta_max), step or 1.0))
    elif sampling == "deflection":
        xs = np.arange(step or 0.001, x_max + 1e-12, step or 0.001)
        thetas = [_tip_angle_at(x) for x in xs]
    else:
        raise ArgumentError(f"sampling must be 'tip angle' or 'deflection', got {sampling!r}")
    x, eps_p, eps_s = _exact_errors(thetas)
    cp, r2p = _lstsq(x, eps_p)
    cs, r2s = _lstsq(x, eps_s)
    return ErrorFunctionFit(cp, cs, r2p, r2s, x, eps_p, eps_s, sampling)


def corrected_errors(coefficients_P, coefficients_S, x_max: float = 0.75, num: int = 1500):
    """Relative errors of the corrected formulas P_lin/(1+eps_P), S_lin/(1+eps_S) against the exact
    solution, on a fine grid of tip angles up to delta/L = x_max: returns (x, error_P, error_S)."""
    theta_max = _tip_angle_at(x_max)
    x, eps_p, eps_s = _exact_errors(np.linspace(theta_max / num, theta_max, num))
    err_p = (1.0 + eps_p) / (1.0 + error_function(coefficients_P, x)) - 1.0
    err_s = (1.0 + eps_s) / (1.0 + error_function(coefficients_S, x)) - 1.0
    return x, err_p, err_s


def linear_limit(tolerance: float = 0.01, x_max: float = 0.75) -> float:
    """Largest delta/L up to which the uncorrected linear load is within ``tolerance`` of the exact one."""
    def excess(x):
        c = end_deflected(x, 1.0, 1.0)
        return abs(linear_load(x, 1.0, 1.0) / c.load - 1.0) - tolerance
    if excess(x_max) < 0:
        return x_max
    from scipy import optimize

    return optimize.brentq(excess, 1e-6, x_max, xtol=1e-12)


# -- the end load at any angle (Howell's n) -------------------------------------------------------

#: Gauss-Legendre nodes on [0, 1] for the angled elastica's integrals (96: the vertical-load case
#: agrees with the elliptic integrals to 1e-12)
_GL_W, _GL_WT = np.polynomial.legendre.leggauss(96)
_GL_W, _GL_WT = 0.5 * (_GL_W + 1.0), 0.5 * _GL_WT


def load_angle_limit(n: float) -> float:
    """The tip angle an end load P (-n, 1) approaches but never reaches: the beam would lie along
    the load, atan2(1, -n) (pi/2 for a transverse load, less for a tensile n < 0)."""
    return math.atan2(1.0, -n)


def angled_tips(theta0, n: float):
    """The cantilever under an end load of fixed direction, P (-n, 1) in the frame of the
    undeformed beam (Howell's n: the ratio of the axial to the transverse component, n > 0
    compressive), for tip angles ``theta0`` (an array, radians, each below
    :func:`load_angle_limit`): (alpha^2 = P L^2 / EI, x/L, y/L) of the tip.

    The elastica EI theta'' = -P (cos theta + n sin theta), theta(0) = 0, theta'(L) = 0 has the
    first integral theta'^2 = 2 (P/EI) F(theta), F = sin theta0 - sin theta - n (cos theta0 - cos
    theta); L, x and y are integrals over theta of 1, cos and sin against d theta / theta', whose
    inverse square root at theta0 the substitution theta = theta0 (1 - w^2) removes. For n = 0 this
    is :func:`end_loaded`'s elliptic-integral solution (the tests check the two agree).
    """
    t0 = np.atleast_1d(np.asarray(theta0, dtype=float))[:, None]
    th = t0 * (1.0 - _GL_W**2)
    F = np.sin(t0) - np.sin(th) - n * (np.cos(t0) - np.cos(th))
    with np.errstate(invalid="ignore", divide="ignore"):
        g = 2.0 * t0 * _GL_W / np.sqrt(F)
    I0, Ix, Iy = g @ _GL_WT, (g * np.cos(th)) @ _GL_WT, (g * np.sin(th)) @ _GL_WT
    return I0 * I0 / 2.0, Ix / I0, Iy / I0
