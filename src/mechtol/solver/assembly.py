"""Assembly: solve h(X, U; q) = 0 for the unknowns, at one input value or along a sweep.

A solve succeeds only when the residual, scaled by the size of the terms of each
equation, is below :data:`mechtol.solver.newton.RTOL`, whatever the Newton solver reports: a solver
that claims success with a residual above tolerance has failed, and no number
comes out of it.

A sweep walks the input from its declared value to each swept value by
continuation: each position starts from the previous one plus the exact tangent
dU/dq = -B^-1 dh/dq, the step is halved when Newton fails or lands too far from
that prediction (another assembly branch), and the sweep stops with an
:class:`~mechtol.errors.AssemblyError` naming the input value where the
mechanism cannot go on (it toggles or cannot assemble), never jumping silently.

Examples
--------
>>> from mechtol.model.model import Model
>>> m = Model("slider-crank")
>>> _ = m.parameter("r2", 1.0); _ = m.parameter("r3", 3.0)
>>> _ = m.input("theta2", 90, unit="deg")
>>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
>>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"])
>>> _ = m.output("x", "x")
>>> sol = solve(m)
>>> round(sol.outputs["x"], 6) == round(8 ** 0.5, 6)   # x = sqrt(r3^2 - r2^2)
True
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import (ArgumentError, AssemblyError, ConvergenceError, ProblemError, ResourceError, SingularError, Stuck,
                     UnstableError, interrupted, non_finite)
from ..model.compiled import CompiledModel
from ..model.model import Model
from ..tables import html_table, summarized
from .inertia import Counter
from .newton import (condition, condition_limit, involved_unknowns, linearize, newton, null_unknowns,
                     walk)

__all__ = ["Solution", "Sweep", "solve", "sweep", "reach", "solution_of", "sweep_of", "model_of", "rebind"]

logger = logging.getLogger(__name__)


@summarized
@dataclass(frozen=True)
class Solution:
    """An assembled position. Vectors are in internal units (radians).

    The mechanism solved at one set of input values: what :func:`solve` returns and what every
    analysis at one position takes. A Solution exists only where the scaled residual of every
    equation is below :data:`mechtol.solver.newton.RTOL`. The fields are vectors in internal
    units (an angle declared in deg is in radians, every other unit as declared); the properties
    give them by name, in declared units.

    Parameters
    ----------
    model : Model
        The mechanism solved.
    X : ndarray, shape (n_X,)
        Parameters, internal units, in the order of ``model.compiled.names.parameters``: each at
        its mean (nominal plus any shift) unless ``solve(parameters=...)`` replaced it.
    U : ndarray, shape (n_U,)
        Unknowns, internal units, in the order of ``model.compiled.unknown_names`` (with their
        time derivatives where outputs take rates); angles wrapped to (-pi, pi] where the
        equations allow it.
    q : ndarray, shape (n_inputs,)
        Inputs, internal units.
    y : ndarray, shape (n_outputs,)
        Outputs, internal units, in the order of ``model.compiled.output_names``.
    residual : float
        The largest scaled residual ``|h_i| / (size of the terms of h_i)``, dimensionless.
    q_declared : ndarray, shape (n_inputs,)
        The inputs as asked for, declared units (kept so that 120 deg is reported
        as 120, not as the round trip through radians).

    Attributes
    ----------
    at : dict of str to float
        Input values, declared units.
    unknowns : dict of str to float
        Unknowns, declared units (angles in degrees wrapped to (-180, 180]).
    outputs : dict of str to float
        Outputs, declared units (a vector output P gives P.x and P.y).
    compiled : CompiledModel
        ``model.compiled``.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> sol = mechtol.solve(m, parameters={"a": 10.5})
    >>> sol.outputs, sol.unknowns, sol.at, sol.X.tolist()
    ({'gap': 6.5}, {'gap': 6.5}, {}, [10.5, 4.0])
    >>> bool(sol.residual <= mechtol.solver.newton.RTOL)
    True
    """

    model: Model
    X: np.ndarray
    U: np.ndarray
    q: np.ndarray
    y: np.ndarray
    residual: float
    q_declared: np.ndarray

    @property
    def compiled(self) -> CompiledModel:
        return self.model.compiled

    @property
    def at(self) -> dict[str, float]:
        """Input values, declared units."""
        return dict(zip(self.compiled.input_names, self.q_declared.tolist()))

    @property
    def unknowns(self) -> dict[str, float]:
        """Unknowns, declared units (angles in degrees wrapped to (-180, 180])."""
        c = self.compiled
        return dict(zip(c.unknown_names, (self.U / c.u_scale).tolist()))

    @property
    def outputs(self) -> dict[str, float]:
        """Outputs, declared units (a vector output P gives P.x and P.y)."""
        c = self.compiled
        return dict(zip(c.output_names, (self.y / c.y_scale).tolist()))

    def _summary_items(self) -> dict:
        """The summary's first lines (mechtol.tables.summarized): where, and what was found, by name."""
        return {"at": self.at, "outputs": self.outputs, "unknowns": self.unknowns}

    def _repr_html_(self) -> str:
        at = ", ".join(f"{k} = {v:g}" for k, v in self.at.items()) or "no inputs"
        rows = [["unknown", k, v] for k, v in self.unknowns.items()] + [["output", k, v] for k, v in self.outputs.items()]
        return html_table(["", "name", "value"], rows, caption=f"{self.model.name}: solved at {at}")


def solve(model: Model, at: Mapping[str, float] | None = None, *,
          parameters: Mapping[str, float] | None = None,
          guess: Mapping[str, float] | Sequence[float] | None = None) -> Solution:
    """Solve the position at the given inputs.

    Solves h(X, U; q) = 0 for the unknowns U at the parameters X and inputs q, and evaluates
    the outputs y = g(X, U; q). A solve succeeds only when every scaled residual is below
    :data:`mechtol.solver.newton.RTOL`, whatever Newton reports.

    The guesses of the problem belong to its declared input values: Newton starts
    there, and an input asked for at another value is reached by continuation
    from the declared one, so that the answer is on the declared assembly branch
    (never a silent jump to another one). A beam frame's guesses are its unloaded
    state: it is continued from rest, the stability of each state counted on the
    way, and an unstable state is refused (:class:`~mechtol.errors.UnstableError`).

    Parameters
    ----------
    model : Model
        The mechanism (compiled on first use).
    at : mapping, optional
        Input values (declared units) replacing the declared ones, e.g. ``{"theta6": 120}``;
        default: the declared values.
    parameters : mapping, optional
        Parameter values (declared units) replacing the nominal ones; the others stay at their
        mean (nominal plus any shift). Default: none replaced.
    guess : mapping or sequence, optional
        Starting values of the unknowns (declared units) at the requested inputs;
        Newton then starts there directly, without continuation. A mapping replaces the
        declared guesses of the unknowns it names; a sequence gives one value per entry of
        ``model.compiled.unknown_names``. Default: the declared guesses, at the declared inputs.

    Returns
    -------
    solution : Solution
        The assembled position: ``solution.unknowns`` and ``solution.outputs`` by name in
        declared units, ``solution.at`` the inputs as asked for, ``solution.residual`` the
        largest scaled residual.

    Raises
    ------
    ConvergenceError
        Newton did not converge from the guesses; the message names the equations
        with the largest residuals and the unknowns most involved in them.
    AssemblyError
        The requested input value cannot be reached from the declared one.
    UnstableError
        A beam frame's equilibrium continued from rest is unstable there (a subclass of
        AssemblyError; the message says where the stability was lost).
    ProblemError
        ``at``, ``parameters`` or ``guess`` names what is not declared, gives a value that is
        not a finite number, or (a sequence) has the wrong length.
    NonFiniteError
        An output is not finite at the solution (:class:`mechtol.errors.NonFiniteError`).

    Notes
    -----
    The nominal position needs the nonlinear solution of the implicit equations (thesis
    Section 4.2, eqs. (4.3)-(4.6) for the mechanism of Figure 4.1; Wittwer 2001, Section 4.5
    names it the main difficulty of the method). Continuation predicts each step with the exact
    tangent dU/dq = -B^-1 dh/dq, B = dh/dU: the linearization of thesis eq. (4.12) with the
    input in place of the parameters.

    Examples
    --------
    A slider-crank, crank r2 = 1, coupler r3 = 3, declared at theta2 = 90 deg and solved at 120
    deg by continuation; the slider is at x = r2 cos(theta2) + sqrt(r3^2 - r2^2 sin(theta2)^2):

    >>> import math, mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.01); _ = m.parameter("r3", 3.0, tol=0.01)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> sol = mechtol.solve(m, at={"theta2": 120})
    >>> sol.at
    {'theta2': 120.0}
    >>> t = math.radians(120)
    >>> round(sol.outputs["x"], 9) == round(math.cos(t) + math.sqrt(9 - math.sin(t) ** 2), 9)
    True
    >>> round(sol.unknowns["theta3"], 6) == round(-math.degrees(math.asin(math.sin(t) / 3)), 6)
    True
    """
    c = model.compiled
    X = c.parameter_vector(parameters)
    q_target = c.input_vector(at)
    frame = getattr(model, "frame", None)
    counters = []
    if frame is not None and guess is None:
        # a beam frame's guesses are its unloaded state, exact where its inputs are 0; its position is
        # the equilibrium path continued from rest, input by input, its stability counted at each step.
        # Newton from rest straight to a loaded state may land on any equilibrium there (the
        # chevron's at d = 30 um: 6 negative eigenvalues, on no path a device goes through)
        q = np.zeros_like(q_target)
        U, res = _from_guess(model, _guess_vector(c, None), X, q)
    else:
        q = q_target.copy() if guess is not None else c.input_values.copy()
        U, res = _from_guess(model, _guess_vector(c, guess), X, q)
    for k in np.flatnonzero(q != q_target):
        v_from = q[k] / c.q_scale[k]
        v_to = at[c.input_names[k]] if at and c.input_names[k] in at else q_target[k] / c.q_scale[k]
        counter = Counter(c, frame) if frame is not None and guess is None else None
        U, res, _ = _continue(model, X, q, k, U, v_from, v_to, res, inertia=counter)
        if counter is not None:
            counters.append((k, v_from, v_to, counter))
        q[k] = q_target[k]
    if counters:
        _stable(model, counters, q)
    y = np.array(c.output(X, U, q), dtype=float).ravel()
    non_finite(c.output_names, y / c.y_scale, "output", c.format_at(q))
    return Solution(model, X, U, q, y, res, _declared_inputs(c, at))


def _stable(model: Model, counters, q) -> None:
    """Refuse a frame's state continued from rest that is unstable: no device rests there.

    ``counters``: (input index, from, to, Counter) of each input walked, in order.
    """
    c = model.compiled
    last = counters[-1][3]
    if not last.negative:
        return
    lost, where = None, ""
    for k, v_from, v_to, counter in counters:
        for s_before, s_after, before, after in counter.changes:
            if before == 0 and after > 0:
                a, b = (v_from + s_ * (v_to - v_from) for s_ in (s_before, s_after))
                unit = model.inputs[c.input_names[k]].unit
                lost = 0.5 * (a + b)
                where = f" between {c.input_names[k]} = {a:.4g} and {b:.4g}" + (f" {unit}" if unit else "")
                break
        if lost is not None:
            break
    negative = last.negative
    raise UnstableError(
        f"the frame's equilibrium continued from rest to {c.format_at(q)} is unstable ({negative} negative "
        f"eigenvalue{'s' if negative > 1 else ''} of its tangent stiffness): a device driven there has left this "
        f"path where it lost its stability{where} (buckled into another branch at a bifurcation, or snapped at a "
        "limit point), and mechtol does not answer on a state no device rests in. The path a device follows: "
        "mechtol.snap_path(model).solution(value), or `mechtol sweep` on a problem with a [path] table; "
        "mechtol.sweep traces the unstable path itself", negative, lost)


#: a scaled residual Newton cannot bring below this is a gap, not slow convergence
OPEN_RESIDUAL = 1e-3
CANNOT_CLOSE = (", or the dimensions: a residual that large is a gap the loops cannot close"
                " (a link too short to reach)")


def _from_guess(model: Model, U0, X, q):
    """Newton from the guesses, with a message that helps when it fails."""
    c = model.compiled
    try:
        U, res, _ = newton(c, U0, X, q)
    except ConvergenceError as err:
        worst = err.worst
        try:
            involved = involved_unknowns(c, linearize(c, X, U0, q).B, worst)
        except RuntimeError as failure:
            if interrupted(failure):
                raise KeyboardInterrupt from None
            involved = []
        detail = ", ".join(f"{eq} ({r:.2g})" for eq, r in worst)
        message = (f"the nominal solve did not converge at {c.format_at(q)} from the guesses: "
                   f"{err}" + (f"; largest scaled residuals in {detail}" if worst else "")
                   + (f"; unknowns involved: {', '.join(involved)}" if involved else "")
                   + ". Check the guesses in [unknowns] (they must be near an assembled position)"
                   + (CANNOT_CLOSE if worst and worst[0][1] > OPEN_RESIDUAL else ""))
        raise ConvergenceError(message, worst) from None
    return U, res


def _declared_inputs(c: CompiledModel, at) -> np.ndarray:
    """The inputs in declared units as given (``at`` was validated by input_vector)."""
    declared = np.array([inp.value for inp in c.model.inputs.values()], dtype=float)
    for name, value in (at or {}).items():
        declared[c.input_names.index(name)] = float(value)
    return declared


def _guess_vector(c: CompiledModel, guess) -> np.ndarray:
    if guess is None:
        return c.guess.copy()
    if isinstance(guess, Mapping):
        U0 = c.guess.copy()
        for name, value in guess.items():
            k = c.index("unknowns", name)
            U0[k] = float(value) * c.u_scale[k]
        return U0
    U0 = np.asarray(guess, dtype=float).ravel()
    if U0.shape != c.guess.shape:
        raise ProblemError(f"guess has {U0.size} values for {c.guess.size} unknowns")
    return U0 * c.u_scale


@summarized
@dataclass(frozen=True)
class Sweep:
    """Positions along a swept input. Arrays are in internal units, one row per position.

    What :func:`sweep` returns, and what the analyses over a motion cycle take
    (:func:`mechtol.error_band`, :func:`mechtol.cycle_reliability`, ...). ``len(sweep)`` is
    the number of positions; :meth:`output` and :meth:`unknown` give one quantity along the
    sweep in declared units, :meth:`solution` one position as a :class:`Solution`.

    Parameters
    ----------
    model : Model
        The mechanism swept.
    input : str
        The swept input.
    values : ndarray, shape (n,)
        The swept values, declared units.
    X : ndarray, shape (n_X,)
        Parameters, internal units (the same at every position).
    q : ndarray, shape (n, n_inputs)
        Inputs at each position, internal units.
    U : ndarray, shape (n, n_U)
        Unknowns at each position, internal units.
    y : ndarray, shape (n, n_outputs)
        Outputs at each position, internal units.
    condition : ndarray, shape (n,)
        Condition number of the equilibrated dh/dU at each position (dimensionless; large
        near a toggle).
    residual : ndarray, shape (n,)
        The largest scaled residual at each position (dimensionless).

    Examples
    --------
    >>> import numpy as np, mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.01); _ = m.parameter("r3", 3.0, tol=0.01)
    >>> _ = m.input("theta2", 90, unit="deg", sweep=(0, 180, 7))
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> sw = mechtol.sweep(m)
    >>> len(sw), sw.input, sw.values.tolist()
    (7, 'theta2', [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0])
    >>> sw.output("x")[[0, -1]].round(6).tolist()          # x = r2 + r3, then r3 - r2
    [4.0, 2.0]
    >>> sw.solution(3).at, round(sw.solution(3).outputs["x"] ** 2, 9)   # x^2 = r3^2 - r2^2
    ({'theta2': 90.0}, 8.0)
    """

    model: Model
    input: str
    values: np.ndarray
    X: np.ndarray
    q: np.ndarray
    U: np.ndarray
    y: np.ndarray
    condition: np.ndarray
    residual: np.ndarray

    def __len__(self):
        return len(self.values)

    def solution(self, k: int) -> Solution:
        """The k-th position as a :class:`Solution`."""
        declared = self.q[k] / self.model.compiled.q_scale
        declared[self.model.compiled.input_names.index(self.input)] = self.values[k]
        return Solution(self.model, self.X, self.U[k], self.q[k], self.y[k], float(self.residual[k]),
                        declared)

    def held(self) -> tuple[dict, dict]:
        """The other inputs' values and the parameters the sweep was solved with (declared units; only
        the parameters away from their means): ``at=`` and ``parameters=`` to solve its positions again."""
        c = self.model.compiled
        at = {n: float(self.q[0][k] / c.q_scale[k]) for k, n in enumerate(c.input_names) if n != self.input}
        params = {n: float(self.X[k] / c.x_scale[k]) for k, n in enumerate(c.parameter_names)
                  if self.X[k] != c.nominal[k]}
        return at, params

    def output(self, name: str) -> np.ndarray:
        """One output along the sweep, declared units."""
        c = self.model.compiled
        k = c.index("outputs", name)
        return self.y[:, k] / c.y_scale[k]

    def unknown(self, name: str) -> np.ndarray:
        """One unknown along the sweep, declared units (angles wrapped)."""
        c = self.model.compiled
        k = c.index("unknowns", name)
        return self.U[:, k] / c.u_scale[k]


def sweep(model: Model, input: str | None = None, values: Sequence[float] | None = None, *,
          at: Mapping[str, float] | None = None,
          parameters: Mapping[str, float] | None = None) -> Sweep:
    """Solve every position of a sweep by continuation.

    The sweep starts from :func:`solve` at ``at`` (the declared input values by default),
    then walks from the grid point nearest that value outwards, both ways, each position
    reached from its neighbour by continuation (the step halved when Newton fails or lands
    on another branch). It never jumps silently to another assembly branch: where the
    mechanism cannot go on it stops with an error naming the input value.

    Parameters
    ----------
    model : Model
        The mechanism (compiled on first use).
    input : str, optional
        The input to sweep; default: the one input that declares a sweep.
    values : sequence of float, optional
        Values to visit (declared units), strictly increasing or strictly decreasing;
        default: the input's declared sweep (start, stop, count; ends included).
    at, parameters : mapping, optional
        Other input values and parameter values (declared units), as in :func:`solve`;
        default: the declared inputs and the parameters' means.

    Returns
    -------
    positions : Sweep
        One position per value: ``positions.output(name)`` and ``positions.unknown(name)``
        along the sweep in declared units, ``positions.condition`` the condition number of
        dh/dU at each position.

    Raises
    ------
    AssemblyError
        The mechanism cannot reach a swept value: it toggles or stops assembling
        there (the message names the last value reached and the unknowns involved).
    SingularError
        A position is singular (dh/dU rank deficient): its condition number is above the
        model's ``condition_limit`` (default :data:`mechtol.solver.newton.COND_LIMIT`).
    ConvergenceError
        The starting solve does not converge (see :func:`solve`).
    ProblemError
        No input named and not exactly one declares a sweep, an undeclared name, or
        ``values`` that are not a non-empty, strictly monotonic list of finite numbers.
    ResourceError
        The positions would not fit in half the machine's memory
        (:class:`mechtol.errors.ResourceError`).
    NonFiniteError
        An output is not finite at a position (:class:`mechtol.errors.NonFiniteError`).

    Notes
    -----
    A sweep gives the nominal positions over the full motion of a linkage, where the error
    bands are found (thesis Sections 4.1 and 4.5).

    Examples
    --------
    The slider-crank of :func:`solve` over half a turn of the crank, against the closed form:

    >>> import numpy as np, mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.01); _ = m.parameter("r3", 3.0, tol=0.01)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> sw = mechtol.sweep(m, "theta2", np.linspace(0, 180, 7))
    >>> t = np.radians(sw.values)
    >>> bool(np.allclose(sw.output("x"), np.cos(t) + np.sqrt(9 - np.sin(t) ** 2), rtol=0, atol=1e-9))
    True
    >>> bool(np.all(sw.condition < 10))                   # far from a toggle
    True
    """
    c = model.compiled
    input = model.driving_input(input, swept=True)
    k_in = c.input_names.index(input)
    declared = model.inputs[input].sweep
    if values is not None and np.ndim(values) != 1:       # a number, or a table: refused before its size is read
        raise ProblemError(f"sweep values must be a non-empty list of finite numbers, got {values!r}")
    _fits(c, len(values) if values is not None else declared[2] if declared is not None else 0)
    try:
        grid = np.asarray(model.inputs[input].sweep_values() if values is None else values, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(f"sweep values must be a non-empty list of finite numbers, got {values!r}") from None
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid)):
        raise ProblemError("sweep values must be a non-empty list of finite numbers")
    steps = np.diff(grid)
    if not (np.all(steps > 0) or np.all(steps < 0)):
        raise ProblemError("sweep values must be strictly increasing or strictly decreasing")
    start = solve(model, at, parameters=parameters)
    X, q0 = start.X, start.q
    scale = c.q_scale[k_in]
    n = grid.size
    U = np.empty((n, c.U.shape[0]))
    y = np.empty((n, c.y.shape[0]))
    conds = np.empty(n)
    residuals = np.empty(n)
    # start at the grid point nearest the solved value, then walk outwards both ways
    first = int(np.argmin(np.abs(grid - start.q_declared[k_in])))
    Q = np.repeat(q0[None, :], n, axis=0)
    Q[:, k_in] = grid * scale
    lins = [None] * n
    for direction in (range(first, n), range(first - 1, -1, -1)):
        if direction.start == first:
            U_prev, v_prev, r_prev, lin = start.U, start.q_declared[k_in], start.residual, None
        else:
            U_prev, v_prev, r_prev, lin = U[first], grid[first], residuals[first], lins[first]
        for k in direction:
            # lin: the linearization at the position walked from (Q[k] there, as _continue builds it)
            # a frame's stability counted on the way: no step across a change of it longer than
            # CRITICAL_STEP, so that the sweep stays on its path through a bifurcation
            counter = Counter(c, model.frame) if getattr(model, "frame", None) is not None else None
            U_prev, r_prev, lin = _continue(model, X, q0, k_in, U_prev, v_prev, grid[k], r_prev, lin, counter)
            v_prev, q, lins[k] = grid[k], Q[k], lin
            U[k], y[k], residuals[k] = U_prev, lin.y.ravel(), r_prev
            non_finite(c.output_names, y[k] / c.y_scale, "output", c.format_at(q))
            conds[k], null = condition(lin)
            if conds[k] > condition_limit(c):
                raise SingularError(
                    f"the mechanism is singular (toggles) at {c.format_at(q)}: dh/dU has "
                    f"condition number {conds[k]:.3g}; unknowns involved: "
                    f"{', '.join(null_unknowns(c, null))}", null_unknowns(c, null), conds[k])
    return Sweep(model, input, grid, X, Q, U, y, conds, residuals)


#: a sweep may use at most this fraction of the machine's memory
MEMORY_FRACTION = 0.5


def _fits(c: CompiledModel, n: int) -> None:
    """Refuse a sweep whose positions (each keeps its linearization) would not fit in memory."""
    n_h, n_x, n_u, n_q, n_y = c.h.shape[0], c.X.shape[0], c.U.shape[0], c.q.shape[0], c.y.shape[0]
    per_position = 8 * ((n_h + n_y) * (n_x + n_u + n_q + 2) + 2 * n_u + n_q) + 2_000    # arrays, objects
    need = n * per_position
    try:
        have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):           # not a POSIX system: no estimate
        return
    if need > MEMORY_FRACTION * have:
        raise ResourceError(f"a sweep of {n:,} positions would need about {need / 2**30:,.1f} GiB of memory, more than "
                            f"{MEMORY_FRACTION:.0%} of this machine's {have / 2**30:,.1f} GiB: sweep fewer positions "
                            f"(at most about {int(MEMORY_FRACTION * have / per_position):,})")


def _continue(model: Model, X, q0, k_in, U, v_from, v_to, res, lin=None, inertia=None):
    """Walk input k_in from v_from to v_to (declared units), the rest of q0 held.

    Returns (U, residual, linearization) at v_to. ``inertia``: a frame's Counter (see ``walk``).
    """
    c = model.compiled
    qa, qb = q0.copy(), q0.copy()
    qa[k_in], qb[k_in] = v_from * c.q_scale[k_in], v_to * c.q_scale[k_in]
    try:
        return walk(c, X, qa, X, qb, U, res, lin, inertia)
    except Stuck as stuck:
        v = v_from + stuck.fraction * (v_to - v_from)
        name = c.input_names[k_in]
        where = (f"the mechanism cannot be assembled beyond {c.format_at(stuck.q)} on the way from "
                 f"{name} = {v_from:g} to {v_to:g}")
        if stuck.reason == "dead point":
            why = ("a dead point: there the assembly folds (dh/dU changes sign), and beyond it lies only the "
                   "other assembly, which mechtol does not answer on")
        else:
            why = ("no assembly beyond it on this branch: Newton fails or would jump to another assembly however "
                   "small the step (a dead point, or the end of the range where the mechanism assembles)")
        raise AssemblyError(
            f"{where}: {why}; there dh/dU has condition number {stuck.condition:.3g} (a dead point if large); "
            f"unknowns involved: {', '.join(stuck.unknowns)}", value=v) from None


def solution_of(subject: Solution | Model, at: Mapping[str, float] | None = None, *,
                reference: Solution | None = None) -> Solution:
    """The position an analysis runs at.

    Analyses take the :class:`Solution` they analyse. Scripts written against the first
    API pass a model instead, with ``at`` (the inputs, declared units) or ``reference``
    (a solution already solved): that still works, through here, and means what it meant
    then: the model's tolerances at the reference's position (a model from
    :meth:`~mechtol.Model.with_tolerances` can reuse its original's solution).

    Raises
    ------
    ArgumentError
        ``subject`` is neither a Solution nor a Model, a Solution comes with ``at``, or a
        reference belongs to a model with other parameters, inputs or unknowns.
    """
    if isinstance(subject, Solution):
        if at is not None or (reference is not None and reference is not subject):
            raise ArgumentError("a Solution fixes the position already: give at= or reference= "
                                "only with a Model")
        return subject
    if not isinstance(subject, Model):
        raise ArgumentError(f"expected a Solution (mechtol.solve) or a Model, got {type(subject).__name__}")
    if reference is None:
        return solve(subject, at)
    return rebind(reference, subject)


def rebind(position: Solution | Sweep, model: Model) -> Solution | Sweep:
    """``position`` (a Solution or a Sweep) as a position of ``model``: the first API's way of
    analysing a model (a copy with other tolerances, say) at a position solved for another.

    Raises
    ------
    ArgumentError
        The two name other parameters, inputs or unknowns.
    """
    if position.model is model:
        return position
    mine, theirs = model.compiled.names, position.model.compiled.names
    if (mine.parameters, mine.inputs, mine.unknowns) != (theirs.parameters, theirs.inputs, theirs.unknowns):
        raise ArgumentError(f"the reference solution belongs to another mechanism ({position.model.name}): "
                            "its parameters, inputs or unknowns differ from the model's")
    return dataclasses.replace(position, model=model)


def reach(model: Model, input: str, span: float = 360.0, count: int = 73) -> tuple[float, float, bool]:
    """How far ``input`` can be driven from its declared value by continuation, up to ``span`` (declared
    units) either way: (low, high, whole). ``whole``: the whole span ahead is reached (a crank's full
    turn: low is the declared value, high a span on); else (low, high) is the range between the places
    it stops at on either side: a toggle, the end of its assembly, or a singular position such as a
    parallelogram's change point (a grid point short of it).
    """
    start = model.inputs[input].value

    def farthest(grid):
        try:
            sweep(model, input, grid)
            return grid[-1], True
        except AssemblyError as err:
            if err.value is not None:
                return err.value, False
        except SingularError:
            pass
        lo, hi = 1, len(grid) - 1          # the longest prefix of the grid a sweep reaches (bisection)
        while lo < hi:
            mid = (lo + hi + 1) // 2
            try:
                sweep(model, input, grid[:mid + 1])
                lo = mid
            except (AssemblyError, SingularError):
                hi = mid - 1
        return grid[lo], False

    high, whole = farthest(np.linspace(start, start + span, count))
    if whole:
        return start, high, True
    low, _ = farthest(np.linspace(start, start - span, count))
    return low, high, False


def sweep_of(subject: Sweep | Model, input: str | None = None, values: Sequence[float] | None = None, *,
             at: Mapping[str, float] | None = None) -> Sweep:
    """The positions an analysis over a sweep runs at: ``subject`` itself, or, for a model, its
    sweep (:func:`sweep` with ``input``, ``values`` and ``at``)."""
    if isinstance(subject, Sweep):
        if input is not None or values is not None or at is not None:
            raise ArgumentError("a Sweep fixes the positions already: give input=, values= or at= "
                                "only with a Model")
        return subject
    if isinstance(subject, Model):
        return sweep(subject, input, values, at=at)
    raise ArgumentError(f"expected a Sweep (mechtol.sweep) or a Model, got {type(subject).__name__}")


def model_of(subject: Solution | Sweep | Model) -> Model:
    """The model an analysis is about, before anything is solved (what it checks first)."""
    if isinstance(subject, (Solution, Sweep)):
        return subject.model
    if isinstance(subject, Model):
        return subject
    raise ArgumentError(f"expected a Solution, a Sweep or a Model, got {type(subject).__name__}")
