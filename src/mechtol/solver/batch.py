"""Batched nonlinear solves: many parameter sets at once, every column checked and classified.

Vertex enumeration, Monte Carlo and the starts of the optimisation solve
h(X_k, U_k; q_k) = 0 for thousands of columns X_k. The work per column is one
compiled function (:class:`BatchSolver`): a Newton step from a start U, then, at
its result, the scaled residual, a finiteness check and the branch test, mapped
over chunks of columns and evaluated through ``casadi.Function.buffer`` (CasADi's names are plain: it publishes no inventory).

1. **The first pass** starts every column from the DLM's linear prediction
   U_lin = U_ref + dU/dX (X - X_ref), so one step brings a typical column below
   the tolerance; more steps (up to :data:`NEWTON_PASSES`) are taken while the
   residual keeps falling. A column is solved when its residual, scaled by the
   size of the terms of each equation at the reference, is below the tolerance
   (:data:`mechtol.solver.newton.RTOL` unless asked otherwise); it is on the reference's
   branch when Newton's correction of the prediction is small against the
   prediction's own stride (the test of :func:`mechtol.solver.newton.off_branch`).
2. **The columns that fail** are continued together: every one walks from the
   reference design towards its own along X(s) = X_ref + s (X - X_ref), by
   bisection on s with a secant predictor (the exact tangent at s = 0), each trial
   one batched call over the columns still walking (in the compiled code where it can be had: each
   column's walk in a lane of the vectorised step, :mod:`mechtol.solver.kernels`). A column that reaches s = 1
   is recovered; one whose bracket closes below 1 cannot be assembled on the
   reference's branch with its dimensions (``no_assembly``), and the fraction of
   the way it got is kept (``reached``): the assembly boundary along its path.

Every column ends with a status: ``ok``, ``not_converged`` or ``branch_jump``
(these two only without retry), or ``no_assembly``. Nothing is dropped and
nothing is left unclassified; a failed column's U and y are NaN.

Columns may belong to different references (positions of a sweep, stacked into
the same calls, :func:`solve_stacked`); a column's numbers never depend on the
other columns of its call.

Examples
--------
>>> import numpy as np, mechtol
>>> m = mechtol.Model("stack")
>>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.unknown("gap", 1.0)
>>> _ = m.equation("gap = a - 4"); _ = m.output("gap", "gap")
>>> ref = mechtol.solve(m)
>>> result = solve_many(ref, np.array([[9.0, 10.0, 11.5]]))
>>> result.y.ravel().tolist(), result.counts()["ok"]
([5.0, 6.0, 7.5], 3)
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi
import numpy as np

from ..errors import ArgumentError, ConvergenceError
from ..solver_options import cache_dir
from ..tables import summarized
from .kernels import WIDTH, VectorStep, cached_library, compiler
from .newton import RTOL, SENSE_BLOCK, linearize, orientation, singular_error

__all__ = ["BatchSolver", "BatchResult", "Reference", "batch_solver", "solve_many", "solve_stacked", "STATUS",
           "sensed_closures", "SENSE_BLOCK",
           "NEWTON_PASSES", "cache_dir", "compiler", "COMPILE_THRESHOLD"]

logger = logging.getLogger(__name__)

#: status codes of a column
STATUS = ("ok", "not_converged", "branch_jump", "no_assembly")
OK, NOT_CONVERGED, BRANCH_JUMP, NO_ASSEMBLY = range(4)

#: Newton steps a column may take in one solve (each one a batched pass over the columns still
#: short of the tolerance whose residual the last step cut by PROGRESS at least), and in one
#: trial of continuation (from a prediction close by: more steps mean the trial is too long)
NEWTON_PASSES = 6
CONTINUATION_PASSES = 3
PROGRESS = 0.25
#: continuation: the bisection on s closes a bracket this narrow (the assembly boundary is found
#: to within about it), and this much narrower where the only failure known is the column's own
#: design close by (whether the design itself assembles is decided there)
BRACKET = 2.0**-5
BRACKET_AT_END = 2.0**-12
#: continuation: a bracket within this of s = 1 is closed to BRACKET_AT_END
NEAR_END = 2.0**-4
#: continuation: at most this many trials per column (a guard; bisection needs about 20)
MAX_TRIALS = 200

#: batches of at least this many columns (one Monte Carlo block) compile the solver when it is
#: not compiled yet (~0.5 s once per model and machine); once it is, every batch uses it
COMPILE_THRESHOLD = 8192
#: the compiled step is generated for this many columns and mapped over as many groups as a
#: call needs (at most MAX_GROUPS a call); interpreted calls take INTERPRETED_WIDTH columns
GROUP = 256
MAX_GROUPS = 32
INTERPRETED_WIDTH = 4096
#: C compiler flags: -ffp-contract=off keeps the compiled arithmetic that of the interpreter (no
#: fused multiply-adds); -fno-math-errno lets sin and cos of one angle share a sincos call and
#: sqrt be one instruction (libm's same results, bit for bit; measured ~5 % faster; -O3 against
#: -O2: within the noise)
CFLAGS = ("-O3", "-fno-math-errno", "-shared", "-fPIC", "-ffp-contract=off")
#: unknowns up to this many: the Newton step's linear solve is written out in the graph (symbolic
#: QR, straight-line code); more: CasADi's sparse QR
INLINE_SOLVE = 16


def _build_library(function: casadi.Function) -> casadi.Function | None:
    """``function`` as generated C, compiled once and cached on disk by the code's content
    (:func:`mechtol.solver.kernels.cached_library`: checked before it is loaded), or None."""
    with tempfile.TemporaryDirectory() as tmp:
        name = function.name()
        generator = casadi.CodeGenerator(f"{name}.c", {"with_header": False})
        generator.add(function)
        generator.generate(tmp + os.sep)
        code = (Path(tmp) / f"{name}.c").read_bytes()
    library = cached_library(name, code, CFLAGS)
    return None if library is None else casadi.external(name, str(library))


class BatchSolver:
    """One Newton step with its checks, for many columns at once: compiled, mapped, through buffers.

    For each column (internal units) it takes X, q, a start U, the prediction U_pred the branch
    test compares with, the reference U_ref that prediction strode from, and the inverse term
    sizes ``scale`` of the equations, and returns

    - ``U``: U - B^-1 h, one Newton step;
    - ``y``: the outputs there;
    - ``check``: four rows, the scaled residual max|h_i scale_i| at the start and at U, the sum
      |h| + |y| at U (not finite: a failed evaluation; a maximum would hide a NaN), and the
      branch flag (1: U is far from U_pred against the stride U_pred - U_ref, or a closure's
      determinant at U has the sign opposite to the reference's ``sense``: the other assembly).

    The step is generated as C for :data:`GROUP` columns, compiled once (cached on disk) and
    mapped over as many groups as a call needs, split across ``threads``; without a compiler
    it runs interpreted.

    Parameters
    ----------
    compiled : CompiledModel
    threads : int, optional
        Threads of the compiled map ($MECHTOL_THREADS, else the cores, at most 8).
    """

    def __init__(self, compiled, threads: int | None = None):
        self.compiled = compiled
        if threads is None:
            threads = int(os.environ.get("MECHTOL_THREADS") or min(os.cpu_count() or 1, 8))
        self.threads = max(1, threads)
        self._library: casadi.Function | bool | None = None   # None: not tried yet; False: unavailable
        self._step = _step_function(compiled)
        self._evaluators: dict = {}
        self._vector_step: VectorStep | bool | None = None    # None: not tried yet; False: unavailable

    def _vector(self) -> VectorStep | None:
        """The vectorised step (:mod:`mechtol.solver.kernels`), built or loaded on first use; None
        where it cannot be had (the scalar paths serve)."""
        if self._vector_step is None:
            built = VectorStep.build(self._step, self.threads) if self._step.is_a("SXFunction") else None
            self._vector_step = built or False
        return self._vector_step or None

    def _vector_call(self, vector, columns, shared, N, passes=None):
        """The step over N columns by the vectorised code (``passes``: Newton's passes, as
        :class:`~mechtol.solver.kernels.VectorStep` takes them): padded to whole
        blocks with a valid column, so that every column goes through the same vector code wherever it sits."""
        n = -(-N // WIDTH) * WIDTH
        ins = []
        for src, one in zip(columns, shared):
            a = np.asarray(src, dtype=float)
            if one:
                ins.append(np.ascontiguousarray(a))
            elif n == N and a.flags.f_contiguous:
                ins.append(a)
            else:
                b = np.empty((a.shape[0], n), order="F")
                b[:, :N] = a
                b[:, N:] = a[:, :1]
                ins.append(b)
        outs = [np.empty((self._step.size1_out(k), n), order="F") for k in range(self._step.n_out())]
        vector(n, ins, outs, passes)
        return tuple(o[:, :N] for o in outs)

    def _compiled_group(self):
        """The compiled step of GROUP columns (built or loaded on first use), or None."""
        if self._library is None:
            library = _build_library(self._step.map(GROUP))
            self._library = False if library is None else library
        return self._library or None

    def _evaluator(self, groups: int, compiled: bool):
        """The step mapped over ``groups`` x GROUP columns (compiled) or that many columns
        (interpreted), with its bound buffers: built once per size."""
        key = (compiled, groups)
        if key not in self._evaluators:
            if compiled:
                mapped, width = self._library.map(groups, "thread", min(self.threads, groups)), groups * GROUP
            else:
                mapped, width = self._step.map(groups), groups
            buf, run = mapped.buffer()
            ins, outs = [], []
            for k in range(self._step.n_in()):
                a = np.zeros((self._step.size1_in(k), width), order="F")
                if a.size:
                    buf.set_arg(k, memoryview(a.reshape(-1, order="F")))
                ins.append(a)
            for k in range(self._step.n_out()):
                a = np.zeros((self._step.size1_out(k), width), order="F")
                if a.size:
                    buf.set_res(k, memoryview(a.reshape(-1, order="F")))
                outs.append(a)
            self._evaluators[key] = (run, buf, ins, outs, width)
        return self._evaluators[key]

    def __call__(self, X, q, U, U_pred, U_ref, scale, sense):
        """One step for every column; returns (U, y, check), one column per column of X.

        ``q``, ``U_ref``, ``scale`` and ``sense`` (the reference's assembly sense of each closure of
        :func:`sensed_closures`, 0: not checked) may be single vectors (shared by every column) or one
        column each; the rest one column each. Column-major (Fortran-ordered) arrays are read
        and written in place, without a copy. Nothing is decided here: see :func:`solve_stacked`.
        """
        X = np.asarray(X, dtype=float)
        N = X.shape[1]
        columns = [X, q, U, U_pred, U_ref, scale, sense]
        shared = [np.ndim(a) == 1 for a in columns]
        # every call runs vectorised where that code can be had (built once per model, ~0.3 s for the
        # four-bar, then cached on disk; shared inputs by a zero stride): a column's numbers never depend on the other
        # columns of its call, nor on the calls before it; else the scalar step, compiled or not
        if N and compiler() is not None:
            vector = self._vector()
            if vector is not None:
                return self._vector_call(vector, columns, shared, N)
        compiled = self._library is not False and (self._library is not None or N >= COMPILE_THRESHOLD) \
            and self._compiled_group() is not None
        results = [np.empty((self._step.size1_out(k), N), order="F") for k in range(self._step.n_out())]
        # calls of at most MAX_GROUPS groups; a shorter one (the rest, a small batch) is rounded
        # up to a power of two of groups, so that a few sizes of evaluator serve every call
        full = MAX_GROUPS * GROUP if compiled else INTERPRETED_WIDTH
        for start in range(0, N, full):
            stop = min(N, start + full)
            k = stop - start
            need = -(-k // GROUP) if compiled else k
            run, buf, ins, outs, width = self._evaluator(1 << max(0, int(need - 1).bit_length()), compiled)
            whole = k == width
            for i, (dest, src, one) in enumerate(zip(ins, columns, shared)):
                if not dest.size:
                    continue
                if one:
                    dest[:, :] = np.asarray(src, dtype=float)[:, None]
                    buf.set_arg(i, memoryview(dest.reshape(-1, order="F")))
                elif whole and src[:, start:stop].flags.f_contiguous:   # read in place
                    buf.set_arg(i, memoryview(src[:, start:stop].reshape(-1, order="F")))
                else:
                    dest[:, :k] = src[:, start:stop]
                    dest[:, k:] = src[:, start:start + 1]    # pad with a valid column
                    buf.set_arg(i, memoryview(dest.reshape(-1, order="F")))
            for i, (o, r) in enumerate(zip(outs, results)):
                if o.size:
                    buf.set_res(i, memoryview((r[:, start:stop] if whole else o).reshape(-1, order="F")))
            run()
            if buf.ret() != 0:
                raise ConvergenceError(f"the batched CasADi evaluation failed (return code {buf.ret()})")
            if not whole:
                for r, o in zip(results, outs):
                    r[:, start:stop] = o[:, :k]
        return tuple(results)


def sensed_closures(c) -> list[int]:
    """The closures (``CompiledModel.closures``) whose assembly sense every
    column's solution must share with its reference: those of at most
    :data:`mechtol.solver.newton.SENSE_BLOCK` unknowns (a dyad is two; a larger block, a frame's, has no
    assembly to flip, and a costly determinant)."""
    return [k for k, (rows, _) in enumerate(c.closures) if rows.size <= SENSE_BLOCK]


def _step_function(c) -> casadi.Function:
    """The per-column step of :class:`BatchSolver` as one CasADi Function (see its docstring)."""
    n_u, n_p, n_q = c.U.shape[0], c.X.shape[0], c.q.shape[0]
    h_B = casadi.Function("h_B", [c.X, c.U, c.q], [c.h, casadi.jacobian(c.h, c.U)])
    sensed = sensed_closures(c)
    J = casadi.jacobian(c.h, c.U) if n_u else None
    dets = [casadi.det(J[list(c.closures[k][0]), list(c.closures[k][1])]) for k in sensed]
    h_y = casadi.Function("h_y", [c.X, c.U, c.q], [c.h, c.y, casadi.vertcat(*dets) if dets else casadi.SX(0, 1)])
    Sym = casadi.SX if n_u <= INLINE_SOLVE else casadi.MX
    X, q, U, U_pred, U_ref = (Sym.sym(n, k) for n, k in (("X", n_p), ("q", n_q), ("U", n_u), ("U_pred", n_u),
                                                         ("U_ref", n_u)))
    scale = Sym.sym("scale", c.h.shape[0])
    sense = Sym.sym("sense", len(sensed))
    h0, B0 = h_B(X, U, q)
    if n_u:
        step = casadi.solve(B0, h0) if Sym is casadi.SX else casadi.solve(B0, h0, "qr")
        U1 = U - step
    else:
        U1 = U
    h1, y, det1 = h_y(X, U1, q)
    res0 = casadi.mmax(casadi.fabs(h0 * scale)) if n_u else Sym(0)
    res1 = casadi.mmax(casadi.fabs(h1 * scale)) if n_u else Sym(0)
    total = casadi.sum1(casadi.fabs(h1)) + casadi.sum1(casadi.fabs(y))
    jump = _distance(c, U1, U_pred) > casadi.fmax(0.5 * _distance(c, U_pred, U_ref), 1e-3) if n_u else Sym(0)
    if sensed:       # a closure whose determinant has the sign opposite to its reference's: the other assembly
        jump = casadi.fmax(jump, casadi.mmax(det1 * sense < 0))
    return casadi.Function("newton_column", [X, q, U, U_pred, U_ref, scale, sense],
                           [U1, y, casadi.vertcat(res0, res1, total, jump)],
                           ["X", "q", "U", "U_pred", "U_ref", "scale", "sense"], ["U_next", "y", "check"])


def _distance(c, a, b):
    """max_i |a_i - b_i| / (1 + |b_i|), angles compared wrapped (the measure of ``off_branch``)."""
    d = a - b
    parts = []
    for i in range(c.U.shape[0]):
        di = d[i]
        if c.angle_unknowns[i]:             # to [-pi, pi): only its size counts
            di = di - 2 * math.pi * casadi.floor((di + math.pi) / (2 * math.pi))
        parts.append(casadi.fabs(di) / (1 + casadi.fabs(b[i])))
    return casadi.mmax(casadi.vertcat(*parts))


def batch_solver(compiled) -> BatchSolver:
    """The :class:`BatchSolver` of a compiled model: built on first use, then reused."""
    return compiled.memo("batch solver", lambda: BatchSolver(compiled))


@summarized
@dataclass(frozen=True)
class Reference:
    """What a batch's columns are solved about: a solution's X, U and q, dU/dX there, and the
    inverse sizes of its equations' terms (the yardstick of every column's residual)."""

    X: np.ndarray
    U: np.ndarray
    q: np.ndarray
    dU_dX: np.ndarray
    scale: np.ndarray
    #: the assembly sense of each closure of :func:`sensed_closures` here (+1, -1; 0 where singular)
    sense: np.ndarray

    @classmethod
    def of(cls, solution) -> Reference:
        """The reference at an assembled ``solution``.

        Raises
        ------
        SingularError
            dh/dU is exactly singular there (a toggle): there is no linear prediction.
        """
        c = solution.model.compiled
        lin = linearize(c, solution.X, solution.U, solution.q)
        try:
            dU_dX = -np.linalg.solve(lin.B, lin.A) if lin.B.size else np.zeros((0, solution.X.size))
        except np.linalg.LinAlgError:
            raise singular_error(c, lin, f"the reference {c.format_at(solution.q)}",
                                 "a batch cannot be predicted from a toggle position") from None
        # the sizes move by about the relative tolerances across samples: a sound yardstick, unless
        # an equation's terms all vanish at the reference (a loop's y at a dead centre, every term
        # 0) and are of the tolerances' size in the samples: then the terms' reach over the
        # tolerance box, |A| t + |B| |dU/dX| t, is the yardstick
        reach = np.asarray(c.tol, dtype=float).copy()
        for b in c.blocks:
            reach[list(b.columns)] = b.radius
        spread = np.abs(lin.A) @ reach + (np.abs(lin.B) @ (np.abs(dU_dX) @ reach) if lin.B.size else 0.0)
        size = np.maximum(lin.size.ravel(), spread.ravel())
        sense = orientation(c, lin.B)[sensed_closures(c)] if lin.B.size else np.zeros(0)
        return cls(solution.X, solution.U, solution.q, dU_dX, 1.0 / (size + 1e-300), sense)

    def predict(self, X: np.ndarray, rows=None) -> np.ndarray:
        """The linear prediction U_ref + dU/dX (X - X_ref) of every column of X; ``rows``: the only rows
        of X that differ from X_ref (Monte Carlo's drawn parameters), the others left out of the product."""
        if rows is None:
            return self.U[:, None] + self.dU_dX @ (X - self.X[:, None])
        return self.U[:, None] + self.dU_dX[:, rows] @ (X[rows] - self.X[rows, None])


@summarized
@dataclass(frozen=True)
class BatchResult:
    """Solutions of many columns, internal units, with the status of each.

    ``U``, ``y`` hold NaN where ``status`` is not ok: a failed solve never produces a
    number. ``reached``: for a ``no_assembly`` column, the fraction s of the way from the
    reference's design to its own where continuation could go no further (NaN for the
    others). ``retried``: the columns recovered by continuation, by their first-pass kind.
    """

    U: np.ndarray
    y: np.ndarray
    status: np.ndarray
    retried: dict
    reached: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.status == OK

    def counts(self) -> dict[str, int]:
        """Number of columns of each status."""
        return {name: int(np.count_nonzero(self.status == k)) for k, name in enumerate(STATUS)}

    def failed(self) -> dict[str, int]:
        """Number of columns of each failure kind (``ok`` left out)."""
        return {k: v for k, v in self.counts().items() if k != "ok"}


def solve_many(reference, X: np.ndarray, *legacy, retry: bool = True, tol: float = RTOL) -> BatchResult:
    """Solve the reference's model for every column of X (internal units) at the reference's inputs.

    ``reference`` is a :class:`~mechtol.solver.assembly.Solution`; columns start from its linear
    prediction, are checked (residual below ``tol``, branch) and, where they fail and
    ``retry``, continued from its design (see the module docstring). (The first API's
    ``solve_many(model, reference, X)`` is accepted too.)
    """
    if legacy:                      # solve_many(model, reference, X)
        reference, X = X, legacy[0]
    return solve_stacked(reference.model.compiled, [(Reference.of(reference), X)], retry=retry, tol=tol)[0]


def solve_stacked(c, parts: Sequence[tuple[Reference, np.ndarray]], *, retry: bool = True,
                  tol: float = RTOL, drawn=None, stacked: np.ndarray | None = None) -> list[BatchResult]:
    """Solve the columns of several references in the same batched calls: one BatchResult per part.

    ``parts`` pairs a :class:`Reference` (a position) with its columns X (n_parameters x N_part);
    ``drawn``: the only rows of X that differ from the references' (Monte Carlo's: ``c.varied`` and the
    blocks' columns), which the linear prediction then takes alone. ``stacked``: the parts' columns
    side by side in one column-major float array (each part's X a view of its columns), read in place.
    """
    solver = batch_solver(c)
    sizes = [np.shape(X)[1] for _, X in parts]
    N = sum(sizes)
    if stacked is not None and (stacked.shape != (c.X.shape[0], N) or stacked.dtype != float
                                or not stacked.flags.f_contiguous):
        raise ArgumentError(f"stacked: a column-major float array of {c.X.shape[0]} x {N} is needed")
    if stacked is None and len(parts) == 1 and isinstance(parts[0][1], np.ndarray) and parts[0][1].dtype == float \
            and parts[0][1].flags.f_contiguous:
        stacked = parts[0][1]            # one part: read in place too
    in_place = stacked is not None
    X = stacked if in_place else np.empty((c.X.shape[0], N), order="F")
    U_lin = np.empty((c.U.shape[0], N), order="F")
    bounds = np.cumsum([0, *sizes])
    for (ref, Xp), start, stop in zip(parts, bounds[:-1], bounds[1:]):
        if not in_place:
            X[:, start:stop] = Xp
        U_lin[:, start:stop] = ref.predict(X[:, start:stop], drawn)
    refs = [ref for ref, _ in parts]
    # a reference vector the same for every part is shared by every column (a sweep's design)
    X_ref, U_ref, q, scale, sense = (_per_column(refs, field, sizes, bounds)
                                     for field in ("X", "U", "q", "scale", "sense"))
    U, y, good, jump = _newton(solver, X, q, U_lin, U_lin, U_ref, scale, sense, tol)
    status = np.where(good, OK, np.where(jump, BRANCH_JUMP, NOT_CONVERGED)).astype(np.int8)
    recovered = np.full(X.shape[1], -1, dtype=np.int8)     # the first-pass kind of a recovered column
    reached = np.full(X.shape[1], np.nan)
    bad = np.flatnonzero(status != OK)
    # an explicit model (no unknowns) has nothing to continue: a column that failed there is a
    # non-finite output, counted not_converged
    if retry and bad.size and c.U.shape[0]:
        U_c, y_c, ok_c, reached_c = _continue(solver, _take(X, bad), _take(q, bad), _take(X_ref, bad),
                                               _take(U_ref, bad), _take(U_lin, bad), _take(scale, bad),
                                               _take(sense, bad), tol)
        # a first-pass jump that continuation lands on again was on the branch all the same
        same = np.zeros(bad.size, dtype=bool)
        again = np.flatnonzero(ok_c & (status[bad] == BRANCH_JUMP))
        if again.size:
            d = _wrapped(c, U_c[:, again] - _take(U, bad[again]))
            same[again] = np.all(np.abs(d) <= 1e-7 * (1 + np.abs(U_c[:, again]).max(axis=0)), axis=0)
        take = ok_c & ~same
        recovered[bad[take]] = status[bad[take]]
        _put(U, bad[take], U_c[:, take])
        _put(y, bad[take], y_c[:, take])
        status[bad[ok_c]] = OK
        status[bad[~ok_c]] = NO_ASSEMBLY
        reached[bad[~ok_c]] = reached_c[~ok_c]
    failed = np.flatnonzero(status != OK)
    _put(U, failed, np.full((U.shape[0], failed.size), np.nan))
    _put(y, failed, np.full((y.shape[0], failed.size), np.nan))
    results, start = [], 0
    for n in sizes:
        part = slice(start, start + n)
        counts = {STATUS[k]: int(np.count_nonzero(recovered[part] == k)) for k in (NOT_CONVERGED, BRANCH_JUMP)}
        results.append(BatchResult(U[:, part], y[:, part], status[part], counts, reached[part]))
        start += n
    return results


def _per_column(refs, field, sizes, bounds):
    """A reference vector of each part, one column per column (or the vector itself, if all agree)."""
    vectors = [getattr(ref, field) for ref in refs]
    if all(np.array_equal(v, vectors[0]) for v in vectors[1:]):
        return vectors[0]
    out = np.empty((vectors[0].size, bounds[-1]), order="F")
    for v, start, stop in zip(vectors, bounds[:-1], bounds[1:]):
        out[:, start:stop] = v[:, None]
    return out


def _take(a, idx):
    """Columns idx of a per-column array, column-major (a shared vector as it is)."""
    return a if np.ndim(a) == 1 else a.T[idx].T


def _put(a, idx, values):
    """a[:, idx] = values, for column-major arrays."""
    a.T[idx] = values.T


def _fortran(a):
    """A per-column array in column-major order (the batch solver reads it in place); a vector as it is."""
    return np.asfortranarray(a, dtype=float) if np.ndim(a) == 2 else np.asarray(a, dtype=float)


def _wrapped(c, d):
    """Differences of unknowns with the angles wrapped to (-pi, pi]."""
    d = np.array(d, dtype=float)
    d[c.angle_unknowns] = np.pi - np.mod(np.pi - d[c.angle_unknowns], 2.0 * np.pi)
    return d


def _newton(solver, X, q, U0, U_pred, U_ref, scale, sense, tol, passes=NEWTON_PASSES):
    """Newton steps for every column from U0 until its scaled residual is below ``tol``.

    A column takes another step (a batched pass over those that need one; in the compiled code,
    block by block, where the vectorised step has it) while its last
    step cut its residual by :data:`PROGRESS` at least (Newton's quadratic convergence does
    far better once it is close), at most ``passes`` steps in all. Returns (U, y, solved:
    converged, finite and on the branch, jump: converged on another branch).
    """
    columns = [X, q, U0, U_pred, U_ref, scale, sense]
    vector = solver._vector() if X.shape[1] and compiler() is not None else None
    if vector is not None and vector.newton is not None:
        # every pass in the compiled code, block by block: the loop below's tests in C, the same bits,
        # without its gathers and scatters of the columns still short of the tolerance
        U, y, check = solver._vector_call(vector, columns, [np.ndim(a) == 1 for a in columns], X.shape[1],
                                          (tol, PROGRESS, passes))
        passes = 1
    else:
        U, y, check = solver(*columns)
    todo = np.flatnonzero(~(check[1] <= tol) & (check[1] < PROGRESS * check[0]) & np.isfinite(check[2]))
    for _ in range(passes - 1):
        if not todo.size:
            break
        U_k, y_k, check_k = solver(_take(X, todo), _take(q, todo), _take(U, todo), _take(U_pred, todo),
                                   _take(U_ref, todo), _take(scale, todo), _take(sense, todo))
        _put(U, todo, U_k)
        _put(y, todo, y_k)
        check[:, todo] = check_k
        todo = todo[~(check_k[1] <= tol) & (check_k[1] < PROGRESS * check_k[0]) & np.isfinite(check_k[2])]
    converged = (check[1] <= tol) & np.isfinite(check[2])
    jump = converged & (check[3] > 0.5)
    return U, y, converged & ~jump, jump


def _continue(solver, X, q, X_ref, U_ref, U_lin, scale, sense, tol):
    """Continuation of failed columns from the reference design to their own (:func:`_walk`): by the compiled
    walk where the vectorised step has it (each column's bisection in a lane of the vector code, no
    per-trial bookkeeping in numpy; the same arithmetic in the same order, so the same bits: tested),
    else by numpy, all columns' trials at once. Returns (U, y, ok, reached)."""
    vector = solver._vector() if compiler() is not None else None
    if vector is None or vector.walker is None:
        return _walk(solver, X, q, X_ref, U_ref, U_lin, scale, sense, tol)
    n_u, n = U_lin.shape
    U = np.full((n_u, n), np.nan, order="F")
    y = np.full((solver._step.size1_out(1), n), np.nan, order="F")
    reached, ok = np.empty(n), np.zeros(n, dtype=np.int8)
    params = (tol, PROGRESS, BRACKET, BRACKET_AT_END, NEAR_END, CONTINUATION_PASSES, MAX_TRIALS)
    vector.walk([_fortran(a) for a in (X, q, X_ref, U_ref, U_lin, scale, sense)], np.array(params, dtype=float),
                [U, y, reached, ok])
    return U, y, ok.astype(bool), reached


def _walk(solver, X, q, X_ref, U_ref, U_lin, scale, sense, tol):
    """Continuation of failed columns from the reference design to their own, all at once.

    Along X(s) = X_ref + s (X - X_ref) each column keeps the last assembled point s_ok (with
    its U, and the one before it for the secant) and the nearest point known not to solve,
    s_bad (at first 1: the column's own design, which the first pass could not solve). Each
    trial goes to the middle of [s_ok, s_bad], or nearer where the last trial was too long,
    predicts U there (the exact tangent U_lin - U_ref at s = 0, then the secant through the
    last two points), takes Newton steps and keeps the result if it solved on the branch.

    - Newton does not converge at t: t becomes s_bad (beyond the assembly boundary, as far as
      is known).
    - Newton converges on another branch at t: the equations do solve there (the prediction
      overshot, near a boundary typically onto the mirror branch), so s_bad stays and the next
      trial goes halfway to t.
    - A bracket narrower than :data:`BRACKET` (:data:`BRACKET_AT_END` where the only known
      failure is the column's own design, close by) is tried once more at s_bad from close by:
      a success means that failure came from too far (towards the design again); a failure ends
      the walk, no_assembly at s_ok.

    Returns (U, y, ok, reached) for the columns.
    """
    n_u, n = U_lin.shape
    U_ref = np.asfortranarray(np.broadcast_to(np.asarray(U_ref, dtype=float).reshape(n_u, -1), (n_u, n)))
    shared = np.ndim(X_ref) == 1                 # one reference design for every column
    X_ref = np.asarray(X_ref, dtype=float)[:, None] if shared else X_ref
    dX = np.asfortranarray(X - X_ref)
    tangent = np.asfortranarray(U_lin - U_ref)
    s_ok, s_prev, s_bad = np.zeros(n), np.zeros(n), np.ones(n)
    reach = np.full(n, np.nan)       # where the last trial was too long: go no further than halfway
    U_ok, U_prev = U_ref.copy(order="F"), U_ref.copy(order="F")
    U_out, y_out = np.full((n_u, n), np.nan, order="F"), None
    ok, done = np.zeros(n, bool), np.zeros(n, bool)
    for _ in range(MAX_TRIALS):
        a = np.flatnonzero(~done)
        if not a.size:
            break
        so, sb, rc = s_ok[a], s_bad[a], reach[a]
        closed = (sb - so) <= np.where((sb >= 1.0) & (1.0 - so < NEAR_END), BRACKET_AT_END, BRACKET)
        t = np.where(closed, sb, 0.5 * (so + sb))
        short = np.isfinite(rc)
        t = np.where(short, 0.5 * (so + np.minimum(rc, sb)), t)
        closed &= ~short
        started = so > 0
        Uo = _take(U_ok, a)
        slope = _take(tangent, a)
        on = np.flatnonzero(started)
        slope[:, on] = (Uo[:, on] - _take(U_prev, a[on])) / (so[on] - s_prev[a[on]])
        U_pred = np.asfortranarray(Uo + slope * (t - so))
        X_t = np.asfortranarray((X_ref if shared else _take(X_ref, a)) + t * _take(dX, a))
        U_t, y_t, good, jump = _newton(solver, X_t, _take(q, a), U_pred, U_pred, Uo, _take(scale, a),
                                       _take(sense, a), tol, CONTINUATION_PASSES)
        if y_out is None:
            y_out = np.full((y_t.shape[0], n), np.nan, order="F")
        moved = a[good]
        s_prev[moved] = so[good]
        _put(U_prev, moved, Uo[:, good])
        s_ok[moved] = t[good]
        _put(U_ok, moved, U_t[:, good])
        reach[moved] = np.nan
        end = t[good] >= 1.0
        arrived = moved[end]
        ok[arrived] = done[arrived] = True
        _put(U_out, arrived, U_t[:, good][:, end])
        _put(y_out, arrived, y_t[:, good][:, end])
        s_bad[moved[closed[good] & ~end]] = 1.0   # that failure came from too far: towards the design again
        overshot = a[jump]                         # solvable at t, but predicted onto another branch
        reach[overshot] = t[jump]
        failed = ~good & ~jump
        done[a[failed & closed]] = True           # failed from close by: the walk ends here
        s_bad[a[failed & ~closed]] = t[failed & ~closed]
        reach[a[failed]] = np.nan
    if y_out is None:
        y_out = np.full((0, n), np.nan)
    return U_out, y_out, ok, np.where(ok, np.nan, s_ok)
