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
from dataclasses import dataclass, field

import numpy as np
from scipy import special

from ..errors import MechtolError
from ..model import clearances
from ..model.distributions import to_parameters, wilson
from ..model.model import Model
from ..solver.assembly import Solution, model_of, solution_of
from ..solver.batch import solve_many
from ..solver.sampling import seed_sequence
from .capability import johnson_fit
from .dlm import sensitivity
from .form import design_points, series_probability
from .moments import second_order
from .montecarlo import monte_carlo

__all__ = ["interference", "Exceedance", "probability_below", "ImportanceSample", "importance_sampling", "Rejects",
           "rejects", "disagreements", "DISAGREEMENT"]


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


# -- importance sampling around a design point -----------------------------------------------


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
    """Predicted rejects of one output against its lsl/usl, in ppm, by five methods and a fitted tail.

    ``mc`` is (ppm, low, high) with the 95 % Wilson interval, or None; ``form`` the union over both
    limits of every design point's half-space (:mod:`mechtol.analysis.form`), ``sorm`` the same
    union with Tvedt's equivalent betas, ``form_points`` every design point found; None where a
    method could not run (``notes`` says why). ``disagreements``: each approximation that Monte
    Carlo's interval excludes by more than a factor of two (:data:`DISAGREEMENT`), with the rule.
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
    sorm: float | None = None
    disagreements: list = field(default_factory=list)
    #: the stationary points of the design-point searches that are saddles, not design points:
    #: {"limit", "side", "beta"} each
    saddles: list = field(default_factory=list)


#: an approximation is flagged when Monte Carlo's 95 % interval excludes it and the two differ by more
#: than this factor; an approximation that is right to its own accuracy stays inside the interval or
#: within the factor, and is not flagged
DISAGREEMENT = 2.0
#: what each approximation assumes, for the note that flags it
ASSUMES = {"first_order": "a normal output with the DLM's linear sigma",
           "second_order": "a normal output with the second-order mean and sigma",
           "form": "a flat limit surface at each design point",
           "sorm": "a quadratic limit surface at each design point",
           "fitted": "a Johnson curve with the samples' four moments"}
LABELS = {"first_order": "the first-order model", "second_order": "the second-order model", "form": "FORM",
          "sorm": "SORM", "fitted": "the fitted tail"}


def _normal_rejects(mean, sd, lsl, usl) -> float:
    p = 0.0
    if lsl is not None:
        p += float(special.ndtr((lsl - mean) / sd)) if sd > 0 else float(mean < lsl)
    if usl is not None:
        p += float(special.ndtr(-(usl - mean) / sd)) if sd > 0 else float(mean > usl)
    return p


def disagreements(values: Mapping[str, float | None], mc: tuple | None) -> list[dict]:
    """The approximations (ppm) that Monte Carlo's (ppm, low, high) excludes by more than a factor two.

    The rule: Monte Carlo solves the nonlinear equations for every sample, so where its 95 % interval
    excludes an approximation by more than :data:`DISAGREEMENT` times, the approximation's assumption
    does not hold here and Monte Carlo is to be trusted. An interval without a reject (low 0) decides
    only against an approximation above DISAGREEMENT times its upper end.
    """
    if mc is None:
        return []
    p, lo, hi = mc
    out = []
    for method, v in values.items():
        if v is None or not math.isfinite(v) or lo <= v <= hi:
            continue
        ratio = (v / p if v > p else p / v) if v > 0 and p > 0 else math.inf
        if (p > 0 and ratio > DISAGREEMENT) or (p == 0 and v > DISAGREEMENT * hi):
            out.append({"method": method, "ppm": v, "mc": list(mc), "ratio": ratio, "trust": "monte_carlo",
                        "note": (f"{LABELS[method]} gives {v:.4g} ppm, outside Monte Carlo's 95 % interval "
                                 f"{lo:.4g}-{hi:.4g} ppm ({p:.4g}) by "
                                 + (f"a factor {ratio:.3g}" if math.isfinite(ratio) else "more than a factor two")
                                 + f": trust Monte Carlo, which solves the nonlinear equations for every "
                                 f"sample; {LABELS[method]} assumes {ASSUMES[method]}")})
    return out


def rejects(solution: Solution | Model, at: Mapping[str, float] | None = None, *, samples: int = 100_000,
            seed: int | tuple[int, ...] = 0, mc_values: np.ndarray | None = None,
            mc_normals: np.ndarray | None = None, reference: Solution | None = None) -> dict[str, Rejects]:
    """Predicted rejects (ppm) about ``solution`` of every output that has spec limits, side by side.

    first order: normal with the DLM's mean and sigma; second order: normal with
    :func:`mechtol.analysis.moments.second_order`'s mean and sigma; Monte Carlo: the fraction of
    nonlinear solutions outside the limits (``samples``, or the solved outputs given as
    ``mc_values``, solved x n_outputs, with their standard normals ``mc_normals``); FORM and SORM:
    every design point of each limit (:func:`mechtol.analysis.form.design_points`, started also from
    the failed samples nearest the origin), their union. Each limit is tried whatever another's fate.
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
        run = monte_carlo(ref, samples=samples, seed=seed, keep_samples=True)
        mc_values, mc_normals = run.values, run.normals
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
        points, searches, saddles, these = [], [], [], list(notes)
        for limit, side in ((o.lsl, "lower"), (o.usl, "upper")):
            if limit is None:
                continue
            failures = None
            if mc_values is not None and mc_normals is not None:
                beyond = mc_values[:, k] < limit if side == "lower" else mc_values[:, k] > limit
                failures = mc_normals[beyond, :c.varied.size]
            try:
                found = design_points(ref, o.name, limit, side=side, failures=failures)
            except MechtolError as err:
                these.append(f"FORM at {limit:g}: {err}")
                searches.append(None)
                continue
            searches.append(found)
            points += found.points
            saddles += [{"limit": float(limit), "side": side, "beta": b} for b in found.saddles]
            these += _search_notes(found)
        form_ppm = sorm_ppm = None
        if points and None not in searches:
            form_ppm = 1e6 * series_probability(points)
            sorm = series_probability(points, "sorm")
            sorm_ppm = None if sorm is None else 1e6 * sorm
            if sorm is None:
                these.append("SORM: Tvedt's formula does not apply at every design point ("
                             + "; ".join(p.sorm_note for p in points if p.sorm_note) + ")")
        flagged = disagreements({"first_order": first, "second_order": so, "form": form_ppm, "sorm": sorm_ppm,
                                 "fitted": fitted}, mc)
        these += [d["note"] for d in flagged]
        out[o.name] = Rejects(o.name, o.lsl, o.usl, first, so, mc, form_ppm, points, these, fitted, family,
                              sorm_ppm, flagged, saddles)
    return out


def _search_notes(found) -> list[str]:
    """What a design-point search met that a reader of the rejects should know."""
    notes = []
    if found.saddles:
        notes.append(f"FORM at {found.limit:g}: {len(found.saddles)} stationary point"
                     f"{'s' * (len(found.saddles) > 1)} of the search (beta "
                     + ", ".join(f"{b:.3g}" for b in found.saddles) + ") "
                     + ("are saddles" if len(found.saddles) > 1 else "is a saddle")
                     + " of the distance to the limit, not a design point: the search went on from "
                     + ("them" if len(found.saddles) > 1 else "it") + " along the directions that lower it")
    if len(found.points) > 1:
        notes.append(f"FORM at {found.limit:g}: {len(found.points)} design points (beta "
                     + ", ".join(f"{p.beta:.4g}" for p in found.points) + "), combined as a series system")
    return notes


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
