"""``mechtol fit``: the distributions of a CSV file's columns of measurements, their capability, and
the problem-file entries that use them."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..errors import ArgumentError, ProblemError
from ..model import fits
from ..present.records import fit_record, number
from ..present.render import fmt, table
from ._common import emit, positive_int, seed


def add_parser(sub):
    p = sub.add_parser("fit", help="fit distributions to a CSV of measurements (and print the entries to paste)",
                       description="Fit each numeric column of a CSV file (a header row, one measured part per "
                                   "row): normal, lognormal, Weibull, Johnson SU and SB by maximum likelihood, and "
                                   "from 500 rows the empirical distribution; the family is chosen by AIC and "
                                   "an Anderson-Darling test whose p-value allows for the estimated parameters. "
                                   "A column that holds no number (a part number) is skipped and named. With "
                                   "limits (--limits, or the tolerances a problem file declares for them), Cp, "
                                   "Cpk and the share outside; with --confidence, their bootstrap intervals.")
    p.add_argument("data", metavar="FILE.csv", help="the measurements (CSV with a header row)")
    p.add_argument("--column", action="append", default=[], metavar="NAME",
                   help="fit only this column (repeatable; default: every numeric one)")
    p.add_argument("--family", choices=[f for f in fits.FAMILIES], metavar="FAMILY",
                   help=f"fit this family instead of choosing ({', '.join(fits.FAMILIES)})")
    p.add_argument("--limits", action="append", default=[], metavar="NAME=LSL,USL",
                   help="a column's specification limits, for its capability (repeatable)")
    p.add_argument("--problem", metavar="PROBLEM",
                   help="a problem file whose parameters name this file: their nominal +- tol are the limits")
    p.add_argument("--confidence", type=float, metavar="LEVEL",
                   help="intervals of Cp, Cpk and the share outside at this confidence (0.95, say) from a "
                        "parametric bootstrap of each fit: few measurements mean an uncertain distribution")
    p.add_argument("--resamples", type=positive_int, default=200, metavar="N",
                   help="bootstrap resamples (default 200)")
    p.add_argument("--seed", type=seed, default=0, metavar="S", help="seed of the tests and the bootstrap")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")
    p.set_defaults(run=run)


def _limits(args, path: Path) -> dict[str, tuple[float, float]]:
    out = {}
    for text in args.limits:
        name, _, value = text.partition("=")
        try:
            lsl, usl = (float(v) for v in value.split(","))
        except ValueError:
            raise ArgumentError(f"--limits {text}: write NAME=LSL,USL (two numbers)") from None
        if not (math.isfinite(lsl) and math.isfinite(usl) and lsl < usl):
            raise ArgumentError(f"--limits {text}: LSL must lie below USL")
        out[name.strip()] = (lsl, usl)
    if args.problem:
        problem = Path(args.problem)
        try:
            data = tomllib.loads(problem.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise ProblemError(f"cannot read the problem file: {err}", source=str(problem)) from None
        for name, e in (data.get("parameters") or {}).items():
            if isinstance(e, dict) and "data" in e and "tol" in e and \
                    (problem.parent / e["data"]).resolve() == path.resolve():
                column = e.get("column", name)
                out.setdefault(column, (e["nominal"] - e["tol"], e["nominal"] + e["tol"]))
    return out


def run(args) -> int:
    if args.confidence is not None and not 0 < args.confidence < 1:
        raise ArgumentError("--confidence is a level between 0 and 1 (0.95, say)")
    path = Path(args.data)
    header, cells = fits.read_columns(path)
    unknown = [c for c in args.column if c not in cells]
    if unknown:
        raise ArgumentError(f"no column {', '.join(unknown)} in {path} (its columns: {', '.join(header)})")
    limits = _limits(args, path)
    missing = [name for name in limits if name not in cells]
    if missing:
        raise ArgumentError(f"--limits {missing[0]}: {path} has no column {missing[0]} (its columns: {', '.join(header)})")
    record = {"data": str(path), "rows": len(next(iter(cells.values()), [])), "columns": {}, "skipped": {}}
    for column in args.column or header:
        if not any(_number(c) for c in cells[column]):
            first = next((c for c in cells[column] if c), "")
            record["skipped"][column] = f"not numeric (row 2 holds {first!r})"
            continue
        values = fits.numeric_column(cells[column], f"{path}, column {column}")
        f = fits.fit(values, column, family=args.family, seed=args.seed)
        entry = fit_record(f)
        if column in limits:
            lsl, usl = limits[column]
            entry["limits"] = [lsl, usl]
            entry["capability"] = {k: number(v) for k, v in fits.capability(f, lsl, usl).items()}
            if args.confidence is not None:
                entry["intervals"] = {k: [number(a), number(b)] for k, (a, b) in fits.bootstrap(
                    f, lsl, usl, confidence=args.confidence, resamples=args.resamples, seed=args.seed).items()}
                entry["confidence"] = args.confidence
        entry["toml"] = _entry(column, f, path, limits.get(column))
        record["columns"][column] = entry
    if not record["columns"]:
        raise ProblemError(f"{path}: no numeric column to fit")
    return emit(args, None, record, _text)


def _number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def _entry(column: str, f, path: Path, limits) -> str:
    """The [parameters] line that uses this fit: the nominal is the drawing's (the limits' middle, else
    the fitted mean, to be replaced), the family fixed to the one chosen (no choosing again)."""
    nominal = (limits[0] + limits[1]) / 2 if limits else f.mean
    tol = f", tol = {(limits[1] - limits[0]) / 2:.6g}" if limits else ""
    return (f'{column} = {{ nominal = {nominal:.6g}, data = "{path.as_posix()}", column = "{column}"{tol}, '
            f'family = "{f.family}" }}')


def _ppm(p):
    return "-" if p is None else f"{1e6 * p:,.0f}"


def _text(model, record) -> str:
    lines = [f"{record['data']}: {record['rows']} rows"]
    for column, why in record["skipped"].items():
        lines.append(f"column {column}: {why}, skipped")
    rows = [[c, str(e["n"]), e["family"], fmt(e["mean"], 7), fmt(e["std"], 4), fmt(e["skewness"], 3),
             fmt(e["kurtosis"], 3), "-" if e["p_value"] is None else fmt(e["p_value"], 2)]
            for c, e in record["columns"].items()]
    lines += ["", table(["column", "n", "family", "mean", "sigma", "skewness", "excess kurtosis", "A-D p"], rows), ""]
    for c, e in record["columns"].items():
        lines.append(f"{c}: {e['reason']}")
        if "capability" in e:
            cap = e["capability"]
            text = (f"  against {fmt(e['limits'][0])} .. {fmt(e['limits'][1])}: Cp {fmt(cap['cp'], 3)}, "
                    f"Cpk {fmt(cap['cpk'], 3)}, outside {_ppm(cap['outside'])} ppm")
            if "intervals" in e:
                iv = e["intervals"]
                text += (f" ({100 * e['confidence']:g} % intervals, parametric bootstrap: Cp {fmt(iv['cp'][0], 3)}"
                         f"-{fmt(iv['cp'][1], 3)}, Cpk {fmt(iv['cpk'][0], 3)}-{fmt(iv['cpk'][1], 3)}, outside "
                         f"{_ppm(iv['outside'][0])}-{_ppm(iv['outside'][1])} ppm)")
            lines.append(text)
        if e["family"] == "empirical":
            lines.append("  the empirical distribution: sampling only (no FORM), and no tail beyond the data")
    lines += ["", "[parameters] entries (the data path relative to the problem file; nominal: the drawing's value)"]
    lines += [e["toml"] for e in record["columns"].values()]
    return "\n".join(lines)
