"""Lock-up: the share of the mechanisms built that cannot run the whole cycle.

A build near a Grashof limit, or with a dead point just outside the stroke, assembles at its
declared position but locks part of the way round: somewhere in the sweep range its loops cannot
close on the branch it was drawn on. :func:`lockup` gives the share of such builds two ways:

``monte_carlo``
    common samples of the parameters (the samples of ``cycle_reliability``'s Monte Carlo with the
    same seed) solved at every position of the sweep through the nonlinear equations, each on the
    drawn branch (the batch solver's branch test and assembly sense,
    :mod:`mechtol.solver.batch`), and at extra positions near each dead point the nominal comes
    close to (the local minima of its closure slack, else the local maxima of the condition number
    of dh/dU): a fine grid of :data:`REFINE` points to either side of the position and the vertex of
    the parabola through it and its neighbours. A sample locks if it fails at one of them; its
    first failure (in the sweep's order) gives its kind, ``no_assembly`` (continuation from the
    nominal design to the build's stops short: its loops cannot close there on this branch),
    ``not_converged`` or ``branch_jump``. With its 95 % Wilson interval.
``first_order``
    the smallest closure slack over the sweep, linearised in the parameters at the position where
    the nominal's is smallest, and its probability of falling below zero under the normal model,
    Phi(-slack / sigma). A closure is a block of the block-triangular form of dh/dU
    (``CompiledModel.closures``); a dyad of sides a and b closing a
    distance d has the slack min(a + b - d, d - |a - b|) (a revolute dyad), a circle of radius a
    meeting a line at distance d the slack a - d (a dyad with a slider, also where the loop's two
    components close apart, as a slider-crank written with its slide along x). None, with the
    reason, where the mechanism is not a chain of such dyads.

Examples
--------
A four-bar 0.5 from its Grashof limit, every link +-0.3 (sigma 0.1): ground 50, crank 10, coupler
40.5 and rocker 20, so that coupler + rocker - crank - ground = 0.5 with sigma 0.2. Builds with a
negative margin cannot turn their crank through 180 deg (the dyad cannot reach across):
P = Phi(-2.5) = 0.621 %.

>>> import mechtol
>>> from scipy.special import ndtr
>>> m = mechtol.Model("four-bar at the Grashof edge")
>>> for name, value in (("g", 50.0), ("r", 10.0), ("p", 40.5), ("q", 20.0)):
...     _ = m.parameter(name, value, tol=0.3)
>>> _ = m.input("theta", 90, unit="deg", sweep=(90, 450, 73))
>>> _ = m.unknown("phi", 15, unit="deg"); _ = m.unknown("psi", 100, unit="deg")
>>> _ = m.loop(["r @ theta", "p @ phi", "-q @ psi", "-g @ 0"])
>>> _ = m.output("psi", expr="psi", unit="deg")
>>> result = lockup(mechtol.sweep(m), samples=4000, seed=1)
>>> round(result.first_order, 5), round(float(ndtr(-2.5)), 5)
(0.00621, 0.00621)
>>> lo, hi = result.monte_carlo_ci
>>> bool(lo < ndtr(-2.5) < hi), result.worst_position
(True, 180.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import casadi
import numpy as np

from ..errors import ArgumentError
from ..model.distributions import wilson
from ..solver.assembly import Sweep, solve, sweep
from ..solver.batch import OK, STATUS, Reference
from ..solver.newton import linearize
from ..tables import html_table, summarized
from .montecarlo import GridRuns, sample, solve_grid

__all__ = ["Lockup", "lockup", "Closures", "closures", "REFINE"]

#: extra positions to either side of a position near a dead point (a fine grid of the grid step)
REFINE = 16
#: a closure's part whose length may not change with its own unknown (a rigid link) changes by less
#: than this, relative, over a turn of it
_RIGID = 1e-9


@summarized
@dataclass(frozen=True)
class Closures:
    """The closure slacks of a model: ``function(X, U, q)`` gives one slack per dyad (internal units,
    a length; negative: it cannot close), ``names`` says which, ``reason`` why there is none (the
    mechanism is not a chain of dyads) or None."""

    function: casadi.Function | None
    names: tuple[str, ...]
    reason: str | None


def closures(c) -> Closures:
    """The closure slacks of compiled model ``c`` (see the module docstring), built once."""
    return c.memo("closure slacks", lambda: _build_closures(c))


def _build_closures(c) -> Closures:
    names = c.names.equations
    n_u = n_h = c.n_positions                 # the positions' equations and unknowns, before rates and forces
    loops = {lp.name: terms for lp, terms in c.loop_terms()}
    at = (c.nominal, c.guess, c.input_values)          # the drawing: where rigidity is checked
    slacks, labels = [], []

    def refuse(why):
        return Closures(None, (), f"not a chain of dyads: {why}")

    for rows, cols in c.closures:
        if np.all(cols >= n_u):                       # the rates' equations: linear, they never lock
            continue
        if rows.size == 1:
            r, k = int(rows[0]), int(cols[0])
            h, u = c.h[r], c.U[k]
            if not casadi.depends_on(casadi.jacobian(h, u), u):
                continue                               # a drive, a lock: linear, it always closes
            # one component of a loop, in one turning side (a dyad whose other side slides along the
            # other axis, as a slider-crank's coupler): a sin(u + c) = -rest closes while |rest| <= a
            loop, _, axis = names[r].rpartition(".")
            terms = loops.get(loop) if r < n_h and axis in ("x", "y") and c.angle_unknowns[k] else None
            if terms is None:
                return refuse(f"equation {names[r]} is nonlinear in {c.unknown_names[k]} alone")
            on = [t for t in terms if casadi.depends_on(t, u)]
            off = [t for t in terms if not casadi.depends_on(t, u)]
            a = casadi.norm_2(casadi.sum2(casadi.horzcat(*on)))
            if not _rigid(c, a, u, at):
                return refuse(f"the side of {c.unknown_names[k]} in {loop} changes its length as it turns")
            rest = casadi.sum2(casadi.horzcat(*off))["xy".index(axis)] if off else casadi.SX(0)
            slacks.append(a - casadi.fabs(rest))
            labels.append(f"{c.unknown_names[k]} ({loop}.{axis})")
            continue
        block = [c.unknown_names[k] for k in cols]
        if rows.size > 2:
            return refuse(f"{', '.join(block)} close together ({rows.size} unknowns: a triad or larger)")
        eqs = [names[r] for r in rows]
        loop = {e.rsplit(".", 1)[0] for e in eqs}
        if len(loop) != 1 or sorted(e.rsplit(".", 1)[1] for e in eqs) != ["x", "y"] or max(rows) >= n_h:
            return refuse(f"{', '.join(block)} close in {' and '.join(eqs)}, not in the two equations of one loop")
        terms = loops.get(loop.pop())
        if terms is None:
            return refuse(f"{', '.join(eqs)} is no planar loop")
        u = [c.U[int(k)] for k in cols]
        parts: list[list] = [[], [], []]             # the terms on the first unknown, the second, neither
        for t in terms:
            on = [casadi.depends_on(t, x) for x in u]
            if all(on):
                return refuse(f"a term of {eqs[0].rsplit('.', 1)[0]} moves with both {block[0]} and {block[1]}")
            parts[0 if on[0] else 1 if on[1] else 2].append(t)
        angle = [bool(c.angle_unknowns[k]) for k in cols]
        total = [casadi.sum2(casadi.horzcat(*p)) if p else casadi.SX.zeros(2, 1) for p in parts]
        if all(angle):
            a, b, d = (casadi.norm_2(v) for v in total)
            if not all(_rigid(c, n, x, at) for n, x in ((a, u[0]), (b, u[1]))):
                return refuse(f"a side of the dyad {', '.join(block)} changes its length as it turns")
            slacks.append(casadi.fmin(a + b - d, d - casadi.fabs(a - b)))
        elif any(angle):
            i, j = (0, 1) if angle[0] else (1, 0)        # i: the turning side, j: the sliding one
            s = u[j]
            e = casadi.jacobian(total[j], s)
            if casadi.depends_on(e, s) or casadi.depends_on(e, u[i]):
                return refuse(f"the slide of {block[j]} turns with the dyad {', '.join(block)}")
            a = casadi.norm_2(total[i])
            if not _rigid(c, a, u[i], at):
                return refuse(f"a side of the dyad {', '.join(block)} changes its length as it turns")
            rest = total[j] - e * s + total[2]
            d = casadi.fabs(e[0] * rest[1] - e[1] * rest[0]) / casadi.norm_2(e)
            slacks.append(a - d)
        else:
            J = casadi.jacobian(casadi.vertcat(*[c.h[int(r)] for r in rows]), casadi.vertcat(*u))
            if casadi.depends_on(J, casadi.vertcat(*u)):
                return refuse(f"{', '.join(block)} close nonlinearly without a turning side")
            continue                                   # two slides, linear: it always closes
        labels.append(f"{', '.join(block)} ({eqs[0].rsplit('.', 1)[0]})")
    if not slacks:
        return Closures(None, (), None)
    f = casadi.Function("closure_slack", [c.X, c.U, c.q], [casadi.vertcat(*slacks)], ["X", "U", "q"], ["slack"])
    return Closures(f, tuple(labels), None)


def _rigid(c, length, u, at) -> bool:
    """``length`` does not change as ``u`` turns (checked at the drawing, over a turn)."""
    f = casadi.Function("side", [c.X, c.U, c.q], [length, casadi.jacobian(length, u)])
    value, slope = (float(v) for v in f(*at))
    return abs(slope) * 2 * math.pi <= _RIGID * max(abs(value), 1e-300)


@summarized
@dataclass(frozen=True)
class Lockup:
    """The share of builds that lock somewhere in the sweep: what :func:`lockup` returns.

    Probabilities are fractions; positions in the swept input's declared unit; ``slack`` and
    ``slack_sigma`` in the length unit.

    Parameters
    ----------
    input : str
        The swept input.
    samples : int
        The Monte Carlo's samples.
    seed : int or tuple of int
        Their seed.
    locked : int
        The samples that lock.
    monte_carlo : float
        ``locked / samples``.
    monte_carlo_ci : tuple of float
        Its 95 % Wilson interval.
    counts : dict of str to int
        The locking samples by the kind of their first failure (``no_assembly``, ``not_converged``,
        ``branch_jump``).
    worst_position : float or None
        The position at which most of the locking samples cannot assemble (None: none locks).
    first_order : float or None
        P(smallest closure slack < 0) under the normal model, linearised at ``slack_position``. None
        where the mechanism is not a chain of dyads (``notes`` says why).
    slack : float or None
        The nominal's smallest closure slack over the sweep, min(a + b - d, d - abs(a - b)) of a dyad
        of sides a, b closing a distance d.
    slack_position : float or None
        Where it is smallest.
    slack_sigma : float or None
        Its first-order standard deviation there.
    closure : str or None
        The dyad that has it.
    positions : ndarray
        Every position the samples were solved at: the sweep's and ``refined`` more near the dead points.
    refined : int
        How many of the positions the refinement near dead points added.
    notes : tuple of str
        What each estimate rests on, and where they disagree.
    failures : ndarray, optional
        Per position, the samples that fail there (internal: :meth:`including` adds to it).
    kind : ndarray, optional
        Per sample, the status of its first failure (0: it runs the whole sweep).
    runs : tuple of MonteCarlo, optional
        The Monte Carlo at :func:`lockup`'s ``monte_carlo_at`` positions, from the same solves.

    Examples
    --------
    A slider-crank whose coupler (29.9 +-0.3, sigma 0.1) barely reaches its slider line at the end
    of the stroke: the build locks where e - r2 sin(theta) > r3 at 262 deg, a slack of mean
    29.9 - (10 + 20 x 0.990) = 0.0946 and sigma 0.1, so P = Phi(-0.946) = 0.172:

    >>> import mechtol
    >>> m = mechtol.Model("short coupler")
    >>> _ = m.parameter("r2", 20.0); _ = m.parameter("r3", 29.9, tol=0.3); _ = m.parameter("e", 10.0)
    >>> _ = m.input("theta2", 200, unit="deg")
    >>> _ = m.unknown("theta3", 40, unit="deg"); _ = m.unknown("x", 5)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0", "-e @ 90deg"])
    >>> _ = m.output("x", expr="x")
    >>> r = lockup(mechtol.sweep(m, "theta2", [200, 230, 262]), samples=2000, seed=1)
    >>> round(r.first_order, 3), r.worst_position, r.counts["no_assembly"] == r.locked
    (0.172, 262.0, True)
    """

    input: str
    samples: int
    seed: object
    locked: int
    monte_carlo: float
    monte_carlo_ci: tuple[float, float]
    counts: dict                          # kind -> samples whose first failure is of that kind
    worst_position: float | None          # the position where most locking samples cannot assemble
    first_order: float | None
    slack: float | None                   # the nominal's smallest closure slack
    slack_position: float | None          # where it is smallest
    slack_sigma: float | None             # its first-order standard deviation
    closure: str | None                   # the dyad that has it
    positions: np.ndarray                 # every position the samples were solved at
    refined: int                          # how many of them are the refinement's
    notes: tuple = ()
    failures: np.ndarray = field(default=None, repr=False)  # per position: the samples that fail there
    kind: np.ndarray = field(default=None, repr=False)      # per sample: status of its first failure, 0: ok
    runs: tuple = field(default=(), repr=False)     # the Monte Carlo at lockup's monte_carlo_at positions

    def including(self, more: dict) -> Lockup:
        """This result with more failures (``{sample index: (status, position value)}``, found between
        positions by another pass over the same samples): the share recomputed."""
        if not more:
            return self
        kind = self.kind.copy()
        positions, failures = list(self.positions), list(self.failures)
        for i, (status, value) in more.items():
            if kind[i] == OK:
                kind[i] = status
            if float(value) in positions:
                failures[positions.index(float(value))] += 1
            else:
                positions.append(float(value))
                failures.append(1)
        return _summary(self, kind, np.asarray(failures), np.asarray(positions, dtype=float))

    def _repr_html_(self) -> str:
        lo, hi = self.monte_carlo_ci
        rows = [["Monte Carlo", f"{self.monte_carlo:.4g}", f"[{lo:.4g}, {hi:.4g}]"],
                ["first order", "n/a" if self.first_order is None else f"{self.first_order:.4g}", ""]]
        return html_table(["lock-up", "probability", "95 % interval"], rows,
                          caption=f"builds that cannot run the whole sweep of {self.input}")


def lockup(positions: Sweep, *, samples: int, seed: int | tuple = 0,
           progress: Callable[[int, int, int], None] | None = None, monte_carlo_at: Sequence[int] = (),
           ellipse_outputs: Sequence[str] | None = None) -> Lockup:
    """The share of builds that cannot run the whole sweep: by Monte Carlo and to first order.

    Parameters
    ----------
    positions : Sweep
        The nominal's positions (:func:`mechtol.sweep`): the range every build must run.
    samples : int
        Monte Carlo samples (>= 1), the common samples of every position.
    seed : int or tuple of int, default 0
        The samples' seed: the same as :func:`mechtol.cycle_reliability`'s with the same seed.
    progress : callable, optional
        ``progress(done, total, failed)`` over the sample-positions.
    monte_carlo_at : sequence of int, default ()
        Positions (indices into the sweep) at which to keep the Monte Carlo statistics of the samples
        solved there, in ``runs``: the numbers of
        :func:`~mechtol.analysis.montecarlo.monte_carlo_along` there, from the same solves
        (:func:`mechtol.check_band` takes them as ``runs``).
    ellipse_outputs : sequence of str, optional
        The outputs whose contour those statistics count (the model's default outputs).

    Returns
    -------
    result : Lockup
        ``monte_carlo`` with ``monte_carlo_ci`` and ``counts`` by kind; ``worst_position`` where
        most locking samples cannot assemble; ``first_order`` (None where the mechanism is not a chain
        of dyads, the reason in ``notes``) with the nominal's smallest ``slack``, its
        ``slack_position`` and ``slack_sigma``; ``runs`` the Monte Carlo at ``monte_carlo_at``.

    Raises
    ------
    ArgumentError
        ``positions`` is not a Sweep, ``samples`` is not an integer >= 1, or ``monte_carlo_at``
        names a position the sweep does not have.

    Examples
    --------
    A crank that can always turn (its coupler and rocker far from a Grashof limit) never locks:

    >>> import mechtol
    >>> m = mechtol.Model("crank-rocker")
    >>> for name, value in (("g", 50.0), ("r", 10.0), ("p", 45.0), ("q", 30.0)):
    ...     _ = m.parameter(name, value, tol=0.3)
    >>> _ = m.input("theta", 90, unit="deg", sweep=(90, 450, 37))
    >>> _ = m.unknown("phi", 20, unit="deg"); _ = m.unknown("psi", 100, unit="deg")
    >>> _ = m.loop(["r @ theta", "p @ phi", "-q @ psi", "-g @ 0"])
    >>> r = lockup(mechtol.sweep(m), samples=500, seed=1)
    >>> r.locked, r.worst_position, r.first_order < 1e-100       # a margin of 15 against sigma 0.2
    (0, None, True)
    """
    if not isinstance(positions, Sweep):
        raise ArgumentError(f"lockup takes a Sweep (mechtol.sweep), got {type(positions).__name__}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ArgumentError(f"samples must be an integer >= 1, got {samples!r}")
    sw = positions
    model, c = sw.model, sw.model.compiled
    shape = closures(c)
    slack = None
    if shape.function is not None:
        slack = np.array([np.array(shape.function(sw.X, sw.U[k], sw.q[k]), dtype=float).ravel()
                          for k in range(len(sw))])
    extra = _refinement(sw, slack)
    everything = np.union1d(sw.values, extra) if extra.size else np.asarray(sw.values, dtype=float)
    if sw.values[-1] < sw.values[0]:
        everything = everything[::-1]
    picks = [int(k) for k in monte_carlo_at]
    if any(not 0 <= k < len(sw) for k in picks):
        raise ArgumentError(f"monte_carlo_at: positions are indices into the sweep's {len(sw)} positions, "
                            f"got {picks}")
    refs = _references(sw, everything)
    X = sample(model, samples, seed)
    kind = np.zeros(samples, dtype=np.int8)
    n = len(everything)
    failures = np.zeros(n, dtype=np.int64)
    # the Monte Carlo at the picked positions from the same solves: the grid position of each
    runs = GridRuns([sw.solution(k) for k in picks], samples, seed, ellipse_outputs=ellipse_outputs)
    where = {}
    for j, k in enumerate(picks):
        where.setdefault(int(np.flatnonzero(everything == sw.values[k])[0]), []).append(j)
    for cols, k, res in solve_grid(c, refs, X, progress):
        fresh = (kind[cols] == OK) & (res.status != OK)
        kind[cols] = np.where(fresh, res.status, kind[cols])
        failures[k] += int(np.count_nonzero(res.status != OK))
        for j in where.get(k, ()):
            runs.add(j, X[:, cols], res)
    base = Lockup(sw.input, samples, seed, 0, 0.0, (0.0, 1.0), {}, None, None, None, None, None, None,
                  everything, int(everything.size - len(sw)), runs=tuple(runs.runs()))
    base = _first_order(base, sw, shape, slack)
    return _summary(base, kind, failures, everything)


def _summary(r: Lockup, kind, failures, positions) -> Lockup:
    """``r`` with its Monte Carlo numbers from the samples' first failures and the failures per position."""
    locked = int(np.count_nonzero(kind != OK))
    p, lo, hi = wilson(locked, r.samples)
    counts = {STATUS[s]: int(np.count_nonzero(kind == s)) for s in range(1, len(STATUS))}
    worst = None
    if locked:      # where the most fail; of positions that tie (a zone every locking build fails in) the middle one
        order = np.argsort(positions)
        ties = positions[order][failures[order] == failures.max()]
        worst = float(ties[(ties.size - 1) // 2])
    r = replace(r, locked=locked, monte_carlo=p, monte_carlo_ci=(lo, hi), counts=counts, worst_position=worst,
                positions=positions, failures=failures, kind=kind)
    return replace(r, notes=_notes(r))


def _refinement(sw: Sweep, slack) -> np.ndarray:
    """Positions between the grid's near each dead point the nominal comes close to: about each local
    minimum of its smallest closure slack (else each local maximum of the condition number), a fine
    grid of REFINE points to either side and the vertex of the parabola through it and its neighbours."""
    values = np.asarray(sw.values, dtype=float)
    n = values.size
    if n < 3:
        return np.zeros(0)
    measure = slack.min(axis=1) if slack is not None and slack.size else -np.log(np.asarray(sw.condition, dtype=float))
    extra = []
    for k in range(n):
        left, right = measure[k - 1] if k else np.inf, measure[k + 1] if k < n - 1 else np.inf
        if not (measure[k] <= left and measure[k] <= right and (left > measure[k] or right > measure[k])):
            continue
        for j in (k - 1, k + 1):
            if 0 <= j < n:
                extra += list(values[k] + (values[j] - values[k]) * np.arange(1, REFINE + 1) / (REFINE + 1))
        if 0 < k < n - 1:
            h1, h2 = values[k] - values[k - 1], values[k + 1] - values[k]
            m0, m1, m2 = measure[k - 1], measure[k], measure[k + 1]
            denom = h2 * (m0 - m1) + h1 * (m2 - m1)
            if denom > 0:
                vertex = values[k] + 0.5 * (h2 * h2 * (m0 - m1) - h1 * h1 * (m2 - m1)) / denom
                if min(values[k - 1], values[k + 1]) < vertex < max(values[k - 1], values[k + 1]):
                    extra.append(vertex)
    extra = np.array(sorted(set(float(v) for v in extra) - set(values.tolist())))
    return extra


def _references(sw: Sweep, values: np.ndarray) -> list:
    """The batch references at every value: the sweep's own where it has the position, the others solved
    by a second sweep over them (on the same branch, from the same start)."""
    own = {float(v): k for k, v in enumerate(sw.values)}
    new = np.array([v for v in values if float(v) not in own])
    if sw.values[-1] < sw.values[0]:
        new = new[::-1] if new.size and new[0] < new[-1] else new
    more = {}
    if new.size:
        at, params = sw.held()
        grid = np.sort(new) if sw.values[-1] > sw.values[0] else np.sort(new)[::-1]
        extra = sweep(sw.model, sw.input, grid, at=at, parameters=params)
        more = {float(v): extra.solution(k) for k, v in enumerate(extra.values)}
    return [Reference.of(sw.solution(own[float(v)]) if float(v) in own else more[float(v)]) for v in values]


def _first_order(r: Lockup, sw: Sweep, shape: Closures, slack) -> Lockup:
    """``r`` with the first-order estimate: the smallest closure slack over the sweep, linearised where the
    nominal's is smallest (the vertex of its parabola between grid positions), and P(slack < 0)."""
    from scipy import special
    if shape.function is None:
        note = shape.reason or "every closure is linear: none can fail to close"
        return replace(r, first_order=None if shape.reason else 0.0, notes=(f"first order: {note}",))
    k, j = np.unravel_index(int(np.argmin(slack)), slack.shape)
    values = np.asarray(sw.values, dtype=float)
    at_value = float(values[k])
    if 0 < k < len(values) - 1:
        h1, h2 = values[k] - values[k - 1], values[k + 1] - values[k]
        m0, m1, m2 = slack[k - 1, j], slack[k, j], slack[k + 1, j]
        denom = h2 * (m0 - m1) + h1 * (m2 - m1)
        if denom > 0:
            vertex = values[k] + 0.5 * (h2 * h2 * (m0 - m1) - h1 * h1 * (m2 - m1)) / denom
            if min(values[k - 1], values[k + 1]) < vertex < max(values[k - 1], values[k + 1]):
                at_value = float(vertex)
    at, params = sw.held()
    position = solve(sw.model, at={**at, sw.input: at_value}, parameters=params) if at_value != values[k] \
        else sw.solution(int(k))
    c = sw.model.compiled
    lin = linearize(c, position.X, position.U, position.q)
    f = shape.function
    X, U, q = casadi.SX.sym("X", c.X.shape[0]), casadi.SX.sym("U", c.U.shape[0]), casadi.SX.sym("q", c.q.shape[0])
    s_j = f(X, U, q)[int(j)]
    grad = casadi.Function("slack_gradient", [X, U, q], [s_j, casadi.jacobian(s_j, X), casadi.jacobian(s_j, U)])
    value, gX, gU = (np.array(v, dtype=float) for v in grad(position.X, position.U, position.q))
    dU_dX = -np.linalg.solve(lin.B, lin.A) if lin.B.size else np.zeros((0, position.X.size))
    g = gX.ravel() + gU.ravel() @ dU_dX
    sigma = float(math.sqrt(max(g @ c.parameter_covariance @ g, 0.0)))
    s0 = float(value.ravel()[0])
    p = float(special.ndtr(-s0 / sigma)) if sigma > 0 else float(s0 < 0)
    return replace(r, first_order=p, slack=s0, slack_position=at_value, slack_sigma=sigma,
                   closure=shape.names[int(j)])


def _notes(r: Lockup) -> tuple:
    notes = [n for n in r.notes if n.startswith("first order:")]
    if r.first_order is not None and r.slack is not None:
        notes.append(f"first order: the smallest closure slack, {r.slack:.4g} with sigma {r.slack_sigma:.3g}, of "
                     f"{r.closure} at {r.input} = {r.slack_position:.6g}")
    if r.refined:
        notes.append(f"{r.refined} positions between the grid's, near the dead points the nominal comes close to")
    lo, hi = r.monte_carlo_ci
    if r.first_order is not None and r.locked and not lo <= r.first_order <= hi:
        notes.append(f"the first-order estimate {r.first_order:.4g} lies outside the Monte Carlo interval "
                     f"[{lo:.4g}, {hi:.4g}]: the closure slack is not linear over the tolerances")
    return tuple(dict.fromkeys(notes))
