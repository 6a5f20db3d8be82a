"""``mechtol import``: a mechanism from Pyslvs' expression or PMKS' text, as a problem file."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import ArgumentError, MechtolError
from ..model.imports import parse_pmks, parse_pyslvs, problem_tables

from ..model.problem import loads, problem_text
from ..present.files import write_text
from ..solver.assembly import reach


def add_parser(sub):
    p = sub.add_parser(
        "import", help="a problem file from a Pyslvs expression or a PMKS text file",
        description="Read a mechanism in Pyslvs' expression (M[J[R, P[x, y], L[ground, L1]], ...]) or "
                    "PMKS' text format (link,link,TYPE,x,y[,angle][,flags] a line) and write a problem "
                    "file that describes it by its joints (J0, J1, ... in the source's order); mechtol "
                    "derives its loops when it is loaded. A driver that cannot turn a full revolution is "
                    "swept between its toggles.")
    p.add_argument("format", choices=("pyslvs", "pmks"), help="the source's format")
    p.add_argument("source", metavar="SOURCE", help="a file, or (pyslvs) the expression itself")
    p.add_argument("--input", action="append", default=[], metavar="B,D",
                   help="pyslvs: the input pair, 0-based joint indices base,driven (D = B: a slider's "
                        "travel); repeatable; PMKS files name their driver")
    p.add_argument("--out", required=True, metavar="FILE.toml", help="the problem file to write")
    p.add_argument("--unit", default="mm", help="the coordinates' length unit (default mm)")
    p.add_argument("--tolerance", metavar="T",
                   help="a general tolerance of every dimension: a number (in --unit) or an ISO 2768 class "
                        "f, m, c or v")
    p.add_argument("--name", help="the problem's name (default: the source's)")
    p.set_defaults(run=run, at=[])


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
    source = Path(args.source)
    is_file = source.is_file()
    text = source.read_text(encoding="utf-8") if is_file else args.source
    tolerance = args.tolerance
    if tolerance is not None and tolerance not in ("f", "m", "c", "v"):
        try:
            tolerance = float(tolerance)
        except ValueError:
            raise ArgumentError(f"--tolerance {tolerance!r}: a number or an ISO 2768 class f, m, c, v") from None
    label = source.name if is_file else "expression"
    if args.format == "pyslvs":
        entries, pairs, name = parse_pyslvs(text), _pairs(args.input), None
    else:
        if not is_file:
            raise ArgumentError(f"{args.source}: no such file (PMKS text is read from a file)")
        entries, driver, name = parse_pmks(text)
        if args.input:
            pairs = _pairs(args.input)
        else:
            if driver is None:
                raise MechtolError("the PMKS file names no driver and has no R or P joint on two links")
            pairs = [_pmks_pair(entries, driver)]
    tables = problem_tables(entries, pairs, name=args.name or name or f"{args.format} {label}", unit=args.unit,
                            tolerance=tolerance, source=f"imported from {args.format}: {label}")
    model = loads(problem_text(tables), source=args.out)
    size = max(max(abs(c) for e in entries for c in e.at), 1.0)
    for input_name, entry in tables["inputs"].items():
        angle = entry.get("unit") == "deg"
        low, high, whole = reach(model, input_name, span=360.0 if angle else 2 * size)
        if angle and whole:
            continue
        entry["sweep"] = [round(float(low), 9), round(float(high), 9), 73]
        if not args.quiet:
            what = "cannot turn a full revolution" if angle else "slides"
            print(f"mechtol: note: {input_name} {what}: swept between where it stops, {low:g} to {high:g}",
                  file=sys.stderr)
    path = write_text(args.out, problem_text(tables))
    if not args.quiet:
        print(f"wrote {path}", file=sys.stderr)
    return 0


def _pmks_pair(entries, driver) -> tuple[int, int]:
    """PMKS drives the second link of its driver joint: the pair from the driver to another joint of it."""
    e = entries[driver]
    if e.kind == "RP":
        raise MechtolError(f"PMKS joint {driver} drives, and an RP joint cannot be an input")
    if e.kind == "P":
        return driver, driver
    link = e.links[1] if len(e.links) > 1 else e.links[0]
    other = next((k for k, o in enumerate(entries) if k != driver and link in o.links and len(o.links) >= 2), None)
    if other is None:
        raise MechtolError(f"PMKS joint {driver} drives {link}, which has no other joint")
    return driver, other
