"""The exceptions mechtol raises, and the checks that word them.

Every error a user can cause, by a problem file, by an argument out of range or
by a mechanism that will not assemble, is a :class:`MechtolError`; the command
line turns it into one line on stderr and exit status 2. Anything else that
escapes is a bug in mechtol. ::

    MechtolError
    ├── ProblemError        a problem description (file or Python API) is wrong
    ├── ArgumentError       an argument of an analysis is out of its range
    ├── AllocationError     specifications that no tolerances within the process limits meet
    └── SolveError          a nonlinear solve gave no trustworthy solution
        ├── ConvergenceError
        ├── AssemblyError
        └── SingularError

:class:`Stuck` is not a user's error: continuation raises it and its caller
words it (an :class:`AssemblyError`, or a sample counted as not assembled).
"""

from __future__ import annotations

import contextlib
import difflib
import math
import signal
import threading
from collections.abc import Iterable

__all__ = [
    "MechtolError",
    "ProblemError",
    "ArgumentError",
    "AllocationError",
    "SolveError",
    "NonFiniteError",
    "ResourceError",
    "OutputError",
    "ConvergenceError",
    "AssemblyError",
    "UnstableError",
    "SingularError",
    "Stuck",
    "did_you_mean",
    "located",
    "checked_number",
    "non_finite",
    "interrupted",
    "interrupts_kept",
    "checkpoint",
]


class MechtolError(Exception):
    """Base class of every error mechtol raises on purpose.

    Every error a user can cause, by a problem file, by an argument out of range or by a
    mechanism that will not assemble, is a ``MechtolError``: catch it to handle them all. The
    command line prints its message as one line on stderr (``mechtol: error: ...``) and exits
    with status 2. Anything else that escapes is a bug in mechtol. mechtol raises the subclasses
    below (and raises ``MechtolError`` itself only where none fits, e.g. a model with no input
    asked for its driving input).

    Parameters
    ----------
    message : str
        What went wrong, in the user's words; ``str(err)`` gives it back.

    Notes
    -----
    The hierarchy::

        MechtolError
        ├── ProblemError        a problem description (file or Python API) is wrong
        ├── ArgumentError       an argument of an analysis is out of its range
        ├── AllocationError     specifications no tolerances within the process limits meet
        └── SolveError          a nonlinear solve gave no trustworthy solution
            ├── ConvergenceError
            ├── AssemblyError
            └── SingularError

    Examples
    --------
    >>> import mechtol
    >>> issubclass(mechtol.ProblemError, mechtol.MechtolError)
    True
    >>> [issubclass(e, mechtol.SolveError) for e in (mechtol.ConvergenceError, mechtol.AssemblyError,
    ...                                               mechtol.SingularError)]
    [True, True, True]
    >>> try:
    ...     mechtol.loads("[paramters]")          # a misspelt table
    ... except mechtol.MechtolError as err:
    ...     print(type(err).__name__, "-", err)
    ProblemError - <string>: unknown table [paramters] (known: ...) (did you mean 'parameters'?)
    """

    def __init__(self, message: str = ""):
        # one message, as the docstring says (the subclasses that carry more define their own)
        super().__init__(message)


class ProblemError(MechtolError, ValueError):
    r"""A problem description (file or Python API) is wrong.

    The message names where: the file (``source``), the table and the key, and
    for expressions the offending token. Parts that are not known where the
    error is raised are filled in by :meth:`locate` on the way out.

    mechtol raises it from :func:`mechtol.load` and :func:`mechtol.loads` for every fault of a
    problem file (not TOML, an unknown table or key, a missing value, a value out of range, an
    undeclared name in an expression), from the :class:`~mechtol.Model` builder methods as each
    declaration is checked, when the model compiles, and from :func:`mechtol.solve` and
    :func:`mechtol.sweep` for a name that is not declared, a guess of the wrong length or sweep
    values that are not strictly monotonic. It is a ``ValueError`` too.

    Parameters
    ----------
    message : str
        What is wrong, in the user's words.
    source : str, optional
        The file (or ``"<string>"``) the problem came from.
    table : str, optional
        The TOML table, e.g. ``"parameters"`` or ``"loop"``.
    key : str, optional
        The key inside the table, e.g. ``"r1"`` or ``"r1.tol"``.
    hint : str, optional
        A suggestion, e.g. ``"did you mean 'theta2'?"``.

    Attributes
    ----------
    where : str
        ``"[table] key"``, the parts that are known (``""`` if none).

    Examples
    --------
    A misspelt key of a problem file, caught: its table, key and hint.

    >>> import mechtol
    >>> try:
    ...     mechtol.loads("[parameters]\nr1 = { nominal = 1.0, tl = 0.1 }")
    ... except mechtol.ProblemError as err:
    ...     print(err.table, err.key, err.hint)
    ...     print(err)
    parameters r1.tl did you mean 'tol'?
    <string>: [parameters] r1.tl: unknown key 'tl' (allowed: ...) (did you mean 'tol'?)

    Made directly, its parts make up the message:

    >>> print(mechtol.ProblemError("must be positive", source="a.toml", table="parameters", key="r1.tol"))
    a.toml: [parameters] r1.tol: must be positive
    """

    def __init__(self, message, *, source=None, table=None, key=None, hint=None):
        self.message = message
        self.source = _text(source)
        self.table = _text(table)
        self.key = _text(key)          # a file's key may be any TOML value (name = -1): kept as text
        self.hint = hint
        super().__init__(message)

    def locate(self, *, source=None, table=None, key=None):
        """Fill in the parts of the location that are still unknown; return self."""
        self.source = self.source or _text(source)
        self.table = self.table or _text(table)
        self.key = self.key or _text(key)
        return self

    @property
    def where(self):
        parts = []
        if self.table:
            parts.append(f"[{self.table}]")
        if self.key:
            parts.append(self.key)
        return " ".join(parts)

    def __str__(self):
        head = ": ".join(p for p in (self.source, self.where) if p)
        text = f"{head}: {self.message}" if head else self.message
        if self.hint:
            text += f" ({self.hint})"
        return text


def _text(part):
    """A part of an error's location as text (None stays None)."""
    return None if part is None else str(part)


class ArgumentError(MechtolError, ValueError):
    """An argument of an analysis is out of its range (samples < 1, an unknown objective ...).

    mechtol raises it when an analysis is called with an argument it cannot use: a sample count
    below 1, a seed that is not a non-negative integer, an unknown sampling design, method,
    objective or distribution, a probability outside its range, an object that is not a
    :class:`~mechtol.Solution` (or :class:`~mechtol.Sweep`, or model) where one is expected, a
    Solution given together with ``at=``; and for a command-line option that does not parse. The
    problem itself may be fine: that is the difference from :class:`ProblemError`. It is a
    ``ValueError`` too.

    Parameters
    ----------
    message : str
        Which argument, its value and the range it must lie in.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> try:
    ...     mechtol.monte_carlo(mechtol.solve(m), samples=0, seed=1)
    ... except mechtol.ArgumentError as err:
    ...     print(err)
    samples must be a positive integer, got 0
    """


class AllocationError(MechtolError):
    """The specifications cannot be met within the process limits, or nothing is to be allocated.

    mechtol raises it from :func:`mechtol.allocate` before any optimisation runs: no parameter
    has a cost model, no spec is declared or a named one is not, a spec cannot be met even with
    every tolerance at its process minimum ``t_min``, or a spec does not fit the mechanism (a
    ``normal`` spec whose point does not move ...). An IPOPT run that does not converge is a
    :class:`SolveError` instead.

    Parameters
    ----------
    message : str
        Which spec (or declaration) and why, e.g. what the tightest tolerances reach.

    Examples
    --------
    A gap a - b within 0.15 when each tolerance is at least 0.1: worst case 0.1 + 0.1 = 0.2.

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> _ = m.cost("a", t_min=0.1, t_max=1.0); _ = m.cost("b", t_min=0.1, t_max=1.0)
    >>> _ = m.spec("fit", "worst_case", output="gap", limit=0.15)
    >>> try:
    ...     mechtol.allocate(m)
    ... except mechtol.AllocationError as err:
    ...     print(err)
    spec 'fit' cannot be met: even with every tolerance at its process minimum (t_min) it reaches 0.2,
    above its limit 0.15
    """


class SolveError(MechtolError, RuntimeError):
    """A nonlinear solve did not give a trustworthy solution.

    The base of the errors of a position that cannot be had (:class:`ConvergenceError`,
    :class:`AssemblyError`, :class:`SingularError`, and :class:`NonFiniteError` for a result
    that is not a finite number): catch it to handle any of them. mechtol raises it itself
    when an optimisation does not converge from any start (IPOPT in :func:`mechtol.optimize`,
    :func:`mechtol.allocate`, the design), or :func:`mechtol.form` finds no design point. It is
    a ``RuntimeError`` too.

    Parameters
    ----------
    message : str
        What did not converge, and where.

    Examples
    --------
    An equation with no real solution: ``g = sqrt(a - 5)`` with a = 1.

    >>> import mechtol
    >>> m = mechtol.Model("no solution")
    >>> _ = m.parameter("a", 1.0); _ = m.unknown("g", 1.0)
    >>> _ = m.equation("g = sqrt(a - 5)"); _ = m.output("g", "g")
    >>> try:
    ...     mechtol.solve(m)
    ... except mechtol.SolveError as err:
    ...     print(type(err).__name__, isinstance(err, RuntimeError))
    ConvergenceError True
    """


class NonFiniteError(SolveError):
    """A result that is not a finite number (an output, a sensitivity, a stack-up): never shown
    as one. The message names what and where."""


class ResourceError(MechtolError):
    """A run that would not fit in memory, or would take far longer than asked: refused with the
    estimate, before it starts."""


class OutputError(MechtolError, OSError):
    """A result file could not be written (the folder cannot be made, no permission, disk full):
    the path and the system's reason. Nothing half-written is left behind."""


class ConvergenceError(SolveError):
    """Newton did not bring the residual below tolerance.

    mechtol raises it from :func:`mechtol.solve` (and so :func:`mechtol.sweep`, which starts
    from a solve) when Newton, from the guesses, fails, returns a non-finite value or leaves a
    scaled residual ``|h_i| / (size of the terms of h_i)`` above
    :data:`mechtol.solver.newton.RTOL` (1e-9). The message names the equations with the largest
    residuals and the unknowns most involved in them; a residual above 1e-3 is named a gap the
    loops cannot close (a link too short to reach).

    Parameters
    ----------
    message : str
        What failed, where (the input values) and what to check.
    worst : sequence of (str, float), optional
        The equations with the largest scaled residuals, largest first (default: none).

    Attributes
    ----------
    worst : list of (str, float)
        The equations with the largest scaled residuals, largest first.

    Examples
    --------
    A slider-crank whose coupler (r3 = 1) is too short to reach the slider line from a crank
    r2 = 3 standing at 90 deg:

    >>> import mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 3.0); _ = m.parameter("r3", 1.0)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> try:
    ...     mechtol.solve(m)
    ... except mechtol.ConvergenceError as err:
    ...     print(sorted(name for name, _ in err.worst))
    ...     print(err)
    ['loop1.x', 'loop1.y']
    the nominal solve did not converge at theta2 = 90 deg from the guesses: ... a gap the loops cannot
    close (a link too short to reach)
    """

    def __init__(self, message, worst=()):
        self.worst = list(worst)
        super().__init__(message)


class AssemblyError(SolveError):
    """The mechanism cannot be assembled at a requested input value.

    Raised by a sweep that leaves the assembly range or would jump to another
    branch. ``value`` is the last input value (declared units) reached.

    mechtol raises it from :func:`mechtol.sweep`, and from :func:`mechtol.solve` asked for an
    input value other than the declared one (reached by continuation from there), when the
    continuation cannot go on: Newton fails or would jump to another assembly branch however
    small the step. The message names the input value reached, the condition number of dh/dU
    there (large at a toggle) and the unknowns involved.

    Parameters
    ----------
    message : str
        Where the mechanism stops and on the way to which value.
    value : float, optional
        The last input value reached, in the input's declared unit (default None: not known).

    Attributes
    ----------
    value : float or None
        As given.

    Examples
    --------
    A slider-crank with crank r2 = 3 and coupler r3 = 2 assembles only while
    r2 sin(theta2) <= r3, i.e. theta2 <= asin(2/3) = 41.81 deg; asked for 60 deg:

    >>> import math, mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 3.0); _ = m.parameter("r3", 2.0)
    >>> _ = m.input("theta2", 0, unit="deg")
    >>> _ = m.unknown("theta3", 0, unit="deg"); _ = m.unknown("x", 5)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> try:
    ...     mechtol.solve(m, at={"theta2": 60})
    ... except mechtol.AssemblyError as err:
    ...     print(bool(41 < err.value <= math.degrees(math.asin(2 / 3))))
    ...     print(err)
    True
    the mechanism cannot be assembled beyond theta2 = 41... deg on the way from theta2 = 0 to 60: ...
    """

    def __init__(self, message, value=None):
        self.value = None if value is None else float(value)      # a plain number, as JSON and users take it
        super().__init__(message)


class UnstableError(AssemblyError):
    """A beam frame's equilibrium continued from rest is unstable where it was asked for.

    :func:`mechtol.solve` continues a frame's equilibrium from rest and counts the negative
    eigenvalues of its tangent stiffness on the way; where the state it reaches has any, no device
    rests in it: a device driven there has buckled into another branch at a bifurcation, or snapped at
    a limit point, before. The message says where the stability was lost; the path a device follows
    is :meth:`mechtol.analysis.path.SnapPath.solution` (a problem with a ``[path]`` table: the CLI's
    solve, analyze and sensitivity answer there).

    Parameters
    ----------
    message : str
        Where it was asked for, the negative count, and where the stability was lost.
    negative : int
        The number of negative eigenvalues of the tangent stiffness at the state reached.
    lost : float, optional
        The input value (declared unit) near which the stability was lost (None: not on this walk).

    Examples
    --------
    >>> err = UnstableError("unstable at d = 30 um", negative=2, lost=1.56)
    >>> isinstance(err, AssemblyError), err.negative, err.lost
    (True, 2, 1.56)
    """

    def __init__(self, message, negative, lost=None):
        self.negative = int(negative)
        self.lost = None if lost is None else float(lost)
        super().__init__(message, value=lost)


class SingularError(SolveError):
    """dh/dU is singular (or numerically so): the mechanism is at a toggle.

    mechtol raises it where a position is needed with a regular dh/dU and its condition
    number (dh/dU made dimensionless: each row by the size of its equation's terms, each column
    by its largest entry) is above the model's ``condition_limit`` (default
    :data:`mechtol.solver.newton.COND_LIMIT`, 1e6): at a position of :func:`mechtol.sweep`, in
    :func:`mechtol.sensitivity` (a toggle has no sensitivities, dU = -B^-1 A dX of thesis eq.
    (4.12) needs B = dh/dU invertible) and in the analyses built on it.

    Parameters
    ----------
    message : str
        Where, the condition number and the unknowns involved.
    unknowns : sequence of str, optional
        The unknowns that make up the null direction of dh/dU (default: none).
    condition : float, optional
        The condition number of the equilibrated dh/dU (default inf).

    Attributes
    ----------
    unknowns : list of str
        The unknowns that make up the null direction of dh/dU.
    condition : float
        The condition number of the equilibrated dh/dU.

    Examples
    --------
    A slider-crank with r2 = r3 at theta2 = 90 deg: the coupler stands vertical over the
    slider (x = 0), a toggle.

    >>> import mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.01); _ = m.parameter("r3", 1.0, tol=0.01)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -89.99, unit="deg"); _ = m.unknown("x", 0.01)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> try:
    ...     mechtol.sensitivity(mechtol.solve(m))
    ... except mechtol.SingularError as err:
    ...     print(sorted(err.unknowns), err.condition > 1e6)
    ['theta3', 'x'] True
    """

    def __init__(self, message, unknowns=(), condition=float("inf")):
        self.unknowns = list(unknowns)
        self.condition = condition
        super().__init__(message)


class Stuck(Exception):
    """Continuation could not go on: raised by :func:`mechtol.solver.newton.walk`, worded by its caller.

    ``fraction`` is how far along the path it got, ``U``, ``X``, ``q`` the last
    assembled position, ``condition`` and ``unknowns`` the diagnosis of dh/dU there; ``reason``
    ``"dead point"`` where the next step would change a closure's assembly sense (a dead point
    lies just ahead), else empty (Newton fails or would jump however small the step).
    """

    def __init__(self, fraction, U, X, q, condition, unknowns, reason: str = ""):
        self.fraction, self.U, self.X, self.q = fraction, U, X, q
        self.condition, self.unknowns, self.reason = condition, unknowns, reason
        super().__init__(f"stuck at {fraction:.6g} of the way")


@contextlib.contextmanager
def located(table: str, key: str | None = None):
    """Give a ProblemError raised inside the block its table and key (if it has none yet)."""
    try:
        yield
    except ProblemError as err:
        raise err.locate(table=table, key=key)


def checked_number(value, what: str, *, positive: bool = False) -> float:
    """``value`` as a float if it is a finite number (and positive, if asked); else a ProblemError.

    >>> checked_number(2, "tol")
    2.0
    >>> checked_number("2", "tol")
    Traceback (most recent call last):
    ...
    mechtol.errors.ProblemError: tol must be a number, got '2'
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ProblemError(f"{what} must be finite, got {value}")
    if positive and value <= 0:
        raise ProblemError(f"{what} must be positive, got {value:g}")
    return value


def _one_edit_apart(a: str, b: str) -> bool:
    """True if b is a with one character changed, inserted, deleted, or two neighbours swapped."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [k for k in range(len(a)) if a[k] != b[k]]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1
                                  and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]])
    short, long_ = sorted((a, b), key=len)
    return any(long_[:k] + long_[k + 1:] == short for k in range(len(long_)))


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A "did you mean" hint for a misspelt ``name``, or None if nothing is close.

    Names one edit away come first (short names like r2/r1 are too short for a
    similarity ratio), then names that look alike.

    >>> did_you_mean("r2", ["r1", "x"])
    "did you mean 'r1'?"
    >>> did_you_mean("theta_3", ["theta2", "theta3", "r1"])
    "did you mean 'theta3' or 'theta2'?"
    """
    candidates = [c for c in dict.fromkeys(candidates) if c != name]
    close = [c for c in candidates if _one_edit_apart(name, c) or c.lower() == name.lower()]
    close += [c for c in difflib.get_close_matches(name, candidates, n=3, cutoff=0.6) if c not in close]
    if not close:
        return None
    return "did you mean " + " or ".join(f"'{c}'" for c in close[:3]) + "?"


def non_finite(names, values, what: str, where: str) -> None:
    """Raise :class:`NonFiniteError` if any of ``values`` is not finite, naming those entries."""
    import numpy as np       # here, not at the top: the command line imports this module before its
                             # handling of Ctrl-C is in place, and numpy's import takes a tenth of a second

    bad = [(n, v) for n, v in zip(names, np.asarray(values, dtype=float).ravel()) if not np.isfinite(v)]
    if bad:
        listed = ", ".join(f"{n} ({v})" for n, v in bad)
        raise NonFiniteError(f"{what} {listed} {'is' if len(bad) == 1 else 'are'} not finite at {where}: a "
                             "square root or logarithm of a negative number, an overflow, or a division by zero "
                             "in the model's expressions there")


def interrupted(err: BaseException) -> bool:
    """Whether ``err`` is a Ctrl-C in disguise.

    A KeyboardInterrupt raised while CasADi is computing comes back as CasADi's RuntimeError
    ("... KeyboardInterrupt"), or, inside numpy's ``__array__`` of a CasADi matrix, as a SystemError
    with the interrupt as its context. A caller that takes a RuntimeError for a failed solve must ask
    this first, or the user's interrupt becomes one more failed Newton step.

    >>> interrupted(RuntimeError("Error in Function::call for 'rf' [Newton]: KeyboardInterrupt"))
    True
    >>> interrupted(RuntimeError("Error in Function::call for 'rf' [Newton]: NaN detected"))
    False
    """
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt) or (isinstance(err, RuntimeError) and "KeyboardInterrupt" in str(err)):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False



#: the Ctrl-Cs the handler of :func:`interrupts_kept` noted within its outermost block, which clears it
#: as it ends: until then every :func:`checkpoint` raises again
_NOTED: list = []


def _note(signum, frame):
    _NOTED.append(signum)
    raise KeyboardInterrupt


def checkpoint() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C was noted within the running :func:`interrupts_kept` block.

    It raises at every checkpoint until the outermost block ends, so an interrupt swallowed on its way,
    the one a checkpoint raised among them, stops the run at the next.
    """
    if _NOTED:
        raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_kept():
    """Within the block, a Ctrl-C is noted as well as raised, so that one swallowed on its way is not lost.

    Python raises KeyboardInterrupt wherever the main thread is when the signal is handled, and some
    places swallow it: CasADi's IPOPT interface catches it (and returns NonIpopt_Exception_Thrown), a
    C function that looks up an attribute clears every error (``PyObject_HasAttr``), a weakref callback
    or ``__del__`` discards it, an import turns it into an ImportError. A noted interrupt is raised
    again at every :func:`checkpoint` (the solver core's Newton, between Monte Carlo batches and
    reproduce targets) and when the block ends, and it wins over any other exception leaving the
    block (the failed solve or import it caused). Only the outermost block forgets it, as the
    interrupt leaves it. Blocks nest; outside the main thread, or under a SIGINT handler of someone
    else's, the block changes nothing.
    """
    ours = signal.getsignal(signal.SIGINT) is _note
    if threading.current_thread() is not threading.main_thread() or not (
            ours or signal.getsignal(signal.SIGINT) is signal.default_int_handler):
        yield
        return
    if not ours:
        _NOTED.clear()
        signal.signal(signal.SIGINT, _note)
    try:
        try:
            yield
        except KeyboardInterrupt:
            raise
        except BaseException as err:
            if _NOTED:                # what the swallowed interrupt left behind: the interrupt it is
                raise KeyboardInterrupt from err
            raise
        checkpoint()
    finally:
        if not ours:
            _forget_interrupts()


def _forget_interrupts() -> None:
    """Python's own SIGINT handler back and the noted interrupts forgotten (the outermost block's end).
    ``signal.signal`` first runs a handler whose signal is pending, ours: a Ctrl-C at that very instant
    is raised once the default handler is in place."""
    late = False
    while True:
        try:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            break
        except KeyboardInterrupt:
            late = True
    _NOTED.clear()
    if late:
        raise KeyboardInterrupt
