"""How results are shown to a person: text tables, a Markdown page, figures.

Every view is drawn from a result, never computed here: the text of each command
from its JSON record (:mod:`mechtol.present.records`, the ``--json`` contract), so that text
and JSON always show the same numbers; the Markdown page and the figure of a
comparison from the :class:`~mechtol.analysis.comparison.Comparison` itself (they show what the
record leaves out: every vertex, the contours). :mod:`mechtol.present.plots` holds the
drawing primitives; the command line (:mod:`mechtol.cli`) prints and writes.

Examples
--------
>>> print(table(["output", "value"], [["P.x", fmt(9.3349812, 5)]]))
output  value
------  -----
P.x     9.335
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.comparison import Comparison
from . import plots

__all__ = ["fmt", "table", "units", "header", "solution_text", "sensitivity_text", "comparison_text",
           "allocation_text", "comparison_markdown", "comparison_figure", "fits_text"]


def fmt(x, digits: int = 6) -> str:
    """``x`` to ``digits`` significant digits; "-" for a number that does not exist (None, NaN, inf)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}"


def pct(x, digits: int = 6) -> str:
    """A fraction ``x`` as a percentage to ``digits`` significant digits; "-" if it does not exist."""
    return fmt(None if x is None else 100 * x, digits)


def table(headers: list[str], rows: list[list[str]]) -> str:
    """A plain text table, first column left-aligned, the others right-aligned."""
    widths = [max(len(str(r[k])) for r in [headers, *rows]) for k in range(len(headers))]
    def line(r):
        return "  ".join(str(c).ljust(w) if k == 0 else str(c).rjust(w)
                         for k, (c, w) in enumerate(zip(r, widths)))
    return "\n".join([line(headers), line(["-" * w for w in widths]), *map(line, rows)])


def units(model) -> tuple[dict[str, str], dict[str, str]]:
    """Declared unit labels ('' where none): (parameters, inputs and unknowns; outputs)."""
    labels = {}
    for group in (model.parameters, model.inputs, model.unknowns):
        for name, item in group.items():
            labels[name] = item.unit or ""
    c = model.compiled
    for name, unit in zip(c.unknown_names, c.unknown_units):      # the rates dt(u), dt2(u) too
        labels.setdefault(name, unit or "")
    outputs = {}
    for out in model.outputs.values():
        for comp in out.components:
            outputs[comp] = out.unit or (model.length_unit if out.vector is not None else None) or ""
    return labels, outputs


def fits_text(fits: dict) -> list[str]:
    """A line for each parameter fitted to measurements: its source, family, mean and sigma, and why."""
    return [f"{name}: fitted to {f['source']} ({f['n']} measurements): {f['family']}, mean {fmt(f['mean'], 7)}, "
            f"sigma {fmt(f['std'], 4)}, tol {fmt(f['tol'], 4)}; {f['reason']}" for name, f in fits.items()]


def header(model, record) -> list[str]:
    """Problem name, the inputs it was solved at, the length unit."""
    labels, _ = units(model)
    lines = [record["problem"]]
    if record["at"]:
        lines.append("at " + ", ".join(f"{k} = {fmt(v)} {labels[k]}".rstrip()
                                       for k, v in record["at"].items()))
    if model.length_unit:
        lines.append(f"lengths in {model.length_unit}")
    return lines


# -- the text of each command, from its JSON record ------------------------------------------


def solution_text(model, record) -> str:
    """The nominal position: unknowns and outputs with their units (``mechtol solve``)."""
    labels, out_labels = units(model)
    lines = header(model, record) + [""]
    rows = [[k, fmt(v, 8), labels[k]] for k, v in record["unknowns"].items()]
    if rows:
        lines += [table(["unknown", "value", "unit"], rows), ""]
    rows = [[k, fmt(v, 8), out_labels[k]] for k, v in record["outputs"].items()]
    lines += [table(["output", "value", "unit"], rows)]
    for name, e in record.get("effort_check", {}).items():
        verdict = "agree" if e["agrees"] else "DISAGREE: the force system or the loads are inconsistent"
        lines.append(f"{name}: {fmt(e['equilibrium'], 10)} {e['unit']} from the equilibrium, "
                     f"{fmt(e['virtual_work'], 10)} by virtual work ({verdict}, difference {fmt(e['difference'], 2)})")
    return "\n".join(lines)


def sensitivity_text(model, record) -> str:
    """Sensitivities, stack-ups and contributions (``mechtol sensitivity``)."""
    _, out_labels = units(model)
    outputs = list(record["outputs"])
    lines = [solution_text(model, record), "", "sensitivity dOutput/dParameter"]
    params = list(next(iter(record["sensitivity"].values()), {}))
    rows = []
    radius = {n: b.radius for b in model.compiled.blocks for n in (f"{b.name}.x", f"{b.name}.y")}
    for p in params:
        tol = model.parameters[p].tol if p in model.parameters else None
        label = f"|v|<={fmt(radius[p], 4)}" if p in radius else (fmt(tol, 4) if tol else "exact")
        rows.append([p, label] + [fmt(record["sensitivity"][o][p], 5) for o in outputs])
    lines += [table(["parameter", "tol"] + outputs, rows), ""]
    rows = [[o, fmt(record["worst_case"][o], 5), fmt(record["rss"][o], 5),
             fmt(3 * record["rss"][o], 5) if record["rss"][o] is not None else "-", out_labels[o]]
            for o in outputs]
    lines += ["stack-up (4.17), (4.18)",
              table(["output", "worst case +-", "rss sigma", "3 sigma", "unit"], rows), ""]
    contrib = record["contribution"]
    names = list(next(iter(contrib.values()), {}))
    if names:
        rows = [[p] + [pct(contrib[o][p], 4)
                       for o in outputs] for p in names]
        lines += ["percent variance contribution", table(["parameter"] + outputs, rows)]
    else:
        lines += ["no toleranced parameters: nothing varies"]
    if "contribution_by_process" in record:
        by = record["contribution_by_process"]
        first = by[outputs[0]]
        rows = [[f"{kind[:-1]} {n}"] + [pct(by[o][kind][n], 4) for o in outputs]
                for kind in ("offsets", "levels", "dimensions") for n in first[kind]]
        lines += ["", "percent variance by shared process offset, by level, and the dimensions' own",
                  table(["source"] + outputs, rows)]
    return "\n".join(lines)


def comparison_text(model, record) -> str:
    """Every method side by side (``mechtol analyze``)."""
    lines = [sensitivity_text(model, record), ""]
    outputs = list(record["outputs"])
    if "clearance" in record:
        ideal, shift = record["clearance"]["ideal"], record["clearance"]["shift"]
        rows = [[o, fmt(record["outputs"][o], 8), fmt(ideal[o], 8), fmt(shift[o], 5)] for o in outputs]
        lines += ["force-closed clearances: the nominal is the mechanism as built (mean clearance)",
                  table(["output", "as built", "no clearance", "shift"], rows), ""]
    if record["vertex"] is not None:
        rows = [[o, fmt(record["worst_case"][o], 5), fmt(record["vertex"][o][0], 5),
                 fmt(record["vertex"][o][1], 5)] for o in outputs]
        lines += ["worst case through the nonlinear equations (deviation from nominal)",
                  table(["output", "DLM +-", "vertex min", "vertex max"], rows), ""]
    opt = record["optimize"]
    if opt is not None:
        dev = ", ".join(f"{k} {fmt(v, 5)}" for k, v in opt["deviation"].items())
        lines += [f"optimisation (IPOPT, {opt['objective']}): |deviation| {fmt(opt['max_magnitude'], 6)} "
                  f"at ({dev}), {'at a vertex' if opt['at_vertex'] else 'not at a vertex'}, "
                  f"status {opt['status']}", ""]
    e = record["ellipse"]
    if e is not None:
        lines += [f"bivariate normal model of {', '.join(e['outputs'])}: sigma1 {fmt(e['sigma1'], 5)}, "
                  f"sigma2 {fmt(e['sigma2'], 5)}, theta_R {fmt(e['theta_R_deg'], 5)} deg "
                  "(from +y to the major axis)", ""]
    e = record.get("ellipsoid")
    if e is not None:
        axes = "; ".join("(" + ", ".join(fmt(v, 4) for v in a) + ")" for a in e["axes"])
        yields = ", ".join(f"{n}-sigma {pct(p, 5)} %" for n, p in e["yields"].items())
        lines += [f"trivariate normal model of {', '.join(e['outputs'])}: sigmas "
                  + ", ".join(fmt(v, 5) for v in e["sigmas"]) + f" along {axes}",
                  f"inside the ellipsoid (chi-square, 3 dof): {yields}", ""]
    mc = record["mc"]
    if mc is not None:
        fails = ", ".join(f"{k} {v}" for k, v in mc["failed"].items() if v) or "none"
        design = "" if mc["sampling"] == "random" else f", {mc['sampling']} design"
        lines += [f"Monte Carlo: {mc['samples']} samples (seed {mc['seed']}{design}), {mc['solved']} assembled, "
                  f"failed: {fails}"]
        ci = mc["intervals"]
        rows = [[o, fmt(mc["mean"][o], 8), fmt(mc["std"][o], 5),
                 f"{fmt(ci[o]['std'][0], 4)} - {fmt(ci[o]['std'][1], 4)}", fmt(record["rss"][o], 5),
                 fmt(mc["skewness"][o], 3), fmt(mc["kurtosis"][o], 4)] for o in outputs]
        lines += [table(["output", "mean", "std", "std 95 % CI", "RSS sigma", "skewness", "kurtosis"], rows)]
        lines += [f"note: {o}'s intervals assume {a}" for o in outputs for a in ci[o]["assumed"]]
        for n, (frac, lo, hi) in mc["inside"].items():
            lines.append(f"inside the {n}-sigma contour of {', '.join(mc['ellipse_outputs'])}: "
                         f"{pct(frac, 5)} % (95 % CI {pct(lo, 5)} - {pct(hi, 5)}), "
                         f"expected {pct(mc['expected'][n], 5)} %")
        lines.append("")
    rejects = record.get("rejects")
    if rejects:
        rows = []
        for o, r in rejects.items():
            mc = "-" if r["mc"] is None else f"{fmt(r['mc'][0], 4)} ({fmt(r['mc'][1], 4)} - {fmt(r['mc'][2], 4)})"
            rows.append([o, fmt(r["lsl"]), fmt(r["usl"]), fmt(r["first_order"], 4), fmt(r["second_order"], 4), mc,
                         fmt(r["form"], 4), fmt(r["sorm"], 4),
                         fmt(r["fitted"], 4) + (f" ({r['fitted_family']})" if r["fitted_family"] else "")])
        lines += ["predicted rejects against the specification limits (ppm)",
                  table(["output", "lsl", "usl", "first order", "second order", "Monte Carlo (95 % CI)", "FORM", "SORM",
                         "fitted tail"], rows), ""]
        points = [[o, p["side"], fmt(p["limit"]), fmt(p["beta"], 4), fmt(1e6 * p["probability"], 4),
                   fmt(p["breitung"], 4), fmt(p["hohenbichler"], 4), fmt(p["tvedt"], 4)]
                  for o, r in rejects.items() for p in r["form_points"]]
        if points:
            lines += ["design points (FORM and SORM at each, ppm)",
                      table(["output", "side", "limit", "beta", "FORM", "Breitung", "Hohenbichler", "Tvedt"], points),
                      ""]
        lines += [f"note: {n}" for r in rejects.values() for n in r["notes"]]
    mf = record.get("model_form")
    if mf:
        rows = [[o, fmt(v["band"], 4), fmt(v["sigma"], 4), fmt(v["fab_sigma"], 4), fmt(v["ratio"], 3)]
                for o, v in mf["outputs"].items()]
        bounds = ", ".join(f"{k} in [{fmt(lo)}, {fmt(hi)}]" for k, (lo, hi) in mf["bounds"].items())
        lines += [f"model form ({bounds}), apart from the fab",
                  table(["output", "band +-", "model sigma", "fab sigma", "model / fab"], rows), ""]
    si = record.get("sobol")
    if si:
        run = record["sobol_run"]
        rows = []
        for o, per in si.items():
            for src, v in per.items():
                rows.append([o, src, pct(v["dlm"], 4), pct(v["first"], 4),
                             f"{pct(v['first_ci'][0], 3)} - {pct(v['first_ci'][1], 3)}",
                             pct(v["total"], 4),
                             f"{pct(v['total_ci'][0], 3)} - {pct(v['total_ci'][1], 3)}"])
        dropped = f", {run['dropped']} rows dropped for failed solves" if run["dropped"] else ""
        lines += [f"Sobol indices through the nonlinear model (%; {run['samples']} rows, {run['evaluations']} solves"
                  f"{dropped}; {100 * run['confidence']:g} % intervals over {run['replicates']} scrambled replicates)",
                  table(["output", "source", "DLM", "first", "first CI", "total", "total CI"], rows)]
        lines += [f"warning: the first-order DLM contributions of {', '.join(run['flagged'])} disagree with the "
                  f"Sobol indices by more than 10 points: the linear model is not to be trusted there"
                  ] if run["flagged"] else []
        lines.append("")
    caps = record.get("capability")
    if caps:
        rows = []
        for o, cap in caps.items():
            for name, m in cap["method"].items():
                rows.append([o, name.replace("_", " "), fmt(m["cp"], 4), fmt(m["cpk"], 4), fmt(m["pp"], 4),
                             fmt(m["ppk"], 4)])
            if cap["fitted"] and cap["fitted"].get("family"):
                f = cap["fitted"]
                rows.append([o, f"fitted ({f['family']})", fmt(f["cp"], 4), fmt(f["cpk"], 4), fmt(f["pp"], 4),
                             fmt(f["ppk"], 4)])
        lines += ["capability (Pp, Ppk: the percentile method)",
                  table(["output", "method", "Cp", "Cpk", "Pp", "Ppk"], rows), ""]
    for k, why in record["skipped"].items():
        lines.append(f"skipped {k}: {why}")
    lines.append("time: " + ", ".join(f"{k} {v:.3g} s" for k, v in record["timing_s"].items()))
    return "\n".join(lines)


def allocation_text(model, record) -> str:
    """Allocated tolerances, specs, baselines and checks (``mechtol allocate``)."""
    rows = []
    for name, t in record["tolerances"].items():
        c = model.costs[name]
        rows.append([name, fmt(c.t_min, 4), fmt(c.t_max, 4), fmt(record["declared"]["tolerances"][name], 4),
                     fmt(t, 5), fmt(record["costs"][name], 5)])
    lines = [record["problem"], "", table(["parameter", "t_min", "t_max", "declared", "allocated", "cost"], rows), ""]
    rows = [[n, s["type"], fmt(s["limit"], 5), fmt(s["achieved"], 6),
             "" if s["where"] is None else ", ".join(f"{k} = {fmt(v)}" for k, v in s["where"].items())]
            for n, s in record["specs"].items()]
    lines += [table(["spec", "type", "limit", "achieved", "where largest"], rows), ""]
    lines.append(f"total cost {fmt(record['cost'], 6)} (declared tolerances: {fmt(record['declared']['cost'], 6)})")
    if record["iterations"]:
        lines.append(f"after {record['iterations']} re-allocation(s) against tightened limits: "
                     + ", ".join(f"{k} {fmt(v, 6)}" for k, v in record["effective_limits"].items()))
    for name, b in record["baselines"].items():
        label = {"scaled": "declared tolerances scaled", "equal_contribution": "equal contributions"}[name]
        if b["feasible"]:
            lines.append(f"baseline, {label}: cost {fmt(b['cost'], 6)}, saving {pct(b['saving'], 3)} %")
        else:
            lines.append(f"baseline, {label}: {b['why']}")
    for name, v in record.get("verification", {}).items():
        if v["method"] == "Monte Carlo over the cycle":
            lo, hi = v["interval"]
            lines.append(f"check {name}: Monte Carlo over the cycle, {v['samples']} common samples, "
                         f"{fmt(v['probability'], 4)} "
                         f"left |e| <= {fmt(v['limit'], 5)} somewhere (95 % CI {fmt(lo, 4)} - {fmt(hi, 4)}) against "
                         f"{fmt(v['target'], 4)}: {'passed' if v['passed'] else 'FAILED'}")
        elif v["method"] == "vertex enumeration":
            lines.append(f"check {name}: vertex enumeration at {v['positions']} position(s), nonlinear worst case "
                         f"{fmt(v['nonlinear_worst'], 6)} against {fmt(v['limit'], 5)}: "
                         f"{'passed' if v['passed'] else 'FAILED'}")
        else:
            lo, hi = v["interval"]
            lines.append(f"check {name}: Monte Carlo, {v['samples']} samples per position, worst {pct(v['inside'], 5)} % "
                         f"within {fmt(v['limit'], 5)} (95 % CI {pct(lo, 5)} - {pct(hi, 5)}) against the target "
                         f"{pct(v['target'], 5)} %: {'passed' if v['passed'] else 'FAILED'}")
    if record.get("verified"):
        lines.append("the final tolerances pass the nonlinear check the re-allocation makes")
    elif record.get("unverified"):
        lines.append(f"not verified: {record['unverified']}")
    lines += [f"note: {n}" for n in record.get("notes", ())]
    return "\n".join(lines)


# -- the comparison's page and figure, from the Comparison ------------------------------------


def comparison_markdown(result: Comparison, *, figure: str | None = None, source: str | None = None,
                        extra_figures=()) -> str:
    """A Markdown page of the comparison: the methods side by side (``figure``: its PNG's file name;
    ``extra_figures``: the Pareto chart's and the histograms' file names)."""
    model, sol, sens = result.model, result.solution, result.sensitivity
    lines = [f"# {model.name}", ""]
    if source:
        lines += [f"Problem file: `{source}`", ""]
    at = ", ".join(f"{k} = {v:g}" for k, v in sol.at.items())
    if at:
        lines += [f"Position: {at} (declared units).", ""]
    if model.length_unit:
        lines += [f"Lengths in {model.length_unit}.", ""]
    fitted = [p for p in model.parameters.values() if p.fit is not None]
    if fitted:
        lines += ["Parameters fitted to measurements:", ""] + [
            f"- {p.name}: {p.fit.source} ({p.fit.n} rows), {p.fit.family}, mean {fmt(p.fit.mean, 7)}, sigma "
            f"{fmt(p.fit.std, 4)}; {p.fit.reason}" for p in fitted] + [""]
    if model.clearances or model.features:
        lines += ["Joint clearances and zones: " + ", ".join(
            [f"{n} ({cl.model})" for n, cl in model.clearances.items()]
            + [f"{n} ({f.kind} {f.zone:g})" for n, f in model.features.items()]) + ".", ""]
    if result.ideal is not None:
        lines += ["## As built", "", "Force-closed pins: the nominal is the mechanism as built (mean clearance), "
                  "against the ideal one with every clearance closed.", "",
                  "| output | as built | no clearance | shift |", "|---|---|---|---|"]
        lines += [f"| {o} | {fmt(v, 7)} | {fmt(result.ideal.outputs[o], 7)} | {fmt(result.shift[o], 5)} |"
                  for o, v in sol.outputs.items()] + [""]
    lines += ["## Worst case", "", "Half-widths (DLM, eq. 4.17) and the range of the deviation from nominal "
              "through the nonlinear equations.", "",
              "| output | nominal | DLM ± | vertex min | vertex max |", "|---|---|---|---|---|"]
    v = result.vertices
    for i, o in enumerate(sens.output_names):
        lo = v.low[i] if v is not None else None
        hi = v.high[i] if v is not None else None
        lines.append(f"| {o} | {fmt(sol.y[i] / model.compiled.y_scale[i], 7)} | {fmt(sens.worst_case[i], 5)} | "
                     f"{fmt(lo, 5)} | {fmt(hi, 5)} |")
    lines.append("")
    if v is not None:
        failed = sum(v.failed.values())
        grid = (f" (each link vertex with {', '.join(v.block_names)} at {v.directions} directions each, "
                "at c_max)") if v.block_names else ""
        lines += [f"{len(v.signs)} vertices{grid}, {failed} failed to assemble." if failed
                  else f"{len(v.signs)} vertices{grid}, all assembled.", ""]
    if result.optimum is not None:
        o = result.optimum
        dev = ", ".join(f"{n} {d:+.5g}" for n, d in zip(o.output_names, o.deviation))
        lines += [f"Optimisation (IPOPT, {o.objective}): |Δ| = {o.magnitude:.5g} at ({dev}); "
                  f"status {o.status}; {'at a vertex' if o.at_vertex else 'not at a vertex'}.", ""]
        if result.best_vertex_magnitude is not None:
            lines += [f"Best vertex |Δ| = {result.best_vertex_magnitude:.5g}.", ""]
    lines += ["## Statistics", "", "| output | RSS σ (4.18) | 3σ | Monte Carlo mean − nominal | Monte Carlo σ |",
              "|---|---|---|---|---|"]
    mc = result.mc
    for i, o in enumerate(sens.output_names):
        mean = mc.mean[i] - mc.nominal[i] if mc is not None else None
        sd = mc.std[i] if mc is not None else None
        lines.append(f"| {o} | {fmt(sens.rss[i], 5)} | {fmt(3 * sens.rss[i], 5)} | {fmt(mean, 5)} | {fmt(sd, 5)} |")
    lines.append("")
    if result.ellipse is not None:
        e = result.ellipse
        lines += [f"Bivariate normal model of {', '.join(e.names)} (4.19)-(4.23): σ1 = {e.sigma1:.5g}, "
                  f"σ2 = {e.sigma2:.5g}, θR = {np.degrees(e.theta_R):.4g}° (from +y to the major axis).", ""]
    if result.ellipsoid is not None:
        e = result.ellipsoid
        axes = "; ".join("(" + ", ".join(f"{v:.4f}" for v in a) + ")" for a in e.axes.T)
        lines += [f"Trivariate normal model of {', '.join(e.names)}: principal σ = "
                  + ", ".join(f"{v:.5g}" for v in e.sigmas) + f" along {axes}; the normal model holds "
                  f"{100 * e.yield_(3.0):.3f} % inside the 3σ ellipsoid (χ², 3 dof).", ""]
    if mc is not None:
        fails = ", ".join(f"{k} {n}" for k, n in mc.failed.items() if n) or "none"
        lines += [f"Monte Carlo: {mc.samples:,} samples (seed {mc.seed}), {mc.solved:,} assembled; "
                  f"failed: {fails}.", "",
                  f"| contour of {', '.join(mc.ellipse_outputs)} | expected (χ², normal linear model) "
                  "| Monte Carlo inside (95 % CI) |",
                  "|---|---|---|"]
        for n, (frac, lo, hi) in mc.inside.items():
            lines.append(f"| {n:g}σ | {100 * mc.expected[n]:.3f} % | "
                         f"{100 * frac:.3f} % ({100 * lo:.3f} – {100 * hi:.3f}) |")
        lines.append("")
    contrib = sens.source_contribution
    lines += ["## Percent variance contribution", "", "| parameter | " + " | ".join(sens.output_names) + " |",
              "|---|" + "---|" * len(sens.output_names)]
    for j, name in enumerate(sens.sources):
        lines.append(f"| {name} | " + " | ".join(pct(contrib[i, j], 4) for i in
                                                 range(len(sens.output_names))) + " |")
    lines.append("")
    if result.rejects:
        lines += ["## Predicted rejects against the specification limits", "",
                  "| output | LSL | USL | first order (ppm) | second order (ppm) | Monte Carlo (ppm, 95 % CI) | "
                  "FORM (ppm) | SORM (ppm) | fitted tail (ppm) |", "|---|---|---|---|---|---|---|---|---|"]
        for name, r in result.rejects.items():
            mcs = "-" if r.mc is None else f"{r.mc[0]:.4g} ({r.mc[1]:.4g} – {r.mc[2]:.4g})"
            fit = "-" if r.fitted is None else f"{r.fitted:.4g} ({r.fitted_family.replace('_', ' ')})"
            lines.append(f"| {name} | {fmt(r.lsl, 5)} | {fmt(r.usl, 5)} | {fmt(r.first_order, 4)} | "
                         f"{fmt(r.second_order, 4)} | {mcs} | {fmt(r.form, 4)} | {fmt(r.sorm, 4)} | {fit} |")
        notes = [n for r in result.rejects.values() for n in r.notes]
        lines += [""] + [f"- {n}" for n in notes] + ([""] if notes else [])
    if result.capability:
        lines += ["## Capability", "", "Cp, Cpk from each method's mean and σ; Pp, Ppk by the percentile method "
                  "(ISO 22514-2: the 0.135, 50 and 99.865 % quantiles).", "",
                  "| output | method | Cp | Cpk | Pp | Ppk |", "|---|---|---|---|---|---|"]
        for name, cap in result.capability.items():
            rows = list(cap.methods.items()) + ([(f"fitted ({cap.fitted['family'].replace('_', ' ')})", cap.fitted)]
                                                if cap.fitted and cap.fitted.get("family") else [])
            for method, m in rows:
                lines.append(f"| {name} | {method.replace('_', ' ')} | {fmt(m['cp'], 4)} | {fmt(m['cpk'], 4)} | "
                             f"{fmt(m['pp'], 4)} | {fmt(m['ppk'], 4)} |")
            if cap.skewness is not None:
                lines.append(f"| {name} | Monte Carlo skewness {cap.skewness:.3g}, kurtosis {cap.kurtosis:.4g} | | | | |")
        lines.append("")
    if result.sobol is not None:
        si = result.sobol
        lines += ["## Global sensitivity (Sobol indices)", "",
                  f"Through the nonlinear model: {si.samples:,} rows, {si.evaluations:,} solves"
                  + (f", {si.dropped} rows dropped for failed solves" if si.dropped else "")
                  + f"; {100 * si.confidence:g} % intervals, Student's t over {si.replicates} independently "
                    "scrambled replicates.", "",
                  "| output | source | DLM first order | Sobol first order | Sobol total |", "|---|---|---|---|---|"]
        for i, o in enumerate(si.output_names):
            for j, src in enumerate(si.sources):
                dlm = "-" if np.isnan(si.dlm[i, j]) else f"{100 * si.dlm[i, j]:.3g} %"
                lines.append(f"| {o} | {src} | {dlm} | {100 * si.first[i, j]:.3g} % "
                             f"({100 * si.first_ci[i, j, 0]:.3g} – {100 * si.first_ci[i, j, 1]:.3g}) | "
                             f"{100 * si.total[i, j]:.3g} % ({100 * si.total_ci[i, j, 0]:.3g} – "
                             f"{100 * si.total_ci[i, j, 1]:.3g}) |")
        lines.append("")
        if si.dlm_missing:
            lines += [f"No DLM share for {', '.join(si.dlm_missing)} (-): the first-order model gives "
                      f"{'it' if len(si.dlm_missing) == 1 else 'them'} no variance at all.", ""]
        if si.flagged:
            lines += [f"**The first-order DLM contributions of {', '.join(si.flagged)} disagree with the Sobol "
                      "indices by more than 10 points: the linear model is not to be trusted there.**", ""]
    if result.skipped:
        lines += ["## Skipped", ""] + [f"- {k}: {why}" for k, why in result.skipped.items()] + [""]
    lines += ["## Timing", "", "| method | seconds |", "|---|---|"]
    lines += [f"| {k} | {t:.3g} |" for k, t in result.timing_s.items()] + [""]
    if figure:
        lines += [f"![The methods side by side]({figure})", ""]
    for png in extra_figures:
        lines += [f"![{png.removesuffix('.png')}]({png})", ""]
    return "\n".join(lines)


def comparison_figure(result: Comparison):
    """The comparison's point errors in the manner of thesis Figure 4.5: the DLM box, the RSS box,
    the 3 and 6 sigma ellipses, the vertices and the optimum (a spatial point: the ellipsoid's
    three projections)."""
    if result.ellipsoid is not None:
        return _spatial_figure(result)
    e, sens = result.ellipse, result.sensitivity
    idx = [sens.output_names.index(o) for o in e.names]
    vert = None
    if result.vertices is not None:
        vert = result.vertices.deviations[:, idx]
    opt = None
    if result.optimum is not None and tuple(result.optimum.output_names) == tuple(e.names):
        opt = result.optimum.deviation
    return plots.point_errors(
        title=f"{result.model.name}: every method", unit=result.model.length_unit or "", names=e.names,
        boxes=[("DLM worst case", sens.worst_case[idx]), ("RSS ±3σ", 3 * sens.rss[idx])],
        contours=[(f"{n:g}σ ellipse", e.contour(n) - e.center) for n in (3.0, 6.0) if e.V2 > 0],
        vertices=vert, optimum=opt, cloud=None)


def ellipsoid_outlines(e, n: float) -> list:
    """The n-sigma ellipsoid's shadows on the (x, y), (x, z), (y, z) planes, about the centre."""
    return [e.projection(i, j).contour(n) - e.center[[i, j]] for i, j in plots.PROJECTIONS]


def _spatial_figure(result: Comparison):
    e, sens = result.ellipsoid, result.sensitivity
    idx = [sens.output_names.index(o) for o in e.names]
    vert = None if result.vertices is None else result.vertices.deviations[:, idx]
    opt = None
    if result.optimum is not None and tuple(result.optimum.output_names) == tuple(e.names):
        opt = result.optimum.deviation
    return plots.projections(
        title=f"{result.model.name}: every method (the error ellipsoid seen along each axis)",
        unit=result.model.length_unit or "", names=e.names,
        boxes=[("DLM worst case", sens.worst_case[idx]), ("RSS ±3σ", 3 * sens.rss[idx])],
        contours=[(f"{n:g}σ ellipsoid's outline", ellipsoid_outlines(e, n)) for n in (3.0, 6.0)
                  if e.variances[-1] > 0],
        vertices=vert, optimum=opt)


def pareto_figure(result: Comparison, outputs=None, top: int = 12):
    """The variance contributions of each output (at most four) as a Pareto chart: the DLM's
    first-order shares, and the Sobol indices with their intervals where they were computed."""
    sens, si = result.sensitivity, result.sobol
    outputs = list(outputs or (si.output_names if si is not None else sens.output_names))[:4]
    panels = []
    for o in outputs:
        if si is not None and o in si.output_names:
            i = si.output_names.index(o)
            series = [("DLM, first order", np.nan_to_num(si.dlm[i]), None),
                      ("Sobol first order", si.first[i], si.first_ci[i]),
                      ("Sobol total", si.total[i], si.total_ci[i])]
            panels.append((o, si.sources, series))
        else:
            i = sens.output_names.index(o)
            panels.append((o, sens.sources, [("DLM, first order", np.nan_to_num(sens.source_contribution[i]), None)]))
    return plots.pareto(panels, title=f"{result.model.name}: what the variance comes from", top=top)


def histogram_figure(result: Comparison, output: str, bins: int = 80):
    """A limited output's Monte Carlo histogram (its kept samples) with the spec limits, the
    first-order normal model, the second-order one and the four-moment fitted curve."""
    mc = result.mc
    k = mc.output_names.index(output)
    v = mc.values[:, k]
    counts, edges = np.histogram(v, bins=bins)
    o = result.model.outputs[output]
    lo, hi = min(edges[0], o.lsl if o.lsl is not None else edges[0]), max(edges[-1], o.usl if o.usl is not None
                                                                           else edges[-1])
    x = np.linspace(lo, hi, 801)
    curves = []
    cap = (result.capability or {}).get(output)
    for name, style in (("first_order", {"color": "tab:blue", "ls": "--"}),
                        ("second_order", {"color": "tab:green", "ls": ":"})):
        m = cap.methods.get(name) if cap is not None else None
        if m is not None and m["std"] > 0:
            pdf = np.exp(-0.5 * ((x - m["mean"]) / m["std"]) ** 2) / (m["std"] * math.sqrt(2 * math.pi))
            curves.append((f"normal, {name.replace('_', ' ')} (mean, σ)", x, pdf, style))
    if cap is not None and cap.fitted and cap.fitted.get("_curve") is not None:
        curves.append((f"four-moment fit ({cap.fitted['family'].replace('_', ' ')})", x,
                       np.asarray(cap.fitted["_curve"].pdf(x), dtype=float), {"color": "tab:purple"}))
    unit = o.unit or ""
    return plots.histogram(edges, counts, title=f"{result.model.name}: {output}", lsl=o.lsl, usl=o.usl,
                           xlabel=f"{output}{f' ({unit})' if unit else ''}", curves=curves)


def design_text(model, record) -> str:
    """The design's variables, objective, constraints and verification (``mechtol design``)."""
    d = record["design"]
    rows = [[k, fmt(v["before"], 6), fmt(v["after"], 6), f"{fmt(v['bounds'][0])} - {fmt(v['bounds'][1])}"]
            for k, v in d["variables"].items()]
    lines = [record["problem"], table(["variable", "before", "after", "bounds"], rows), ""]
    o = d["objective"]
    lines.append(f"objective {o['kind']}: {fmt(o['before'], 5)} -> {fmt(o['after'], 5)} (the linear model; "
                 f"IPOPT {d['status']}, starts: {', '.join(s['status'] for s in d['starts'])})")
    if d["tolerances"]:
        lines.append("tolerances: " + ", ".join(f"{k} {fmt(t, 4)}" for k, t in d["tolerances"].items()))
    c = d["constraints"]
    if c["path"]["within"] is not None:
        lines.append(f"path: within {fmt(c['path']['max_deviation'], 4)} of today's at {len(c['path']['at'])} positions "
                     f"(limit {fmt(c['path']['within'])}): {'met' if c['path']['met'] else 'NOT MET'}")
    lines.append(f"toggle margin: det B at least {fmt(c['toggle']['smallest'], 4)} of today's (limit "
                 f"{fmt(c['toggle']['margin'])}): {'met' if c['toggle']['met'] else 'NOT MET'}")
    v = d["verification"]
    mc = v["mc_check"]
    worst = max(abs(z) for z in mc["z"]) if mc["z"] else 0.0
    lines.append(f"verified by continuation: largest normal error {fmt(v['max_normal_error'], 5)}, mean "
                 f"{fmt(v['mean_normal_error'], 5)}; Monte Carlo at {len(mc['values'])} positions "
                 f"({mc['samples']} samples): largest disagreement {worst:.1f} standard errors")
    return "\n".join(lines)


# -- a mechanism's joints, what mechtol derives from them (mechtol loops) ---------------------


def loops_text(model, drawn) -> str:
    """The mobility, links, loops, unknowns and dimensions derived from a problem's [joints]."""
    t = drawn.tables
    kinds = [j.kind for j in drawn.joints.values() if j.kind != "point"]
    links = sorted({ln for j in drawn.joints.values() for ln in j.links}, key=lambda n: (n != "ground", n))
    edges = sum(len(j.links) - 1 for j in drawn.joints.values() if j.kind != "point")
    lines = [model.name, "",
             f"links {len(links)} ({', '.join(links)}); joints {len(kinds)} ("
             + ", ".join(f"{kinds.count(k)} {k}" for k in ("R", "P", "RP") if kinds.count(k)) + f"), {edges} as pairs; "
             f"points {sum(j.kind == 'point' for j in drawn.joints.values())}",
             f"mobility {drawn.mobility} (Gruebler-Kutzbach), driven by "
             + ", ".join(f"{name} ({'the angle of ' + link + ' from ' + a + ' to ' + b if link else 'the travel of ' + a})"
                         for name, link, a, b in drawn.drivers),
             f"loops: L = J - P + 1 = {edges} - {len(links)} + 1 = {len(drawn.loops)}", ""]
    by_name = {lp["name"]: lp for lp in t["loop"]}
    for k, (closing, cycle) in enumerate(drawn.loops):
        name = f"loop{k + 1}_{closing}"
        lines.append(f"{name}: " + " -> ".join(f"{link} ({entry} to {leave})" for link, entry, leave in cycle))
        lines.append("  " + " + ".join(by_name[name]["vectors"]).replace("+ -", "- "))
    lines.append("")
    rows = []
    for n, u in t["unknowns"].items():
        guess = u["guess"] if isinstance(u, dict) else u
        rows.append([n, fmt(guess, 8), (u.get("unit") if isinstance(u, dict) else None) or ""])
    lines += ["unknowns (the drawing's values as guesses)", table(["unknown", "guess", "unit"], rows), ""]
    rows = []
    for n in drawn.dimensions:
        p = t["parameters"][n]
        rows.append([n, fmt(p["nominal"], 8), fmt(p.get("tol"), 4) if p.get("tol") is not None else "exact",
                     p.get("unit") or model.length_unit or ""])
    lines += ["dimensions (parameters)", table(["dimension", "nominal", "tol +-", "unit"], rows)]
    eqs = [f"{k}: {v}" for k, v in t["equations"].items() if k.startswith(("lock_", "drive_"))]
    if eqs:
        lines += ["", "equations"] + [f"  {e}" for e in eqs]
    st = drawn.statics
    if st is not None:
        moving = [b.name for b in st.bodies]
        dynamic = st.has_mass and any(getattr(i, "speed", None) is not None for i in model.inputs.values())
        lines += ["", f"forces: Newton-Euler of {len(moving)} moving links ({', '.join(moving)}), 3 equations each, "
                      + ("at the driving input's declared speed" if dynamic else "quasi-static (no speed declared)")
                      + "; frictionless",
                  "  unknowns: " + ", ".join(f"{n} ({u})" for n, u in st.unknowns),
                  "  loads: " + (", ".join(f"{ld.name} ({ld.kind} on {', '.join(ld.on)})" for ld in st.loads)
                                 + (", gravity" if st.gravity else "") or "none")]
    return "\n".join(lines)
