"""``mechtol report``: a Markdown page setting every method side by side, with its figure."""

from __future__ import annotations

import csv
import datetime
import io
import sys
from pathlib import Path

from ..analysis.allocation import allocate
from ..analysis.bands import error_band
from ..analysis.comparison import METHODS, compare
from ..analysis.cycle import cycle_reliability
from ..analysis.lockup import lockup
from ..errors import MechtolError
from ..present.files import save_figure, staged, write_json, write_text
from ..present.page import csv_tables, report_html
from ..present.records import comparison_record
from ..present.render import comparison_figure, comparison_markdown, histogram_figure, pareto_figure
from ..present.sweeps import cycle_figure, cycle_markdown
from ..solver.assembly import sweep
from ..solver.sampling import DESIGNS
from ._common import AT_HELP, add_tolerance_argument, load_problem, positive_int, seed
from .sweep import limit_argument


#: the common samples of the page's lock-up share (at every position of the sweep): --samples, at most this
LOCKUP_SAMPLES = 10_000


def add_parser(sub):
    p = sub.add_parser("report", help="write a Markdown report of every method at one position",
                       description="Run every method (as 'analyze --method all') and write DIR/report.md "
                                   "with the tables, DIR/summary.json with the numbers and, for a problem "
                                   "with a point (a vector output), DIR/comparison.png in the manner of "
                                   "thesis Figure 4.5.")
    p.add_argument("problem", metavar="PROBLEM", help="problem file (TOML, format v1)")
    p.add_argument("--at", action="append", default=[], metavar="NAME=VALUE", help=AT_HELP)
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write into")
    p.add_argument("--samples", type=positive_int, default=100_000, metavar="N", help="Monte Carlo samples")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="Monte Carlo seed")
    p.add_argument("--sampling", choices=DESIGNS, default="random",
                   help="how Monte Carlo draws: random (default), lhs or qmc")
    p.add_argument("--sobol", action="store_true",
                   help="also the Sobol indices through the nonlinear model (N (k + 2) solves)")
    p.add_argument("--sobol-samples", type=positive_int, default=4096, metavar="N",
                   help="rows of the Sobol estimate, a power of two (default 4096)")
    p.add_argument("--limit", action="append", default=[], metavar="NAME=EPS",
                   help="also the share of mechanisms whose NAME (a point, or a scalar output) leaves "
                        "|deviation| <= EPS anywhere over the swept input (as 'sweep --limit'); a problem's "
                        "cycle specs add theirs. Monte Carlo with --samples common samples")
    add_tolerance_argument(p)
    p.add_argument("--format", choices=("markdown", "html", "csv"), default="markdown",
                   help="markdown (report.md with PNG figures, the default), html (one self-contained "
                        "report.html: every section, figures inline, opens offline) or csv (the tables)")
    p.set_defaults(run=run)


def run(args) -> int:
    model, at = load_problem(args)
    methods = METHODS + (("sobol",) if args.sobol else ())
    result = compare(model, at, methods=methods, samples=args.samples, seed=args.seed, levels=(3.0, 4.5, 6.0),
                     mc_options={"sampling": args.sampling, "keep_samples": args.format == "html"},
                     sobol_options={"samples": args.sobol_samples, "seed": args.seed})
    failed = {}
    cycles = _cycles(args, model, failed)
    final = Path(args.out)
    # the files are written into a staging folder and moved into --out together: an interrupted or
    # failed report leaves the previous complete one (or none), never a summary without its page
    with staged(final) as out:
        files = [final / f.relative_to(out) for f in _write(args, model, result, out, cycles, failed)]
    if not args.quiet:
        for f in files:
            print(f"wrote {f}", file=sys.stderr)
    return 0


def _write(args, model, result, out: Path, cycles: dict, failed: dict) -> list[Path]:
    """The report's files, written into ``out``."""
    files = [write_json(out / "summary.json", comparison_record(result))]
    if args.format != "markdown":
        return files + _page(args, model, result, out, cycles, failed)
    figure = None
    if result.ellipse is not None or result.ellipsoid is not None:
        figure = "comparison.png"
        files.append(save_figure(comparison_figure(result), out / figure))
    extra = []
    if result.sensitivity.varies:
        extra.append("contributions.png")
        files.append(save_figure(pareto_figure(result), out / extra[-1]))
    for name in result.capability or {}:
        if result.mc is not None and result.mc.values is not None:
            extra.append(f"histogram_{name}.png")
            files.append(save_figure(histogram_figure(result, name), out / extra[-1]))
    page = comparison_markdown(result, figure=figure, source=args.problem, extra_figures=extra)
    if cycles or "cycle" in failed:
        pictures = {}
        for name, r in cycles.items():
            pictures[name] = f"cycle_{name}.png"
            files.append(save_figure(cycle_figure(model, r), out / pictures[name]))
        page = page.rstrip("\n") + "\n\n" + (cycle_markdown(cycles, pictures) if cycles else
                                             f"## Over the cycle\n\nThe cycle probability failed: {failed['cycle']}\n")
    files.append(write_text(out / "report.md", page))
    return files


def _cycles(args, model, failed: dict) -> dict:
    """The cycle probabilities --limit and the problem's cycle specs ask for, over the swept input
    (a spec's over its own); ``failed["cycle"]`` says why where they cannot be had."""
    asked = [(limit_argument(model, text), None) for text in args.limit]
    asked += [((s.point or s.output, s.limit), s.over) for s in model.specs.values() if s.kind == "cycle"]
    if not asked:
        return {}
    swept = [i.name for i in model.inputs.values() if i.sweep is not None]
    cycles = {}
    try:
        for (name, eps), over in asked:
            if over is None and len(swept) != 1:
                raise MechtolError(f"--limit {name}: the problem must sweep one input (it sweeps "
                                   f"{len(swept) or 'none'})")
            cycles[name] = cycle_reliability(sweep(model, over or swept[0]), name, limit=eps, samples=args.samples,
                                             seed=args.seed)
    except MechtolError as err:
        failed["cycle"] = str(err)
    return cycles


def _page(args, model, result, out: Path, cycles: dict, failed: dict) -> list[Path]:
    """report.html, or the tables as CSV files: with the band over the sweep, the cycle probabilities
    and the allocation where the problem has them."""
    band = allocation = None
    swept = [i.name for i in model.inputs.values() if i.sweep is not None]
    locked = None
    if model.point is not None and len(model.point) in (2, 3) and len(swept) == 1:
        try:
            band = error_band(sweep(model, swept[0]))
        except MechtolError as err:   # a sweep that does not assemble, a path that does not move: say so
            failed["band"] = f"{swept[0]}: {err}"
        else:
            try:   # the share of builds that cannot run the whole sweep, as sweep --samples gives it
                locked = lockup(band.sweep, samples=min(args.samples, LOCKUP_SAMPLES), seed=args.seed)
            except MechtolError as err:
                failed["lockup"] = str(err)
    if model.costs and model.specs:
        try:
            allocation = allocate(model)
        except MechtolError as err:
            failed["allocation"] = str(err)
    if args.format == "csv":
        files = []
        for name, rows in csv_tables(result, band, allocation, failed, cycles=cycles).items():
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerows(rows)
            files.append(write_text(out / f"{name}.csv", buf.getvalue()))
        return files
    text = Path(args.problem).read_text(encoding="utf-8")
    page = report_html(result, source=args.problem, source_text=text, band=band, allocation=allocation,
                       date=datetime.date.today().isoformat(), failed=failed, cycles=cycles, lockup=locked)
    return [write_text(out / "report.html", page)]
