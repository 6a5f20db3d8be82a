"""Worst case through the nonlinear equations: vertex enumeration and optimisation.

The DLM worst case (4.17) is linear. Two methods check it against the full
equations (thesis Section 4.3.3):

- **vertices**: every combination of extreme tolerances (2^n for n toleranced
  parameters), assembled in one batched solve (:func:`mechtol.solver.batch.solve_many`);
- **optimisation**: IPOPT (``casadi.nlpsol``) maximises the output deviation
  subject to h(X, U) = 0 and the tolerance box nominal -+ tol, along a given
  direction, along the path normal, or in magnitude. Maximising the magnitude
  is non-convex and the nominal design is a stationary point of it (IPOPT
  started there returns 0, "successfully"), so it is started off-centre at the
  vertices along the leading DLM directions, both signs, and the best
  converged optimum is kept. IPOPT's status is checked: an unconverged start
  gives no result, and if no start converges the call raises.

Each NLP is built once per model and set of outputs and reused; the
direction, the inputs and the nominal values are parameters of the NLP.

Both take the :class:`~mechtol.solver.assembly.Solution` they start from.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("stack")
>>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
>>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
>>> sol = mechtol.solve(m)
>>> vertices(sol).high.round(12).tolist(), round(optimize(sol).magnitude, 9)
([0.4], 0.4)
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi
import numpy as np

from .. import solver_options
from ..errors import ArgumentError, ConvergenceError, MechtolError, SolveError
from ..model.model import Model
from ..solver.assembly import Solution, solution_of
from ..solver.batch import solve_many
from ..solver.newton import PRECISE, newton
from ..tables import summarized
from .dlm import sensitivity
from .ellipse import path_normal
from .ellipsoid import normal_spread

__all__ = ["Vertices", "vertices", "Optimum", "optimize", "MAX_VERTICES", "DIRECTIONS"]

logger = logging.getLogger(__name__)

#: vertex enumeration refuses more than this many vertices (2^16: 16 tolerances)
MAX_VERTICES = 2**16
#: vertex enumeration puts each joint clearance at this many directions (every 45 degrees)
DIRECTIONS = 8


@summarized
@dataclass(frozen=True)
class Vertices:
    """Outputs at every vertex of the tolerance box, as deviations from nominal (declared units).

    The record :func:`vertices` returns: for each combination of extreme tolerances, the
    deviation of every output from its nominal value, solved through the full nonlinear
    equations. A joint clearance or a position zone (a block) has no vertices: it is put on
    a grid of directions at its worst-case radius, every combination with every vertex of
    the box.

    Parameters
    ----------
    parameter_names : tuple of str
        The toleranced parameters the equations and outputs depend on (the columns of
        ``signs``).
    signs : ndarray, shape (N, n)
        -1 / +1: which end of each tolerance, nominal -+ tol, at each of the N vertices.
    output_names : tuple of str
        The outputs (the columns of ``deviations``).
    deviations : ndarray, shape (N, n_outputs)
        y - y_nominal at each vertex, in each output's declared unit; NaN where the vertex
        failed to assemble (see ``failed``).
    failed : dict of str to int
        How many vertices failed, by kind ("not_converged", "branch_jump",
        "no_assembly"; zeros included).
    block_names : tuple of str, default ()
        The blocks (joints, zones), each at its worst-case radius.
    angles : ndarray, shape (N, n_blocks), optional
        The direction of each block's vector at each vertex, in degrees from +x, on a grid
        of ``directions``.
    directions : int, default 0
        How many directions each block takes (0 without blocks).

    Attributes
    ----------
    low : ndarray, shape (n_outputs,)
        Smallest deviation of each output over the assembled vertices (declared units).
    high : ndarray, shape (n_outputs,)
        Largest deviation of each output over the assembled vertices (declared units).

    Notes
    -----
    The vertex analysis of Wittwer 2001, Section 4.3.3: the nonlinear equations solved at
    all combinations of the extreme values of the tolerances, to check the DLM worst case
    (eq. (4.17)). :meth:`magnitude` and :meth:`best` give the vertex that moves a point
    furthest.

    Examples
    --------
    gap = a - b with tolerances 0.3 and 0.1: the four vertices give -0.2, -0.4, 0.4, 0.2.

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> v = mechtol.vertices(mechtol.solve(m))
    >>> v.parameter_names, v.signs.tolist()
    (('a', 'b'), [[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]])
    >>> v.deviations.round(12).tolist(), v.low.round(12).tolist(), v.high.round(12).tolist()
    ([[-0.2], [-0.4], [0.4], [0.2]], [-0.4], [0.4])
    >>> v.failed
    {'not_converged': 0, 'branch_jump': 0, 'no_assembly': 0}
    """

    parameter_names: tuple
    signs: np.ndarray
    output_names: tuple
    deviations: np.ndarray
    failed: dict
    block_names: tuple = ()
    angles: np.ndarray | None = None
    directions: int = 0

    @property
    def low(self) -> np.ndarray:
        """Smallest deviation of each output over the assembled vertices."""
        return np.nanmin(self.deviations, axis=0)

    @property
    def high(self) -> np.ndarray:
        return np.nanmax(self.deviations, axis=0)

    def magnitude(self, outputs: Sequence[str]) -> np.ndarray:
        """The norm ``|deviation|`` of the chosen outputs at each vertex."""
        idx = [self.output_names.index(o) for o in outputs]
        return np.linalg.norm(self.deviations[:, idx], axis=1)

    def best(self, outputs: Sequence[str]) -> int:
        """Index of the vertex with the largest deviation magnitude of ``outputs``."""
        return int(np.nanargmax(self.magnitude(outputs)))


def vertices(solution: Solution | Model, at: Mapping[str, float] | None = None, *,
             max_vertices: int = MAX_VERTICES, directions: int = DIRECTIONS,
             reference: Solution | None = None) -> Vertices:
    """Solve the nonlinear equations at every vertex of the tolerance box about ``solution``.

    Every combination of extreme tolerances (nominal -+ tol of each toleranced parameter,
    2^n vertices for n of them) is assembled in one batched solve
    (:func:`mechtol.solver.batch.solve_many`), solved as precisely as a single solve, and
    each output's deviation from nominal is recorded. Toleranced parameters that neither
    the equations nor the outputs depend on (a pin's diameter, which acts through its
    joint's clearance) have no vertices. Each joint clearance and position zone is put at
    ``directions`` evenly spaced directions (0, 360/directions, ... degrees) at its
    worst-case radius: 2^n directions^k combinations for n parameters and k blocks.

    Parameters
    ----------
    solution : Solution or Model
        The nominal position (from :func:`mechtol.solve`): the vertices are solved at its
        inputs, about the parameters' means. (``vertices(model, at)`` and ``reference=`` are
        the first API's way of saying where; see :func:`mechtol.solver.assembly.solution_of`.)
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    max_vertices : int, default MAX_VERTICES (2^16 = 65536)
        The most combinations enumerated; more are refused.
    directions : int, default DIRECTIONS (8, every 45 deg)
        How many directions each joint clearance or position zone takes (at least 2).
    reference : Solution, optional
        With a Model only: a solution already solved, whose position is used.

    Returns
    -------
    vertices : Vertices
        The signs of every vertex and every output's deviation from nominal there (declared
        units; NaN where a vertex failed to assemble, counted in ``failed``).

    Raises
    ------
    MechtolError
        More than ``max_vertices`` combinations, or nothing toleranced.
    ArgumentError
        ``directions`` is not an integer of at least 2, or ``at``/``reference`` come with a
        Solution.
    SingularError
        The nominal position is a toggle (dh/dU singular): no batch can be predicted from it.

    Notes
    -----
    Wittwer 2001, Section 4.3.3 (vertex analysis, one of the two deterministic checks of the
    DLM worst case, eq. (4.17)); see also :func:`optimize`.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> sol = mechtol.solve(m)
    >>> v = mechtol.vertices(sol)
    >>> len(v.signs), v.high.round(12).tolist()               # the DLM worst case 0.3 + 0.1
    (4, [0.4])
    >>> v.high.round(12).tolist() == mechtol.sensitivity(sol).worst_case.round(12).tolist()
    True
    """
    if isinstance(directions, bool) or not isinstance(directions, (int, np.integer)) or directions < 2:
        raise ArgumentError(f"directions must be an integer >= 2, got {directions!r}")
    ref = solution_of(solution, at, reference=reference)
    c = ref.compiled
    idx = np.flatnonzero(c.toleranced & c.involved)
    blocks = [b for b in c.blocks if b.radius > 0 and c.involved[list(b.columns)].any()]
    n, k = idx.size, len(blocks)
    if n == 0 and k == 0:
        raise MechtolError("no parameter is toleranced: there are no vertices")
    count = 2**n * directions**k
    if count > max_vertices:
        what = f"{n} toleranced parameters make 2^{n}" + (f" x {directions}^{k} directions of {k} clearance"
                                                          f"{'s' * (k > 1)}" if k else "")
        raise MechtolError(f"{what} = {count:,} vertices, more than the limit of {max_vertices:,}; use the "
                           "optimisation worst case (or raise max_vertices" + (", or fewer directions)" if k else ")"))
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=n))).reshape(2**n, n)
    grid = np.array(list(itertools.product(range(directions), repeat=k))).reshape(directions**k, k)
    signs, grid = np.repeat(signs, len(grid), axis=0), np.tile(grid, (len(signs), 1))
    angles = 2 * np.pi * grid / directions
    X = np.repeat(ref.X[:, None], len(signs), axis=1)
    X[idx] += (signs * c.tol[idx]).T
    for j, b in enumerate(blocks):
        X[b.columns[0]], X[b.columns[1]] = b.radius * np.cos(angles[:, j]), b.radius * np.sin(angles[:, j])
    result = solve_many(ref, X, tol=PRECISE)      # vertices are few: solved as precisely as one solve
    dev = (result.y - ref.y[:, None]).T / c.y_scale
    return Vertices(tuple(c.parameter_names[j] for j in idx), signs, c.output_names, dev, result.failed(),
                    tuple(b.name for b in blocks), np.degrees(angles), directions if blocks else 0)


@summarized
@dataclass(frozen=True)
class Optimum:
    """The optimisation worst case.

    The record :func:`optimize` returns: the largest deviation of the chosen outputs over
    the tolerance box, subject to the full nonlinear equations, found by IPOPT, and where
    in the box it is reached.

    Parameters
    ----------
    objective : str
        "direction", "normal" or "magnitude": what was maximised.
    output_names : tuple of str
        The outputs whose deviation is maximised.
    deviation : ndarray, shape (n_outputs,)
        Their deviation from nominal at the optimum, in each output's declared unit.
    magnitude : float
        ``|deviation|``, the Euclidean norm of ``deviation`` (declared units).
    direction : ndarray or None
        The unit direction maximised along ("direction", "normal"); None for "magnitude".
    parameters : dict of str to float
        The toleranced parameters at the optimum, in each parameter's declared unit: those
        the equations depend on, each block's components ``NAME.x``, ``NAME.y``, and its
        diameters (at c_max).
    at_vertex : bool
        Every toleranced parameter the equations depend on at an end of its tolerance (to
        1e-6 of it).
    status : str
        IPOPT's return status of the best start.
    starts : list of (str, float or None)
        Every start: IPOPT's status and, if it converged, the objective reached (the squared
        magnitude for "magnitude", d . dy otherwise; internal units); None if it did not.

    Notes
    -----
    The optimisation of Wittwer 2001, Section 4.3.3: the worst magnitude of error with the
    tolerances as constraints (in the thesis's example it lay at one of the vertices).

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> o = mechtol.optimize(mechtol.solve(m), objective="direction", direction=[1.0])
    >>> o.output_names, o.deviation.round(9).tolist(), round(o.magnitude, 9), o.at_vertex
    (('gap',), [0.4], 0.4, True)
    >>> {k: round(v, 9) for k, v in o.parameters.items()}, o.status
    ({'a': 10.3, 'b': 3.9}, 'Solve_Succeeded')
    """

    objective: str
    output_names: tuple
    deviation: np.ndarray
    magnitude: float
    direction: np.ndarray | None
    parameters: dict
    at_vertex: bool
    status: str
    starts: list


class _WorstCaseNLP:
    """max over the tolerance box of (1 - m) d.dy + m |dy|^2 subject to h = 0, built once.

    Its variables are the toleranced parameters the equations depend on and the blocks'
    components (``free``); each block is held in its worst-case disc, |v| <= c_max. (A joint's
    diameters act only through c, and a larger disc never lowers the maximum: they sit at the
    ends that open the clearance most, hole at its largest, pin at its smallest.)
    """

    def __init__(self, c, outputs: tuple[str, ...]):
        self.outputs = outputs
        self.free, self.blocks = _free(c)
        free = self.free
        n_p, n_q, n_u, k = c.X.shape[0], c.q.shape[0], c.U.shape[0], len(outputs)
        zt = casadi.SX.sym("Xt", free.size)
        zu = casadi.SX.sym("U", n_u)
        X_fixed = casadi.SX.sym("X", n_p)
        q = casadi.SX.sym("q", n_q)
        y0 = casadi.SX.sym("y0", k)
        d = casadi.SX.sym("d", k)
        m = casadi.SX.sym("m")
        X = casadi.vertcat(*[zt[int(np.flatnonzero(free == j)[0])] if j in free else X_fixed[j]
                             for j in range(n_p)]) if n_p else casadi.SX(0, 1)
        out_idx = [c.index("outputs", o) for o in outputs]
        dy = c.output(X, zu, q)[out_idx] - y0
        f = -((1 - m) * casadi.dot(d, dy) + m * casadi.dot(dy, dy))
        discs = [X[b.columns[0]] ** 2 + X[b.columns[1]] ** 2 - b.radius ** 2 for b in self.blocks]
        g = casadi.vertcat(c.residual(X, zu, q), *discs)
        nlp = {"x": casadi.vertcat(zt, zu), "p": casadi.vertcat(X_fixed, q, y0, d, m), "f": f, "g": g}
        self.solver = casadi.nlpsol("worst_case", "ipopt", nlp, solver_options.WORST_CASE)
        self.n_u = n_u
        self.lbg = np.concatenate([np.zeros(c.h.shape[0]), np.full(len(discs), -np.inf)])
        self.ubg = np.zeros(c.h.shape[0] + len(discs))

    def __call__(self, X_nom, q, y0, d, magnitude, lo, hi, start_X, start_U):
        p = np.concatenate([X_nom, q, y0, d, [1.0 if magnitude else 0.0]])
        lbx = np.concatenate([lo, np.full(self.n_u, -np.inf)])
        ubx = np.concatenate([hi, np.full(self.n_u, np.inf)])
        sol, status = solver_options.ipopt(self.solver, x0=np.concatenate([start_X, start_U]), p=p, lbx=lbx, ubx=ubx,
                                           lbg=self.lbg, ubg=self.ubg)
        return np.array(sol["x"], dtype=float).ravel(), status


def _free(c) -> tuple[np.ndarray, list]:
    """The optimisation's variables in X: the toleranced parameters the equations and outputs
    depend on, then the components of each block that has a clearance; and those blocks."""
    blocks = [b for b in c.blocks if b.radius > 0]
    return np.concatenate([np.flatnonzero(c.toleranced & c.involved),
                           [j for b in blocks for j in b.columns]]).astype(int), blocks


def _opened(c, blocks) -> dict:
    """The diameters of the blocks' joints at the ends that give c_max (declared units)."""
    out = {}
    for b in blocks:
        if b.size[0] == "diameters":
            for j, sign in ((b.size[1], 1.0), (b.size[2], -1.0)):
                out[c.parameter_names[j]] = float((c.nominal[j] + sign * c.tol[j]) / c.x_scale[j])
    return out


def _start(S_sel, span, n_tol, e):
    """The offset from nominal that moves the outputs furthest along e, to first order: each
    tolerance at the end S^T e points to, each block at its radius along its part of S^T e."""
    w = S_sel.T @ e
    offset = np.sign(w) * span
    for k in range(n_tol, w.size, 2):
        norm = np.hypot(w[k], w[k + 1])
        offset[k:k + 2] = span[k] * (w[k:k + 2] / norm if norm > 0 else np.array([0.5, 0.0]))
    return offset


def _into_discs(c, blocks, X):
    """X with each block's vector brought into its disc (IPOPT's answer may lie a hair outside)."""
    for b in blocks:
        ix, iy = b.columns
        r, cap = math.hypot(X[ix], X[iy]), b.radius
        if r > cap > 0:
            X[ix], X[iy] = X[ix] * cap / r, X[iy] * cap / r
    return X


def _nlp(c, outputs) -> _WorstCaseNLP:
    return c.memo(("worst_case", outputs), lambda: _WorstCaseNLP(c, outputs))


def optimize(solution: Solution | Model, at: Mapping[str, float] | None = None, *,
             outputs: Sequence[str] | None = None, objective: str = "magnitude",
             direction: Sequence[float] | None = None, input: str | None = None,
             reference: Solution | None = None) -> Optimum:
    """The optimisation worst case with IPOPT, about ``solution``.

    IPOPT (``casadi.nlpsol``) maximises the deviation of ``outputs`` from nominal subject to
    h(X, U) = 0 and the tolerance box nominal -+ tol (each joint clearance and position zone
    held in its worst-case disc). Maximising the magnitude is non-convex and the nominal
    design is a stationary point of it, so it is started off-centre at the vertices along
    the leading DLM directions, both signs; a direction or a normal is started at the
    vertex the DLM points to, and at nominal. Each optimum is reassembled exactly by
    Newton; the best converged one is kept. The NLP is built once per model and set of
    outputs and reused.

    Parameters
    ----------
    solution : Solution or Model
        The nominal position (from :func:`mechtol.solve`). (``optimize(model, at)`` and
        ``reference=`` are the first API's way of saying where; see
        :func:`mechtol.solver.assembly.solution_of`.)
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    outputs : sequence of str, optional
        The outputs whose deviation is maximised; default: the first vector
        output (a point), else all outputs.
    objective : {"magnitude", "direction", "normal"}, default "magnitude"
        Maximise ``|dy|``, d . dy for a given ``direction``, or the deviation along
        the normal of the path the outputs trace as ``input`` moves (two outputs; a spatial
        point, three: along the direction of the normal plane with the largest spread).
    direction : sequence of float, optional
        For "direction": the direction in the outputs' space, one component per output
        (normalised here).
    input : str, optional
        For "normal": the driving input (default: :meth:`mechtol.Model.driving_input`).
    reference : Solution, optional
        With a Model only: a solution already solved, whose position is used.

    Returns
    -------
    optimum : Optimum
        The deviation of the outputs at the optimum and its magnitude (declared units), the
        direction, the parameters there (declared units), whether it is a vertex, and
        IPOPT's status of every start.

    Raises
    ------
    ArgumentError
        An unknown objective, or a direction that does not fit it (missing, of the wrong
        length, zero; "normal" without two or three outputs).
    MechtolError
        Nothing toleranced; for "normal", a model without inputs or a path that does not
        move with the input at this position.
    ProblemError
        An output or input name that the model does not have.
    SolveError
        IPOPT converged from no start.
    SingularError
        dh/dU is singular at the position (a toggle): there are no DLM directions to start
        from.

    Notes
    -----
    Wittwer 2001, Section 4.3.3: optimisation with the tolerances as constraints, to find
    whether any combination other than the extremes (the vertices, :func:`vertices`) moves
    the point further. The "normal" objective is the error normal to the path of
    Section 4.4.1 (eqs. (4.26)-(4.27) in the linear model).

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> sol = mechtol.solve(m)
    >>> round(mechtol.optimize(sol).magnitude, 9)                      # |dgap| <= 0.3 + 0.1
    0.4
    >>> o = mechtol.optimize(sol, objective="direction", direction=[-1.0])
    >>> o.deviation.round(9).tolist(), {k: round(v, 9) for k, v in o.parameters.items()}
    ([-0.4], {'a': 9.7, 'b': 4.1})

    A slider-crank's crank pin P = r2 @ theta2 at theta2 = 90 deg moves along -x, so its
    path normal is -y and the deviation along it is the tolerance of r2:

    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.03); _ = m.parameter("r3", 3.0, tol=0.03)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("P", vector=["r2 @ theta2"])
    >>> o = mechtol.optimize(mechtol.solve(m), objective="normal")
    >>> o.output_names, round(float(o.direction[1]), 9), round(float(o.direction @ o.deviation), 9)
    (('P.x', 'P.y'), -1.0, 0.03)
    """
    if objective not in ("magnitude", "direction", "normal"):
        raise ArgumentError(f"objective must be 'magnitude', 'direction' or 'normal', got {objective!r}")
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    outputs = model.default_outputs(outputs)
    out_idx = [c.index("outputs", o) for o in outputs]
    nlp = _nlp(c, outputs)
    free, blocks = nlp.free, nlp.blocks
    n_tol = free.size - 2 * len(blocks)
    if free.size == 0:
        raise MechtolError("no parameter is toleranced: there is no worst case")
    sens = sensitivity(ref)
    # everything below in internal units; S_sel: d(selected outputs)/d(the NLP's variables)
    S_int = sens.S * c.y_scale[:, None] / c.x_scale[None, :]
    S_sel = S_int[np.ix_(out_idx, free)]
    # the reach of each variable: its tolerance, a block component's radius
    span = np.concatenate([c.tol[free[:n_tol]], [b.radius for b in blocks for _ in b.columns]])
    d = None
    if objective == "direction":
        if direction is None or len(direction) != len(outputs):
            raise ArgumentError(f"objective 'direction' needs a direction of {len(outputs)} components")
        d = np.asarray(direction, dtype=float)
        if not np.linalg.norm(d) > 0:
            raise ArgumentError("the direction must not be zero")
        d = d / np.linalg.norm(d)
    elif objective == "normal":
        if len(outputs) not in (2, 3):
            raise ArgumentError("objective 'normal' needs a point: two outputs (planar) or three (spatial)")
        if not c.input_names:
            raise MechtolError("the model has no input: there is no path")
        k_in = c.index("inputs", model.driving_input(input))
        tangent = sens.dy_dq[out_idx, k_in] * c.y_scale[out_idx]
        if len(outputs) == 2:
            d = path_normal(tangent)
        else:    # a spatial path: along the direction of the normal plane with the largest spread
            d = normal_spread(tangent, sens.covariance[np.ix_(out_idx, out_idx)])[1]
        if not np.all(np.isfinite(d)):
            raise MechtolError("the path does not move with the input here: no normal direction")
    if d is not None:
        starts = [_start(S_sel, span, n_tol, d), np.zeros(free.size)]
    else:
        d = np.zeros(len(outputs))
        # the leading DLM directions, both signs: the vertices that maximise the linear projection
        u, _, _ = np.linalg.svd(S_sel * span, full_matrices=False)
        starts = [_start(S_sel, span, n_tol, s * u[:, k]) for k in range(u.shape[1]) for s in (1.0, -1.0)]
        # a tolerance the outputs do not move with starts at its upper end: off the stationary nominal
        for st in starts:
            st[:n_tol] = np.where(st[:n_tol] == 0, span[:n_tol], st[:n_tol])
    lo = np.concatenate([c.nominal[free[:n_tol]] - span[:n_tol], -span[n_tol:]])
    hi = np.concatenate([c.nominal[free[:n_tol]] + span[:n_tol], span[n_tol:]])
    y0 = ref.y[out_idx]
    X_starts = np.repeat(ref.X[:, None], len(starts), axis=1)
    X_starts[free] += np.array(starts).T
    assembled = solve_many(ref, X_starts)
    best, record = None, []
    for k in range(len(starts)):
        U0 = assembled.U[:, k] if assembled.ok[k] else ref.U
        z, status = nlp(ref.X, ref.q, y0, d, objective == "magnitude", lo, hi, X_starts[free, k], U0)
        # IPOPT relaxes bounds slightly (bound_relax_factor): bring its answer into the box and the discs
        z[:free.size] = np.clip(z[:free.size], lo, hi)
        if blocks:
            X = ref.X.copy()
            X[free] = z[:free.size]
            z[:free.size] = _into_discs(c, blocks, X)[free]
        dy = _polish(c, ref, free, z, out_idx) if status == "Solve_Succeeded" else None
        if dy is None:
            record.append((status, None))
            continue
        value = float(dy @ dy) if objective == "magnitude" else float(d @ dy)
        record.append((status, value))
        if best is None or value > best[0]:
            best = (value, z, dy, status)
    if best is None:
        raise SolveError("the optimisation worst case did not converge from any start: IPOPT returned "
                         + ", ".join(s for s, _ in record))
    _, z, dy, status = best
    Xt = z[:free.size]
    names = [c.parameter_names[j] for j in free]
    ends = np.minimum(np.abs(Xt - lo), np.abs(Xt - hi))[:n_tol]
    at_vertex = bool(np.all(ends <= 1e-6 * span[:n_tol]))
    dev = dy / c.y_scale[out_idx]
    parameters = {**dict(zip(names, (Xt / c.x_scale[free]).tolist())), **_opened(c, blocks)}
    return Optimum(objective, outputs, dev, float(np.linalg.norm(dev)),
                   None if objective == "magnitude" else d, parameters, at_vertex, status, record)


def _polish(c, ref, free, z, out_idx):
    """Assemble IPOPT's optimum exactly: Newton (residual-checked) at its X from its U.

    Returns the outputs' deviation, or None if it does not assemble.
    """
    if not np.all(np.isfinite(z)):
        return None
    X = ref.X.copy()
    X[free] = z[:free.size]
    try:
        U, _, lin = newton(c, z[free.size:], X, ref.q)
    except ConvergenceError:
        return None
    return lin.y.ravel()[out_idx] - ref.y[out_idx]
