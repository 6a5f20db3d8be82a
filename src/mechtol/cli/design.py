"""``mechtol design``: move the nominal dimensions to lower the error (the problem's [design])."""

from __future__ import annotations

import sys
from pathlib import Path

from ..analysis.design import design, write_nominals
from ..present.files import write_text
from ..present.records import design_record
from ..present.render import design_text
from ._common import emit, load_problem, positive_int, seed


def add_parser(sub):
    p = sub.add_parser(
        "design", help="choose the nominal dimensions that lower the error (the problem's [design])",
        description="Optimise the nominal values of the [design] variables with IPOPT over every position of "
                    "the sweep at once (exact derivatives of the DLM through the mechanism's equations): "
                    "the largest (or mean) n-sigma normal error of a point's path, or, with objective = "
                    "\"allocation_cost\", the tolerance cost of [allocation] at the [specs], keeping the path "
                    "within 'within' of today's at the input values 'at' and the mechanism away from its "
                    "toggles. Several starts; the answer verified through the nonlinear equations (the new "
                    "design swept, its band checked by Monte Carlo). Lengths in declared units.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file with a [design] table")
    p.add_argument("--starts", type=positive_int, default=4, metavar="K",
                   help="IPOPT starts: today's design and K-1 seeded points of the box (default 4)")
    p.add_argument("--samples", type=positive_int, default=20_000, metavar="N",
                   help="Monte Carlo samples per checked position of the new design's band (default 20000)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="seed of the starts and the check (default 0)")
    p.add_argument("--write", metavar="FILE.toml", help="also write the problem file with the new nominal values")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")
    p.set_defaults(run=run, at=[])


def run(args) -> int:
    model, _ = load_problem(args)
    result = design(model, starts=args.starts, seed=args.seed, samples=args.samples)
    if args.write:
        text = Path(args.problem).read_text(encoding="utf-8")
        path = write_text(Path(args.write), write_nominals(text, result.values))
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)
    return emit(args, model, {"problem": model.name, "design": design_record(result)}, design_text)
