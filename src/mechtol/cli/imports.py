"""``mechtol import``: a mechanism from Pyslvs' expression or PMKS' text, as a problem file."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import ArgumentError, MechtolError, ProblemError
from ..model.imports import parse_pmks, parse_pyslvs, pmks_input, problem_tables
from ..model.problem import loads, problem_text
from ..present.files import write_text
from ..solver.assembly import reach, sweep

#: a driver that cannot turn a full revolution (or a slider) is swept between the places it stops,
#: each end that stops at a dead point inset by this fraction of the range reached: the written sweep
#: then runs, and builds near the nominal, whose dead points lie a little to either side, run it too
INSET = 0.02
#: the sweep's positions, ends included
POSITIONS = 73


def add_parser(sub):
    p = sub.add_parser(
        "import", help="a problem file from a Pyslvs expression or a PMKS text file",
        description="Read a mechanism in Pyslvs' expression (M[J[R, P[x, y], L[ground, L1]], ...]) or "
                    "PMKS' text format (link,link,TYPE,x,y[,angle][,flags] a line, or lines separated by |) "
                    "and write a problem file that describes it by its joints (J0, J1, ... in the source's "
                    "order); mechtol derives its loops when it is loaded. SOURCE is a file, or else the text "
                    "itself. A driver that cannot turn a full revolution is swept between the places it "
                    f"stops, each end inset by {INSET:.0%} of that range from the dead point.")
    p.add_argument("format", choices=("pyslvs", "pmks"), help="the source's format")
    p.add_argument("source", metavar="SOURCE", help="a file, or the expression (text) itself")
    p.add_argument("--input", action="append", default=[], metavar="B,D",
                   help="the input pair, 0-based joint indices base,driven: the driven link's angle is that of "
                        "the vector from joint B to joint D (D = B: a slider's travel); repeatable. Required "
                        "for pyslvs; PMKS text names its driver, which this replaces")
    p.add_argument("--out", required=True, metavar="FILE.toml", help="the problem file to write")
    p.add_argument("--unit", default="mm", help="the coordinates' length unit (default mm)")
    p.add_argument("--tolerance", metavar="T",
                   help="a general tolerance of every dimension: a number (in --unit) or an ISO 2768 class "
                        "f, m, c or v")
    p.add_argument("--name", help="the problem's name (default: the source's)")
    p.set_defaults(run=run, at=[])


def source_text(source: str, fmt: str) -> tuple[str, str | None]:
    """The text of SOURCE and the name of the file it was read from (None: SOURCE is the text itself).

    A SOURCE that names no existing file is the text: however long, whatever it holds (a name too
    long for a path or with a NUL byte is text too, never an OS error)."""
    try:
        is_file = Path(source).is_file()
    except (OSError, ValueError):
        is_file = False
    if is_file:
        try:
            return Path(source).read_text(encoding="utf-8"), Path(source).name
        except OSError as err:
            raise ArgumentError(f"cannot read {source}: {err.strerror}") from None
        except UnicodeDecodeError:
            raise ArgumentError(f"{source} is not a UTF-8 text file") from None
    looks = source.lstrip().startswith("M[") if fmt == "pyslvs" else "," in source
    if not looks:
        what = "a Pyslvs expression (M[J[...], ...])" if fmt == "pyslvs" else "PMKS text (link,link,TYPE,x,y lines)"
        raise ArgumentError(f"{source!r} is no file, and not {what}")
    return source, None


def _pairs(items) -> list[tuple[int, int]]:
    pairs = []
    for item in items:
        try:
            base, driven = (int(v) for v in item.split(","))
        except ValueError:
            raise ArgumentError(f"--input {item!r}: write BASE,DRIVEN (two joint indices)") from None
        pairs.append((base, driven))
    return pairs


def run(args) -> int:
    for option, value in (("--name", args.name), ("--unit", args.unit)):
        try:        # text that goes into the file: bytes the shell passed that are not UTF-8 cannot
            if value is not None:
                value.encode("utf-8")
        except UnicodeEncodeError:
            raise ArgumentError(f"{option}: not UTF-8 text (the problem file is written in UTF-8)") from None
    text, filename = source_text(args.source, args.format)
    label = filename or ("the Pyslvs expression" if args.format == "pyslvs" else "the PMKS text")
    tolerance = args.tolerance
    if tolerance is not None and tolerance not in ("f", "m", "c", "v"):
        try:
            tolerance = float(tolerance)
        except ValueError:
            raise ArgumentError(f"--tolerance {tolerance!r}: a number or an ISO 2768 class f, m, c, v") from None
    name = None
    try:
        if args.format == "pyslvs":
            entries = parse_pyslvs(text)
            if not args.input:
                raise ArgumentError("a Pyslvs expression names no input: give the input pair, --input BASE,DRIVEN "
                                    "(0-based joint indices)")
            pairs = _pairs(args.input)
        else:
            entries, driver, name = parse_pmks(text)
            if args.input:
                pairs = _pairs(args.input)
            elif driver is None:
                raise ProblemError("the PMKS text names no driver and has no R or P joint on two links: give the "
                                   "input pair with --input BASE,DRIVEN")
            else:
                entries, pair = pmks_input(entries, driver)
                pairs = [pair]
        tables = problem_tables(entries, pairs, name=args.name or name or f"{args.format} {label}", unit=args.unit,
                                tolerance=tolerance, source=f"imported from {args.format}: {label}")
        model = loads(problem_text(tables), source=f"{label} (imported)")
        _sweep_ranges(args, model, tables, entries)
    except ProblemError as err:
        # the tables are mechtol's derivation, not the user's file: say what the mechanism is, not where
        raise MechtolError(f"cannot import {label}: {err.message}" + (f" ({err.hint})" if err.hint else "")) from None
    path = write_text(args.out, problem_text(tables))
    if not args.quiet:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _sweep_ranges(args, model, tables, entries) -> None:
    """Each input's sweep: a full turn where the driver turns one; else between the places it stops,
    each end inset by :data:`INSET` of the range, checked by sweeping it."""
    size = max(max(abs(c) for e in entries for c in e.at), 1.0)
    for input_name, entry in tables["inputs"].items():
        angle = entry.get("unit") == "deg"
        low, high, whole = reach(model, input_name, span=360.0 if angle else 2 * size)
        if angle and whole:
            continue
        value = model.inputs[input_name].value
        inset = INSET * (high - low)
        near = [end for end, gap in (("low", value - low), ("high", high - value)) if gap < inset]
        low, high = min(low + inset, value), max(high - inset, value)
        if not high > low:
            raise ProblemError(f"{input_name} cannot move from its drawn value {value:g}: the drawing is at a "
                               "dead point")
        entry["sweep"] = [round(float(low), 9), round(float(high), 9), POSITIONS]
        sweep(model, input_name, [float(v) for v in _grid(entry["sweep"])])
        if not args.quiet:
            what = "cannot turn a full revolution" if angle else "slides"
            print(f"mechtol: note: {input_name} {what}: swept between where it stops, inset by {INSET:.0%} of the "
                  f"range: {low:g} to {high:g}", file=sys.stderr)
            for end in near:
                print(f"mechtol: note: the drawing ({input_name} = {value:g}) lies within {INSET:.0%} of the range "
                      f"from the dead point at its {end} end: builds near the nominal may not reach it", file=sys.stderr)


def _grid(spec):
    start, stop, count = spec
    return [start + (stop - start) * k / (count - 1) for k in range(count)]
