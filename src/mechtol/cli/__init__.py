"""The ``mechtol`` command: a thin layer over the library.

Each subcommand is a module with ``add_parser(subparsers)`` and ``run(args)``.
Errors the user can fix (a bad problem file, a mechanism that does not assemble)
print one line ``mechtol: error: ...`` on stderr and exit with status 2;
``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import logging
import os
import signal
import sys
import threading
import traceback
import warnings

from .._version import __version__
from ..errors import MechtolError, ProblemError, SolveError, checkpoint, interrupted, interrupts_kept

__all__ = ["main"]

_LOG = logging.getLogger("mechtol.cli")

#: the subcommands, each a module of this package, in the order --help lists them; imported by
#: ``_parser()`` (inside :func:`main`'s handling of Ctrl-C: the analyses they import take a while)
COMMANDS = ("solve", "sensitivity", "analyze", "sweep", "allocate", "design", "report", "reproduce", "loops",
            "imports", "fit")


def _commands(names=COMMANDS) -> list:
    import importlib

    return [importlib.import_module(f".{name}", __name__) for name in names]


def _wanted(argv: list[str] | None) -> tuple[str, ...]:
    """The subcommands a command line needs parsed: the one it names (a run imports what that command
    uses, not what the ten others do: a third of a second of start-up), none for ``--version``, every
    one for ``--help``, no command or a misspelt one (argparse lists them)."""
    if argv is None:
        return COMMANDS
    for arg in argv:
        if arg in ("--debug", "--quiet"):           # the global flags: no values
            continue
        if arg == "--version":
            return ()
        return (arg,) if arg in COMMANDS else COMMANDS
    return COMMANDS


def _parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The command line's parser, with the subcommands ``argv`` needs (every one without it)."""
    parser = argparse.ArgumentParser(
        prog="mechtol",
        description="Tolerance analysis of mechanisms: how manufacturing variation moves "
                    "the output of a mechanism (Wittwer 2001, extended).",
        epilog="Values on the command line and in the output are in each quantity's declared unit "
               "(angles declared unit = \"deg\" are in degrees). Run 'mechtol COMMAND --help' for more.")
    parser.add_argument("--version", action="version", version=f"mechtol {__version__}")
    _global_flags(parser, default=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in _commands(_wanted(argv)):
        command.add_parser(sub)
    for subparser in sub.choices.values():  # accepted after the command too
        _global_flags(subparser, default=argparse.SUPPRESS)
    return parser


def _global_flags(parser, default):
    parser.add_argument("--debug", action="store_true", default=default,
                        help="show the traceback of an error")
    parser.add_argument("--quiet", action="store_true", default=default,
                        help="no warnings or progress on stderr")


#: glibc's mallopt(M_TOP_PAD): heap kept above what is in use when it grows or shrinks
_M_TOP_PAD = -2
#: Monte Carlo frees and allocates arrays of a few MiB for every block. glibc gives such memory
#: back to the system and faults it in again on the next block once a smaller allocation has set
#: its thresholds (the pilot of a long run does): some 700,000 page faults and 2 s of system time
#: in a sweep's check of 10^7 samples. A pad keeps it in the heap; untouched pad costs nothing.
TOP_PAD = 256 << 20


def _keep_freed_memory() -> bool:
    """Ask glibc to keep :data:`TOP_PAD` bytes of heap (this process is mechtol's own); elsewhere
    nothing. True if it took."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):      # not glibc
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return mallopt(_M_TOP_PAD, TOP_PAD) == 1


#: the environment variable that hands reproduce's pinned process the read end of a pipe that held
#: this process's signal wakeup: a Ctrl-C whose handler ran in another thread (numpy's OpenBLAS
#: workers do not block SIGINT) just before the exec, too late for this process to raise it, is a byte
#: there
INTERRUPT_PIPE = "MECHTOL_INTERRUPT_PIPE"


def _as_the_reference(argv: list[str]) -> None:
    """``mechtol reproduce`` as a command runs itself again pinned to the reference platform
    (:func:`mechtol.reproduce.environment.reference_platform`), so that results/ come out byte for
    byte as committed on any x86-64 with AVX2; returns (doing nothing) where there is nothing to
    pin. Never for ``main(argv)`` called in a process of someone else's (a test, a notebook)."""
    command = next((a for a in argv if not a.startswith("-")), None)
    if command != "reproduce" or any(a in ("-h", "--help") for a in argv):
        return
    from ..reproduce.environment import reference_platform

    pins = reference_platform()
    if pins is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    # a Ctrl-C from here on reaches the new process: blocked in this thread, it waits across the exec
    # (the mask is kept, and main unblocks it inside its handling); one the C handler took in another
    # thread meanwhile is a byte in the wakeup pipe, whose read end the new process inherits
    read, write = os.pipe()
    os.set_blocking(write, False)
    os.set_inheritable(read, True)
    wakeup = signal.set_wakeup_fd(write)
    try:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        checkpoint()                               # one this process noted before: raised here
        os.execve(sys.executable, [sys.executable, "-m", "mechtol", *argv],
                  {**os.environ, **pins, INTERRUPT_PIPE: str(read)})
    finally:            # reached only where the exec did not happen: this process goes on, interruptible again
        signal.set_wakeup_fd(wakeup)
        os.close(read)
        os.close(write)
        _deliver_held_interrupts()


def _interrupts_across_exec() -> None:
    """Raise KeyboardInterrupt if the process that ran this one (:func:`_as_the_reference`) took a Ctrl-C
    it had no time to raise: a byte in the pipe named by :data:`INTERRUPT_PIPE` (taken out of the
    environment, so that nothing this process runs inherits it)."""
    fd = os.environ.pop(INTERRUPT_PIPE, None)
    if fd is None:
        return
    try:
        fd = int(fd)
        os.set_blocking(fd, False)
        taken = os.read(fd, 64)           # its write end closed with the exec: b"" when nothing came
    except (ValueError, OSError):         # not a pipe of ours (a variable set by hand)
        return
    finally:
        with contextlib.suppress(TypeError, OSError):
            os.close(fd)
    if taken:
        raise KeyboardInterrupt


def _unraisable_interrupts_quiet() -> None:
    """A Ctrl-C raised inside a ``__del__`` or a weakref callback is printed by Python as "Exception ignored
    in ..." and dropped; in mechtol's own process it is noted (:func:`mechtol.errors.interrupts_kept`) and
    raised again at the next checkpoint, so that the one line "mechtol: interrupted" is all that is said.
    Every other unraisable exception goes to Python's own hook."""
    default = sys.unraisablehook

    def hook(unraisable):
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            default(unraisable)
    sys.unraisablehook = hook


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 user error, 1 internal error, 130
    interrupted: a Ctrl-C at any moment, the imports of the first second included)."""
    try:
        # from its first line on, an interrupt is noted (errors.interrupts_kept): one that an import or
        # CasADi swallows is raised again at the next checkpoint or as the block ends, never lost
        with interrupts_kept():
            _deliver_held_interrupts()
            if argv is None:
                _unraisable_interrupts_quiet()
                _interrupts_across_exec()
            return _main(argv)
    except Exception as err:     # an interrupt in disguise, under a SIGINT handler of someone else's
        if not interrupted(err):
            raise
    except KeyboardInterrupt:
        pass
    print("mechtol: interrupted", file=sys.stderr)
    if argv is None:
        _exit_interrupted()
    return 130


def _exit_interrupted() -> None:
    """End the command-line process with status 130 now. Left to the interpreter's shutdown, an
    interrupt that arrived inside an import or across reproduce's exec could still be counted as
    unhandled there, and the process end by the signal (status -2) after saying it was interrupted.
    The exit functions run first (the temporary cache folder's removal among them)."""
    import atexit

    try:
        atexit._run_exitfuncs()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)


def _deliver_held_interrupts() -> None:
    """SIGINT unblocked if it arrived blocked (:func:`_as_the_reference` blocks it across its exec): one
    sent meanwhile is delivered now, inside main's handling. Only in the main thread, only where the
    platform has signal masks."""
    if hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread():
        if signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set()):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _main(argv: list[str] | None) -> int:
    if argv is None:
        _as_the_reference(sys.argv[1:])
    parser = _parser(sys.argv[1:] if argv is None else argv)
    _keep_freed_memory()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.ERROR if args.quiet else logging.WARNING,
                        format="mechtol: %(levelname)s: %(message)s", stream=sys.stderr)
    if args.debug:                   # mechtol's own debug lines (the warnings it caught among them)
        logging.getLogger("mechtol").setLevel(logging.DEBUG)
    # dask configures its loggers when imported (later, for --backend dask): tell it through its config
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error" if args.quiet else "warning")
    try:
        with interrupts_kept(), warnings.catch_warnings(record=True) as caught:
            # numpy's and matplotlib's warnings are not mechtol's words: every result is checked
            # (a non-finite one is an error of its own), so they go to the log, shown with --debug
            warnings.simplefilter("always")
            try:
                return args.run(args) or 0
            finally:
                for w in caught:
                    _LOG.debug("%s: %s", w.category.__name__, w.message)
    except MechtolError as err:
        if args.debug:
            traceback.print_exc()
        where = getattr(args, "problem", None)
        if isinstance(err, ProblemError) and where and not err.source:   # found after loading
            err.locate(source=str(where))
        message = f"{where}: {err}" if isinstance(err, SolveError) and where else str(err)
        print(f"mechtol: error: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed early (| head): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:  # a bug in mechtol: say so, briefly
        if interrupted(err):      # an interrupt in disguise: main says so
            raise KeyboardInterrupt from None
        if args.debug:
            traceback.print_exc()
        print(f"mechtol: internal error: {type(err).__name__}: {err} "
              "(this is a bug in mechtol; --debug shows the traceback)", file=sys.stderr)
        return 1
