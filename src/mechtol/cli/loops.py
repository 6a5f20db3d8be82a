"""``mechtol loops``: what mechtol derives from a mechanism described by its joints."""

from __future__ import annotations

import sys

from ..errors import ProblemError
from ..model.problem import problem_text
from ..present.files import write_text
from ..present.render import loops_text
from ._common import load_problem


def add_parser(sub):
    p = sub.add_parser(
        "loops", help="the loops, unknowns and dimensions derived from a problem's [joints]",
        description="Print what mechtol derives from a mechanism described by its joints ([joints], "
                    "[links]): the mobility, the independent loops (a cycle basis of the joint graph, "
                    "L = J - P + 1) as the links they pass, the unknowns with the drawing's guesses and the "
                    "toleranced dimensions; with --write, the equivalent vector-loop problem file.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file with a [joints] table")
    p.add_argument("--write", metavar="OUT.toml", help="write the equivalent vector-loop problem file")
    p.set_defaults(run=run, at=[])


def run(args) -> int:
    # the drawing's derivation, not compiled: linear in the joints, whatever their number (the
    # solve of a model that large refuses up front or answers: mechtol solve)
    model, _ = load_problem(args, outputs=False, compile=False)
    drawn = getattr(model, "derivation", None)
    if drawn is None:
        raise ProblemError("the problem has no [joints]: its loops are the file's own", source=args.problem)
    print(loops_text(model, drawn))
    if args.write:
        tables = drawn.tables
        if drawn.statics is not None:       # a vector-loop file has no bodies to carry them
            tables = {**tables, "parameters": {k: v for k, v in tables["parameters"].items()
                                               if k not in drawn.statics.fixed}}
            if not args.quiet:
                print("mechtol: note: the [mass] and [loads] are not written: a vector-loop file has no links to "
                      "carry them", file=sys.stderr)
        path = write_text(args.write, "# derived by mechtol loops from " + args.problem + "\n\n"
                          + problem_text(tables))
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)
    return 0
