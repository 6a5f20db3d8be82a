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
reliability method (:func:`~mechtol.analysis.form.form`: the most probable failure point in standard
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

from ..errors import ArgumentError, MechtolError, SolveError
from ..model import clearances
from ..model.distributions import to_parameters, wilson
from ..model.model import Model
from ..solver.assembly import Solution, model_of, solution_of
from ..solver.batch import solve_many
from ..solver.sampling import seed_sequence
from ..tables import summarized
from .capability import johnson_fit
from .dlm import sensitivity
from .form import design_points, series_probability
from .moments import second_order
from .montecarlo import monte_carlo

__all__ = ["interference", "Exceedance", "probability_below", "ImportanceSample", "importance_sampling", "Rejects",
           "rejects", "disagreements", "DISAGREEMENT"]


def interference(load_mean: float, load_sigma: float, strength_mean: float, strength_sigma: float) -> float:
    """P(load > strength) for independent normal load and strength."""
    from scipy import special
    spread = math.hypot(load_sigma, strength_sigma)
    if spread == 0:
        return float(load_mean > strength_mean)
    return float(special.ndtr((load_mean - strength_mean) / spread))


@summarized
@dataclass(frozen=True)
class Exceedance:
    """Probability that an output lies below a limit: first order and Monte Carlo.

    What :func:`probability_below` returns. For a margin (strength minus stress) and limit 0
    the probability is that of failure (stress-strength interference).

    Parameters
    ----------
    output : str
        The output's name.
    limit : float
        The limit, in the output's declared unit.
    nominal : float
        The output's nominal value, in its declared unit.
    sigma : float
        Its first-order (DLM, RSS) standard deviation, declared unit.
    first_order : float
        Phi((limit - nominal) / sigma): the output taken as normal (a step, 0 or 1, when
        sigma is 0).
    mc : Estimate or None
        Monte Carlo fraction of the solved samples below the limit with its 95 % Wilson
        interval, an :class:`~mechtol.model.distributions.Estimate` (estimate, low, high); None
        when no Monte Carlo ran.
    samples : int
        Monte Carlo samples (0 if not run); failed samples are reported in ``failed``.
    failed : dict of str to int
        The Monte Carlo's failed samples by kind (``not_converged``, ``branch_jump``,
        ``no_assembly``); empty when none ran.

    Examples
    --------
    The beam of Wittwer 2001, Table 3.2 at d = 20 um: stress 1306.35 (sigma 70.00) against the
    strength 1560 (sigma 128); it fractures where the margin is below 0:

    >>> import mechtol
    >>> m = mechtol.Model("beam")
    >>> _ = m.parameter("stress", 1306.35, tol=3 * 70.0); _ = m.parameter("Sy", 1560.0, tol=3 * 128.0)
    >>> _ = m.unknown("margin", 250.0); _ = m.equation("margin = Sy - stress")
    >>> _ = m.output("margin", "margin")
    >>> e = mechtol.probability_below(mechtol.solve(m), "margin", 0.0, samples=20000, seed=1)
    >>> round(e.nominal, 6), round(e.sigma, 6) == round((70.0**2 + 128.0**2) ** 0.5, 6)
    (253.65, True)
    >>> round(100 * e.first_order, 3), e.samples         # P[fracture] 4.105 % in the thesis
    (4.105, 20000)
    >>> fraction, low, high = e.mc
    >>> bool(low < e.first_order < high)
    True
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

    First order: the output is normal with its nominal value y0 and the RSS standard deviation
    sigma of the DLM, P = Phi((limit - y0) / sigma). Monte Carlo (``samples`` > 0): the fraction
    of the solved nonlinear samples (:func:`mechtol.analysis.montecarlo.monte_carlo`) whose
    output is below the limit, with its 95 % Wilson interval; failed samples are excluded from
    the fraction and counted. For a margin (strength minus stress) and limit 0 this is the
    probability of failure. (``probability_below(model, ..., at=...)`` is the first API's way
    of saying where.)

    Parameters
    ----------
    solution : Solution or Model
        The position: its outputs' nominal values and sensitivities.
    output : str
        The output's name.
    limit : float, default 0.0
        The limit, in the output's declared unit.
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    samples : int, default 0
        Monte Carlo samples; 0 runs none (first order only).
    seed : int, default 0
        The Monte Carlo's seed.

    Returns
    -------
    Exceedance
        ``first_order`` the normal model's probability, ``mc`` the Monte Carlo's (fraction, low,
        high) or None, with the output's ``nominal`` and first-order ``sigma`` (declared unit).

    Raises
    ------
    ProblemError
        ``output`` is not an output of the model.
    SingularError
        The position is a toggle: the output has no first-order sigma.
    ArgumentError
        ``samples`` or ``seed`` out of range, or ``at`` with a Solution.
    SolveError
        No Monte Carlo sample could be assembled.

    Notes
    -----
    Stress-strength interference as in Wittwer 2001, Section 3.3.4 (Table 3.2, P[fracture]):
    with the strength one more toleranced parameter, the margin is an ordinary output.

    Examples
    --------
    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> e = mechtol.probability_below(mechtol.solve(m), "gap", 5.8, samples=20000, seed=1)
    >>> bool(abs(e.first_order - ndtr(-0.2 / (2 ** 0.5 * 0.1))) < 1e-12)   # gap: N(6, 0.02)
    True
    >>> bool(e.mc[1] < e.first_order < e.mc[2])
    True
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
            raise SolveError("no Monte Carlo sample could be assembled")
        below = int(np.count_nonzero(run.values[:, k] < limit))
        mc, failed = wilson(below, run.solved), run.failed
    return Exceedance(output, float(limit), nominal, sigma, first, mc, samples, failed)


# -- importance sampling around a design point -----------------------------------------------


@summarized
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
    sample is mapped to the parameters through the Gaussian copula and assembled (batched,
    checked); ``event(y)`` takes the outputs (declared units, n_outputs x N) and returns a
    mask. Weights phi(u) / q(u) are exact, so the estimate is unbiased whatever the proposal;
    a proposal centred on the design point makes a small probability cheap to confirm.

    Parameters
    ----------
    solution : Solution or Model
        The nominal position: the samples are solved at its inputs, starting from it.
    event : callable
        ``event(y)`` with y the solved samples' outputs (n_outputs x N_solved, rows in the
        order of the model's outputs, each in its declared unit) returns a boolean mask of
        length N_solved: which samples are in the event.
    samples : int, default 20_000
        Samples drawn from the proposal.
    seed : int or tuple of int, default 0
        The same seed gives the same numbers.
    shift : sequence of float, optional
        The proposal's mean in standard normal space, one entry per toleranced parameter
        (a design point's ``u``, :func:`mechtol.analysis.form.form`); default the origin.
    scale : float, default 1.0
        The proposal's standard deviation in every direction of standard normal space.
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    reference : Solution, optional
        With a Model only: a position already solved
        (:func:`mechtol.solver.assembly.solution_of`).

    Returns
    -------
    ImportanceSample
        ``probability`` with its ``standard_error`` and a 95 % normal ``interval`` (p -+ 1.96
        se, clipped at 0); ``samples`` drawn, ``hits`` in the event, ``failed`` solves by kind,
        and the ``proposal`` as text.

    Raises
    ------
    MechtolError
        The model has joint clearances or position zones (use Monte Carlo).
    ArgumentError
        ``seed`` out of range, ``at``/``reference`` with a Solution, fewer than 2 ``samples``, a
        ``scale`` that is not a positive number, or a ``shift`` of the wrong length.

    Notes
    -----
    With n toleranced parameters the weight is
    ``w(u) = phi_n(u) / q(u) = scale^n exp(-u.u / 2 + (u - shift).(u - shift) / (2 scale^2))``,
    and p is the mean of w(u) 1[event] over the N samples, se its sample standard deviation
    over sqrt(N). A sample that fails to assemble has weight 0 (it
    counts as outside the event) and is counted in ``failed``.

    Examples
    --------
    P(gap < 5.4) of a linear stack is Phi(-4.24), about 1.1e-5: far too small for 2,000 plain
    samples, but not around the design point:

    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> sol = mechtol.solve(m)
    >>> u = mechtol.form(sol, "gap", 5.4).u
    >>> est = mechtol.importance_sampling(sol, lambda y: y[0] < 5.4, shift=u, samples=2000, seed=1)
    >>> exact = float(ndtr(-0.6 / (2 ** 0.5 * 0.1)))
    >>> bool(abs(est.probability - exact) < 3 * est.standard_error), est.proposal
    (True, 'N(u*, 1^2 I)')
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    clearances.refuse(c, "importance sampling")
    n = int(np.count_nonzero(c.toleranced))
    if not isinstance(samples, (int, np.integer)) or isinstance(samples, bool) or samples < 2:
        raise ArgumentError(f"importance sampling needs samples >= 2 (an integer), got {samples!r}")
    if not (isinstance(scale, (int, float, np.floating)) and math.isfinite(scale) and scale > 0):
        raise ArgumentError(f"the proposal's scale must be a finite number > 0, got {scale!r}")
    mean = np.zeros(n) if shift is None else np.asarray(shift, dtype=float)
    if mean.shape != (n,) or not np.all(np.isfinite(mean)):
        raise ArgumentError(f"shift must be {n} finite numbers (one per toleranced parameter, standard normal "
                            f"space), got shape {mean.shape}")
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


@summarized
@dataclass(frozen=True)
class Rejects:
    """Predicted rejects of one output against its lsl/usl, in ppm, by five methods and a fitted tail.

    What :func:`rejects` returns for each output with specification limits. ``mc`` is (ppm,
    low, high) with the 95 % Wilson interval, or None; ``form`` the union over both limits of
    every design point's half-space (:mod:`mechtol.analysis.form`), ``sorm`` the same union
    with Tvedt's equivalent betas, ``form_points`` every design point found; None where a
    method could not run (``notes`` says why). ``disagreements``: each approximation that
    Monte Carlo's interval excludes by more than a factor of two (:data:`DISAGREEMENT`), with
    the rule. Every rate is in ppm (parts per million) of the parts made, both limits together.

    Parameters
    ----------
    output : str
        The output's name.
    lsl : float or None
        Its lower specification limit, in the output's declared unit (None: no lower limit).
    usl : float or None
        Its upper specification limit, declared unit (None: no upper limit).
    first_order : float
        Normal with the DLM's nominal value and RSS sigma (ppm).
    second_order : float or None
        Normal with the second-order mean and sigma (:mod:`mechtol.analysis.moments`), ppm;
        None where they could not be computed.
    mc : tuple of float or None
        Monte Carlo's rate (ppm) of the solved samples outside the limits, with its 95 %
        Wilson interval, an :class:`~mechtol.model.distributions.Estimate` (ppm, low, high); None when
        no Monte Carlo ran.
    form : float or None
        FORM: the union of the design points' half-spaces (ppm); None unless every limit's
        search found a design point.
    form_points : list of MostProbablePoint
        Every design point found, of both limits.
    notes : list of str
        What a reader should know: a method that could not run and why, saddles met by the
        search, several design points, and each disagreement with Monte Carlo.
    fitted : float or None, default None
        The reject rate (ppm) of a Johnson curve fitted to the Monte Carlo's four moments
        (:mod:`mechtol.analysis.capability`); None without Monte Carlo or a curve that fits.
    fitted_family : str or None, default None
        Its family: ``"normal"``, ``"lognormal"``, ``"johnson_su"`` or ``"johnson_sb"``.
    sorm : float or None, default None
        SORM: the same union with each point's equivalent beta -Phi^-1(P_Tvedt) (ppm); None
        where Tvedt's formula does not apply at some point.
    disagreements : list of dict, optional
        Default empty. Each approximation Monte Carlo's interval excludes by more than :data:`DISAGREEMENT`
        times: ``method``, ``ppm``, ``mc``, ``ratio``, ``trust`` (``"monte_carlo"``) and the
        ``note`` that words the rule.
    saddles : list of dict, optional
        Default empty. The stationary points of the design-point searches that are saddles, not design
        points: ``limit``, ``side`` and ``beta`` each.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("beam")
    >>> _ = m.parameter("stress", 1306.35, tol=3 * 70.0); _ = m.parameter("Sy", 1560.0, tol=3 * 128.0)
    >>> _ = m.unknown("margin", 250.0); _ = m.equation("margin = Sy - stress")
    >>> _ = m.output("margin", "margin", lsl=0.0)
    >>> r = mechtol.rejects(mechtol.solve(m), samples=20000, seed=1)["margin"]
    >>> r.lsl, r.usl, round(r.first_order, 1), round(r.form, 1)     # the thesis' 4.105 %
    (0.0, None, 41049.6, 41049.6)
    >>> len(r.form_points), round(r.form_points[0].beta, 6) == round(253.65 / (70.0**2 + 128.0**2) ** 0.5, 6)
    (1, True)
    >>> bool(r.mc[1] < r.first_order < r.mc[2]), r.disagreements, r.notes
    (True, [], [])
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
    from scipy import special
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
    the failed samples nearest the origin), their union; and the tail of a Johnson curve fitted to
    the Monte Carlo's four moments. Each limit is tried whatever another's fate: a method that
    fails leaves None and a note, not an error. An approximation that Monte Carlo's interval
    excludes by more than :data:`DISAGREEMENT` times is flagged (``disagreements``).

    Parameters
    ----------
    solution : Solution or Model
        The position. A model without specification limits returns ``{}`` before anything is
        solved.
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    samples : int, default 100_000
        Monte Carlo samples (seeded ``seed``); 0 runs none. Ignored when ``mc_values`` is given.
    seed : int or tuple of int, default 0
        The Monte Carlo's seed.
    mc_values : ndarray, optional
        The outputs of a Monte Carlo already run (solved x n_outputs, declared units, e.g.
        ``MonteCarlo.values`` of ``keep_samples=True``), used instead of a new run.
    mc_normals : ndarray, optional
        Their standard normals (solved x draws, ``MonteCarlo.normals``): the failed samples
        nearest the origin start FORM's searches.
    reference : Solution, optional
        With a Model only: a position already solved
        (:func:`mechtol.solver.assembly.solution_of`).

    Returns
    -------
    dict of str to Rejects
        Output name -> its :class:`Rejects` (ppm by each method, the design points, notes),
        for every output with ``lsl`` or ``usl``, in the order they were declared.

    Raises
    ------
    ArgumentError
        ``samples`` or ``seed`` out of range, or ``at``/``reference`` with a Solution.
    SingularError
        The position is a toggle: no first-order model.
    SolveError
        With a Model: the position does not assemble (:func:`mechtol.solve`).

    Notes
    -----
    Wittwer 2001, Section 4.4.2: the DLM's covariance, unlike a box of worst-case limits,
    predicts the yield or percent rejects. FORM and SORM after Breitung 1984, Hohenbichler and
    Rackwitz 1988 and Tvedt 1990 (:mod:`mechtol.analysis.form`). Specification limits are
    declared on an output, ``Model.output(..., lsl=, usl=)`` or ``lsl``/``usl`` in a problem
    file.

    Examples
    --------
    A linear stack gap = a - b, sigma 0.1 each: the gap is N(6, 0.02) and every approximation is
    exact, the normal tails Phi(-0.3/s) + Phi(-0.4/s), s = sqrt(0.02):

    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b")
    >>> _ = m.output("gap", "gap", lsl=5.7, usl=6.4)
    >>> r = mechtol.rejects(mechtol.solve(m), samples=20000, seed=1)
    >>> list(r), [p.side for p in r["gap"].form_points]
    (['gap'], ['lower', 'upper'])
    >>> exact = 1e6 * float(ndtr(-0.3 / 0.02 ** 0.5) + ndtr(-0.4 / 0.02 ** 0.5))
    >>> [round(v / exact, 9) for v in (r["gap"].first_order, r["gap"].second_order, r["gap"].form, r["gap"].sorm)]
    [1.0, 1.0, 1.0, 1.0]
    >>> round(exact, 1), r["gap"].disagreements
    (19286.3, [])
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
            mc = wilson(int(bad), len(v)).scaled(1e6)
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
