"""The solver core: Newton with a residual check, continuation, the branch test, conditioning.

Everything that solves h(X, U; q) = 0 goes through here: the nominal solve and
the sweeps (:mod:`mechtol.solver.assembly`), the batched solves' retries
(:mod:`mechtol.solver.batch`) and the linearization the DLM differentiates
(:mod:`mechtol.analysis.dlm`). It works on a :class:`~mechtol.model.compiled.CompiledModel`
and imports none of the analyses.

- A solve counts only when the residual, scaled by the size of the terms of
  each equation, is below :data:`RTOL`, whatever the Newton solver reports
  (:func:`newton`): no number comes out of a solve that did not meet it.
- :func:`walk` continues a solution along a straight line in (X, q), predicting
  with the exact tangent and halving its step where Newton fails or would jump
  to another assembly branch (:func:`off_branch`).
- :func:`condition` measures how singular dh/dU is, made dimensionless; above
  :func:`condition_limit` a position is a toggle.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("stack")
>>> _ = m.parameter("a", 10.0); _ = m.unknown("gap", 1.0)
>>> _ = m.equation("gap = a - 4"); _ = m.output("gap", "gap")
>>> c = m.compiled
>>> U, residual, lin = newton(c, c.guess, c.nominal, c.input_values)
>>> U.tolist(), lin.B.tolist(), condition(lin)[0]
([6.0], [[1.0]], 1.0)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ConvergenceError, SingularError, Stuck, checkpoint, interrupted

__all__ = ["RTOL", "PRECISE", "COND_LIMIT", "COND_WARN", "Linearization", "linearize", "condition", "condition_limit",
           "null_unknowns", "newton", "involved_unknowns", "walk", "off_branch", "wrap_angle", "orientation",
           "MAX_MOTION", "SENSE_BLOCK"]

#: residual tolerance, relative to the size of the terms of each equation
RTOL = 1e-9
#: what a solve polishes to where it can (quadratic convergence: a step or two beyond RTOL)
PRECISE = 1e-4 * RTOL
#: dimensionless condition number of dh/dU (see :func:`condition`) above which a position
#: is singular: an exact toggle solved numerically gives about 1e7, a slider-crank
#: 0.01 deg away from its toggle 6e3, the Figure 4.1 mechanism at most 19 over its cycle
COND_LIMIT = 1e6
#: above this, sensitivities are reported with a warning
COND_WARN = 1e4
#: Newton steps of our own after CasADi's solver when its absolute stopping test came too early
REFINE_STEPS = 8
#: continuation: the smallest step, as a fraction of the path, before a walk gives up
MIN_STEP = 2.0**-20
#: continuation of a beam frame: a step across which its stability changes is at most this long (a
#: fraction of the walk)
CRITICAL_STEP = 2.0**-10
#: continuation of a beam frame: a step's prediction moves its displacements by at most this fraction of
#: their yardstick (a linkage's MAX_MOTION keeps a closure on its assembly; a frame has no closures, and
#: its stability, counted at every step, is what keeps it on its path: the whole walk in one step where
#: the frame is linear enough for Newton to take it)
FRAME_MOTION = 1.0
#: continuation: at most this many steps per walk (a walk creeping towards a limit stops)
MAX_STEPS = 400
#: continuation: a step moves no unknown further than this by its prediction: radians for an angle,
#: a fraction of its own magnitude for any other unknown (about 11 deg: far less than the distance
#: between two assemblies of a linkage away from its dead points)
MAX_MOTION = 0.2
#: closures of at most this many unknowns keep their assembly sense (a dyad has two, a triad six)
SENSE_BLOCK = 6


def wrap_angle(a):
    """Wrap radians to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


class Linearization(NamedTuple):
    """The linearization Function's outputs at one position, as numpy arrays (internal units).

    ``h`` and ``y`` are columns; A = dh/dX, B = dh/dU, C = dg/dX, D = dg/dU, Hq = dh/dq,
    Gq = dg/dq; ``size`` the size of the terms of each equation, the yardstick of its residual.
    Along a sweep every field gains a leading axis of positions.
    """

    h: np.ndarray
    y: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Hq: np.ndarray
    Gq: np.ndarray
    size: np.ndarray

    @property
    def scaled_residual(self) -> np.ndarray:
        """|h_i| over the size of the terms of equation i."""
        h, size = self.h.ravel(), self.size.ravel()
        with np.errstate(invalid="ignore", over="ignore"):     # a NaN residual fails the test that follows
            return np.abs(h) / (size + 1e-300) if h.size else h


def linearize(c, X, U, q) -> Linearization:
    """The linearization of compiled model ``c`` at (X, U, q)."""
    return Linearization(*(np.array(m, dtype=float) for m in c.linearization(X, U, q)))


def condition_limit(c) -> float:
    """The condition number of dh/dU above which a position of ``c``'s model is singular:
    the model's own ``condition_limit``, else :data:`COND_LIMIT`."""
    return c.model.condition_limit or COND_LIMIT


def condition(lin: Linearization) -> tuple[float, np.ndarray]:
    """Condition number of dh/dU made dimensionless, and its null direction.

    Each row is divided by the size of its equation's terms (``size`` of the linearization)
    and each column by its largest entry (a choice of unit for that unknown).
    Rows are not normalised by their own largest entry: that would hide a row
    that vanishes at a toggle.
    """
    B = lin.B
    if B.size == 0:
        return 1.0, np.zeros(0)
    size = lin.size.ravel()
    # a subnormal term size (a parameter of 1e-313) would overflow the row to inf:
    # such a row is scaled by its own largest entry instead
    normal = size >= np.finfo(float).tiny
    with np.errstate(over="ignore"):
        B = B / np.where(normal, size, 1.0)[:, None]
    bad = ~normal | ~np.all(np.isfinite(B), axis=1)
    if np.any(bad):
        raw = lin.B[bad]
        peak = np.max(np.abs(raw), axis=1, keepdims=True)
        B[bad] = raw / np.where(peak > 0, peak, 1.0)
    col = np.max(np.abs(B), axis=0, keepdims=True)
    B = B / np.where(col > 0, col, 1.0)
    _, s, vt = np.linalg.svd(B)
    cond = math.inf if s[-1] == 0 else float(s[0] / s[-1])
    return cond, vt[-1]


def null_unknowns(c, direction: np.ndarray) -> list[str]:
    """The unknowns that make up a null direction of dh/dU (entries within 0.3 of the largest)."""
    if direction.size == 0:
        return []
    big = np.abs(direction) >= 0.3 * np.max(np.abs(direction))
    return [n for n, b in zip(c.unknown_names, big) if b]


def singular_error(c, lin: Linearization, where: str, consequence: str) -> SingularError:
    """The error of a position where dh/dU is singular: its condition number and the unknowns of
    its null direction, with what cannot be had there (``consequence``)."""
    cond, null = condition(lin)
    involved = null_unknowns(c, null)
    return SingularError(f"dh/dU is singular at {where} (condition number {cond:.3g}): {consequence}; "
                         f"unknowns involved: {', '.join(involved)}", involved, cond)


def newton(c, U0, X, q, corrector: bool = False) -> tuple[np.ndarray, float, Linearization]:
    """One Newton solve from U0, residual-checked and with angles wrapped.

    Returns (U, scaled residual, linearization at U); raises ConvergenceError.

    ``corrector``: the continuation corrector (fewer iterations) instead of the full solve.
    """
    checkpoint()                     # every solve and continuation step: a swallowed Ctrl-C stops here
    if c.rootfinder is None:
        lin = linearize(c, X, U0, q)
        return U0, 0.0, lin
    solver = c.corrector if corrector else c.rootfinder
    try:
        U = np.array(solver(U0, np.concatenate([X, q])), dtype=float).ravel()
    except RuntimeError as err:  # NaN/Inf in an evaluation (sqrt of a negative, ...), or a Ctrl-C
        if interrupted(err):
            raise KeyboardInterrupt from None
        raise ConvergenceError(f"Newton failed: {str(err).splitlines()[-1]}") from None
    if not np.all(np.isfinite(U)):
        raise ConvergenceError("Newton returned a non-finite value")
    lin = linearize(c, X, U, q)
    res = lin.scaled_residual
    # CasADi stops on an absolute residual (and step): for a model in small units that can be
    # long before the relative check is met. Refine with the exact Jacobian while that helps,
    # aiming well below the check (quadratic convergence: a step or two more).
    for _ in range(REFINE_STEPS):
        if not np.all(np.isfinite(res)) or res.max() <= PRECISE:
            break
        try:
            step = np.linalg.solve(lin.B, lin.h.ravel())
        except np.linalg.LinAlgError:
            break
        trial = U - step
        lin_t = linearize(c, X, trial, q)
        res_t = lin_t.scaled_residual
        if not (np.all(np.isfinite(res_t)) and res_t.max() < res.max()):
            break
        U, lin, res = trial, lin_t, res_t
    if not np.all(np.isfinite(res)) or res.max() > RTOL:
        order = np.argsort(-np.nan_to_num(res, nan=np.inf))
        worst = [(c.names.equations[k], float(res[k])) for k in order[:3]]
        raise ConvergenceError("Newton did not bring the residual below tolerance", worst)
    if c.angle_unknowns.any():  # report angles wrapped, if the equations allow it
        W = U.copy()
        W[c.angle_unknowns] = wrap_angle(U[c.angle_unknowns])
        if not np.array_equal(W, U):
            lin_w = linearize(c, X, W, q)
            if lin_w.scaled_residual.max() <= RTOL:
                U, lin = W, lin_w
    return U, float(res.max()), lin


def involved_unknowns(c, B: np.ndarray, worst) -> list[str]:
    """Unknowns with the largest entries of dh/dU in the worst equations' rows."""
    names = []
    for eq, _ in worst:
        row = np.abs(B[c.names.equations.index(eq)])
        if row.size and row.max() > 0:
            for k in np.argsort(-row)[:2]:
                if row[k] > 0 and c.unknown_names[k] not in names:
                    names.append(c.unknown_names[k])
    return names


def orientation(c, B: np.ndarray) -> np.ndarray:
    """The assembly sense of each closure of ``c`` at a position: the sign (+1, -1; 0 where exactly
    singular) of the determinant of each diagonal block of dh/dU in its block triangular form
    (``CompiledModel.closures``): for a dyad of a linkage, which side of the
    line through its ends its middle joint lies on; det(dh/dU) is their product.

    A continuous path of regular positions keeps every sign: a sign that changes between two steps
    is a dead point crossed (the closure folds) or a jump to another assembly. A closure of more than
    :data:`SENSE_BLOCK` unknowns (a frame's equilibrium) is not a linkage's closure: its sign is given
    as 0, not checked (a frame's limit points and bifurcations are found by its own path).
    """
    B = np.asarray(B, dtype=float)
    out = np.zeros(len(c.closures))
    for k, (rows, cols) in enumerate(c.closures):
        if rows.size > SENSE_BLOCK:
            continue
        block = B[np.ix_(rows, cols)]
        if np.all(np.isfinite(block)):
            out[k] = np.sign(block[0, 0]) if block.size == 1 else np.linalg.slogdet(block)[0]
    return out


def _yardsticks(c, U: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """What a step's motion of each unknown is measured against, fixed for a walk at its start: a
    radian for an angle; for the other unknowns one yardstick per declared unit, the largest magnitude
    among the unknowns of that unit at the start, where the first tangent predicts them at the end of
    the path, and their declared guesses (c.u_reference): a slider's travel against the travels, a
    frame's displacements against the largest of them, never a quantity against its own value near 0;
    0 (not counted) for the unknowns' rates, which do not decide an assembly."""
    n = c.n_positions
    ref = np.zeros(U.shape[0])
    end = np.abs(U[:n] + tangent[:n]) if np.all(np.isfinite(tangent[:n])) else np.zeros(n)
    size = np.maximum(np.maximum(np.abs(U[:n]), end), c.u_reference[:n])
    units = np.array([str(u) for u in c.unknown_units[:n]], dtype=object)
    for unit in set(units[~c.angle_unknowns[:n]]):
        same = (units == unit) & ~c.angle_unknowns[:n]
        ref[:n][same] = size[same].max()
    ref[:n][c.angle_unknowns[:n]] = 1.0
    return ref


def _motion(tangent: np.ndarray, ref: np.ndarray) -> float:
    """How far the unknowns move per unit of the path parameter, predicted by the tangent: the largest
    |dU_j/ds| over its yardstick (``_yardsticks``; an unknown whose yardstick is 0 does not count)."""
    counted = ref > 0
    if not np.any(counted):
        return 0.0
    return float(np.max(np.abs(tangent[counted]) / ref[counted]))


def walk(c, Xa, qa, Xb, qb, U, res, lin: Linearization | None = None, inertia=None):
    """Continuation along the straight line (X, q) = (Xa, qa) + s ((Xb, qb) - (Xa, qa)), s: 0 -> 1.

    Starts from the assembled U at s = 0 (scaled residual ``res``; ``lin`` its
    linearization, if the caller has it). Each step predicts with the exact
    tangent dU/ds = -B^-1 (A dX/ds + Hq dq/ds), corrects with Newton, and is
    halved when Newton fails or lands on another branch. Returns U at s = 1, its
    residual and its linearization; raises :class:`~mechtol.errors.Stuck` otherwise.

    Invariants that make the branch test trustworthy whatever the length of the path:

    - a step moves no unknown further than :data:`MAX_MOTION` by its prediction (a radian for an
      angle, see ``_yardsticks``): the test of :func:`off_branch`, a correction small against the
      step, is then a test against a small step, never against the whole interval;
    - every closure keeps its assembly sense (:func:`orientation`) from one step to the next: a
      step across which one changes is refused, and a walk that cannot go on without changing one
      stops at the dead point (``Stuck.reason == "dead point"``);
    - with ``inertia`` (a beam frame's :class:`mechtol.solver.inertia.Counter`, called with dh/dU),
      a step across which the tangent stiffness's negative count changes is at most
      :data:`CRITICAL_STEP` long: the critical point lies inside it, and a longer step that lands
      on another branch with another count is refused (Newton from a long prediction may reach any
      equilibrium there); each change is recorded in ``inertia.changes``.
    """
    dX, dq = Xb - Xa, qb - qa
    s, step, tangent, cap = 0.0, 1.0, None, 1.0
    sense, flipped, ref = None, False, None
    # invariant: lin, when not None, is the linearization at (Xa + s dX, U, qa + s dq); sense its
    # orientation, the one every accepted step keeps
    for _ in range(MAX_STEPS):
        if s >= 1.0:
            return U, res, lin
        if tangent is None:  # once per position reached, not per attempted step
            if lin is None:
                lin = linearize(c, Xa + s * dX, U, qa + s * dq)
            if sense is None:
                sense = orientation(c, lin.B)
            if inertia is not None and inertia.negative is None:
                inertia.negative = inertia(lin.B)
            try:
                tangent = -np.linalg.solve(lin.B, lin.A @ dX + lin.Hq @ dq) if U.size else U
            except np.linalg.LinAlgError:
                tangent = np.full_like(U, np.nan)
            if ref is None:
                ref = _yardsticks(c, U, tangent)
            motion = _motion(tangent, ref) if np.all(np.isfinite(tangent)) else 0.0
            cap = (FRAME_MOTION if inertia is not None else MAX_MOTION) / motion if motion > 0 else 1.0
            step = min(step, cap)
        trial = min(1.0, s + step)
        ok = bool(np.all(np.isfinite(tangent)))
        flip = False
        if ok:
            U_pred = U + tangent * (trial - s)
            try:
                U_new, res_new, lin_new = newton(c, U_pred, Xa + trial * dX, qa + trial * dq, corrector=True)
            except ConvergenceError:
                ok = False
            else:
                ok = not off_branch(c, U_new[:, None], U_pred[:, None], U)[0]
                if ok:
                    new_sense = orientation(c, lin_new.B)
                    flip = bool(np.any((new_sense != sense) & (sense != 0) & (new_sense != 0)))
                    ok = not flip
                if ok and inertia is not None:
                    negative = inertia(lin_new.B)
                    ok = negative == inertia.negative or trial - s <= CRITICAL_STEP
                    if ok and negative != inertia.negative:
                        inertia.changes.append((s, trial, inertia.negative, negative))
                        inertia.negative = negative
        if ok:
            U, res, s, tangent, lin = U_new, res_new, trial, None, lin_new
            sense = np.where(sense == 0, new_sense, sense)
            step *= 2.0
            flipped = False
            continue
        flipped = flip or flipped
        step /= 2.0
        if step < MIN_STEP:
            break
    if s >= 1.0:
        return U, res, lin
    X, q = Xa + s * dX, qa + s * dq
    cond, null = condition(lin if lin is not None else linearize(c, X, U, q))
    raise Stuck(s, U, X, q, cond, null_unknowns(c, null), reason="dead point" if flipped else "")


def off_branch(c, U, U_pred, U_ref) -> np.ndarray:
    """Columns of U far from their prediction U_pred against the stride U_pred - U_ref.

    The branch test of continuation and of the batch solver: Newton's correction of
    the prediction must be small against the step itself, angles compared wrapped
    (Newton may return an angle off by 360 deg). U, U_pred: (n_unknowns, N); U_ref
    (n_unknowns,) or the same shape.
    """
    if U.shape[0] == 0:
        return np.zeros(U.shape[1], dtype=bool)
    U_ref = np.asarray(U_ref, dtype=float).reshape(U.shape[0], -1)

    def delta(a, b):
        d = a - b
        d[c.angle_unknowns] = wrap_angle(d[c.angle_unknowns])
        return np.abs(d) / (1.0 + np.abs(b))

    correction = np.max(delta(U, U_pred), axis=0)
    stride = np.max(delta(U_pred, U_ref), axis=0)
    return correction > np.maximum(0.5 * stride, 1e-3)
