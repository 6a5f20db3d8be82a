"""``mechtol solve``: the nominal position of a mechanism (and, with ``--draw``, its drawing)."""

from __future__ import annotations

import sys

from ..present.records import solution_record
from ..present.render import solution_text
from ._common import add_problem_arguments, emit, load_problem, position


def add_parser(sub):
    p = sub.add_parser("solve", help="solve the nominal position (unknowns and outputs)",
                       description="Solve h(X, U; q) = 0 at the nominal parameters and print the "
                                   "unknowns and outputs, in their declared units.")
    add_problem_arguments(p)
    p.add_argument("--draw", metavar="FILE.png",
                   help="also draw the mechanism at the position into FILE.png: its joints and links named "
                        "(a [joints] file), its frame undeformed and deformed ([frame]), or each vector loop "
                        "from the origin ([[loop]]); an explicit formula has nothing to draw")
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args, outputs=False)
    sol, _ = position(model, at)
    if args.draw:              # drawn before anything is printed: a problem with nothing to draw is an error
        from ..present.drawing import mechanism
        from ..present.files import save_figure
        from ..present.plots import close

        fig = mechanism(sol)
        try:
            path = save_figure(fig, args.draw)
        finally:
            close(fig)
    record = solution_record(sol)
    code = emit(args, model, record, solution_text)
    if args.draw and not args.quiet:
        print(f"wrote {path}", file=sys.stderr)
    return code
