"""Tolerance allocation: the least-cost tolerances that meet the specifications.

Choose the tolerances t_j of the parameters that have a cost model
(:class:`~mechtol.model.declarations.Cost`) to minimise sum_j c_j(t_j) within
t_min <= t_j <= t_max, subject to every specification
(:class:`~mechtol.model.declarations.Spec`) at every position it applies to:

- worst case:   ``sum_j |S_ij| t_j + (fixed) <= T``
- statistical:  ``n sqrt(v^T R v + 2 v^T c + (fixed)) <= T``,   ``v_j = S_ij t_j / k_j``
- normal:       the same with ``u^T S_:j`` for ``S_ij``
- cycle:        ``P(t0) + integral of Rice's entry rate <= p``


with S the DLM sensitivities, u the unit normal of a point's path, k_j the
tol/sigma ratio of the process, R the allocated parameters' correlation (the identity
unless they are correlated: measurements of one fixture, say), c their correlation with
the others' contributions, and (fixed) what the toleranced parameters that are not
allocated contribute. A spec ``over`` an input holds at every position
of its sweep: all constraints at once. A ``cycle`` spec bounds the share of mechanisms whose
error leaves ``|e| <= limit`` anywhere in the sweep by ``probability``: its smooth first-order upper
bound (:mod:`mechtol.analysis.cycle`: the share outside at one position plus the expected entries
into the failure region along the cycle, both functions of the variances t_j^2 / k_j^2) is the
constraint, and Monte Carlo with common samples through the nonlinear equations is its check.

This is the DLM assumption: the sensitivities are evaluated once per position,
at the nominal design, and kept fixed; they do not depend on the tolerances.
The constraints are then linear or convex quadratic in t and the usual costs
convex and decreasing, so IPOPT (through CasADi) finds the global optimum. The
nonlinear truth is checked afterwards by :func:`verify` (vertex enumeration for
worst-case specs, seeded Monte Carlo for statistical and cycle ones); ``iterations``
re-allocates against limits tightened where that check fails, and the result says whether
the final tolerances pass it.

Every allocation is set beside two baselines: (a) the declared tolerances
scaled by one common factor until the specs are met, (b) tolerances that make
every allocated parameter contribute equally (to the worst case, or to the
variance) where it matters most.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("stack")
>>> for n, b in (("a", 1.0), ("b", 8.0)):
...     _ = m.parameter(n, 10.0, tol=0.1); _ = m.cost(n, "reciprocal", a=0, b=b, t_min=1e-4, t_max=1)
>>> _ = m.unknown("gap", 0.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
>>> _ = m.spec("fit", "statistical", output="gap", limit=0.3)
>>> r = allocate(m)
>>> [round(r.tolerances[n], 6) for n in ("a", "b")]   # t_j ~ b_j^(1/3): 1 : 2, sum t^2 = 0.09
[0.134164, 0.268328]
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import casadi
import numpy as np

from .. import solver_options
from ..errors import AllocationError, ArgumentError, SolveError
from ..model.distributions import process_ratio, wilson
from ..model.model import Model
from ..solver.assembly import solve, sweep
from ..tables import html_table, summarized
from .cycle import cycle_reliability
from .dlm import sensitivity
from .montecarlo import monte_carlo
from .specs import bound_of, cycle_constraint, linearise, path_normal_of, with_limits
from .worstcase import optimize, vertices

__all__ = ["AUTO_ITERATIONS", "Allocation", "SpecResult", "Baseline", "Declared", "VertexCheck", "MonteCarloCheck",
           "PositionCheck", "CycleCheck", "allocate", "verify", "AllocationError"]

logger = logging.getLogger(__name__)


@summarized
@dataclass(frozen=True)
class SpecResult:
    """One specification at some tolerances: the largest value of its quantity over its positions.

    ``kind`` is the spec's type; ``where`` the position of the largest value ({input: value},
    None for a spec at one position).
    """

    kind: str
    limit: float
    achieved: float
    met: bool
    where: dict | None


@summarized
@dataclass(frozen=True)
class Baseline:
    """A baseline allocation: a base set of tolerances scaled by the largest common ``factor``
    that meets every spec. Not ``feasible``: ``why``, and nothing else."""

    feasible: bool
    why: str | None = None
    factor: float | None = None
    tolerances: dict | None = None
    cost: float | None = None
    #: (baseline cost - allocated cost) / baseline cost
    saving: float | None = None


@summarized
@dataclass(frozen=True)
class Declared:
    """The declared tolerances (as the allocated quantity, t = ratio x sigma), their cost and specs."""

    tolerances: dict
    cost: float
    specs: dict[str, SpecResult]


@summarized
@dataclass(frozen=True)
class Allocation:
    """The result of :func:`allocate`: least-cost tolerances and what they achieve (declared units).

    ``specs`` holds each spec at the allocated tolerances, ``baselines`` the two baselines
    (``scaled``, ``equal_contribution``), ``declared`` the declared tolerances for comparison;
    ``effective_limits`` the limits the linearised problem was finally solved for (tightened
    by ``iterations`` re-allocations). With re-allocation asked for, ``checks`` is the nonlinear
    check of the final tolerances (what :func:`verify` gives with the same samples and seed),
    ``verified`` whether it passed, and ``unverified`` why not where it did not. The allocated
    quantity is the tolerance t_j = k_j sigma_j of a process of tol/sigma ratio k_j (the cost
    model's ``ratio``, else the parameter's own or its distribution's), in the parameter's
    declared unit; costs are
    in the cost models' own unit.

    Parameters
    ----------
    parameters : tuple of str
        The allocated parameters (those with a cost model), in declaration order.
    tolerances : dict of str to float
        The allocated tolerance t_j of each, in its declared unit.
    cost : float
        The total cost sum_j c_j(t_j).
    costs : dict of str to float
        Each parameter's cost c_j(t_j).
    specs : dict of str to SpecResult
        Each spec at the allocated tolerances, from the DLM: its ``limit`` (a cycle spec's
        probability), the largest value ``achieved`` over its positions, whether it is
        ``met`` and ``where``.
    status : str
        IPOPT's return status (``"Solve_Succeeded"``).
    baselines : dict of str to Baseline
        ``scaled``: the declared tolerances times the largest common factor that meets every
        spec; ``equal_contribution``: tolerances that make every allocated parameter contribute
        equally where it matters most, so scaled. Each with its ``cost`` and ``saving``, the
        allocation's (baseline cost - allocated cost) / baseline cost, or ``feasible`` False
        and ``why``.
    declared : Declared
        The declared tolerances (as the allocated quantity), their cost and specs.
    iterations : int, default 0
        The re-allocations made.
    rows : list
        The specs linearised at the nominal design (internal: the DLM rows per position that
        :func:`verify` and the baselines use).
    ratios : ndarray
        The tol/sigma ratio k_j of each allocated parameter.
    effective_limits : dict of str to float
        The limit each spec was finally allocated against (a cycle spec's probability), in the
        spec's unit: its own unless re-allocation tightened it.
    checks : dict, optional
        With ``iterations``: the nonlinear check of the final tolerances, spec by spec
        (:class:`VertexCheck`, :class:`MonteCarloCheck` or :class:`CycleCheck`); else None.
    verified : bool, optional
        Whether that check passed (None without ``iterations``).
    unverified : str, optional
        Why not, where it did not.
    notes : tuple of str
        What the user should know of how it was made (re-allocations chosen by default, and why).

    Attributes
    ----------
    baseline_costs : dict of str to float or None
        {baseline: its cost, or None where it cannot meet the specification}.

    Examples
    --------
    Two parts of cost 1/t_a and 4/t_b stack to a gap that must hold +-0.3 worst case. Declared
    at +-0.1 each, the parts cost 1/0.1 + 4/0.1 = 50; scaled by 1.5 to use the whole budget, 33.3;
    allocated, t_j ~ sqrt(b_j) (the Lagrange condition b_j / t_j^2 = lambda), 30:

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> for n, b in (("a", 1.0), ("b", 4.0)):
    ...     _ = m.parameter(n, 10.0, tol=0.1); _ = m.cost(n, "reciprocal", b=b, t_min=1e-3, t_max=1.0)
    >>> _ = m.unknown("gap", 0.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> _ = m.spec("fit", "worst_case", output="gap", limit=0.3)
    >>> r = mechtol.allocate(m)
    >>> r.parameters, round(r.cost, 4), {n: round(c, 4) for n, c in r.costs.items()}
    (('a', 'b'), 30.0, {'a': 10.0, 'b': 20.0})
    >>> scaled = r.baselines["scaled"]
    >>> round(r.declared.cost, 4), round(scaled.factor, 4), round(scaled.cost, 4), round(scaled.saving, 4)
    (50.0, 1.5, 33.3333, 0.1)
    >>> r.baseline_costs == {k: b.cost for k, b in r.baselines.items()}
    True
    >>> f = r.specs["fit"]
    >>> f.kind, f.limit, round(f.achieved, 6), f.met, r.status, r.checks
    ('worst_case', 0.3, 0.3, True, 'Solve_Succeeded', None)
    """

    parameters: tuple
    tolerances: dict
    cost: float
    costs: dict
    specs: dict[str, SpecResult]
    status: str
    baselines: dict[str, Baseline]
    declared: Declared
    iterations: int = 0
    rows: list = field(default_factory=list, repr=False)
    ratios: np.ndarray = field(default=None, repr=False)
    effective_limits: dict = field(default_factory=dict)
    checks: dict | None = None
    verified: bool | None = None
    unverified: str | None = None
    notes: tuple = ()

    def _repr_html_(self) -> str:
        rows = [[n, self.declared.tolerances[n], t, self.costs[n]] for n, t in self.tolerances.items()]
        specs = "; ".join(f"{k}: {v.achieved:.4g} of {v.limit:g}" for k, v in self.specs.items())
        return html_table(["parameter", "declared", "allocated", "cost"], rows,
                          caption=f"allocation: cost {self.cost:.5g} (declared {self.declared.cost:.5g}); {specs}")

    @property
    def baseline_costs(self) -> dict:
        """{baseline: its cost, or None where it cannot meet the specification}."""
        return {k: (b.cost if b.feasible else None) for k, b in self.baselines.items()}


@summarized
@dataclass(frozen=True)
class VertexCheck:
    """A worst-case spec checked by vertex enumeration at its ``positions`` positions (with joint
    clearances, which the vertices hold on a grid of directions, also by the IPOPT worst case of
    the output in both directions, which takes each joint's direction where it hurts)."""

    method: ClassVar[str] = "vertex enumeration"
    limit: float
    nonlinear_worst: float
    passed: bool
    positions: int


@summarized
@dataclass(frozen=True)
class PositionCheck:
    """Monte Carlo at one position: the fraction ``inside`` the limit, its 95 % Wilson interval
    (``low``, ``high``) and the failed samples; ``at`` the input value (None: one position)."""

    at: float | None
    inside: float
    low: float
    high: float
    failed: dict


@summarized
@dataclass(frozen=True)
class CycleCheck:
    """A cycle spec checked by Monte Carlo with common samples through the nonlinear equations
    (:func:`~mechtol.analysis.cycle.cycle_reliability`): the share ``probability`` that left the band
    anywhere, its 95 % Wilson ``interval``, the rejects by kind; ``passed``: not significantly above
    the ``target``."""

    method: ClassVar[str] = "Monte Carlo over the cycle"
    samples: int
    seed: int
    target: float
    limit: float
    probability: float
    interval: tuple[float, float]
    rejects: dict
    passed: bool


@summarized
@dataclass(frozen=True)
class MonteCarloCheck:
    """A statistical or normal spec checked by seeded Monte Carlo at some positions.

    ``inside`` and ``interval`` are those of the worst position (``worst_position``);
    ``target`` the yield the spec promises; ``passed``: no position significantly below it.
    """

    method: ClassVar[str] = "Monte Carlo"
    samples: int
    seed: int
    target: float
    limit: float
    worst_position: float | None
    inside: float
    interval: tuple[float, float]
    passed: bool
    positions: tuple[PositionCheck, ...]


def _ratios(model, names):
    return np.array([process_ratio(model.parameters[n], model.costs[n].ratio) for n in names])


def _spec_report(rows: list, t, ratios) -> dict[str, SpecResult]:
    out = {}
    for r in rows:
        a = r.achieved(t, ratios)
        k = int(np.argmax(a))
        bound = bound_of(r.spec)
        where = None if r.spec.over is None or r.cycle is not None else {r.spec.over: float(r.values[k])}
        out[r.spec.name] = SpecResult(r.spec.kind, bound, float(a[k]), bool(a[k] <= bound * (1 + 1e-9)), where)
    return out


def _meets(rows, t, ratios) -> bool:
    return all(np.all(r.achieved(t, ratios) <= bound_of(r.spec) * (1 + 1e-9)) for r in rows)


def _cost(model, names, t) -> tuple[float, dict]:
    costs = {n: float(model.costs[n](float(x))) for n, x in zip(names, t)}
    return sum(costs.values()), costs


def _largest_factor(rows, base, ratios, lo, hi) -> float | None:
    """The largest lambda such that base * lambda, clipped to [lo, hi], meets every spec (bisection).

    The spec quantities grow with every tolerance, so meeting them is monotone in lambda.
    """
    def ok(lam):
        return _meets(rows, np.clip(base * lam, lo, hi), ratios)

    if not ok(0.0):
        return None
    top = 1.0
    while ok(top):
        if top > 1e12:
            return top          # even the process maxima meet the specs
        top *= 2.0
    bottom = top / 2.0 if top > 1.0 else 0.0
    for _ in range(100):
        mid = 0.5 * (bottom + top)
        bottom, top = (mid, top) if ok(mid) else (bottom, mid)
    return bottom


def _baseline(model, names, rows, base, ratios, lo, hi, what, allocated_cost) -> Baseline:
    lam = _largest_factor(rows, base, ratios, lo, hi)
    if lam is None:
        return Baseline(False, why=f"no common factor meets the specs within the process limits ({what})")
    t = np.clip(base * lam, lo, hi)
    total, _ = _cost(model, names, t)
    return Baseline(True, factor=float(lam), tolerances=dict(zip(names, t.tolist())), cost=total,
                    saving=(total - allocated_cost) / total)


class _NLP:
    """min sum_j c_j(t_j) subject to the linearised specs, built once per model and spec set."""

    def __init__(self, model, names, shapes):
        n = len(names)
        z = casadi.SX.sym("z", n)                       # t = z * t_max
        tmax = np.array([model.costs[nm].t_max for nm in names])
        t = z * tmax
        f = casadi.SX(0)
        for j, nm in enumerate(names):
            f = f + model.costs[nm](t[j])
        params, g = [], []
        for kind, positions, *levels in shapes:
            if kind == "cycle":
                g.append(cycle_constraint(positions, levels, t, params))
                continue
            G = casadi.SX.sym("G", positions, n)        # |g| for worst case, (g/k)^2 or, correlated, g/k
            F = casadi.SX.sym("F", positions)
            T = casadi.SX.sym("T")
            if kind == "worst_case":
                params += [casadi.vec(G), F, T]
                g += [(casadi.dot(G[p, :].T, t) + F[p]) / T - 1 for p in range(positions)]
                continue
            if not levels:                              # independent parameters: sum_j (g_j/k_j)^2 t_j^2
                params += [casadi.vec(G), F, T]
                g += [(casadi.dot(G[p, :].T, t * t) + F[p]) / T - 1 for p in range(positions)]
                continue
            R, X = casadi.SX.sym("R", n, n), casadi.SX.sym("X", positions, n)   # correlation, cross terms
            params += [casadi.vec(G), F, T, casadi.vec(R), casadi.vec(X)]
            for p in range(positions):
                u = G[p, :].T * t                       # g_j sigma_j
                var = casadi.dot(u, casadi.mtimes(R, u)) + 2 * casadi.dot(u, X[p, :].T) + F[p]
                g.append(var / T - 1)
        nlp = {"x": z, "f": f, "g": casadi.vertcat(*g), "p": casadi.vertcat(*params)}
        self.solver = casadi.nlpsol("allocation", "ipopt", nlp, solver_options.ALLOCATION)
        self.tmax = tmax

    def __call__(self, rows, ratios, lo, hi, start, limits):
        p = []
        for r in rows:
            T = limits[r.spec.name]
            if r.cycle is not None:
                cy = r.cycle
                e0 = np.zeros(len(cy.weights))
                e0[cy.start] = 1.0
                p += [(r.g / ratios).ravel(order="F"), (cy.gd / ratios).ravel(order="F"), cy.F, cy.Fd, cy.Fc,
                      cy.mean, cy.dmean, cy.weights, e0, [v for v, _ in cy.levels], [T]]
                continue
            if r.spec.kind == "worst_case":
                p += [np.abs(r.g).ravel(order="F"), r.fixed, [T]]
            elif r.R is None:
                p += [((r.g / ratios) ** 2).ravel(order="F"), r.fixed, [T**2 / r.spec.sigma_level**2]]
            else:
                p += [(r.g / ratios).ravel(order="F"), r.fixed, [T**2 / r.spec.sigma_level**2],
                      r.R.ravel(order="F"), r.cross.ravel(order="F")]
        sol, status = solver_options.ipopt(self.solver, x0=start / self.tmax, p=np.concatenate(p), lbx=lo / self.tmax,
                                           ubx=hi / self.tmax, ubg=0)
        return np.array(sol["x"], dtype=float).ravel() * self.tmax, status


def allocate(model: Model, *, specs: Sequence[str] | None = None, iterations: int | None = None,
             samples: int = 20_000, seed: int = 0, positions: int = 10) -> Allocation:
    """Least-cost tolerances meeting the model's specifications (see the module docstring).

    Minimises sum_j c_j(t_j) over the tolerances t_j of the parameters with a cost model
    (``[allocation]``, :meth:`Model.cost <mechtol.model.model.Model.cost>`), each within its
    process limits [t_min, t_max], subject to every chosen spec (``[specs]``,
    :meth:`Model.spec <mechtol.model.model.Model.spec>`) at every position it applies to,
    with the DLM sensitivities taken once at the nominal design: linear or convex quadratic
    constraints, solved by IPOPT (through CasADi). The tolerances IPOPT returns are scaled back
    by the largest common factor that meets every limit. Two baselines (the declared
    tolerances scaled, and equal contributions) are set beside the result; ``iterations``
    checks it through the nonlinear equations and re-allocates where that check fails.
    Toleranced parameters without a cost model keep their tolerances and use up part of each
    limit.

    Parameters
    ----------
    model : Model
        The problem, with its cost models and specs (declared units: a tolerance in its
        parameter's unit, a limit in its output's).
    specs : sequence of str, optional
        The specs to meet; default: all of the model's.
    iterations : int, optional
        After allocating, check each spec through the nonlinear equations with :func:`verify`'s
        test (``samples`` at ``positions`` positions, ``seed``) and, where it fails, re-allocate
        against a limit tightened by the ratio of the limit to what the check found (worst case:
        the vertices' largest deviation; statistical and normal: the deviation Monte Carlo finds
        at the promised yield); at most this many times. The final tolerances are checked too: the
        result says whether they pass (``verified``) and, if not, why. 0: the allocation rests on
        the DLM alone. Default: 0 where that is exact to first order, else :data:`AUTO_ITERATIONS`
        (with a note): where a statistical, normal or cycle spec meets an input that is not normal
        (uniform, triangular, fitted to measurements ...), whose yield at n sigma the normal model's
        Phi(n) does not give.
    samples : int, default 20_000
        With ``iterations``: the Monte Carlo samples of each check.
    seed : int, default 0
        With ``iterations``: the checks' seed (the same seed, the same samples).
    positions : int, default 10
        With ``iterations``: the evenly spread positions a swept statistical or normal spec is
        checked at by Monte Carlo (and the one where it is largest).

    Returns
    -------
    allocation : Allocation
        ``tolerances`` the allocated t_j (declared units), ``cost`` and ``costs``, ``specs`` each
        spec's largest value at them (DLM), ``baselines`` and ``declared`` for comparison, and,
        with ``iterations``, ``checks``, ``verified`` and ``unverified``.

    Raises
    ------
    AllocationError
        No cost models or specs, or the specs cannot be met even at the process minima;
        an unknown spec name; a statistical or normal limit too large to allocate against;
        a normal spec whose point does not move; a cycle spec with correlated allocated
        parameters or one allocating a joint's sizes.
    SolveError
        IPOPT did not converge; with ``iterations``, vertices of a worst-case check failed to
        assemble.
    AssemblyError
        A spec's sweep cannot be solved (:func:`mechtol.sweep`).
    SingularError
        A position a spec applies to is a toggle: it has no sensitivities.

    Notes
    -----
    The constraints (module docstring): worst case ``sum_j |S_ij| t_j + (fixed) <= T``; statistical
    ``n sqrt(v^T R v + 2 v^T c + (fixed)) <= T`` with ``v_j = S_ij t_j / k_j`` (the normal spec the
    same along the path normal u, ``u^T S_:j``, as thesis Figure 4.4 measures it); a cycle spec the
    first-order upper bound of the share leaving the band (:mod:`mechtol.analysis.cycle`: the
    share outside at one position plus Rice's expected entries into the failure region) <= p.
    The sensitivities are those of the DLM (Wittwer 2001, Section 4.3, eq. (4.16)), fixed at the
    nominal design: with the usual convex, decreasing costs, IPOPT's optimum is the global one.

    Examples
    --------
    A worst-case stack gap = a - b within +-0.3, the parts costing 1/t_a and 4/t_b: the
    Lagrange condition b_j / t_j^2 = lambda gives t_j = 0.3 sqrt(b_j) / (sqrt(1) + sqrt(4)),
    at a cost (sqrt(1) + sqrt(4))^2 / 0.3 = 30:

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> for n, b in (("a", 1.0), ("b", 4.0)):
    ...     _ = m.parameter(n, 10.0, tol=0.1); _ = m.cost(n, "reciprocal", b=b, t_min=1e-3, t_max=1.0)
    >>> _ = m.unknown("gap", 0.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> _ = m.spec("fit", "worst_case", output="gap", limit=0.3)
    >>> r = mechtol.allocate(m)
    >>> {n: round(t, 6) for n, t in r.tolerances.items()}, round(r.cost, 4)
    ({'a': 0.1, 'b': 0.2}, 30.0)
    """
    names = tuple(model.costs)
    if not names:
        raise AllocationError("no parameter has a cost model: declare them in [allocation]")
    if iterations is not None and (isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0):
        raise AllocationError(f"iterations must be a whole number, 0 or more (got {iterations!r})")
    chosen = list(model.specs) if specs is None else list(specs)
    for s in chosen:
        if s not in model.specs:
            raise AllocationError(f"unknown spec '{s}' (declared: {', '.join(model.specs) or 'none'})")
    if not chosen:
        raise AllocationError("no specification to meet: declare them in [specs]")
    notes = []
    if iterations is None:
        iterations = _auto_iterations(model, chosen, notes)
    ratios = _ratios(model, names)
    lo = np.array([model.costs[n].t_min for n in names])
    hi = np.array([model.costs[n].t_max for n in names])
    rows = [linearise(model, model.specs[s], names) for s in chosen]
    for r in rows:   # a statistical limit enters squared: one whose square overflows is no limit to allocate to
        if r.spec.kind in ("statistical", "normal") and not abs(r.spec.limit / r.spec.sigma_level) < 1e150:
            raise AllocationError(f"spec '{r.spec.name}': its limit {r.spec.limit:g} is too large to allocate "
                                  "against (a tolerance stack it could bind does not exist)")
    for r in rows:   # feasibility: the tightest tolerances must meet every spec
        a = r.achieved(lo, ratios)
        if np.any(a > bound_of(r.spec) * (1 + 1e-9)):
            k = int(np.argmax(a))
            if r.cycle is not None:
                raise AllocationError(
                    f"spec '{r.spec.name}' cannot be met: even with every tolerance at its process minimum (t_min) "
                    f"the first-order bound of the share leaving |e| <= {r.spec.limit:g} over {r.spec.over} is "
                    f"{a[k]:.4g}, above {r.spec.probability:g}")
            where = "" if r.spec.over is None else f" at {r.spec.over} = {r.values[k]:g}"
            raise AllocationError(
                f"spec '{r.spec.name}' cannot be met: even with every tolerance at its process minimum "
                f"(t_min) it reaches {a[k]:.6g}{where}, above its limit {r.spec.limit:g}"
                + (" (the parameters that are not allocated already use up the budget)" if (
                    r.spec.kind == "worst_case" and r.fixed[k] >= r.spec.limit) or (
                    r.spec.kind != "worst_case" and r.spec.sigma_level * math.sqrt(r.fixed[k]) >= r.spec.limit)
                   else ""))
    shapes = tuple((r.spec.kind, len(r.values), *(("correlated",) if r.R is not None else ())) if r.cycle is None else
                   ("cycle", len(r.cycle.weights), *(sign for _, sign in r.cycle.levels)) for r in rows)
    nlp = model.compiled.memo(("allocation", names, shapes), lambda: _NLP(model, names, shapes))
    # the declared tolerances in the allocated quantity (t = ratio x sigma)
    declared = np.array([model.parameters[n].sigma * r if model.parameters[n].toleranced else model.costs[n].t_max
                         for n, r in zip(names, ratios)])
    limits = {r.spec.name: bound_of(r.spec) for r in rows}     # what the NLP is asked for
    done, checks, verified, unverified = 0, None, None, None
    while True:
        t, status = nlp(rows, ratios, lo, hi, np.clip(declared, lo, hi), limits)
        if status != "Solve_Succeeded":
            # from the declared tolerances IPOPT may stray where a cycle bound's terms overflow (a spec
            # far from met there); from the same tolerances scaled until every spec is met it stays inside
            lam = _largest_factor(with_limits(rows, limits), np.clip(declared, lo, hi), ratios, lo, hi)
            if lam is not None:
                logger.info("allocation: IPOPT returned %s from the declared tolerances; again from them "
                            "scaled by %.4g, where every spec is met", status, lam)
                t, status = nlp(rows, ratios, lo, hi, np.clip(declared * lam, lo, hi), limits)
        if status != "Solve_Succeeded":
            raise SolveError(f"the allocation did not converge: IPOPT returned {status}")
        # IPOPT meets its constraints to ~1e-8: scale back by the largest common factor that
        # meets every (asked-for) limit exactly
        asked = with_limits(rows, limits)
        t = np.clip(t, lo, hi)
        factor = _largest_factor(asked, t, ratios, lo, hi)
        if factor is not None and factor < 1:
            t = np.clip(t * factor, lo, hi)
        if iterations == 0:
            break
        m = model.with_tolerances(dict(zip(names, t)))     # one model (and compilation) a pass
        checks, found = _check(m, rows, samples, seed, positions, t, ratios)
        failing = [r for r in rows if not checks[r.spec.name].passed]
        if not failing:
            verified = True
            break
        if done >= iterations:
            unverified = (f"after {done} re-allocation{'s' * (done != 1)} the nonlinear check still fails for "
                          + ", ".join(r.spec.name for r in failing) + " (more iterations may mend it)")
            break
        mendable = [r for r in failing if found.get(r.spec.name, 0.0) > bound_of(r.spec) * (1 + 1e-9)]
        if not mendable:
            unverified = ("the nonlinear check fails for " + ", ".join(r.spec.name for r in failing)
                          + " because samples did not assemble, which tighter tolerances on these limits cannot mend")
            break
        for r in mendable:
            limits[r.spec.name] *= bound_of(r.spec) / found[r.spec.name]
        done += 1
    total, costs = _cost(model, names, t)
    # the baselines meet the same (possibly tightened) limits as the allocation
    asked = with_limits(rows, limits)
    baselines = {
        "scaled": _baseline(model, names, asked, declared, ratios, lo, hi, "declared tolerances scaled", total),
        "equal_contribution": _baseline(model, names, asked, _equal_shares(asked, ratios), ratios, lo, hi,
                                        "equal contributions", total),
    }
    declared_cost, _ = _cost(model, names, np.clip(declared, lo, hi))
    return Allocation(names, dict(zip(names, t.tolist())), total, costs, _spec_report(rows, t, ratios),
                      status, baselines,
                      Declared(dict(zip(names, declared.tolist())), declared_cost,
                               _spec_report(rows, np.clip(declared, lo, hi), ratios)),
                      done, rows, ratios, dict(limits), checks, verified, unverified, tuple(notes))


#: the re-allocations :func:`allocate` makes by default where the DLM's yield is not exact to first
#: order (an input that is not normal under a statistical, normal or cycle spec)
AUTO_ITERATIONS = 3


def _auto_iterations(model: Model, chosen, notes: list) -> int:
    """0 where every chosen spec's yield is the normal model's to first order (worst-case specs, or
    every toleranced input normal), else AUTO_ITERATIONS, the reason appended to ``notes``."""
    if all(model.specs[s].kind == "worst_case" for s in chosen):
        return 0
    odd = [p.name for p in model.parameters.values() if p.toleranced
           and (p.fit is not None or p.distribution != "normal")]
    if not odd:
        return 0
    shown = ", ".join(odd[:4]) + (f" and {len(odd) - 4} more" if len(odd) > 4 else "")
    notes.append(f"{shown} {'is' if len(odd) == 1 else 'are'} not normal, so the DLM's n-sigma limit does not "
                 f"give the yield Phi(n) promises: allocated with up to {AUTO_ITERATIONS} re-allocations "
                 "checked by Monte Carlo through the nonlinear equations (iterations=0 leaves them out)")
    return AUTO_ITERATIONS


def _equal_shares(rows, ratios) -> np.ndarray:
    """Tolerances (up to a common factor) with equal contributions where each parameter matters most."""
    weights = []
    for r in rows:
        g = np.abs(r.g) if r.spec.kind == "worst_case" else np.abs(r.g) / ratios
        weights.append(np.max(g, axis=0))
    w = np.max(np.array(weights), axis=0)
    return np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), 1e6)


def _vertex_worst(m, rows) -> float:
    """The nonlinear worst case of a worst-case spec's output by vertex enumeration at its positions (model m)."""
    output = rows.spec.output
    worst = 0.0
    for v in rows.values:
        at = None if rows.spec.over is None else {rows.spec.over: float(v)}
        sol = solve(m, at)
        vert = vertices(sol)
        if sum(vert.failed.values()):
            raise SolveError(f"spec '{rows.spec.name}': {sum(vert.failed.values())} vertices failed to assemble")
        k = vert.output_names.index(output)
        worst = max(worst, float(np.nanmax(np.abs(vert.deviations[:, k]))))
        if m.compiled.blocks:     # the vertices hold each joint on a grid of directions: IPOPT between them
            for sign in (1.0, -1.0):
                opt = optimize(sol, outputs=[output], objective="direction", direction=[sign])
                worst = max(worst, sign * float(opt.deviation[0]))
    return worst


def _positions(rows, positions: int, t, ratios):
    """The rows (one per position: the first of its directions) a nonlinear check visits: ``positions``
    evenly spread ones and the one where the spec's linear quantity is largest at tolerances t, where
    the spec is active (a check that missed it would pass tolerances that fail there)."""
    if rows.spec.over is None:
        return [0]
    n = len(rows.values) // rows.stride
    spread = np.linspace(0, n - 1, min(positions, n)).round().astype(int)
    worst = int(np.argmax(rows.achieved(np.asarray(t, dtype=float), ratios))) // rows.stride
    return [int(k) * rows.stride for k in np.unique(np.append(spread, worst))]


def _deviations(m, rows, k: int, samples: int, seed) -> tuple[np.ndarray, dict]:
    """Monte Carlo deviations of a statistical or normal spec's quantity at position k (model m).

    Normal specs: along the unit normal of the path at that position, as the band's own check
    (Figure 4.4) measures it. Returns the deviations of the solved samples and the failures.
    """
    spec, c = rows.spec, m.compiled
    at = None if spec.over is None else {spec.over: float(rows.values[k])}
    ref = solve(m, at)
    run = monte_carlo(ref, samples=samples, seed=seed, keep_samples=True)
    if spec.kind == "normal":
        comps, u = path_normal_of(m, spec, sensitivity(ref))
        return (run.values[:, comps] - run.nominal[comps]) @ u, run.failed
    k_out = c.index("outputs", spec.output)
    return run.values[:, k_out] - run.nominal[k_out], run.failed


def _target(spec) -> float:
    """The yield a statistical spec promises: P(|Z| <= n) of a normal variable."""
    from scipy import special
    return float(2 * special.ndtr(spec.sigma_level) - 1)


def verify(model: Model, allocation: Allocation, *, samples: int = 100_000, seed: int = 0,
           positions: int = 10) -> dict[str, VertexCheck | MonteCarloCheck]:
    """Check an allocation through the nonlinear equations, spec by spec.

    Worst-case specs: vertex enumeration at every position of the spec; passed if
    the largest deviation is within the limit. Statistical and normal specs: seeded
    Monte Carlo (at ``positions`` evenly spread positions of a swept spec, and at the position where
    the first-order model puts the spec's quantity highest, where the allocation makes it active); the
    fraction within the limit is compared with the target ``P(|Z| <= n)`` of a normal
    variable at the spec's sigma level; passed if the target lies at or below the
    upper end of the 95 % Wilson interval of every position (the yield is not
    significantly below the target). Cycle specs: Monte Carlo with ``samples`` common samples solved at
    every position of the sweep (:func:`~mechtol.analysis.cycle.cycle_reliability`); passed if the
    share that leaves the band anywhere is not significantly above the spec's probability (the lower end of
    its Wilson interval at or below it). A normal spec measures each sample's deviation
    along the unit normal of the path at its position, as Figure 4.4's check does. The
    test :func:`allocate` re-allocates by (the same samples for the same seed).

    Parameters
    ----------
    model : Model
        The problem the allocation was made for: it is checked with the allocated tolerances in
        place of its own (:meth:`Model.with_tolerances <mechtol.model.model.Model.with_tolerances>`).
    allocation : Allocation
        The result of :func:`allocate` for ``model``.
    samples : int, default 100_000
        Monte Carlo samples at each position (statistical and normal specs) or common samples
        over the sweep (cycle specs).
    seed : int, default 0
        The same seed gives the same samples; a position of a swept spec is seeded (seed, its
        index in the sweep).
    positions : int, default 10
        The evenly spread positions a swept statistical or normal spec is checked at (with the
        one where it is largest); a worst-case spec is checked at all of its positions.

    Returns
    -------
    checks : dict of str to VertexCheck, MonteCarloCheck or CycleCheck
        Spec name to its check: ``passed``, with ``nonlinear_worst`` (vertex enumeration,
        the output's declared unit), ``inside`` and ``interval`` at the worst position against
        ``target`` (Monte Carlo) or ``probability`` and ``interval`` against ``target`` (cycle).

    Raises
    ------
    SolveError
        Vertices of a worst-case spec failed to assemble.
    ProblemError
        The allocation names a parameter ``model`` does not declare.
    ArgumentError
        ``samples`` is not a positive integer.

    Notes
    -----
    A statistical or normal spec also fails its check where any sample did not assemble at a
    checked position. The yield target of sigma level n is ``P(|Z| <= n) = 2 Phi(n) - 1``
    (0.9973 for n = 3); the interval is Wilson's score interval at 95 %.

    Examples
    --------
    A statistical stack, written as a problem file: the allocation (t_j ~ b_j^(1/3)) holds
    3 sqrt(sum (t_j / 3)^2) = 0.3 by the DLM, and Monte Carlo through the equations finds the
    yield not significantly below 99.73 %:

    >>> import mechtol
    >>> m = mechtol.loads('''
    ... [parameters]
    ... a = { nominal = 10.0, tol = 0.1 }
    ... b = { nominal = 4.0, tol = 0.1 }
    ... [unknowns]
    ... gap = 6.0
    ... [equations]
    ... closure = "gap = a - b"
    ... [outputs]
    ... gap = "gap"
    ... [allocation]
    ... a = { cost = "reciprocal", b = 1.0, t_min = 0.001, t_max = 1.0 }
    ... b = { cost = "reciprocal", b = 8.0, t_min = 0.001, t_max = 1.0 }
    ... [specs]
    ... fit = { type = "statistical", output = "gap", limit = 0.3 }
    ... ''')
    >>> r = mechtol.allocate(m)
    >>> {n: round(t, 6) for n, t in r.tolerances.items()}
    {'a': 0.134164, 'b': 0.268328}
    >>> check = mechtol.verify(m, r, samples=5000, seed=1)["fit"]
    >>> check.method, round(check.target, 4), check.passed
    ('Monte Carlo', 0.9973, True)
    """
    m = model.with_tolerances(allocation.tolerances)
    at = np.array([allocation.tolerances[n] for n in allocation.parameters])
    return _check(m, allocation.rows, samples, seed, positions, at, allocation.ratios)[0]


#: a vertex check passes within this share of its limit: the allocation meets a limit to 1e-9 (its
#: constraints' slack) and a nonlinear solve is exact to its residual tolerance (1e-9 scaled), so an
#: allocation at the limit of an exactly linear stack must not fail its check by round-off
VERIFY_RTOL = 1e-8


def _check(m, rows, samples, seed, positions, t, ratios) -> tuple[dict, dict]:
    """The nonlinear check of every spec in model m (its tolerances t), and what it found of each:
    the vertices' largest deviation, or the largest deviation at the promised yield over the
    positions significantly below it (0 where none is)."""
    if any(r.spec.kind != "worst_case" for r in rows) and (
            isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1):
        raise ArgumentError(f"checking a statistical, normal or cycle spec needs samples >= 1 (an integer), "
                            f"got {samples!r}")
    checks, found = {}, {}
    for rows_ in rows:
        spec = rows_.spec
        if spec.kind == "cycle":
            r = cycle_reliability(sweep(m, spec.over), spec.point or spec.output, limit=spec.limit, samples=samples,
                                  seed=seed, directions=1)
            passed = bool(r.monte_carlo_ci[0] <= spec.probability)       # not significantly above the target
            checks[spec.name] = CycleCheck(samples, seed, spec.probability, spec.limit, r.monte_carlo,
                                           tuple(r.monte_carlo_ci), r.rejects, passed)
            found[spec.name] = 0.0 if passed else r.monte_carlo
            continue
        if spec.kind == "worst_case":
            worst = _vertex_worst(m, rows_)
            checks[spec.name] = VertexCheck(spec.limit, worst, bool(worst <= spec.limit * (1 + VERIFY_RTOL)),
                                            len(rows_.values))
            found[spec.name] = worst
            continue
        target = _target(spec)
        results, beyond = [], 0.0
        for k in _positions(rows_, positions, t, ratios):
            # seeded by the position's index in the sweep: a position draws the same samples
            # whichever others are checked beside it, in every pass of allocate and in verify
            dev, failed = _deviations(m, rows_, k, samples, (seed, k // rows_.stride))
            frac, lo, hi = wilson(int(np.count_nonzero(np.abs(dev) <= spec.limit)), len(dev))
            results.append(PositionCheck(None if spec.over is None else float(rows_.values[k]), frac, lo, hi, failed))
            if hi < target and len(dev):
                beyond = max(beyond, float(np.quantile(np.abs(dev), target)))
        worst = min(results, key=lambda r: r.inside)
        passed = bool(all(r.high >= target for r in results) and not any(sum(r.failed.values()) for r in results))
        checks[spec.name] = MonteCarloCheck(samples, seed, target, spec.limit, worst.at, worst.inside,
                                            (worst.low, worst.high), passed, tuple(results))
        found[spec.name] = beyond
    return checks, found
