"""Pseudo-rigid-body model (PRBM) relations: flexible segments as rigid links with torsional springs.

A flexible segment of length L, bending stiffness EI, is replaced by a rigid
link of length gamma L (gamma: the characteristic radius factor) pinned at a
characteristic pivot, with a torsional spring there of constant K. The
thesis uses the fixed-pinned segment (Section 5.2, equation 5.1):

    K = gamma K_Theta E I / L,    gamma = 0.85, K_Theta = 2.61

Configurations and the source of each constant:

``fixed-pinned``
    A segment clamped at one end, pinned (free to rotate, loaded by a force)
    at the other: gamma = 0.85 and K_Theta = 2.61, as the thesis uses them
    (Section 5.2), after Howell and Midha (1995). :func:`fit_fixed_pinned`
    re-derives both from the exact elliptic-integral solution of
    :mod:`mechtol.compliant.beams`, and the tests check they come out as these values.
``fixed-guided``
    Clamped at one end, guided (no rotation) at the other: the inflection point
    at mid-length makes each half a fixed-pinned segment of length L/2, so the
    pseudo-rigid link is gamma L long with two pivots, each with
    K = gamma K_Theta E I / (L/2) = 2 gamma K_Theta E I / L (derived here from
    the fixed-pinned constants; Howell, *Compliant Mechanisms*, 2001, ch. 5
    models it the same way).
``small-length flexural pivot``
    A short flexure (much shorter and more flexible than the links it joins)
    under an end moment bends into a circular arc, theta = M L / (EI): the
    pivot sits at its middle (gamma = 1/2 is the usual choice) and K = E I / L
    exactly (Howell and Midha, 1994).

In a problem file the relations are derived expressions, for example
``K2 = "gamma*Ktheta*E*w2*h2^3/(12*L2)"`` and an equation ``"r2 = gamma*L2"``
(``problems/parallel_compliant.toml``).

Examples
--------
>>> round(spring_constant("fixed-pinned", E=162000, I=2 * 3**3 / 12, L=200), 2)   # uN um / rad
8086.43
>>> prb_length("fixed-pinned", 200)
170.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MechtolError
from ..model import prbm_fits
from ..tables import summarized
from . import beams

__all__ = ["CONFIGURATIONS", "Configuration", "spring_constant", "prb_length", "fit_fixed_pinned",
           "GAMMA", "K_THETA", "LoadRatioFit", "fit_load_ratio", "DEFLECTION_ERROR", "HOWELL", "howell_gamma",
           "load_ratio_table", "load_ratio_polynomials", "LOAD_RATIOS"]

#: the thesis' fixed-pinned constants (Section 5.2)
GAMMA = 0.85
K_THETA = 2.61


@summarized
@dataclass(frozen=True)
class Configuration:
    """A PRBM configuration: its characteristic radius factor and stiffness coefficient.

    Each of its ``pivots`` has K = ``segments`` gamma K_Theta E I / L, a beam of
    ``segments`` fixed-pinned pieces of length L / ``segments``; with
    ``k_theta`` None (no characteristic stiffness) K = E I / L.
    """

    name: str
    gamma: float
    k_theta: float | None
    segments: int
    pivots: int
    source: str

    @property
    def spring_factor(self) -> float:
        """K / (E I / L) at the configuration's own constants."""
        return 1.0 if self.k_theta is None else self.segments * self.gamma * self.k_theta


CONFIGURATIONS = {
    "fixed-pinned": Configuration("fixed-pinned", GAMMA, K_THETA, 1, 1,
                                  "thesis Section 5.2, after Howell and Midha (1995)"),
    "fixed-guided": Configuration("fixed-guided", GAMMA, K_THETA, 2, 2,
                                  "two fixed-pinned halves of length L/2 (inflection point at mid-length)"),
    "small-length flexural pivot": Configuration("small-length flexural pivot", 0.5, None, 1, 1,
                                                 "circular-arc bending under an end moment, K = EI/L "
                                                 "(Howell and Midha, 1994)"),
}


def _config(name: str) -> Configuration:
    if name not in CONFIGURATIONS:
        raise ArgumentError(f"unknown PRBM configuration {name!r} (one of {', '.join(CONFIGURATIONS)})")
    return CONFIGURATIONS[name]


def spring_constant(configuration: str, *, E: float, I: float, L: float, gamma: float | None = None,
                    k_theta: float | None = None) -> float:
    """The torsional spring constant of each characteristic pivot (eq. 5.1 for fixed-pinned).

    ``gamma`` and ``k_theta`` replace the configuration's constants where it has them.
    """
    c = _config(configuration)
    if c.k_theta is None:
        return E * I / L
    g = c.gamma if gamma is None else gamma
    k = c.k_theta if k_theta is None else k_theta
    return c.segments * g * k * E * I / L


def prb_length(configuration: str, L: float, gamma: float | None = None) -> float:
    """Length of the pseudo-rigid link, gamma L."""
    return (_config(configuration).gamma if gamma is None else gamma) * L


def fit_fixed_pinned(max_tip_angle_deg: float = 77.0, num: int = 200) -> tuple[float, float]:
    """gamma and K_Theta of the fixed-pinned segment, from the exact end-loaded cantilever.

    gamma: the radius (from a pivot at (1 - gamma) L) that best fits the exact tip
    path by least squares over tip angles up to ``max_tip_angle_deg``; K_Theta:
    the mean of P L^2 cos(Theta) / (EI Theta) over the same range, Theta the
    pseudo-rigid-body angle (from K Theta = P gamma L cos Theta, K = gamma K_Theta EI/L).
    """
    thetas = np.radians(np.linspace(max_tip_angle_deg / num, max_tip_angle_deg, num))
    tips = np.array([beams._shape(t) for t in thetas])            # alpha, delta/L, a/L
    alpha, y, x = tips[:, 0], tips[:, 1], tips[:, 2]

    def misfit(g):
        # distance of the exact tip from the circle of radius g about (1 - g, 0)
        return np.sum((np.hypot(x - (1 - g), y) - g) ** 2)

    from scipy.optimize import minimize_scalar      # here: scipy.optimize takes a quarter of a second to import
    g = float(minimize_scalar(misfit, bounds=(0.7, 0.95), method="bounded",
                              options={"xatol": 1e-10}).x)
    big_theta = np.arctan2(y, x - (1 - g))
    k_theta = float(np.mean(alpha**2 * np.cos(big_theta) / big_theta))
    if not (math.isfinite(g) and math.isfinite(k_theta)):
        raise MechtolError("the PRBM fit failed")
    return g, k_theta


# -- gamma(n) and K_Theta(n), Howell's criterion on the project's own elastica -----------------------

#: the relative deflection error the pseudo-rigid-body tip may have (Howell and Midha, 1995: 0.5 %)
DEFLECTION_ERROR = 0.005
#: the published values at n = 0 (Howell, *Compliant Mechanisms*, 2001, Table 5.1; Howell and
#: Midha, 1995), and their fit gamma(n) (Howell and Midha's eq. 39) for comparison
HOWELL = {"gamma_0": 0.8517, "k_theta_0": 2.67617, "theta_max_0_deg": 64.3}


def howell_gamma(n: float) -> float:
    """Howell and Midha's (1995) piecewise fit of gamma(n), -5 <= n <= 10 (their eq. 39)."""
    if 0.5 <= n <= 10.0:
        return 0.841655 - 0.0067807 * n + 0.000438004 * n * n
    if -1.8316 <= n < 0.5:
        return 0.852144 - 0.0182867 * n
    if -5.0 <= n < -1.8316:
        return 0.912364 + 0.0145928 * n
    raise ArgumentError(f"Howell's fit covers -5 <= n <= 10, got n = {n:g}")


@summarized
@dataclass(frozen=True)
class LoadRatioFit:
    """The pseudo-rigid-body constants of a fixed-pinned (end-loaded) segment for one load ratio n.

    ``gamma``: the characteristic radius factor; ``theta_max_deg``: the pseudo-rigid-body angle up
    to which its tip stays within :data:`DEFLECTION_ERROR` of the exact one; ``k_theta``: the
    stiffness coefficient over that range; ``limited_by_load``: the range ends where the beam
    nears the load's own direction, not at the error (strongly tensile loads), and gamma then
    minimises the largest error over it; ``max_error``: that largest relative error.
    """

    n: float
    gamma: float
    theta_max_deg: float
    k_theta: float
    limited_by_load: bool
    max_error: float


#: the tip angles are explored in steps of this many degrees (the crossing of the error bound is
#: interpolated between them)
_STEP_DEG = 0.02


def _tip_grid(n: float) -> np.ndarray:
    """Tip angles up to 95 % of the load's own direction (beyond it the beam is a string along the load)."""
    top = 0.95 * beams.load_angle_limit(n)
    return np.radians(np.arange(_STEP_DEG, math.degrees(top), _STEP_DEG))


def _best(objective, lo=0.6, hi=0.99, step=0.0025) -> float:
    """The minimiser of ``objective`` on [lo, hi]: a grid, then a bounded search about its best point
    (the objectives are piecewise smooth and may have several local optima)."""
    grid = np.arange(lo, hi + step / 2, step)
    k = int(np.argmin([objective(g) for g in grid]))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    from scipy.optimize import minimize_scalar      # here: scipy.optimize takes a quarter of a second to import
    return float(minimize_scalar(objective, bounds=(a, b), method="bounded", options={"xatol": 1e-8}).x)


def _prb(gamma, tips):
    """The pseudo-rigid-body angle of each exact tip, and its tip's relative deflection error."""
    _, x, y = tips
    pivot = 1.0 - gamma
    big_theta = np.arctan2(y, x - pivot)
    error = np.abs(np.hypot(x - pivot, y) - gamma) / np.hypot(x - 1.0, y)
    return big_theta, error


def _reach(gamma, tips):
    """Theta_max for this gamma (the error's first crossing of the bound, interpolated), and
    whether the bound is never crossed on the grid."""
    big_theta, error = _prb(gamma, tips)
    over = np.flatnonzero(error > DEFLECTION_ERROR)
    if not over.size:
        return float(big_theta[-1]), True
    k = int(over[0])
    if k == 0:
        return 0.0, False
    f = (DEFLECTION_ERROR - error[k - 1]) / (error[k] - error[k - 1])
    return float(big_theta[k - 1] + f * (big_theta[k] - big_theta[k - 1])), False


def fit_load_ratio(n: float) -> LoadRatioFit:
    """gamma, Theta_max and K_Theta of the end-loaded cantilever at load ratio n, from the exact
    elastica (:func:`mechtol.compliant.beams.angled_tips`) by Howell and Midha's criterion: gamma is the
    value whose pseudo-rigid-body tip stays within :data:`DEFLECTION_ERROR` (relative to the
    deflection) of the exact tip up to the largest pseudo-rigid-body angle Theta_max; K_Theta is
    the least-squares slope, through the origin, of the tangential load index F_t L^2 / EI =
    alpha^2 (cos Theta + n sin Theta) against Theta over 0 < Theta <= Theta_max (the torque
    relation gamma L F_t = K Theta with K = gamma K_Theta EI / L).
    """
    n = float(n)
    tips = beams.angled_tips(_tip_grid(n), n)
    # gamma maximises Theta_max; where several reach the end of the range without the error
    # reaching the bound (a load near the beam's own direction), the one with the smallest largest error
    grid = np.arange(0.6, 0.99 + 1e-9, 0.0025)
    reach = np.array([_reach(g, tips) for g in grid], dtype=object)
    ends = np.array([bool(r[1]) for r in reach])
    if ends.any():
        worst = [float(_prb(g, tips)[1].max()) if e else np.inf for g, e in zip(grid, ends)]
        k = int(np.argmin(worst))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        from scipy.optimize import minimize_scalar      # here: scipy.optimize takes a quarter of a second to import
        gamma = float(minimize_scalar(lambda g: _prb(g, tips)[1].max(), bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-8}).x)
    else:
        gamma = _best(lambda g: -_reach(g, tips)[0])
    theta_max, limited = _reach(gamma, tips)
    big_theta, error = _prb(gamma, tips)
    inside = big_theta <= theta_max
    load = tips[0] * (np.cos(big_theta) + n * np.sin(big_theta))
    k_theta = float(big_theta[inside] @ load[inside] / (big_theta[inside] @ big_theta[inside]))
    return LoadRatioFit(n, gamma, math.degrees(theta_max), k_theta, limited, float(error[inside].max()))


#: the load ratios the shipped smooth fits (:mod:`mechtol.model.prbm_fits`) are fitted through
LOAD_RATIOS = np.arange(-5.0, 10.0 + 1e-9, 0.25)


def load_ratio_table(ratios=LOAD_RATIOS) -> list[LoadRatioFit]:
    """:func:`fit_load_ratio` at each load ratio."""
    return [fit_load_ratio(n) for n in ratios]


def load_ratio_polynomials(table: list[LoadRatioFit] | None = None, degree: int = prbm_fits.DEGREE):
    """The coefficients (highest power first) of the least-squares polynomials in the load angle
    phi = atan2(1, -n) through gamma(n) and K_Theta(n): what :mod:`mechtol.model.prbm_fits` ships (the
    tests refit them and compare), and the largest deviation of each from the table."""
    table = load_ratio_table() if table is None else table
    phi = np.arctan2(1.0, -np.array([f.n for f in table]))
    gamma, k = np.array([f.gamma for f in table]), np.array([f.k_theta for f in table])
    cg, ck = np.polyfit(phi, gamma, degree), np.polyfit(phi, k, degree)
    return cg, ck, float(np.abs(np.polyval(cg, phi) - gamma).max()), float(np.abs(np.polyval(ck, phi) - k).max())
