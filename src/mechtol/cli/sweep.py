"""``mechtol sweep``: the error band of a point over a sweep of the input (thesis Figure 4.4), and with
``--limit`` the share of mechanisms that leave the band anywhere in the cycle."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.cycle import cycle_reliability
from ..analysis.forces import cycle_forces
from ..analysis.lockup import lockup
from ..analysis.path import snap_path
from ..analysis.path_yield import snap_yield
from ..errors import ArgumentError
from ..present.files import save_figure
from ..present.paths import path_figure, path_record, path_text, yield_record
from ..present.records import band_record, cycle_forces_record, cycle_record, lockup_record
from ..present.sweeps import band_figure, band_text, cycle_figure, cycle_forces_text, cycle_text
from ._common import (add_tolerance_argument, add_backend_arguments, add_problem_arguments, budget, connect, emit, load_problem,
                      positive_int, progress_bar, seed)


def add_parser(sub):
    p = sub.add_parser(
        "sweep", help="the n-sigma band over a sweep: a point's maximum normal error (Figure 4.4) or an output's",
        description="Solve every position of the input's sweep by continuation and print the point's "
                    "path and its n-sigma maximum normal (perpendicular) error by the DLM, or with "
                    "--output NAME a scalar output's n-sigma error (a speed, an acceleration); with "
                    "--samples, check it by Monte Carlo at some positions, and give the share of builds that "
                    "lock (cannot assemble somewhere in the sweep: a Grashof limit crossed, a dead point "
                    "inside the stroke), by Monte Carlo at every position and to first order from the "
                    "closures' slack. With --limit NAME=EPS, also the "
                    "share of mechanisms whose NAME (a point's path-normal error, or a scalar output's "
                    "deviation) exceeds EPS anywhere in the cycle: by Monte Carlo through the nonlinear "
                    "equations (with --samples), to first order, by Rice's upcrossing rate and its bound, "
                    "beside the worst single position's. A problem with a [path] table (a bistable beam frame) "
                    "is traced through its snap instead: the principal and followed paths with each state's "
                    "stability, the bifurcations located, the snap force, the force that pulls it back and the "
                    "second stable position with their sensitivities; with --samples, the share of builds still "
                    "bistable and snapping within the spec, by Monte Carlo through the path and to first order.")
    add_problem_arguments(p)
    p.add_argument("--input", metavar="NAME", help="the input to sweep (default: the one with a sweep)")
    p.add_argument("--point", metavar="NAME",
                   help="the point (a vector output) to band (default: the first; a problem described by its "
                        "joints names its point of interest first)")
    p.add_argument("--output", metavar="NAME",
                   help="band a scalar output instead (a speed, an acceleration: its n-sigma error)")
    p.add_argument("--sigma", type=float, default=3.0, metavar="N", help="sigma level (default 3)")
    p.add_argument("--samples", type=positive_int, metavar="N",
                   help="Monte Carlo samples: the same N builds solved at every position (common samples), "
                        "for the lock-up share and the check at the checked positions (neither without it)")
    p.add_argument("--check-positions", type=positive_int, default=10, metavar="K",
                   help="how many evenly spread positions Monte Carlo checks (default 10)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="Monte Carlo seed (default 0)")
    p.add_argument("--limit", action="append", default=[], metavar="NAME=EPS",
                   help="the share of mechanisms whose NAME leaves |deviation| <= EPS (NAME's unit) anywhere in "
                        "the sweep; NAME a point (its path-normal error) or a scalar output; NAME alone: the "
                        "output's own lsl/usl. Repeatable. --samples N solves N common samples at every position")
    p.add_argument("--plot", metavar="FILE.png",
                   help="also draw the band into this PNG file (with --limit, each NAME's shares into FILE_NAME.png)")
    add_backend_arguments(p)
    add_tolerance_argument(p)
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args)
    if model.path_spec is not None:
        return _path(args, model)
    if args.samples:
        connect(args)
    if not (args.sigma > 0 and math.isfinite(args.sigma)):
        raise ArgumentError(f"--sigma {args.sigma:g}: the sigma level must be a finite positive number")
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
    limits = [limit_argument(model, text) for text in args.limit]
    band = error_band(model, args.input, at=at, n=args.sigma, outputs=outputs)   # checks the point before sweeping
    check = locked = None
    if args.samples:
        picks = np.linspace(0, len(band.values) - 1, min(args.check_positions, len(band.values)))
        picks = picks.round().astype(int)
        # the lock-up solves every sample at every position; with random samples solved here, the
        # check's positions are among them (the same samples, seed): one pass gives both
        one_pass = args.backend == "local" and args.sampling == "random"
        budget(args, band.sweep.solution(0),
               args.samples * ((0 if one_pass else len(np.unique(picks))) + len(band.values)))
        if one_pass:
            locked = lockup(band.sweep, samples=args.samples, seed=args.seed, monte_carlo_at=picks,
                            ellipse_outputs=band.outputs,
                            progress=progress_bar(args, "Monte Carlo over the cycle (check and lock-up)"))
            check = check_band(band, picks, samples=args.samples, seed=args.seed, runs=locked.runs)
        else:
            check = check_band(band, picks, samples=args.samples, seed=args.seed, backend=args.backend,
                               scheduler=args.scheduler, progress=progress_bar(args), sampling=args.sampling)
            locked = lockup(band.sweep, samples=args.samples, seed=args.seed,
                            progress=progress_bar(args, "Monte Carlo over the cycle (lock-up)"))
    cycles = {}
    for name, eps in limits:
        if args.samples:
            budget(args, band.sweep.solution(0), args.samples * len(band.values))
        cycles[name] = cycle_reliability(band.sweep, name, limit=eps, samples=args.samples or 0, seed=args.seed,
                                         progress=progress_bar(args, f"Monte Carlo over the cycle ({name})"),
                                         lockup=locked)
        if locked is not None:      # builds the cycle's refinement found locking between positions
            locked = locked.including(cycles[name].locked_between)
    if args.plot:
        written = [save_figure(band_figure(model, band, check), args.plot)]
        plot = Path(args.plot)
        for name, r in cycles.items():
            written.append(save_figure(cycle_figure(model, r, args.sigma),
                                       plot.with_name(f"{plot.stem}_{name}{plot.suffix}")))
        if not args.quiet:
            for path in written:
                print(f"wrote {path}", file=sys.stderr)
    record = band_record(band, check)
    if locked is not None:
        record["lockup"] = lockup_record(locked)
    if cycles:
        record["cycle"] = {name: cycle_record(r) for name, r in cycles.items()}
    if model.statics is not None:
        record["forces"] = cycle_forces_record(cycle_forces(band.sweep))
    return emit(args, model, record, _text)


def _path(args, model) -> int:
    """A problem with a [path] table: the principal and followed paths through its snap, their stability and
    quantities, and with --samples the bistable share and the snap force's yield (mechtol.analysis.path)."""
    for flag, value in (("--point", args.point), ("--output", args.output), ("--limit", args.limit or None)):
        if value is not None:
            raise ArgumentError(f"{flag}: a problem with a [path] table sweeps its path through the snap "
                                f"({model.path_spec.force} along its input); {flag} does not apply")
    p = snap_path(model, input=args.input)
    y = None
    if args.samples:
        y = snap_yield(p, samples=args.samples, seed=args.seed,
                       progress=progress_bar(args, "Monte Carlo through the path"))
    if args.plot:
        path = save_figure(path_figure(model, p, y), args.plot)
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)
    record = path_record(p)
    if y is not None:
        record["yield"] = yield_record(y)
    return emit(args, model, record, path_text)


def _text(model, record) -> str:
    return (band_text(model, record) + ("\n\n" + cycle_text(model, record) if "cycle" in record else "")
            + ("\n\n" + cycle_forces_text(model, record["forces"]) if "forces" in record else ""))


def limit_argument(model, text: str) -> tuple[str, float | None]:
    """``NAME=EPS`` (or ``NAME``: the output's own lsl/usl) of --limit."""
    name, sep, value = text.partition("=")
    name = name.strip()
    names = [n for n, o in model.outputs.items() if o.is_vector] + list(model.compiled.output_names)
    if name not in names:
        raise ArgumentError(f"--limit {text}: '{name}' is neither a point nor an output of the problem "
                            f"(one of {', '.join(names)})")
    if not sep:
        return name, None
    try:
        eps = float(value)
    except ValueError:
        raise ArgumentError(f"--limit {text}: EPS must be a number (in {name}'s unit), got {value!r}") from None
    if not (eps > 0 and math.isfinite(eps)):
        raise ArgumentError(f"--limit {text}: EPS must be a positive number (in {name}'s unit)")
    return name, eps
