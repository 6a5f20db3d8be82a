"""The exceptions mechtol raises, and the checks that word them.

Every error a user can cause, by a problem file, by an argument out of range or
by a mechanism that will not assemble, is a :class:`MechtolError`; the command
line turns it into one line on stderr and exit status 2. Anything else that
escapes is a bug in mechtol.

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

import numpy as np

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
    """Base class of every error mechtol raises on purpose."""


class ProblemError(MechtolError, ValueError):
    """A problem description (file or Python API) is wrong.

    The message names where: the file (``source``), the table and the key, and
    for expressions the offending token. Parts that are not known where the
    error is raised are filled in by :meth:`locate` on the way out.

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
    """An argument of an analysis is out of its range (samples < 1, an unknown objective ...)."""


class AllocationError(MechtolError):
    """The specifications cannot be met within the process limits, or nothing is to be allocated."""


class SolveError(MechtolError, RuntimeError):
    """A nonlinear solve did not give a trustworthy solution."""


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

    Attributes
    ----------
    worst : list of (str, float)
        The equations with the largest scaled residuals, largest first.
    """

    def __init__(self, message, worst=()):
        self.worst = list(worst)
        super().__init__(message)


class AssemblyError(SolveError):
    """The mechanism cannot be assembled at a requested input value.

    Raised by a sweep that leaves the assembly range or would jump to another
    branch. ``value`` is the last input value (declared units) reached.
    """

    def __init__(self, message, value=None):
        self.value = value
        super().__init__(message)


class SingularError(SolveError):
    """dh/dU is singular (or numerically so): the mechanism is at a toggle.

    Attributes
    ----------
    unknowns : list of str
        The unknowns that make up the null direction of dh/dU.
    condition : float
        The condition number of the equilibrated dh/dU.
    """

    def __init__(self, message, unknowns=(), condition=float("inf")):
        self.unknowns = list(unknowns)
        self.condition = condition
        super().__init__(message)


class Stuck(Exception):
    """Continuation could not go on: raised by :func:`mechtol.solver.newton.walk`, worded by its caller.

    ``fraction`` is how far along the path it got, ``U``, ``X``, ``q`` the last
    assembled position, ``condition`` and ``unknowns`` the diagnosis of dh/dU there.
    """

    def __init__(self, fraction, U, X, q, condition, unknowns):
        self.fraction, self.U, self.X, self.q = fraction, U, X, q
        self.condition, self.unknowns = condition, unknowns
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



#: the Ctrl-Cs the handler of :func:`interrupts_kept` noted and no checkpoint has raised yet
_NOTED: list = []


def _note(signum, frame):
    _NOTED.append(signum)
    raise KeyboardInterrupt


def checkpoint() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C was noted and swallowed on its way (see :func:`interrupts_kept`)."""
    if _NOTED:
        _NOTED.clear()
        raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_kept():
    """Within the block, a Ctrl-C is noted as well as raised, so that one swallowed on its way is not lost.

    Python raises KeyboardInterrupt wherever the main thread is when the signal is handled, and some
    places swallow it: CasADi's IPOPT interface catches it (and returns NonIpopt_Exception_Thrown), a
    weakref callback or ``__del__`` discards it. A noted interrupt is raised again at the next
    :func:`checkpoint` (the solver core's Newton, between reproduce targets) or when the block ends.
    Blocks nest; outside the main thread, or under a SIGINT handler of someone else's, the block
    changes nothing.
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
        yield
    except KeyboardInterrupt:
        _NOTED.clear()
        raise
    finally:
        if not ours:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    checkpoint()
