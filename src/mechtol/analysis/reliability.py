"""Probability that an output crosses a limit, including a random one (thesis Section 3.3.4).

The chance that a beam breaks is the chance that its stress exceeds its
strength, both random: stress-strength interference. In a problem file the
strength is one more toleranced parameter and the output a margin,
``margin = "Sy - stress"``; the beam fails where margin < 0. That makes it an
ordinary output, and the same first-order and Monte Carlo machinery applies:

- first order: the output is normal with the nominal value and the RSS
  standard deviation of the DLM, P(y < limit) = Phi((limit - y0) / sigma);
- Monte Carlo: the fraction of nonlinear solutions below the limit, with its
  Wilson interval.

For two independent normal quantities the closed form is :func:`interference`.

Probabilities far too small for plain Monte Carlo come from the first-order
reliability method (:func:`form`: the most probable failure point in standard
normal space, found with IPOPT subject to the equilibrium equations) and are
confirmed by :func:`importance_sampling` around that point, through the
nonlinear equations. :func:`rejects` sets four estimates of the rejects against
an output's specification limits side by side.

Examples
--------
>>> round(100 * interference(1306.35, 70.00, 1560.0, 128.0), 3)   # thesis Table 3.2, d = 20 um
4.105
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import casadi
import numpy as np
from scipy import special

from .. import solver_options
from ..errors import MechtolError, SolveError
from ..model import clearances
from ..model.distributions import standard_map, to_parameters, wilson
from ..model.model import Model
from ..solver.assembly import Solution, model_of, solution_of
from ..solver.batch import solve_many
from ..solver.newton import newton
from ..solver.sampling import seed_sequence
from .capability import johnson_fit
from .dlm import sensitivity
from .moments import second_order
from .montecarlo import monte_carlo

__all__ = ["interference", "Exceedance", "probability_below", "MostProbablePoint", "form",
           "ImportanceSample", "importance_sampling", "Rejects", "rejects"]


def interference(load_mean: float, load_sigma: float, strength_mean: float, strength_sigma: float) -> float:
    """P(load > strength) for independent normal load and strength."""
    spread = math.hypot(load_sigma, strength_sigma)
    if spread == 0:
        return float(load_mean > strength_mean)
    return float(special.ndtr((load_mean - strength_mean) / spread))


@dataclass(frozen=True)
class Exceedance:
    """Probability that an output lies below a limit.

    Attributes
    ----------
    output : str
    limit : float
    nominal, sigma : float
        The output's nominal value and first-order standard deviation.
    first_order : float
        Phi((limit - nominal) / sigma).
    mc : (float, float, float) or None
        Monte Carlo fraction below the limit with its 95 % Wilson interval.
    samples : int
        Monte Carlo samples (0 if not run); failed samples are reported in ``failed``.
    failed : dict
    """

    output: str
    limit: float
    nominal: float
    sigma: float
    first_order: float
    mc: tuple | None
    samples: int
    failed: dict


def probability_below(solution: Solution | Model, output: str, limit: float = 0.0, *,
                      at: Mapping[str, float] | None = None, samples: int = 0, seed: int = 0) -> Exceedance:
    """P(output < limit) about ``solution``, first order and, with ``samples``, by Monte Carlo.

    For a margin (strength minus stress) and limit 0 this is the probability of failure.
    (``probability_below(model, ..., at=...)`` is the first API's way of saying where.)
    """
    sol = solution_of(solution, at)
    c = sol.compiled
    k = c.index("outputs", output)
    sens = sensitivity(sol)
    nominal = float(sol.y[k] / c.y_scale[k])
    sigma = float(sens.rss[k])
    first = _normal_rejects(nominal, sigma, limit, None)
    mc, failed = None, {}
    if samples:
        run = monte_carlo(sol, samples=samples, seed=seed, keep_samples=True)
        if run.solved == 0:
            raise MechtolError("no Monte Carlo sample could be assembled")
        below = int(np.count_nonzero(run.values[:, k] < limit))
        mc, failed = wilson(below, run.solved), run.failed
    return Exceedance(output, float(limit), nominal, sigma, first, mc, samples, failed)


# -- the most probable point (FORM) and importance sampling ----------------------------------


@dataclass(frozen=True)
class MostProbablePoint:
    """The first-order reliability method for one limit of one output.

    Attributes
    ----------
    output, limit, side : str, float, str
        ``side`` "upper" (failure: output > limit) or "lower" (output < limit).
    beta : float
        The reliability index: the distance of the most probable failure point from the
        origin of standard normal space (negative if the mean design already fails).
    probability : float
        Phi(-beta).
    u : ndarray
        The point in standard normal space; ``parameters``: it in declared units.
    status : str
        IPOPT's return status.
    """

    output: str
    limit: float
    side: str
    beta: float
    probability: float
    u: np.ndarray
    parameters: dict
    status: str


def _form_nlp(model, output):
    """min |u|^2 / 2 subject to h = 0 and y = limit (a parameter), built once per model and output."""
    def build():
        u, X, varied = standard_map(model)
        U = casadi.SX.sym("U", c.U.shape[0])
        q = casadi.SX.sym("q", c.q.shape[0])
        limit = casadi.SX.sym("limit")
        y = c.output(X, U, q)[c.index("outputs", output)]
        nlp = {"x": casadi.vertcat(u, U), "p": casadi.vertcat(q, limit), "f": 0.5 * casadi.dot(u, u),
               "g": casadi.vertcat(c.residual(X, U, q), y - limit)}
        return casadi.nlpsol("form", "ipopt", nlp, solver_options.FORM), len(varied)

    c = model.compiled
    return c.memo(("form", output), build)


def form(solution: Solution | Model, output: str, limit: float, *, at: Mapping[str, float] | None = None,
         reference: Solution | None = None) -> MostProbablePoint:
    """The most probable point of output = limit, and beta, with IPOPT, at ``solution``'s inputs.

    min |u|^2 / 2 subject to h(X(u), U) = 0 and y(X(u), U) = limit, started from the
    linear (DLM) estimate. Which side fails is where the limit lies from the mean
    design's output. IPOPT's status is checked and the point re-assembled.

    Raises
    ------
    SolveError
        IPOPT did not converge, or its point does not assemble.
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    k = c.index("outputs", output)
    y0 = float(ref.y[k] / c.y_scale[k])
    side = "upper" if limit > y0 else "lower"
    solver, n = _form_nlp(model, output)
    if n == 0:
        raise MechtolError("no parameter is toleranced: no probability")
    # the linear estimate: along the gradient of y in standard normal space
    sens = sensitivity(ref)
    grad = (sens.S[k, c.varied] * sens.sigma[c.varied]) @ c.correlation_factor
    if not np.linalg.norm(grad) > 0:
        raise MechtolError(f"'{output}' does not depend on any toleranced parameter")
    u0 = (limit - y0) / float(grad @ grad) * grad
    assembled = solve_many(ref, to_parameters(model, u0[:, None]))
    U0 = assembled.U[:, 0] if assembled.ok[0] else ref.U
    sol, status = solver_options.ipopt(solver, x0=np.concatenate([u0, U0]),
                                       p=np.concatenate([ref.q, [limit * c.y_scale[k]]]), lbg=0, ubg=0)
    z = np.array(sol["x"], dtype=float).ravel()
    if status != "Solve_Succeeded":
        raise SolveError(f"FORM for {output} = {limit:g} did not converge: IPOPT returned {status}")
    u = z[:n]
    X = to_parameters(model, u[:, None])[:, 0]
    try:
        newton(c, z[n:], X, ref.q)
    except SolveError as err:
        raise SolveError(f"FORM for {output} = {limit:g}: the most probable point does not assemble ({err})")
    beta = float(np.linalg.norm(u))
    names = [c.parameter_names[j] for j in c.varied]
    return MostProbablePoint(output, float(limit), side, beta, float(special.ndtr(-beta)), u,
                             dict(zip(names, (X[c.varied] / c.x_scale[c.varied]).tolist())), status)


@dataclass(frozen=True)
class ImportanceSample:
    """An importance-sampling estimate of a small probability.

    ``probability`` with its standard error and a 95 % normal interval; ``samples`` drawn,
    ``failed`` solves (excluded, counted), ``hits`` samples in the event.
    """

    probability: float
    standard_error: float
    interval: tuple
    samples: int
    hits: int
    failed: dict
    proposal: str


def importance_sampling(solution: Solution | Model, event: Callable[[np.ndarray], np.ndarray], *,
                        samples: int = 20_000, seed: int | tuple[int, ...] = 0,
                        shift: Sequence[float] | np.ndarray | None = None, scale: float = 1.0,
                        at: Mapping[str, float] | None = None,
                        reference: Solution | None = None) -> ImportanceSample:
    """P(event) about ``solution`` by importance sampling in standard normal space, through the
    nonlinear equations.

    The proposal is N(shift, scale^2 I) (shift: a most probable point's u; scale > 1 widens
    it for events like "outside an ellipse" that have no single most probable point). Each
    sample is assembled (batched, checked); ``event(y)`` takes the outputs (declared units,
    n_outputs x N) and returns a mask. Weights phi(u) / q(u) are exact.
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    clearances.refuse(c, "importance sampling")
    n = int(np.count_nonzero(c.toleranced))
    mean = np.zeros(n) if shift is None else np.asarray(shift, dtype=float)
    rng = np.random.default_rng(seed_sequence(seed))
    u = mean[:, None] + scale * rng.standard_normal((n, samples))
    logw = (-0.5 * np.sum(u * u, axis=0) + 0.5 * np.sum(((u - mean[:, None]) / scale) ** 2, axis=0)
            + n * np.log(scale))
    result = solve_many(ref, to_parameters(model, u))
    ok = result.ok
    y = result.y / c.y_scale[:, None]
    hit = np.zeros(samples, dtype=bool)
    hit[ok] = np.asarray(event(y[:, ok]), dtype=bool)
    w = np.where(hit, np.exp(logw), 0.0)
    p = float(w.mean())
    se = float(w.std(ddof=1) / np.sqrt(samples))
    return ImportanceSample(p, se, (max(0.0, p - 1.96 * se), p + 1.96 * se), samples, int(hit.sum()),
                            result.failed(), f"N(u*, {scale:g}^2 I)" if shift is not None else f"N(0, {scale:g}^2 I)")


# -- predicted rejects against specification limits ------------------------------------------


@dataclass(frozen=True)
class Rejects:
    """Predicted rejects of one output against its lsl/usl, in ppm, by four methods and a fitted tail.

    ``mc`` is (ppm, low, high) with the 95 % Wilson interval, or None; ``form`` the sum
    over both limits of Phi(-beta); ``second_order`` None where it does not apply.
    """

    output: str
    lsl: float | None
    usl: float | None
    first_order: float
    second_order: float | None
    mc: tuple | None
    form: float | None
    form_points: list
    notes: list
    #: the reject rate of a Johnson curve fitted to the Monte Carlo's four moments (ppm), and its family
    fitted: float | None = None
    fitted_family: str | None = None


def _normal_rejects(mean, sd, lsl, usl) -> float:
    p = 0.0
    if lsl is not None:
        p += float(special.ndtr((lsl - mean) / sd)) if sd > 0 else float(mean < lsl)
    if usl is not None:
        p += float(special.ndtr(-(usl - mean) / sd)) if sd > 0 else float(mean > usl)
    return p


def rejects(solution: Solution | Model, at: Mapping[str, float] | None = None, *, samples: int = 100_000,
            seed: int | tuple[int, ...] = 0, mc_values: np.ndarray | None = None,
            reference: Solution | None = None) -> dict[str, Rejects]:
    """Predicted rejects (ppm) about ``solution`` of every output that has spec limits, by four
    methods side by side.

    first order: normal with the DLM's mean and sigma; second order: normal with
    :func:`mechtol.analysis.moments.second_order`'s mean and sigma; Monte Carlo: the fraction of
    nonlinear solutions outside the limits (``samples``, or the solved outputs given as
    ``mc_values``, solved x n_outputs); FORM: Phi(-beta) of each limit's most probable point.
    """
    model = model_of(solution)
    limited = [o for o in model.outputs.values() if o.lsl is not None or o.usl is not None]
    if not limited:             # nothing to predict: nothing is solved
        return {}
    ref = solution_of(solution, at, reference=reference)
    c = ref.compiled
    sens = sensitivity(ref)
    notes = []
    try:
        second = second_order(ref)
    except MechtolError as err:
        second, notes = None, [f"second order: {err}"]
    if mc_values is None and samples:
        mc_values = monte_carlo(ref, samples=samples, seed=seed, keep_samples=True).values
    out = {}
    for o in limited:
        k = c.index("outputs", o.name)
        y0, sd = float(ref.y[k] / c.y_scale[k]), float(sens.rss[k])
        first = 1e6 * _normal_rejects(y0, sd, o.lsl, o.usl)
        so = None if second is None else 1e6 * _normal_rejects(second.mean[k], second.std[k], o.lsl, o.usl)
        mc = fitted = family = None
        if mc_values is not None:
            v = mc_values[:, k]
            bad = np.count_nonzero((v < o.lsl) if o.lsl is not None else np.zeros(len(v), bool)) + \
                np.count_nonzero((v > o.usl) if o.usl is not None else np.zeros(len(v), bool))
            f, lo, hi = wilson(int(bad), len(v))
            mc = (1e6 * f, 1e6 * lo, 1e6 * hi)
            fitted, family = _fitted_rejects(v, o.lsl, o.usl)
        points, form_ppm, these = [], 0.0, list(notes)
        for limit in (o.lsl, o.usl):
            if limit is None:
                continue
            try:
                mpp = form(ref, o.name, limit)
            except (SolveError, MechtolError) as err:
                these.append(f"FORM at {limit:g}: {err}")
                form_ppm = None
                break
            points.append(mpp)
            form_ppm += 1e6 * mpp.probability
        out[o.name] = Rejects(o.name, o.lsl, o.usl, first, so, mc, form_ppm, points, these, fitted, family)
    return out


def _fitted_rejects(v: np.ndarray, lsl, usl) -> tuple[float | None, str | None]:
    """The reject rate (ppm) of a Johnson curve with the four moments of the samples ``v``."""
    if len(v) < 4:
        return None, None
    d = v - v.mean()
    m2 = float(np.mean(d * d))
    if not m2 > 0:
        return None, None
    skewness, kurtosis = float(np.mean(d**3)) / m2**1.5, float(np.mean(d**4)) / m2**2
    frozen, family = johnson_fit(float(v.mean()), math.sqrt(m2), skewness, kurtosis, len(v))
    if frozen is None:
        return None, None
    p = (float(frozen.cdf(lsl)) if lsl is not None else 0.0) + (float(frozen.sf(usl)) if usl is not None else 0.0)
    return 1e6 * p, family
