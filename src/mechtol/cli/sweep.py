"""``mechtol sweep``: the error band of a point over a sweep of the input (thesis Figure 4.4)."""

from __future__ import annotations

import sys

import numpy as np

from ..analysis.bands import check_band, error_band
from ..errors import ArgumentError
from ..present.files import save_figure
from ..present.records import band_record
from ..present.render import band_figure, band_text
from ._common import (add_backend_arguments, add_problem_arguments, budget, connect, emit, load_problem,
                      positive_int, progress_bar, seed)


def add_parser(sub):
    p = sub.add_parser(
        "sweep", help="the n-sigma band over a sweep: a point's maximum normal error (Figure 4.4) or an output's",
        description="Solve every position of the input's sweep by continuation and print the point's "
                    "path and its n-sigma maximum normal (perpendicular) error by the DLM, or with "
                    "--output NAME a scalar output's n-sigma error (a speed, an acceleration); with "
                    "--samples, check it by Monte Carlo at some positions.")
    add_problem_arguments(p)
    p.add_argument("--input", metavar="NAME", help="the input to sweep (default: the one with a sweep)")
    p.add_argument("--point", metavar="NAME",
                   help="the point (a vector output) to band (default: the first; a problem described by its "
                        "joints names its point of interest first)")
    p.add_argument("--output", metavar="NAME",
                   help="band a scalar output instead (a speed, an acceleration: its n-sigma error)")
    p.add_argument("--sigma", type=float, default=3.0, metavar="N", help="sigma level (default 3)")
    p.add_argument("--samples", type=positive_int, metavar="N",
                   help="Monte Carlo samples per checked position (no check without it)")
    p.add_argument("--check-positions", type=positive_int, default=10, metavar="K",
                   help="how many evenly spread positions Monte Carlo checks (default 10)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="Monte Carlo seed (default 0)")
    p.add_argument("--plot", metavar="FILE.png", help="also draw the band into this PNG file")
    add_backend_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args)
    if args.samples:
        connect(args)
    if not args.sigma > 0:
        raise ArgumentError("--sigma must be positive")
    outputs = None
    if args.point is not None and args.output is not None:
        raise ArgumentError("--point and --output: band one of them")
    if args.output is not None:
        if args.output not in model.compiled.output_names:
            raise ArgumentError(f"--output {args.output}: not an output of the problem (one of "
                                f"{', '.join(model.compiled.output_names)})")
        outputs = (args.output,)
    if args.point is not None:
        out = model.outputs.get(args.point)
        if out is None or out.vector is None:
            vectors = [n for n, o in model.outputs.items() if o.vector is not None]
            raise ArgumentError(f"--point {args.point}: not a vector output of the problem (one of "
                                f"{', '.join(vectors) or 'none'})")
        outputs = out.components
    band = error_band(model, args.input, at=at, n=args.sigma, outputs=outputs)   # checks the point before sweeping
    check = None
    if args.samples:
        picks = np.linspace(0, len(band.values) - 1, min(args.check_positions, len(band.values)))
        budget(args, band.sweep.solution(0), args.samples * len(np.unique(picks.round())))
        check = check_band(band, picks.round().astype(int), samples=args.samples, seed=args.seed,
                           backend=args.backend, scheduler=args.scheduler, progress=progress_bar(args),
                           sampling=args.sampling)
    if args.plot:
        path = save_figure(band_figure(model, band, check), args.plot)
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)
    return emit(args, model, band_record(band, check), band_text)
