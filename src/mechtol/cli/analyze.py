"""``mechtol analyze``: worst case and statistics by every method, side by side."""

from __future__ import annotations

from ..analysis.comparison import EXTRA_METHODS, METHODS, compare
from ..present.records import comparison_record
from ..present.render import comparison_text
from ._common import (add_tolerance_argument, add_backend_arguments, add_problem_arguments, budget, connect, emit, load_problem, position,
                      positive_int, progress_bar, seed)


def add_parser(sub):
    p = sub.add_parser(
        "analyze", help="worst case (DLM, vertices, IPOPT) and statistics (RSS, ellipse, Monte Carlo)",
        description="Run the methods of thesis Chapter 4 at one position and set them side by side: "
                    "worst case by DLM (4.17), vertex enumeration and optimisation (IPOPT) through the "
                    "nonlinear equations; statistics by RSS (4.18), the bivariate normal ellipse (a spatial "
                    "point: the error ellipsoid) and Monte Carlo through the nonlinear equations. Joint "
                    "clearances and tolerance zones are included. Values in declared units; deviations "
                    "are from the nominal position.")
    add_problem_arguments(p)
    p.add_argument("--method", choices=(*METHODS, *EXTRA_METHODS, "all"), default="all",
                   help="one method, or all (default); dlm and rss are always computed; sobol (global "
                        "sensitivity, N (k + 2) solves) runs when named, or with all and --sobol")
    p.add_argument("--sobol", action="store_true", help="with --method all, also the Sobol indices")
    p.add_argument("--sobol-samples", type=positive_int, default=4096, metavar="N",
                   help="rows of the Sobol estimate, a power of two (default 4096)")
    p.add_argument("--samples", type=positive_int, default=100_000, metavar="N",
                   help="Monte Carlo samples (default 100000)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="Monte Carlo seed (default 0)")
    add_backend_arguments(p)
    add_tolerance_argument(p)
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args)
    connect(args)
    sol, followed = position(model, at)
    budget(args, sol, args.samples)
    methods = (METHODS + (("sobol",) if args.sobol else ())) if args.method == "all" else ("dlm", "rss", args.method)
    # compare(model, at): the nominal solve is timed with the DLM, as the timings always were; a frame's
    # state off the drawing's continued path (a [path] problem past its snap) is given as the solution
    result = compare(sol if followed else model, None if followed else at, methods=methods, samples=args.samples, seed=args.seed,
                     mc_options={"backend": args.backend, "scheduler": args.scheduler,
                                 "progress": progress_bar(args), "sampling": args.sampling},
                     sobol_options={"samples": args.sobol_samples, "seed": args.seed})
    return emit(args, model, comparison_record(result), comparison_text)
