"""The distributions of parameters: moments, and the map from standard normal space.

Every toleranced parameter X_j has a mean mu_j (the nominal value plus any
shift) and one of these distributions (tol is the half-width of the bounded
ones, sigma the standard deviation that first-order methods use):

``normal``            N(mu, sigma^2)
``uniform``           U(mu - tol, mu + tol);                 sigma = tol/sqrt(3)
``triangular``        symmetric on [mu - tol, mu + tol];     sigma = tol/sqrt(6)
``truncated_normal``  N(mu, s^2) cut at mu -+ tol;           sigma < s

A declaration gives some of tol, sigma, a shift of the mean, an asymmetric
tolerance, Cp or Cpk; :func:`resolve` turns them into the distribution's
(tol, sigma, shift, parent). The ratio tol/sigma of a process is
:func:`process_ratio`.

Correlation enters through a Gaussian copula: standard normals z = L u with
L L^T = R (the correlation matrix) are mapped through each marginal,
X_j = F_j^-1(Phi(z_j)). For normal marginals this is exactly the
multivariate normal with covariance diag(sigma) R diag(sigma); for the others
the correlation of the X's is close to, not exactly, R (the usual Nataf
model). The same map serves Monte Carlo (:func:`to_parameters`, numpy), FORM
and importance sampling (:func:`standard_map`, CasADi: it is differentiable).

A fraction counted from samples comes with its Wilson interval (:func:`wilson`).

Examples
--------
>>> resolve("uniform", tol=0.3, sigma=None)            # sigma = tol / sqrt(3)
Spread(tol=0.3, sigma=0.17320508075688773, shift=0.0, parent=None)
>>> resolve("normal", tol=None, sigma=0.01).tol
0.03
"""

from __future__ import annotations

import math
from typing import NamedTuple

import casadi
import numpy as np

from ..errors import ArgumentError, ProblemError, checked_number, did_you_mean, located
from . import clearances

__all__ = ["DISTRIBUTIONS", "Spread", "resolve", "process_ratio", "truncated_sigma", "fourth_moment",
           "to_parameter", "to_parameter_sx", "to_parameters", "standard_map", "wilson", "Estimate",
           "checked_correlation", "central_moments"]

#: distribution -> ratio tol/sigma. For "normal" it is the default (a 3-sigma
#: process) and any ratio >= 1 may be given; for the bounded distributions the
#: tolerance is the half-width of the support and fixes sigma.
DISTRIBUTIONS: dict[str, float] = {
    "normal": 3.0,
    "uniform": math.sqrt(3.0),
    "triangular": math.sqrt(6.0),
    "truncated_normal": 3.0,     # tol = 3 x the parent sigma unless both are given
}


class Spread(NamedTuple):
    """A parameter's variation: half-width ``tol``, standard deviation ``sigma``, ``shift`` of the
    mean from the nominal value, and the ``parent`` sigma a truncated normal is cut from (else None)."""

    tol: float
    sigma: float
    shift: float
    parent: float | None


def resolve(distribution: str, tol=None, sigma=None, shift=None, tol_minus=None, tol_plus=None, cp=None,
            cpk=None) -> Spread:
    """The (tol, sigma, shift, parent) of a declaration; see :meth:`mechtol.Model.parameter`.

    Raises
    ------
    ProblemError
        An unknown distribution, or values that contradict each other.
    """
    if not isinstance(distribution, str) or distribution not in DISTRIBUTIONS:
        raise ProblemError(f"unknown distribution {distribution!r} (one of: {', '.join(DISTRIBUTIONS)})",
                           hint=did_you_mean(str(distribution), DISTRIBUTIONS))
    shift = 0.0 if shift is None else checked_number(shift, "shift")
    if (tol_minus is None) != (tol_plus is None):
        raise ProblemError("give both tol_minus and tol_plus (or tol)")
    if tol_minus is not None:
        if tol is not None:
            raise ProblemError("give either tol or tol_minus/tol_plus, not both")
        if shift:
            raise ProblemError("tol_minus/tol_plus already fix the shift of the mean; do not give shift too")
        lo = checked_number(tol_minus, "tol_minus", positive=True)
        hi = checked_number(tol_plus, "tol_plus", positive=True)
        shift, tol = (hi - lo) / 2.0, (hi + lo) / 2.0
    ratio = DISTRIBUTIONS[distribution]
    if tol is not None:
        tol = checked_number(tol, "tol", positive=True)
    if sigma is not None:
        sigma = checked_number(sigma, "sigma", positive=True)
    if cp is not None or cpk is not None:
        if tol is None:
            raise ProblemError("Cp and Cpk need the tolerance they refer to (tol)")
        if sigma is not None:
            raise ProblemError("give sigma or Cp/Cpk, not both")
        if distribution != "normal":
            raise ProblemError("Cp and Cpk describe a normal process")
        if cp is not None:
            cp = checked_number(cp, "cp", positive=True)
            sigma = tol / (3.0 * cp)
        if cpk is not None:
            cpk = checked_number(cpk, "cpk", positive=True)
            if cp is not None:
                if cpk > cp:
                    raise ProblemError(f"Cpk = {cpk:g} cannot exceed Cp = {cp:g}")
                if shift == 0.0:
                    shift = tol * (1.0 - cpk / cp)
                elif not math.isclose(abs(shift), tol * (1.0 - cpk / cp), rel_tol=1e-6):
                    raise ProblemError("Cp, Cpk and the shift disagree: |shift| = tol (1 - Cpk/Cp)")
            else:
                if abs(shift) >= tol:
                    raise ProblemError("the shift must lie inside the tolerance")
                sigma = (tol - abs(shift)) / (3.0 * cpk)
    if abs(shift) > 0 and tol is None and sigma is None:
        raise ProblemError("a shift belongs to a toleranced parameter")
    if tol is None and sigma is None:
        return Spread(0.0, 0.0, shift, None)
    if distribution == "truncated_normal":
        parent = sigma if sigma is not None else tol / ratio
        tol = tol if tol is not None else ratio * parent
        return Spread(tol, truncated_sigma(tol, parent), shift, parent)
    if tol is None:
        return Spread(ratio * sigma, sigma, shift, None)
    if sigma is None:
        return Spread(tol, tol / ratio, shift, None)
    if distribution == "normal":
        if sigma > tol:
            raise ProblemError(f"sigma = {sigma:g} exceeds tol = {tol:g}: a tolerance narrower "
                               "than one standard deviation is almost surely a mistake")
    elif not math.isclose(tol / sigma, ratio, rel_tol=1e-6):
        raise ProblemError(f"tol = {tol:g} and sigma = {sigma:g} disagree: for a {distribution} "
                           f"distribution of half-width tol, sigma = tol/{ratio:.4g} = {tol / ratio:.6g}; "
                           "give one of them")
    return Spread(tol, sigma, shift, None)


def process_ratio(parameter, ratio: float | None = None) -> float:
    """tol/sigma of the process that makes ``parameter``: ``ratio`` if given (a cost model's),
    else the parameter's own tol/sigma, else its distribution's (:data:`DISTRIBUTIONS`)."""
    if ratio:
        return ratio
    return parameter.tol / parameter.sigma if parameter.toleranced else DISTRIBUTIONS.get(parameter.distribution, 3.0)


def central_moments(parameter, scale: float = 1.0) -> tuple[float, float]:
    """E[(X - mu)^3] and E[(X - mu)^4] of a toleranced parameter, X in units ``scale`` times its own
    (0 and 3 sigma^4 for a normal; the symmetric distributions' third is 0; a fit's from its shape)."""
    p = parameter
    if p.fit is not None:
        return p.fit.third_moment * scale**3, p.fit.fourth_moment * scale**4
    return 0.0, fourth_moment(p.distribution, p.sigma * scale, p.tol * scale,
                              None if p.parent is None else p.parent * scale)


def _truncated_moments(a: float) -> tuple[float, float]:
    """E[Z^2] and E[Z^4] of a standard normal Z truncated to [-a, a].

    From the recurrence E[Z^n] = (n - 1) E[Z^(n-2)] - 2 a^(n-1) phi(a) / (2 Phi(a) - 1) of the
    symmetric truncated normal (checked against scipy.stats.truncnorm in the tests).
    """
    from scipy import special
    mass = 2 * special.ndtr(a) - 1
    edge = 2 * math.exp(-0.5 * a * a) / math.sqrt(2 * math.pi) / mass       # 2 phi(a) / mass
    second = 1 - a * edge
    return second, 3 * second - a**3 * edge


def truncated_sigma(tol: float, s: float) -> float:
    """Standard deviation of N(0, s^2) truncated at -+tol."""
    return float(s * math.sqrt(_truncated_moments(tol / s)[0]))


def fourth_moment(distribution: str, sigma: float, tol: float, parent: float | None = None) -> float:
    """E[(X - mu)^4] of a distribution with standard deviation sigma (its kurtosis times sigma^4)."""
    if distribution == "normal":
        return 3.0 * sigma**4
    if distribution == "uniform":
        return 9.0 / 5.0 * sigma**4
    if distribution == "triangular":
        return 12.0 / 5.0 * sigma**4
    if distribution == "truncated_normal":
        return float(parent**4 * _truncated_moments(tol / parent)[1])
    raise ArgumentError(f"unknown distribution {distribution!r} (one of: {', '.join(DISTRIBUTIONS)})")


def to_parameter(distribution: str, mu: float, sigma: float, tol: float, parent: float | None, z):
    """X = F^-1(Phi(z)) for standard normal z (numpy)."""
    z = np.asarray(z, dtype=float)
    if distribution == "normal":
        return mu + sigma * z
    from scipy import special       # 0.3 s to import: not for a normal parameter
    u = special.ndtr(z)
    if distribution == "uniform":
        return mu + tol * (2.0 * u - 1.0)
    if distribution == "triangular":
        return np.where(u < 0.5, mu - tol + tol * np.sqrt(2.0 * u),
                        mu + tol - tol * np.sqrt(2.0 * (1.0 - u)))
    if distribution == "truncated_normal":
        a = tol / parent
        lo, hi = special.ndtr(-a), special.ndtr(a)
        return mu + parent * special.ndtri(lo + u * (hi - lo))
    raise ArgumentError(f"unknown distribution {distribution!r} (one of: {', '.join(DISTRIBUTIONS)})")


def _phi_sx(z):
    return 0.5 * (1.0 + casadi.erf(z / math.sqrt(2.0)))


def _erfinv_sx(x, newton_steps: int = 2):
    """erf^-1(x) to double precision as a CasADi expression.

    casadi.erfinv is a rational approximation good to about 2e-6 (casadi.erf is
    exact to round-off), so two Newton steps on erf(r) = x follow it: each squares
    the relative error, 2e-6 -> 4e-12 -> round-off.
    """
    r = casadi.erfinv(x)
    for _ in range(newton_steps):
        r = r - (casadi.erf(r) - x) / (2.0 / math.sqrt(math.pi) * casadi.exp(-r * r))
    return r


def to_parameter_sx(distribution: str, mu: float, sigma: float, tol: float, parent: float | None, z):
    """X = F^-1(Phi(z)) as a CasADi expression (for FORM: differentiable)."""
    if distribution == "normal":
        return mu + sigma * z
    u = _phi_sx(z)
    if distribution == "uniform":
        return mu + tol * (2.0 * u - 1.0)
    if distribution == "triangular":
        return casadi.if_else(u < 0.5, mu - tol + tol * casadi.sqrt(2.0 * u),
                              mu + tol - tol * casadi.sqrt(2.0 * (1.0 - u)))
    if distribution == "truncated_normal":
        from scipy import special
        a = tol / parent
        lo, hi = float(special.ndtr(-a)), float(special.ndtr(a))
        return mu + parent * math.sqrt(2.0) * _erfinv_sx(2.0 * (lo + u * (hi - lo)) - 1.0)
    raise ArgumentError(f"unknown distribution {distribution!r} (one of: {', '.join(DISTRIBUTIONS)})")


def to_parameters(model, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """X (internal units, n_parameters x N) for independent standard normals u (draws x N:
    one per toleranced parameter, then two per block, ``compiled.draws``).

    The copula: u is correlated by the Cholesky factor of the parameters' correlation, then
    each toleranced parameter is X = F^-1(Phi(z)); exact parameters stay at their means. Each
    block (a joint clearance, a position zone) is drawn from its two normals
    (:func:`mechtol.model.clearances.draw`), after the diameters it depends on. ``out``: the
    (n_parameters x N) array to write X into (a block's columns of a batch's array), else a new one.
    """
    c = model.compiled
    params = list(model.parameters.values())
    u = np.atleast_2d(u)
    nv = c.varied.size
    z = u[:nv]
    if not np.array_equal(c.correlation_factor, np.eye(nv)):
        z = c.correlation_factor @ z
    X = np.empty((c.nominal.size, u.shape[1]), order="F") if out is None else out  # column-major: the solver's
    X[:] = c.nominal[:, None]
    for row, k in enumerate(c.varied):
        p = params[k]
        x = (p.fit.quantile(z[row]) if p.fit is not None else
             to_parameter(p.distribution, p.mean, p.sigma, p.tol, p.parent, z[row]))
        X[k] = x * c.x_scale[k]
    if c.blocks:
        clearances.draw(c.blocks, X, u[nv:])
    return X


def standard_map(model):
    """X(u), the copula of :func:`to_parameters` as a CasADi expression (differentiable).

    Returns (u symbol, X expression in internal units, indices of the toleranced parameters).
    """
    c = model.compiled
    clearances.refuse(c, "the standard normal map (FORM, importance sampling)")
    params = list(model.parameters.values())
    varied = list(c.varied)
    u = casadi.SX.sym("u", len(varied))
    z = casadi.mtimes(casadi.DM(c.correlation_factor), u)
    X = [casadi.SX(float(v)) for v in c.nominal]
    for row, k in enumerate(varied):
        p, s = params[k], c.x_scale[k]
        with located("parameters", p.name):
            X[k] = s * (p.fit.quantile_sx(z[row]) if p.fit is not None else
                        to_parameter_sx(p.distribution, p.mean, p.sigma, p.tol, p.parent, z[row]))
    return u, casadi.vertcat(*X), varied


class Estimate(NamedTuple):
    """An estimate with its interval: (estimate, low, high), unpacked as a 3-tuple, named as fields.

    Examples
    --------
    >>> e = Estimate(0.5, 0.4, 0.6)
    >>> e.estimate, e.interval
    (0.5, (0.4, 0.6))
    >>> fraction, low, high = e
    """

    estimate: float
    low: float
    high: float

    @property
    def interval(self) -> tuple[float, float]:
        """(low, high)."""
        return self.low, self.high

    def scaled(self, factor: float) -> "Estimate":
        """The same estimate in another unit (a fraction as ppm: ``scaled(1e6)``)."""
        return Estimate(factor * self.estimate, factor * self.low, factor * self.high)


#: Phi^-1(0.975), the two-sided 95 % normal quantile: scipy.special.ndtri(0.975) written out (the tests
#: check it to the bit), so that a 95 % interval needs no scipy.special (0.3 s of every command's start)
Z_95 = 1.959963984540054


def normal_quantile(p: float) -> float:
    """Phi^-1(p), the standard normal quantile (scipy.special.ndtri; :data:`Z_95` at 0.975)."""
    if p == 0.975:
        return Z_95
    from scipy import special
    return float(special.ndtri(p))


def wilson(k: int, n: int, confidence: float = 0.95) -> Estimate:
    """Fraction k/n with its two-sided Wilson score interval (Newcombe, 1998, method 3), an
    :class:`Estimate` (estimate, low, high).

    The formula of scipy.stats.binomtest(k, n).proportion_ci(method="wilson"), to the bit (the
    tests check it), without the half second that importing scipy.stats adds to every command.
    """
    if n == 0:
        return Estimate(float("nan"), 0.0, 1.0)
    k, n = int(k), int(n)
    p = k / n
    z = normal_quantile(0.5 + 0.5 * confidence)
    denom = 2 * (n + z**2)
    center = (2 * n * p + z**2) / denom
    delta = z / denom * math.sqrt(4 * n * p * (1 - p) + z**2)
    return Estimate(p, float(0.0 if k == 0 else center - delta), float(1.0 if k == n else center + delta))


def checked_correlation(parameters, correlations, a: str, b: str, rho) -> float:
    """rho for the pair (a, b) of toleranced ``parameters`` beside the ``correlations`` declared already:
    a ProblemError (located at [correlation] "a, b") where the pair or the matrix it makes is not valid."""
    key = f"{a}, {b}"
    with located("correlation", key):
        for n in (a, b):
            if n not in parameters:
                raise ProblemError(f"'{n}' is not a declared parameter",
                                   hint=did_you_mean(str(n), parameters))
            if not parameters[n].toleranced:
                raise ProblemError(f"'{n}' is exact: only toleranced parameters can be correlated")
        if a == b:
            raise ProblemError("a parameter cannot be correlated with itself")
        rho = checked_number(rho, "the correlation coefficient")
        if not -1.0 < rho < 1.0:
            raise ProblemError(f"a correlation coefficient lies strictly between -1 and 1, got {rho:g}")
        if (a, b) in correlations or (b, a) in correlations:
            raise ProblemError("this pair is correlated twice")
        trial = {**correlations, (a, b): rho}
        names = list(dict.fromkeys(n for pair in trial for n in pair))
        R = np.eye(len(names))
        for (x, y), r in trial.items():
            R[names.index(x), names.index(y)] = R[names.index(y), names.index(x)] = r
        if np.min(np.linalg.eigvalsh(R)) <= 1e-12:
            raise ProblemError(f"with the pair ({a}, {b}, {rho:g}) the correlation matrix is no longer "
                               "positive definite: these correlations cannot hold together")
    return rho
