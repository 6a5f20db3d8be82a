"""FORM and SORM: every design point of a limit, its curvatures, and the series system.

In standard normal space u (the toleranced parameters through the Gaussian copula of
:func:`mechtol.model.distributions.standard_map`) an output's limit is a surface y(u) = limit,
the solution of h(X(u), U) = 0 holding. A **design point** is a point of that surface nearest the
origin *locally*: a minimum of |u|^2 / 2 subject to h = 0 and y = limit. IPOPT finds stationary
points of that problem; a stationary point is a design point only if its reduced Hessian is
positive definite, 1 + beta kappa_i > 0 for every principal curvature kappa_i of the surface
there. A saddle, such as the first-order design point of a toggle whose output falls
quadratically with a parameter the DLM gives nothing, is not one: the search restarts from it
along its directions of negative curvature.

The search starts from several points: the linear (DLM) estimate, both signs of each
parameter's axis (each ray followed through the nonlinear equations to where it first crosses
the limit), the failed samples of a Monte Carlo nearest the origin where one has run, and any
the caller gives. Every distinct design point is kept.

Curvatures come from the exact Hessian of y through the implicit function (CasADi: the
Lagrangian y + mu^T h, mu solving h_U^T mu = -y_U, projected on the solution manifold), with
the copula map's second derivative in it for non-normal inputs. Signs as OpenTURNS': with the
limit-state function G (G < 0 fails) and alpha = -grad G / |grad G| the unit normal into
failure, beta = alpha . u*, kappa_i are the eigenvalues of the tangent projection of
grad^2 G / |grad G|, positive where the failure domain is convex (its probability below
FORM's). SORM, per design point (Breitung 1984; Hohenbichler and Rackwitz 1988; Tvedt 1990)::

    Breitung      Phi(-beta) prod (1 + beta kappa_i)^(-1/2)
    Hohenbichler  Phi(-beta) prod (1 + rho kappa_i)^(-1/2),  rho = phi(beta) / Phi(-beta)
    Tvedt         A1 + A2 + A3 with A1 Breitung's, r = beta Phi(-beta) - phi(beta),
                  A2 = r [prod (1 + beta kappa)^(-1/2) - prod (1 + (beta + 1) kappa)^(-1/2)],
                  A3 = (beta + 1) r [prod (1 + beta kappa)^(-1/2) - Re prod (1 + (beta + i) kappa)^(-1/2)]

A limit's failures are the union of its design points' half-spaces: P = 1 - Phi_m(beta; R) with
R_ij = alpha_i . alpha_j (:func:`union_probability`); SORM's system value uses each point's
equivalent beta_i = -Phi^-1(P_Tvedt,i) with the same R.

Examples
--------
>>> round(union_probability([3.0], np.eye(1)) * 1e6, 1)           # Phi(-3), ppm
1349.9
>>> p = union_probability([3.0, 3.0], np.eye(2))                   # two independent half-spaces
>>> round(p / (1 - (1 - union_probability([3.0], np.eye(1))) ** 2), 12)
1.0
>>> breitung(3.0, [0.1, 0.1]) < breitung(3.0, [0.0, 0.0]) == union_probability([3.0], np.eye(1))
True
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi
import numpy as np

from .. import solver_options
from ..errors import ArgumentError, MechtolError, SolveError
from ..model.distributions import standard_map, to_parameters
from ..solver.assembly import Solution, solution_of
from ..solver.batch import solve_many
from ..solver.newton import linearize, newton
from ..tables import summarized
from .dlm import sensitivity

__all__ = ["MostProbablePoint", "DesignPoints", "form", "design_points", "series_probability", "union_probability",
           "breitung", "hohenbichler", "tvedt", "MAX_BETA"]

logger = logging.getLogger(__name__)

#: the rays of the start search reach this far (beta 8: P below 1e-15, nothing a tolerance cares for)
MAX_BETA = 8.0
#: points along each ray, evenly spaced out to MAX_BETA
RAY_POINTS = 64
#: two converged points closer than this (times max(1, beta)) in standard normal space are one
SAME_POINT = 1e-4
#: a reduced-Hessian eigenvalue 1 + beta kappa below this is no minimum (a saddle, or a degenerate one)
MINIMUM = 1e-8
#: the union of at most this many design points is computed exactly (inclusion-exclusion)
UNION_POINTS = 8
#: failed Monte Carlo samples used as starts: the nearest the origin, at least 60 degrees apart
FAILURE_STARTS = 4


@summarized
@dataclass(frozen=True)
class MostProbablePoint:
    """One design point of one limit of one output (FORM, and SORM at that point).

    The point ``u*`` of the limit surface y(u) = limit nearest the origin of standard normal
    space (locally), with the geometry SORM needs there: the unit normal ``alpha`` and the
    principal curvatures. FORM's probability is Phi(-beta); SORM corrects it for the
    curvatures by three formulas.

    Parameters
    ----------
    output : str
        The output.
    limit : float
        Its limit, in the output's declared unit.
    side : str
        ``"upper"`` (failure: output > limit) or ``"lower"`` (output < limit).
    beta : float
        The reliability index ``alpha . u*``: the distance of the design point from the origin
        of standard normal space (negative if the mean design already fails).
    probability : float
        FORM's Phi(-beta).
    u : ndarray
        The point in standard normal space, one entry per toleranced parameter.
    parameters : dict of str to float
        The point in parameter space: each toleranced parameter's value there, in its
        declared unit.
    status : str
        IPOPT's return status.
    alpha : ndarray or None, default None
        The unit normal of the limit surface at ``u*``, pointing into failure.
    curvatures : ndarray or None, default None
        The principal curvatures of the limit surface at ``u*`` (n - 1 of them; OpenTURNS' sign:
        positive where the failure domain is convex).
    breitung, hohenbichler, tvedt : float or None, default None
        SORM's probability at this point by each formula; None where a formula does not apply
        (``sorm_note`` says why).
    sorm_note : str or None, default None
        Why a SORM formula does not apply (the mean design fails, or a curvature below
        -1/(beta + 1)); None when all three apply.

    Notes
    -----
    Breitung 1984: Phi(-beta) prod (1 + beta kappa_i)^(-1/2); Hohenbichler and Rackwitz 1988:
    beta replaced by rho = phi(beta) / Phi(-beta); Tvedt 1990: a three-term formula (the module
    docstring of :mod:`mechtol.analysis.form` gives all three).

    Examples
    --------
    y = a^2 - b with a, b ~ N(0, 0.1): failure y > 0.3 lies below the parabola
    u_b = 0.1 u_a^2 - 3 in standard normal space. Its design point is u = (0, -3), beta 3,
    and the surface's curvature there is -0.2 (the failure domain is not convex: SORM's
    probability is above FORM's):

    >>> import numpy as np, mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("parabola")
    >>> _ = m.parameter("a", 0.0, tol=0.3); _ = m.parameter("b", 0.0, tol=0.3)
    >>> _ = m.unknown("y", 1.0); _ = m.equation("y = a**2 - b"); _ = m.output("y", "y")
    >>> p = mechtol.form(mechtol.solve(m), "y", 0.3)
    >>> p.side, round(p.beta, 6), bool(np.allclose(p.u, [0.0, -3.0])), p.curvatures.round(6).tolist()
    ('upper', 3.0, True, [-0.2])
    >>> bool(abs(p.breitung - ndtr(-3.0) / (1 + 3.0 * -0.2) ** 0.5) < 1e-9), p.probability < p.tvedt
    (True, True)
    """

    output: str
    limit: float
    side: str
    beta: float
    probability: float
    u: np.ndarray
    parameters: dict
    status: str
    alpha: np.ndarray | None = None
    curvatures: np.ndarray | None = None
    breitung: float | None = None
    hohenbichler: float | None = None
    tvedt: float | None = None
    sorm_note: str | None = None


@summarized
@dataclass(frozen=True)
class DesignPoints:
    """Every design point found of one limit (most probable first), and what the search met.

    What :func:`design_points` returns. ``saddles`` are the stationary points that are not
    minima (beta of each); ``starts`` how many searches ran, ``failed`` IPOPT's status of each
    that did not converge or whose point would not assemble; ``form`` and ``sorm`` the limit's
    probability (the union of its points' half-spaces; SORM None where Tvedt's formula does
    not apply at some point).

    Parameters
    ----------
    output : str
        The output.
    limit : float
        Its limit, in the output's declared unit.
    side : str
        ``"upper"`` (failure: output > limit) or ``"lower"`` (output < limit).
    points : list of MostProbablePoint
        Every distinct design point found, by increasing beta.
    saddles : list of float, optional
        Default empty. The beta of each stationary point that is a saddle of the distance, not a design point.
    starts : int, default 0
        How many searches ran.
    failed : list of str, optional
        Default empty. Why each failed search failed: IPOPT's status, or a note such as "the point does not
        assemble".
    form : float, default nan
        FORM's probability of the limit: 1 - Phi_m(beta; R), the union of the points'
        half-spaces, R_ij = alpha_i . alpha_j.
    sorm : float or None, default None
        The same union with each point's equivalent beta -Phi^-1(P_Tvedt); None where Tvedt's
        formula does not apply at some point.

    Examples
    --------
    y = a^2 with a ~ N(0, 0.1) exceeds 0.04 where abs(a) > 0.2: two design points, u = 2 and
    u = -2, and the union of their half-spaces is exactly 2 Phi(-2):

    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("square")
    >>> _ = m.parameter("a", 0.0, tol=0.3)
    >>> _ = m.unknown("y", 1.0); _ = m.equation("y = a**2"); _ = m.output("y", "y")
    >>> found = mechtol.design_points(mechtol.solve(m), "y", 0.04, side="upper")
    >>> sorted(round(p.parameters["a"], 6) for p in found.points), [round(p.beta, 6) for p in found.points]
    ([-0.2, 0.2], [2.0, 2.0])
    >>> bool(abs(found.form - 2 * ndtr(-2.0)) < 1e-12), found.saddles
    (True, [])
    """

    output: str
    limit: float
    side: str
    points: list
    saddles: list = field(default_factory=list)
    starts: int = 0
    failed: list = field(default_factory=list)
    form: float = float("nan")
    sorm: float | None = None


# -- the NLP and the implicit derivatives, built once per model and output --------------------


def _form_nlp(model, output):
    """min |u|^2 / 2 subject to h = 0 and y = limit (a parameter), built once per model and output.

    The constraints are scaled, each row of h by the size of its terms at the reference and y - limit
    by the output's standard deviation (parameters ``rows`` and ``spread``): rows of a beam frame's
    stiffness (1e5) and of a linkage's closure (1) then weigh alike in IPOPT's constraint tolerance;
    a positive factor on a row of h = 0 leaves the solution where it was."""
    def build():
        u, X, varied = standard_map(model)
        U = casadi.SX.sym("U", c.U.shape[0])
        q = casadi.SX.sym("q", c.q.shape[0])
        limit = casadi.SX.sym("limit")
        rows = casadi.SX.sym("rows", c.U.shape[0])
        spread = casadi.SX.sym("spread")
        y = c.output(X, U, q)[c.index("outputs", output)]
        nlp = {"x": casadi.vertcat(u, U), "p": casadi.vertcat(q, limit, rows, spread), "f": 0.5 * casadi.dot(u, u),
               "g": casadi.vertcat(c.residual(X, U, q) / rows, (y - limit) / spread)}
        return casadi.nlpsol("form", "ipopt", nlp, solver_options.FORM), len(varied)

    c = model.compiled
    return c.memo(("form", output), build)


def _surface(model, output):
    """The blocks of y's implicit derivatives in u: y, h_u, h_U, y_u, y_U and the Hessian of the
    Lagrangian y + mu^T h in (u, U), as one casadi.Function of (u, U, q, mu)."""
    def build():
        u, X, _ = standard_map(model)
        U = casadi.SX.sym("U", c.U.shape[0])
        q = casadi.SX.sym("q", c.q.shape[0])
        h = c.residual(X, U, q)
        mu = casadi.SX.sym("mu", h.shape[0])
        y = c.output(X, U, q)[c.index("outputs", output)]
        z = casadi.vertcat(u, U)
        hessian, _ = casadi.hessian(y + casadi.dot(mu, h), z)
        return casadi.Function("surface", [u, U, q, mu],
                               [y, casadi.jacobian(h, u), casadi.jacobian(h, U), casadi.gradient(y, u),
                                casadi.gradient(y, U), hessian],
                               ["u", "U", "q", "mu"], ["y", "h_u", "h_U", "y_u", "y_U", "L_zz"])

    c = model.compiled
    return c.memo(("surface", output), build)


def _derivatives(f, u, U, q):
    """Gradient and Hessian of y(u) through the implicit function h(X(u), U(u)) = 0 (internal units)."""
    nh = f.size1_in(3)
    _, h_u, h_U, y_u, y_U, _ = (np.array(m, dtype=float) for m in f(u, U, q, np.zeros(nh)))
    U_u = -np.linalg.solve(h_U, h_u)
    mu = -np.linalg.solve(h_U.T, y_U.ravel())
    L_zz = np.array(f(u, U, q, mu)[5], dtype=float)
    Z = np.vstack([np.eye(len(u)), U_u])
    return y_u.ravel() + U_u.T @ y_U.ravel(), Z.T @ L_zz @ Z


def _geometry(gradient, hessian, u, sign):
    """alpha, beta and the principal curvatures of G = sign (y - limit) (G < 0 fails) at u."""
    g, H = sign * gradient, sign * hessian
    norm = float(np.linalg.norm(g))
    alpha = -g / norm
    n = len(u)
    # an orthonormal basis of the tangent plane: the complement of alpha
    basis = np.linalg.svd(np.eye(n) - np.outer(alpha, alpha))[0][:, :n - 1]
    A = basis.T @ H @ basis / norm
    curvatures, vectors = np.linalg.eigh((A + A.T) / 2)
    return alpha, float(alpha @ u), curvatures, basis @ vectors


# -- SORM's formulas -----------------------------------------------------------------------


def breitung(beta: float, curvatures) -> float | None:
    """Phi(-beta) prod (1 + beta kappa_i)^(-1/2); None unless every 1 + beta kappa_i > 0."""
    from scipy import special
    k = np.asarray(curvatures, dtype=float)
    if np.any(1 + beta * k <= 0):
        return None
    return float(special.ndtr(-beta) * np.prod(1 / np.sqrt(1 + beta * k)))


def hohenbichler(beta: float, curvatures) -> float | None:
    """Phi(-beta) prod (1 + rho kappa_i)^(-1/2), rho = phi(beta)/Phi(-beta); None unless 1 + rho kappa_i > 0."""
    from scipy import special
    k = np.asarray(curvatures, dtype=float)
    rho = math.exp(-0.5 * beta * beta) / math.sqrt(2 * math.pi) / special.ndtr(-beta)
    if np.any(1 + rho * k <= 0):
        return None
    return float(special.ndtr(-beta) * np.prod(1 / np.sqrt(1 + rho * k)))


def tvedt(beta: float, curvatures) -> float | None:
    """Tvedt's three-term formula; None unless every 1 + (beta + 1) kappa_i > 0."""
    from scipy import special
    k = np.asarray(curvatures, dtype=float)
    if np.any(1 + (beta + 1) * k <= 0) or np.any(1 + beta * k <= 0):
        return None
    tail, density = float(special.ndtr(-beta)), math.exp(-0.5 * beta * beta) / math.sqrt(2 * math.pi)
    prod1 = float(np.prod(1 / np.sqrt(1 + beta * k)))
    prod2 = float(np.prod(1 / np.sqrt(1 + (beta + 1) * k)))
    prod3 = complex(np.prod(1 / np.sqrt(1 + (beta + 1j) * k.astype(complex))))
    r = beta * tail - density
    return float(tail * prod1 + r * (prod1 - prod2) + (beta + 1) * r * (prod1 - prod3.real))


# -- the union of half-spaces --------------------------------------------------------------


def _orthant2(a: float, b: float, rho: float) -> float:
    """P(Z1 > a, Z2 > b) for standard normals of correlation rho (one quadrature, to ~1e-12 relative)."""
    from scipy import special
    if rho > 1 - 1e-12:
        return float(special.ndtr(-max(a, b)))
    if rho < -1 + 1e-12:
        return max(0.0, float(special.ndtr(-a) - special.ndtr(b)))
    s = math.sqrt(1 - rho * rho)
    from scipy import integrate       # here: with scipy.optimize and scipy.sparse, a quarter of a second of import

    value, _ = integrate.quad(lambda x: math.exp(-0.5 * x * x) * special.ndtr((rho * x - b) / s), a, math.inf,
                              epsabs=0.0, epsrel=1e-11, limit=200)
    return value / math.sqrt(2 * math.pi)


def _orthant3(betas, R) -> float | None:
    """P(Z1 > a, Z2 > b, Z3 > c) by conditioning on Z1: one quadrature of the bivariate orthant (None
    where Z1 determines another, and the conditional is degenerate)."""
    a, b, c = betas
    r12, r13, r23 = R[0, 1], R[0, 2], R[1, 2]
    s2, s3 = math.sqrt(max(0.0, 1 - r12 * r12)), math.sqrt(max(0.0, 1 - r13 * r13))
    if s2 < 1e-6 or s3 < 1e-6:
        return None
    rho = max(-1.0, min(1.0, (r23 - r12 * r13) / (s2 * s3)))
    from scipy import integrate

    value, _ = integrate.quad(lambda x: math.exp(-0.5 * x * x) * _orthant2((b - r12 * x) / s2, (c - r13 * x) / s3, rho),
                              a, math.inf, epsabs=0.0, epsrel=1e-10, limit=200)
    return value / math.sqrt(2 * math.pi)


def _orthant(betas, R) -> float:
    """P(Z_i > beta_i for all i), Z ~ N(0, R)."""
    from scipy import special
    m = len(betas)
    if m == 1:
        return float(special.ndtr(-betas[0]))
    if m == 2:
        return _orthant2(betas[0], betas[1], R[0, 1])
    if m == 3:
        value = _orthant3(betas, R)
        if value is not None:
            return value
    from scipy.stats import multivariate_normal     # scipy.stats only for four or more points

    return float(multivariate_normal.cdf(-np.asarray(betas), np.zeros(m), R, allow_singular=True, maxpts=200_000 * m,
                                         abseps=1e-13, releps=1e-9, rng=np.random.default_rng(0)))


def union_probability(betas: Sequence[float], R: np.ndarray) -> float:
    """P(union of {alpha_i . u > beta_i}) = 1 - Phi_m(beta; R), R_ij = alpha_i . alpha_j.

    By inclusion-exclusion over the points' intersections, each an upper orthant of N(0, R)
    (small probabilities are not differences of numbers near 1): exact for one point, a
    quadrature for pairs, two nested ones for triples, Genz's algorithm (scipy, seeded; about
    1e-8 absolute) for four or more.
    """
    betas = [float(b) for b in betas]
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if len(betas) > UNION_POINTS:
        raise MechtolError(f"the union of {len(betas)} design points is not computed (at most {UNION_POINTS})")
    total = 0.0
    for size in range(1, len(betas) + 1):
        for subset in itertools.combinations(range(len(betas)), size):
            idx = list(subset)
            total += (-1) ** (size + 1) * _orthant([betas[i] for i in idx], R[np.ix_(idx, idx)])
    return min(1.0, max(0.0, total))


def series_probability(points, which: str = "form") -> float | None:
    """The union probability of design points: FORM's betas (``which="form"``), or Tvedt's equivalent
    betas -Phi^-1(P_Tvedt) (``"sorm"``; None where Tvedt's formula does not apply at some point)."""
    from scipy import special
    if not points:
        return 0.0
    alphas = np.array([p.alpha for p in points])
    if which == "form":
        betas = [p.beta for p in points]
    else:
        if any(p.tvedt is None for p in points):
            return None
        betas = [float(-special.ndtri(p.tvedt)) for p in points]
    return union_probability(betas, alphas @ alphas.T)


# -- the search ----------------------------------------------------------------------------


def _ray_starts(ref, directions, limit_internal, sign, k):
    """Where each ray t d (t in (0, MAX_BETA]) first crosses the limit into failure, solved through the
    nonlinear equations in one batch; rays that do not cross (or do not assemble there) give nothing."""
    if not len(directions):
        return []
    model = ref.model
    t = np.linspace(MAX_BETA / RAY_POINTS, MAX_BETA, RAY_POINTS)
    u = np.concatenate([np.outer(d, t) for d in directions], axis=1)
    result = solve_many(ref, to_parameters(model, u))
    G = np.where(result.ok, sign * (result.y[k] - limit_internal), np.nan).reshape(len(directions), RAY_POINTS)
    G0 = sign * (float(ref.y[k]) - limit_internal)
    starts = []
    for d, g in zip(directions, G):
        crossed = np.flatnonzero(g < 0)
        if not crossed.size:
            continue
        j = int(crossed[0])
        g_before, t_before = (G0, 0.0) if j == 0 else (g[j - 1], t[j - 1])
        if not np.isfinite(g_before) or g_before <= 0:
            starts.append(t[j] * d)
            continue
        starts.append((t_before + (t[j] - t_before) * g_before / (g_before - g[j])) * d)
    return starts


def _failure_starts(failures, n) -> list:
    """The failed samples (standard normal, samples x n) nearest the origin, at least 60 degrees apart."""
    if failures is None or not len(failures):
        return []
    failures = np.asarray(failures, dtype=float).reshape(-1, n)
    chosen = []
    for u in failures[np.argsort(np.linalg.norm(failures, axis=1))]:
        norm = np.linalg.norm(u)
        if norm > 0 and all(u @ c / (norm * np.linalg.norm(c)) < 0.5 for c in chosen):
            chosen.append(u)
        if len(chosen) == FAILURE_STARTS:
            break
    return chosen


def design_points(solution: Solution, output: str, limit: float, *, side: str | None = None,
                  starts: Sequence[Sequence[float]] = (), failures: np.ndarray | None = None,
                  at: Mapping[str, float] | None = None, reference: Solution | None = None) -> DesignPoints:
    """Every design point of ``output`` at ``limit`` that the multi-start search finds, with SORM at each.

    A design point is a point of the limit surface y(u) = limit nearest the origin of standard
    normal space locally: a minimum of ``u.u / 2`` subject to h(X(u), U) = 0 and y = limit,
    found by IPOPT, re-assembled, and kept only if its reduced Hessian is positive definite
    (1 + beta kappa_i > 0 for every principal curvature). A stationary point that is a saddle
    is not kept; the search restarts from it along its directions of negative curvature. The
    searches start from the DLM's linear estimate, both signs of each parameter's axis (each
    ray followed through the nonlinear equations to where it first crosses the limit), the
    failed samples nearest the origin (``failures``) and ``starts``.

    Parameters
    ----------
    solution : Solution or Model
        The position (the inputs at which the limit is studied).
    output : str
        The output's name.
    limit : float
        The limit, in the output's declared unit.
    side : {"lower", "upper"}, optional
        "lower" (failure: output < limit) or "upper"; by default the side of the limit away
        from the mean design's output.
    starts : sequence of sequence of float, optional
        Points of standard normal space (one entry per toleranced parameter) to start from
        besides the built-in ones; default none.
    failures : ndarray, optional
        Standard normal samples (rows, one column per toleranced parameter) known to fail,
        whose nearest to the origin (at most four, at least 60 degrees apart) are tried as
        starts: a Monte Carlo's (``MonteCarlo.normals``).
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    reference : Solution, optional
        With a Model only: a position already solved
        (:func:`mechtol.solver.assembly.solution_of`).

    Returns
    -------
    DesignPoints
        ``points`` (each a :class:`MostProbablePoint`, by increasing beta), the ``saddles``
        met, the searches' ``starts`` and ``failed`` statuses, and the limit's ``form`` and
        ``sorm`` probabilities (the union of the points' half-spaces).

    Raises
    ------
    SolveError
        No start converged to a design point that assembles.
    ArgumentError
        ``side`` is neither "upper" nor "lower".
    MechtolError
        No parameter is toleranced, or more than eight design points were found (their union
        is not computed).
    ProblemError
        ``output`` is not an output of the model.
    SingularError
        The position is a toggle: no DLM estimate to start from.

    Notes
    -----
    Signs as OpenTURNS': G = y - limit (lower side) or limit - y (upper), G < 0 fails; alpha the
    unit normal into failure, beta = alpha . u. SORM at each point by Breitung 1984,
    Hohenbichler and Rackwitz 1988 and Tvedt 1990; the union of several points as a series
    system, P = 1 - Phi_m(beta; R) with R_ij = alpha_i . alpha_j.

    Examples
    --------
    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> found = mechtol.design_points(mechtol.solve(m), "gap", 6.4)
    >>> point = found.points[0]
    >>> found.side, len(found.points), {k: round(v, 6) for k, v in point.parameters.items()}
    ('upper', 1, {'a': 10.2, 'b': 3.8})
    >>> bool(abs(found.form - ndtr(-0.4 / (2 ** 0.5 * 0.1))) < 1e-12), found.sorm == found.form
    (True, True)
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    k = c.index("outputs", output)
    y0 = float(ref.y[k] / c.y_scale[k])
    if side is None:
        side = "upper" if limit > y0 else "lower"
    if side not in ("upper", "lower"):
        raise ArgumentError(f"side must be 'upper' or 'lower', got {side!r}")
    sign = 1.0 if side == "lower" else -1.0             # G = sign (y - limit): G < 0 fails
    solver, n = _form_nlp(model, output)
    if n == 0:
        raise MechtolError("no parameter is toleranced: no probability")
    sens = sensitivity(ref)
    grad = (sens.S[k, c.varied] * sens.sigma[c.varied]) @ c.correlation_factor
    if not np.linalg.norm(grad) > 0 and not len(starts):
        # the DLM gives nothing: the axis rays below still look; the linear estimate is skipped
        logger.info("'%s' has no first-order slope at the reference: FORM starts from the axes", output)
    limit_internal = float(limit * c.y_scale[k])
    # the constraints' scales (see _form_nlp): each equation's terms at the reference, and the output's
    # first-order spread (internal units), never zero
    size = linearize(c, ref.X, ref.U, ref.q).size.ravel()
    rows = np.where(size > 0, size, 1.0)
    spread = float(np.linalg.norm(grad)) * c.y_scale[k]
    spread = spread if spread > 0 else max(abs(limit_internal - float(ref.y[k])), 1e-300)
    queue = [np.asarray(s, dtype=float).ravel() for s in starts]
    if np.linalg.norm(grad) > 0:
        queue.append((limit - y0) / float(grad @ grad) * grad)        # the linear (DLM) estimate
    axes = [s * e for e in np.eye(n) for s in (1.0, -1.0)]
    queue += _ray_starts(ref, axes, limit_internal, sign, k)
    queue += _failure_starts(failures, n)
    surface = _surface(model, output)
    names = [c.parameter_names[j] for j in c.varied]
    points, saddles, failed, tried = [], [], [], 0
    budget = len(queue) + 4 * n
    while queue and tried < budget:
        u0 = queue.pop(0)
        if any(np.linalg.norm(u0 - p.u) < SAME_POINT * max(1.0, abs(p.beta)) for p in points):
            continue
        tried += 1
        assembled = solve_many(ref, to_parameters(model, u0[:, None]))
        U0 = assembled.U[:, 0] if assembled.ok[0] else ref.U
        sol, status = solver_options.ipopt(solver, x0=np.concatenate([u0, U0]),
                                           p=np.concatenate([ref.q, [limit_internal], rows, [spread]]), lbg=0, ubg=0)
        if status != "Solve_Succeeded":
            failed.append(status)
            continue
        z = np.array(sol["x"], dtype=float).ravel()
        u, X = z[:n], to_parameters(model, z[:n, None])[:, 0]
        try:
            U, _, _ = newton(c, z[n:], X, ref.q)
        except SolveError:
            failed.append("the point does not assemble")
            continue
        gradient, hessian = _derivatives(surface, u, U, ref.q)
        if not np.linalg.norm(gradient) > 0:
            failed.append("no slope at the point")
            continue
        alpha, beta, curvatures, directions = _geometry(gradient, hessian, u, sign)
        if any(np.linalg.norm(u - p.u) < SAME_POINT * max(1.0, abs(p.beta)) for p in points):
            continue
        reduced = 1 + beta * curvatures
        if np.any(reduced <= MINIMUM):
            if not any(abs(beta - b) < SAME_POINT * max(1.0, abs(b)) for b in saddles):
                saddles.append(beta)
                # restart off the saddle along each direction that lowers the distance
                for v in directions[:, reduced <= MINIMUM].T:
                    queue += [u + v, u - v]
            continue
        points.append(_point(output, limit, side, alpha, beta, curvatures, u, X, names, c, status))
    if not points:
        why = ", ".join(failed) or "every stationary point was a saddle"
        raise SolveError(f"FORM for {output} = {limit:g} found no design point ({tried} starts: {why})")
    # by beta; points of one beta (a symmetric limit's mirror images) by their place in u, so that the
    # order does not hang on which start found which
    points.sort(key=lambda p: (round(p.beta, 8), tuple(np.round(p.u, 8))))
    return DesignPoints(output, float(limit), side, points, saddles, tried, failed, series_probability(points),
                        series_probability(points, "sorm"))


def _point(output, limit, side, alpha, beta, curvatures, u, X, names, c, status) -> MostProbablePoint:
    from scipy import special
    note = None
    if beta <= 0:
        formulas = (None, None, None)
        note = "the mean design fails: SORM's asymptotic formulas do not apply"
    else:
        formulas = (breitung(beta, curvatures), hohenbichler(beta, curvatures), tvedt(beta, curvatures))
        if None in formulas:
            note = (f"a curvature {float(curvatures.min()):.3g} below -1/(beta + 1): "
                    "SORM's formulas do not all apply (the surface bends toward the origin too much)")
    return MostProbablePoint(output, float(limit), side, beta, float(special.ndtr(-beta)), u,
                             dict(zip(names, (X[c.varied] / c.x_scale[c.varied]).tolist())), status, alpha,
                             curvatures, *formulas, note)


def form(solution: Solution, output: str, limit: float, *, at: Mapping[str, float] | None = None,
         reference: Solution | None = None) -> MostProbablePoint:
    """The most probable design point of output = limit (the smallest beta of :func:`design_points`).

    min ``u.u / 2`` subject to h(X(u), U) = 0 and y(X(u), U) = limit, from several starts;
    which side fails is where the limit lies from the mean design's output. IPOPT's status
    is checked and the point re-assembled. Its ``probability`` Phi(-beta) is FORM's
    first-order estimate of the limit's probability; SORM's three estimates at the point come
    with it.

    Parameters
    ----------
    solution : Solution or Model
        The position (the inputs at which the limit is studied).
    output : str
        The output's name.
    limit : float
        The limit, in the output's declared unit.
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    reference : Solution, optional
        With a Model only: a position already solved
        (:func:`mechtol.solver.assembly.solution_of`).

    Returns
    -------
    MostProbablePoint
        The design point of smallest beta: ``beta``, ``probability`` Phi(-beta), the point
        ``u`` and its ``parameters`` (declared units), ``alpha``, the ``curvatures`` and
        SORM's ``breitung``, ``hohenbichler`` and ``tvedt``. For a limit with several design
        points, :func:`design_points` gives them all and their union.

    Raises
    ------
    SolveError
        No start converged to a design point that assembles.
    MechtolError
        No parameter is toleranced.
    ProblemError
        ``output`` is not an output of the model.

    Notes
    -----
    The first-order reliability method; SORM as Breitung 1984,
    Hohenbichler and Rackwitz 1988, Tvedt 1990.

    Examples
    --------
    For a linear stack FORM is exact: beta = 0.3 / (sqrt(2) 0.1), P = Phi(-beta):

    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> p = mechtol.form(mechtol.solve(m), "gap", 5.7)
    >>> p.side, round(p.beta, 6) == round(0.3 / (2 ** 0.5 * 0.1), 6), p.u.round(6).tolist()
    ('lower', True, [-1.5, 1.5])
    >>> bool(abs(p.probability - ndtr(-0.3 / (2 ** 0.5 * 0.1))) < 1e-12), p.status
    (True, 'Solve_Succeeded')
    """
    return design_points(solution, output, limit, at=at, reference=reference).points[0]
