"""The views of ``mechtol sweep``: the band along a sweep (thesis Figure 4.4) and the share of mechanisms
that leave it somewhere in the cycle, as text (from their records) and as figures.

Examples
--------
>>> METHOD_KINDS["upcrossing"], METHOD_KINDS["pointwise_max"]
('approximation', 'lower bound (first order)')
"""

from __future__ import annotations

import numpy as np

from ..analysis.cycle import FLOOR
from . import plots
from .render import fmt, table, units

__all__ = ["band_text", "lockup_line", "band_figure", "cycle_text", "cycle_figure", "cycle_rows", "cycle_markdown", "METHOD_LABELS",
           "METHOD_KINDS"]

#: how each cycle method is named in a table
METHOD_LABELS = {"monte_carlo": "Monte Carlo (nonlinear, common samples)", "normal": "first order (normal model)",
                 "upcrossing": "upcrossing rate (Rice)", "upcrossing_bound": "first-order upper bound",
                 "pointwise_max": "worst single position"}
#: what each is, in a word or two (the record's ``methods`` says it in full)
METHOD_KINDS = {"monte_carlo": "exact on the grid", "normal": "first order, exact on the grid",
                "upcrossing": "approximation", "upcrossing_bound": "upper bound (first order)",
                "pointwise_max": "lower bound (first order)"}


def band_text(model, record) -> str:
    """The path and its n-sigma normal error along a sweep (``mechtol sweep``)."""
    comps = record["outputs"]
    n = f"{record['n']:g}"
    scalar = len(comps) == 1
    rows = [[fmt(v)] + [fmt(p, 7) for p in point] + [fmt(e, 5), fmt(w, 5)] for v, *point, e, w in
            zip(record["values"], *(record["path"][c] for c in comps), record["max_normal_error"],
                record["worst_case_normal_error"])]
    error = f"{n}-sigma error" if scalar else f"{n}-sigma normal error"
    lines = [record["problem"], table([record["input"], *comps, error, "worst case" if scalar else "worst case normal"],
                                      rows)]
    e, w = record["max_normal_error"], record["worst_case_normal_error"]
    what = f"{n}-sigma error of {comps[0]}" if scalar else f"{n}-sigma maximum normal error"
    e, w = [v for v in e if v is not None], [v for v in w if v is not None]
    lines += ["", f"{what} from {fmt(min(e), 5)} to {fmt(max(e), 5)}; "
                  f"worst case (DLM) from {fmt(min(w), 5)} to {fmt(max(w), 5)}"]
    if record.get("stopped"):
        lines.append(f"note: the point stops at {record['input']} = " + ", ".join(fmt(v) for v in record["stopped"])
                     + ": its path has no normal there, and the band is not given")
    if "lockup" in record:
        lines += ["", lockup_line(record["input"], record["lockup"], model.inputs[record["input"]].unit)]
    if "mc_check" in record:
        ch = record["mc_check"]
        rows = [[fmt(v), fmt(record["max_normal_error"][record["values"].index(v)], 5), fmt(m, 5), fmt(s, 2)]
                for v, m, s in zip(ch["values"], ch["max_normal_error"], ch["standard_error"])]
        lines += ["", f"Monte Carlo check (the same {ch['samples']} samples at every position)",
                  table([record["input"], "DLM", "Monte Carlo", "std error"], rows)]
    return "\n".join(lines)


def lockup_line(input_name: str, lk: dict, unit: str | None = None) -> str:
    """One line: the share of builds that cannot run the whole sweep (a ``lockup_record``)."""
    lo, hi = lk["monte_carlo_ci"]
    first = "n/a (not a chain of dyads)" if lk["first_order"] is None else f"{100 * lk['first_order']:.3g} %"
    where = "" if lk["worst_position"] is None else (f"; most at {input_name} = {fmt(lk['worst_position'])}"
                                                      + (f" {unit}" if unit else ""))
    return (f"lock-up: {100 * lk['monte_carlo']:.3g} % of builds cannot run the whole sweep ({lk['locked']} of "
            f"{lk['samples']} samples; 95 % interval {100 * lo:.3g}-{100 * hi:.3g} %), first order {first}{where}")


def band_figure(model, band, check=None):
    """The n-sigma maximum normal error of a band along its sweep (thesis Figure 4.4), with the
    Monte Carlo check where there is one."""
    unit = model.inputs[band.input].unit or ""
    scalar = len(band.outputs) == 1
    what = f"error of {band.outputs[0]}" if scalar else f"maximum normal error of {band.outputs[0][:-2]}"
    _, out_units = units(model)
    return plots.band(band.values, band.normal_error, n=band.n,
                      title=f"{model.name}: {band.n:g}σ {what}",
                      input_label=f"{band.input}{f' ({unit})' if unit else ''}",
                      unit=(out_units.get(band.outputs[0]) if scalar else model.length_unit) or "",
                      quantity=f"error of {band.outputs[0]}" if scalar else "maximum normal error",
                      check=None if check is None else (check.values, check.normal_error,
                                                        check.standard_error, check.samples))


def _ppm(p):
    return "" if p is None else f"{1e6 * p:,.0f}"


def cycle_forces_text(model, record) -> str:
    """Forces over the sweep (``mechtol sweep`` on a problem with loads): each effort's peak, where,
    and RMS; each joint force's peak; the shaking force and moment on the ground."""
    unit = model.inputs[record["input"]].unit or ""
    lines = [f"forces over {record['input']} (nominal)"]
    rows = [[name, fmt(e["signed"], 6), f"{fmt(e['at'], 6)} {unit}".strip(), fmt(e["rms"], 6),
             "N*m" if model.outputs[name].unit == "N*m" else "N", fmt(e["virtual_work_difference"], 2)]
            for name, e in record["efforts"].items()]
    rows += [[name, fmt(j["peak"], 6), f"{fmt(j['at'], 6)} {unit}".strip(), "-", "N", "-"]
             for name, j in record["joints"].items()]
    sh = record["shaking"]
    if sh is not None:
        rows += [["shaking force", fmt(sh["force_peak"], 6), f"{fmt(sh['force_at'], 6)} {unit}".strip(),
                  fmt(sh["force_rms"], 6), "N", "-"],
                 ["shaking moment", fmt(sh["moment_peak"], 6), f"{fmt(sh['moment_at'], 6)} {unit}".strip(),
                  fmt(sh["moment_rms"], 6), "N*m", "-"]]
    lines.append(table(["quantity", "peak", "at", "rms", "unit", "virtual work -"], rows))
    lines.append("(peak: the effort's signed value where |effort| is largest, a force's largest magnitude; "
                 "virtual work -: the largest difference of the equilibrium's effort from virtual work's; "
                 "frictionless)")
    return "\n".join(lines)


def cycle_text(model, record) -> str:
    """The share of mechanisms leaving the band somewhere along the sweep, by each method, with what
    each is and the notes (``mechtol sweep --limit``): ``record["cycle"]`` of
    :func:`~mechtol.present.records.cycle_record` per name."""
    lines = []
    for name, r in record["cycle"].items():
        band = (f"|deviation| <= {fmt(r['limit'])}" if r["limit"] is not None else
                " and ".join(x for x in (r["lsl"] is not None and f"{name} >= {fmt(r['lsl'])}",
                                         r["usl"] is not None and f"{name} <= {fmt(r['usl'])}") if x))
        where = "a closed cycle" if r["closed"] else "an open sweep"
        lines += ["", "", f"leaving the band anywhere over {r['input']} ({where}): {name}, {band}"]
        rows = []
        for key, label in METHOD_LABELS.items():
            p, floor = r[key], r.get("below", {}).get(key)
            if p is None and floor is None:
                continue
            if key == "monte_carlo":
                lo, hi = r["monte_carlo_ci"]
                extra = f"95 % CI {fmt(lo, 4)} to {fmt(hi, 4)}, {r['samples']:,} samples"
            elif key == "normal":
                extra = (f"+- {fmt(r['normal_standard_error'], 2)} " if floor is None else "") + \
                    f"({r['directions']:,} directions)"
            elif key == "pointwise_max":
                extra = f"at {r['input']} = {fmt(r['worst_position'])}"
            else:
                extra = ""
            shown = [fmt(p, 5), _ppm(p)] if floor is None else [f"< {floor:g}", f"< {1e6 * floor:g}"]
            rows.append([label, *shown, extra, METHOD_KINDS[key]])
        lines.append(table(["method", "probability", "ppm", "", "what it is"], rows))
        if r["rejects"] is not None:
            lines.append("rejects by kind: " + ", ".join(f"{k} {v}" for k, v in r["rejects"].items())
                         + f"; refined between grid positions: {r['refinement']['candidates']} samples, "
                         f"{r['refinement']['added']} added")
        lines += [f"note: {n}" for n in r["notes"]]
    return "\n".join(lines[2:])


def cycle_figure(model, result, n: float = 3.0):
    """A :class:`~mechtol.analysis.cycle.CycleReliability` drawn: the band against the limit above, the
    shares outside and gone below, the cycle probabilities as lines."""
    unit = model.inputs[result.input].unit or ""
    _, out_units = units(model)
    levels = [("cycle, first order", result.normal, {"color": "tab:green", "ls": "-"}),
              ("cycle, upcrossing (Rice)", result.upcrossing, {"color": "tab:orange", "ls": ":"}),
              ("cycle, first-order bound", result.upcrossing_bound, {"color": "tab:gray", "ls": "--"})]
    if result.monte_carlo is not None:
        levels.insert(0, ("cycle, Monte Carlo", result.monte_carlo, {"color": "tab:purple", "ls": "-."}))
    what = "path-normal error" if result.name in model.outputs and model.outputs[result.name].is_vector else "deviation"
    return plots.first_passage(
        result.values, result.mean, result.sigma, result.lower, result.upper, positions=result.positions,
        pointwise=result.pointwise, levels=levels, n=n, mc_pointwise=result.monte_carlo_pointwise,
        mc_first_passage=result.monte_carlo_first_passage,
        title=f"{model.name}: {result.name}'s {what} over the cycle",
        input_label=f"{result.input}{f' ({unit})' if unit else ''}",
        unit=(model.length_unit if what == "path-normal error" else out_units.get(result.name)) or "")


def cycle_rows(result) -> list[list]:
    """[method, probability, interval or error, what it is] for each method a cycle result has."""
    rows = []
    for key, label in METHOD_LABELS.items():
        p = getattr(result, key)
        if p is None:
            continue
        if key == "monte_carlo":
            lo, hi = result.monte_carlo_ci
            extra = f"95 % CI {lo:.4g} to {hi:.4g} ({result.samples:,} samples)"
        elif key == "normal":
            extra = f"± {result.normal_standard_error:.2g} ({result.directions:,} directions)"
        elif key == "pointwise_max":
            extra = f"at {result.input} = {result.worst_position:g}"
        else:
            extra = ""
        rows.append([label, f"< {FLOOR:g}" if key != "monte_carlo" and p < FLOOR else p, extra, result.METHODS[key]])
    return rows


def _band_words(result) -> str:
    if result.deviation:
        return f"|deviation| ≤ {result.limit:g}"
    return " and ".join(w for w in (np.isfinite(result.lower) and f"≥ {result.lower:g}",
                                    np.isfinite(result.upper) and f"≤ {result.upper:g}") if w)


def cycle_markdown(results: dict, figures: dict | None = None) -> str:
    """A Markdown section ("Over the cycle") with each name's cycle probabilities, notes and figure."""
    parts = ["## Over the cycle", ""]
    for name, r in results.items():
        parts += [f"The share of mechanisms whose {name} leaves {_band_words(r)} anywhere over {r.input} "
                  f"({'a closed cycle' if r.closed else 'an open sweep'}):", "",
                  "| method | probability | | what it is |", "|---|---|---|---|"]
        parts += [f"| {label} | {p:.4g} | {extra} | {what} |" for label, p, extra, what in cycle_rows(r)]
        parts += [""] + [f"> {note}" for note in r.notes] + ([""] if r.notes else [])
        if figures and name in figures:
            parts += [f"![{name} over the cycle]({figures[name]})", ""]
    return "\n".join(parts)

