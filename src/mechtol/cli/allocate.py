"""``mechtol allocate``: least-cost tolerances meeting the problem's [specs]."""

from __future__ import annotations

from ..analysis.allocation import allocate, verify
from ..errors import ArgumentError
from ..present.records import allocation_record
from ..present.render import allocation_text
from ._common import add_tolerance_argument, emit, load_problem, positive_int, seed


def add_parser(sub):
    p = sub.add_parser(
        "allocate", help="least-cost tolerances that meet the [specs] (tolerance allocation)",
        description="Choose the tolerances of the parameters in [allocation] to minimise their total cost "
                    "subject to every spec in [specs] (worst case, statistical, or the normal error of a "
                    "point's path, at one position or over a whole sweep), with the DLM sensitivities "
                    "held fixed; set it beside two baselines (the declared tolerances scaled by one "
                    "factor, and equal contributions) and, with --verify, check it through the nonlinear "
                    "equations (vertex enumeration, seeded Monte Carlo). Tolerances in declared units.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file with [allocation] and [specs]")
    p.add_argument("--iterations", type=int, default=None, metavar="K",
                   help="re-allocate up to K times against limits tightened where the nonlinear check "
                        "(the one --verify makes, with the same samples) fails; the final tolerances are "
                        "checked too. 0: the DLM alone. Default: 0, or 3 where a statistical spec meets an "
                        "input that is not normal (uniform, fitted to data ...), whose yield the DLM's "
                        "n sigma does not give (the output says so)")
    p.add_argument("--verify", action="store_true", help="check the allocation through the nonlinear equations")
    p.add_argument("--samples", type=positive_int, default=20_000, metavar="N",
                   help="Monte Carlo samples per checked position (default 20000)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="Monte Carlo seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")
    add_tolerance_argument(p)      # the declared tolerances the baselines scale, and those not allocated
    p.set_defaults(run=run, at=[])


def run(args) -> int:
    model, _ = load_problem(args)
    if args.iterations is not None and args.iterations < 0:
        raise ArgumentError("--iterations must be 0 or more")
    result = allocate(model, iterations=args.iterations, samples=args.samples, seed=args.seed)
    checked = None
    if args.verify:   # re-allocation already checked the final tolerances with the same samples and test
        checked = result.checks if result.checks is not None else verify(model, result, samples=args.samples,
                                                                            seed=args.seed)
    record = {"problem": model.name, **allocation_record(result, checked)}
    return emit(args, model, record, allocation_text)
