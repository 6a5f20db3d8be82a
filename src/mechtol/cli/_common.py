"""Helpers shared by the subcommands: arguments, loading, printing a record (JSON or text), progress."""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time

from ..analysis.montecarlo import BLOCK, monte_carlo
from ..errors import ArgumentError, ProblemError, ResourceError, UnstableError
from ..model.problem import load
from ..present.records import fits_record
from ..present.render import fits_text
from ..solver.assembly import solve
from ..solver.sampling import DESIGNS

_LOG = logging.getLogger("mechtol.cli")

AT_HELP = ("set an input, in its declared unit (repeatable): --at theta6=120 means 120 degrees "
           "if theta6 is declared with unit = \"deg\"")


def add_problem_arguments(parser):
    parser.add_argument("problem", metavar="PROBLEM", help="problem file (TOML, format v1)")
    parser.add_argument("--at", action="append", default=[], metavar="NAME=VALUE", help=AT_HELP)
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object on stdout and nothing else")


TOL_HELP = ("a parameter's tolerance for this run, in its unit (repeatable): the declared tol/sigma ratio is kept "
            "(a normal's sigma = tol/3 unless declared otherwise, an exact parameter's too; a uniform's and a "
            "triangular's half-width; an asymmetric tolerance keeps its shifted mean, Cp its ratio; a measured "
            "shape scales about its mean; a pin's or hole's diameter changes its joint's clearance)")


def add_tolerance_argument(parser):
    parser.add_argument("--tol", action="append", default=[], metavar="NAME=VALUE", help=TOL_HELP)


def _assignments(option: str, items: list[str], example: str, valid, invalid: str, twice) -> dict[str, float]:
    """``NAME=VALUE`` items of a repeatable ``option`` as {name: number}: each name once (``twice(name,
    old, new)`` words the refusal), each number ``valid`` (else ``invalid``)."""
    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ArgumentError(f"{option} {item!r}: write NAME=VALUE, e.g. {option} {example}")
        try:
            number = float(value)
        except ValueError:
            raise ArgumentError(f"{option} {item!r}: {value!r} is not a number") from None
        if not valid(number):
            raise ArgumentError(f"{option} {item!r}: {invalid}")
        if name in values:
            raise ArgumentError(f"{option} {name} is given twice{twice(values[name], number)}")
        values[name] = number
    return values


def parse_tolerances(items: list[str]) -> dict[str, float]:
    """``["r2=0.02"]`` -> ``{"r2": 0.02}`` (--tol); each name once, a positive finite value."""
    return _assignments("--tol", items, "r2=0.02", lambda v: math.isfinite(v) and v > 0,
                        "a tolerance is a positive number", lambda old, new: ": give each parameter once")


def _integer(text: str, least: int, too_small: str) -> int:
    """``text`` as an integer >= ``least``, else argparse's error (``too_small`` before the value)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"{too_small}, got {value}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _integer(text, 1, "must be at least 1")


def seed(text: str) -> int:
    """argparse type: a seed, an integer >= 0."""
    return _integer(text, 0, "a seed is 0 or more")


def parse_at(items: list[str]) -> dict[str, float]:
    """``["theta6=120"]`` -> ``{"theta6": 120.0}``."""
    return _assignments("--at", items, "theta6=120", math.isfinite, "the value must be finite",
                        lambda old, new: f" ({old:g} and {new:g}): give each input once")


def load_problem(args, *, outputs: bool = True, compile: bool = True):
    """Load the problem and check the --at names against its inputs; unless ``outputs`` is False
    (``mechtol solve``, which shows the unknowns too), the problem must declare an output;
    ``compile`` False: the declarations only (``mechtol loops``), the --at names not checked."""
    model = load(args.problem, compile=compile)
    if not compile:
        return model, {}
    tolerances = parse_tolerances(getattr(args, "tol", []))
    if tolerances:
        try:
            model = model.with_tolerances(tolerances, keep_ratio=True)
        except ProblemError as err:
            err.message = f"--tol: {err.message}"
            raise err.locate(source=model.source)
    if not model.outputs and not model.unknowns:
        raise ProblemError("the problem declares no [outputs] and no [unknowns]: there is nothing to compute",
                           source=model.source)
    if not model.outputs and outputs:
        raise ProblemError("the problem declares no [outputs]: there is nothing to analyse "
                           "(mechtol solve shows the unknowns)", source=model.source)
    at = parse_at(args.at)
    try:
        model.compiled.input_vector(at)
    except ProblemError as err:
        err.message = f"--at: {err.message}"
        raise err.locate(source=model.source)
    return model, at


def position(model, at):
    """(solution, followed): the position a command answers at, :func:`mechtol.solve`'s (the drawing's
    branch continued to ``at``), and whether it is instead a [path]'s followed state (below).

    A beam frame with a ``[path]`` table whose equilibrium continued from rest is unstable at ``at``
    (the device has buckled or snapped before it) is answered where the device rests: on the followed
    path (:meth:`mechtol.analysis.path.SnapPath.solution`), said on stderr. Other inputs than the
    path's at their declared values only (the path is traced there).
    """
    try:
        return solve(model, at), False
    except UnstableError as err:
        from ..analysis.path import path_input, snap_path    # the path tracer only where it is needed
        name = path_input(model) if model.path_spec is not None else None
        if name is None or any(k != name and v != model.inputs[k].value for k, v in at.items()):
            raise
        value = at.get(name, model.inputs[name].value)
        _LOG.warning("%s = %g: the equilibrium continued from rest is unstable there (%d negative eigenvalues: "
                     "the device has left it%s); answering on the followed path of [path], where the device rests",
                     name, value, err.negative, "" if err.lost is None else f" near {err.lost:.4g}")
        return snap_path(model).solution(value), True


def print_json(data) -> None:
    json.dump(data, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def emit(args, model, record, render) -> int:
    """Print ``record`` as the one JSON object (--json) or as its text, ``render(model, record)``
    (one of :mod:`mechtol.present.render`'s). A problem with parameters fitted to measurements says
    which fits it used, in ``"fits"`` and above the text."""
    fitted = fits_record(model) if model is not None else {}
    if args.json:
        print_json({**record, "fits": fitted} if fitted else record)
    else:
        print(("\n".join(fits_text(fitted)) + "\n\n" if fitted else "") + render(model, record))
    return 0


def add_backend_arguments(parser):
    parser.add_argument("--backend", choices=("local", "dask"), default="local",
                        help="where Monte Carlo runs: here (default) or on a Dask cluster "
                             "(pip install 'mechtol[distributed]')")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask scheduler address (default: a local cluster of 2 workers)")
    parser.add_argument("--yes", action="store_true",
                        help="run even when a pilot estimates the Monte Carlo at more than an hour")
    parser.add_argument("--sampling", choices=DESIGNS, default="random",
                        help="how Monte Carlo draws: independent samples (random, default), a Latin "
                             "hypercube (lhs) or a scrambled Sobol sequence (qmc), which converge faster")


def progress_bar(args, label: str = "Monte Carlo"):
    """A progress(done, total, failed) callback drawing on stderr, or None (not a terminal, --quiet)."""
    if getattr(args, "quiet", False) or not sys.stderr.isatty():
        return None
    start = time.perf_counter()

    def draw(done, total, failed):
        rate = done / max(time.perf_counter() - start, 1e-9)
        width = 30
        filled = int(width * done / total)
        left = (total - done) / rate if rate > 0 else math.inf
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {100 * done / total:5.1f} % "
                         f"{rate:,.0f} samples/s, failed {failed}, about {_duration(left) if math.isfinite(left) else '?'} left ")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return draw


#: a Monte Carlo of this many solves or more is timed by a pilot first ...
PILOT_FROM = 10**7
#: ... and refused (unless --yes) when the pilot puts it above this many seconds
MAX_SECONDS = 3600.0
#: the pilot that times a large Monte Carlo solves this many samples
PILOT_SAMPLES = 2**16


def connect(args) -> None:
    """With --backend dask, reach the cluster before any work: an unreachable scheduler or a
    missing extra is an error of the command, not a method skipped after the rest has run."""
    if getattr(args, "backend", "local") == "dask":
        from ..solver.dask_backend import client

        client(args.scheduler)


def budget(args, solution, solves: int) -> None:
    """Refuse a Monte Carlo of ``solves`` samples that a pilot (:data:`PILOT_SAMPLES` of them, timed
    after one of its own blocks warms the solver up) estimates at more than :data:`MAX_SECONDS`."""
    if solves < PILOT_FROM or getattr(args, "yes", False):
        return
    monte_carlo(solution, samples=BLOCK, seed=0)
    t = time.perf_counter()
    monte_carlo(solution, samples=PILOT_SAMPLES, seed=1)
    rate = PILOT_SAMPLES / max(time.perf_counter() - t, 1e-9)
    seconds = solves / rate
    if seconds > MAX_SECONDS:
        raise ResourceError(f"{solves:,} Monte Carlo samples would take about {_duration(seconds)} here (a pilot "
                            f"of {PILOT_SAMPLES:,} samples ran at {rate:,.0f} samples/s): ask for fewer, or pass "
                            "--yes to run it anyway")


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= size:
            return f"{seconds / size:,.1f} {unit}"
    return f"{seconds:.0f} s"
