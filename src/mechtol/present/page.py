"""The report page an engineer hands on: one self-contained HTML file (``mechtol report --format html``).

Everything on it comes from the results the analyses return (the same records as the JSON,
:mod:`mechtol.present.records`), its tables built by :mod:`mechtol.tables`, its figures drawn by
:mod:`mechtol.present.render` and :mod:`mechtol.present.plots` and inlined as PNG data URIs: no external script,
font or style sheet, so it opens offline and prints. Sections: the problem (parameters with
nominal, tolerance, distribution and unit; clearances and features; inputs; the position); the
nominal position with a drawing of the mechanism (:func:`mechtol.present.drawing.mechanism`); sensitivities, stack-ups and a Pareto
chart of the contributions; the worst case by DLM, vertices and IPOPT with the ellipse (or the
ellipsoid's projections) and the Monte Carlo cloud; Monte Carlo with its failure accounting;
rejects and capability with histograms where outputs have limits; Sobol indices where they were
computed; the band over the sweep; the allocation; a what-if section whose tolerances are live inputs
(:mod:`mechtol.present.whatif`: the first-order answers recomputed in the page); "what to tighten,
what to relax", computed from the contributions and the allocation; and the run's provenance.
"""

from __future__ import annotations

import base64
import hashlib
import html
import io
from collections.abc import Mapping

import numpy as np

from .._version import __version__
from ..analysis.bands import error_band
from ..analysis.forces import cycle_forces, effort_check
from ..errors import ArgumentError
from ..tables import cell, html_table
from . import drawing, plots
from .records import comparison_record, lockup_record
from .render import comparison_figure, histogram_figure, pareto_figure
from .sweeps import band_figure, cycle_figure, cycle_rows, lockup_line
from .whatif import whatif_section

__all__ = ["report_html", "advice", "csv_tables", "CSS"]

#: the page's own style sheet, inline
CSS = """
body { font-family: sans-serif; max-width: 70em; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { border-bottom: 2px solid #345; } h2 { border-bottom: 1px solid #aaa; margin-top: 2em; }
table.mechtol { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
table.mechtol th, table.mechtol td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: right; }
table.mechtol th { background: #eef; } table.mechtol td:first-child { text-align: left; }
table.mechtol caption { caption-side: top; text-align: left; font-weight: bold; padding: 0.3em 0; }
img { max-width: 100%; } .note { color: #555; font-size: 0.9em; }
@media print { h2 { page-break-before: auto; } img { page-break-inside: avoid; } }
"""


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plots.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _img(fig, alt: str) -> str:
    return f'<p><img alt="{html.escape(alt)}" src="{_png(fig)}"></p>'


def _section(title: str, *parts: str) -> str:
    return f"<h2>{html.escape(title)}</h2>\n" + "\n".join(parts)


def _p(text: str, cls: str | None = None) -> str:
    return f'<p{f" class={chr(34)}{cls}{chr(34)}" if cls else ""}>{html.escape(text)}</p>'


def advice(result, allocation=None, *, threshold: float = 0.10, small: float = 0.01) -> list[str]:
    """"What to tighten, what to relax", computed: the sources that take more than ``threshold`` of
    an output's variance (to tighten first), those that take less than ``small`` of every output's
    (to relax), and, from an allocation, the tolerances it tightens or loosens and by how much."""
    sens = result.sensitivity
    share = np.nan_to_num(sens.source_contribution)
    lines = []
    for i, o in enumerate(sens.output_names):
        big = [(sens.sources[j], share[i, j]) for j in np.argsort(-share[i]) if share[i, j] > threshold]
        if big:
            lines.append(f"{o}: tighten first " + ", ".join(f"{n} ({100 * v:.0f} % of the variance)" for n, v in big))
    if sens.sources and share.size:
        quiet = [sens.sources[j] for j in range(len(sens.sources)) if np.all(share[:, j] < small)]
        if quiet:
            lines.append("relax (below 1 % of every output's variance): " + ", ".join(quiet))
    if allocation is not None:
        for n, t in allocation.tolerances.items():
            d = allocation.declared.tolerances[n]
            if t < 0.95 * d:
                lines.append(f"allocation: tighten {n} from {d:.4g} to {t:.4g} ({t / d:.2f}x)")
            elif t > 1.05 * d:
                lines.append(f"allocation: relax {n} from {d:.4g} to {t:.4g} ({t / d:.2f}x)")
        lines.append(f"allocation: total cost {allocation.cost:.5g} against {allocation.declared.cost:.5g} for the "
                     "declared tolerances")
    return lines


def _problem(model, result) -> str:
    rows = []
    for p in model.parameters.values():
        rows.append([p.name, p.nominal, p.tol if p.toleranced else None, p.sigma if p.toleranced else None,
                     p.distribution if p.toleranced else "exact", p.unit or model.length_unit or ""])
    parts = [html_table(["parameter", "nominal", "tol ±", "sigma", "distribution", "unit"], rows, caption="Parameters")]
    parts += [_p(f"{p.name} is fitted to {p.fit.source} ({p.fit.n} measurements): {p.fit.reason}; its mean "
                 f"{p.fit.mean:.7g}, sigma {p.fit.std:.4g}, tol ± {p.tol:.4g} (3 sigma unless the file states one)"
                 + ("; the empirical distribution has no tail beyond the data" if p.fit.family == "empirical" else "")
                 + ".") for p in model.parameters.values() if p.fit is not None]
    if model.clearances or model.features:
        rows = [[n, cl.model, cl.pin or "-", cl.hole or "-", cl.radial] for n, cl in model.clearances.items()]
        rows += [[n, f"{f.kind} zone", f.zone, f.distribution, "-"] for n, f in model.features.items()]
        parts.append(html_table(["name", "kind", "pin / zone", "hole / distribution", "radial"], rows,
                                caption="Joint clearances and tolerance zones"))
    if model.inputs:
        rows = [[i.name, i.value, i.unit or "", "-" if i.sweep is None else f"{i.sweep[0]:g} to {i.sweep[1]:g}, "
                 f"{i.sweep[2]} positions"] for i in model.inputs.values()]
        parts.append(html_table(["input", "value", "unit", "sweep"], rows, caption="Inputs"))
    at = ", ".join(f"{k} = {v:g}" for k, v in result.solution.at.items()) or "no inputs"
    parts.append(_p(f"Analysed at {at} (declared units)."))
    return _section("The problem", *parts)


def _position(model, result) -> str:
    sol = result.solution
    rows = [["unknown", k, v] for k, v in sol.unknowns.items()] + [["output", k, v] for k, v in sol.outputs.items()]
    parts = [html_table(["", "name", "value"], rows, caption="The nominal position")]
    if model.frame is None:                 # a frame is drawn in its own section
        try:
            parts.append(_img(drawing.mechanism(sol), "the mechanism"))
        except ArgumentError:               # an explicit formula, spatial loops: nothing to draw
            pass
    return _section("The nominal position", *parts)


def _sensitivities(model, result, record) -> str:
    sens = result.sensitivity
    params = list(next(iter(record["sensitivity"].values()), {}))
    rows = [[p] + [record["sensitivity"][o][p] for o in sens.output_names] for p in params]
    parts = [html_table(["parameter"] + list(sens.output_names), rows, caption="Sensitivities dOutput/dParameter",
                        digits=5)]
    rows = [[o, sens.worst_case[i], sens.rss[i], 3 * sens.rss[i]] for i, o in enumerate(sens.output_names)]
    parts.append(html_table(["output", "worst case ± (4.17)", "RSS sigma (4.18)", "3 sigma"], rows,
                            caption="Stack-ups", digits=5))
    share = sens.source_contribution
    rows = [[src] + [100 * share[i, j] for i in range(len(sens.output_names))] for j, src in enumerate(sens.sources)]
    parts.append(html_table(["source"] + [f"{o} (%)" for o in sens.output_names], rows,
                            caption="Percent variance contribution", digits=4))
    if sens.varies:
        parts.append(_img(pareto_figure(result), "contributions"))
    return _section("Sensitivities and stack-ups", *parts)


def _worst_case(result) -> str:
    sens, v, o = result.sensitivity, result.vertices, result.optimum
    rows = [[name, sens.worst_case[i], None if v is None else v.low[i], None if v is None else v.high[i]]
            for i, name in enumerate(sens.output_names)]
    parts = [html_table(["output", "DLM ±", "vertex min", "vertex max"], rows, caption="Worst case", digits=5)]
    if o is not None:
        parts.append(_p(f"Optimisation (IPOPT, {o.objective}): |deviation| {o.magnitude:.5g}, "
                        f"{'at' if o.at_vertex else 'not at'} a vertex, status {o.status}."))
    if v is not None:
        parts.append(_p(f"{len(v.signs):,} vertices, {sum(v.failed.values())} failed to assemble."))
    for method, why in result.skipped.items():
        parts.append(_p(f"{method} skipped: {why}", "note"))
    if result.ellipse is not None or result.ellipsoid is not None:
        fig = comparison_figure(result)
        if result.ellipse is not None and result.mc is not None and result.mc.values is not None:
            idx = [result.mc.output_names.index(n) for n in result.ellipse.names]
            cloud = result.mc.values[:, idx] - result.mc.nominal[idx]
            fig.axes[0].plot(cloud[:, 0], cloud[:, 1], ",", color="0.5", alpha=0.3, zorder=0)
        parts.append(_img(fig, "every method"))
    return _section("Worst case and the error ellipse", *parts)


def _monte_carlo(result, record) -> str:
    mc = result.mc
    if mc is None:
        return ""
    r = record["mc"]
    rows = [[o, r["mean"][o], r["std"][o], f"{cell(r['intervals'][o]['std'][0], 4)} – {cell(r['intervals'][o]['std'][1], 4)}",
             r["skewness"][o], r["kurtosis"][o], r["samples_for"][o]["std_1pct"]] for o in mc.output_names]
    parts = [html_table(["output", "mean", "std", "std 95 % interval", "skewness", "kurtosis", "samples for std to 1 %"],
                        rows, caption=f"Monte Carlo: {mc.samples:,} samples, seed {mc.seed}, {mc.sampling} design",
                        digits=6)]
    parts += [_p(f"{o}'s intervals assume {a}.", "note") for o in mc.output_names for a in r["intervals"][o]["assumed"]]
    rows = [[kind, n] for kind, n in mc.failed.items()] + [[f"recovered from {k}", n] for k, n in mc.recovered.items()]
    parts.append(html_table(["failed", "samples"], rows, caption=f"Failure accounting: {mc.solved:,} assembled"))
    rows = [[f"{n:g} sigma", 100 * mc.expected[n], 100 * f, f"{100 * lo:.4g} – {100 * hi:.4g}"]
            for n, (f, lo, hi) in mc.inside.items()]
    parts.append(html_table(["contour", "normal model (%)", "Monte Carlo (%)", "95 % interval"], rows,
                            caption=f"Inside the contours of {', '.join(mc.ellipse_outputs)}", digits=5))
    return _section("Monte Carlo through the nonlinear equations", *parts)


def _limits(result) -> str:
    if not result.rejects:
        return ""
    rows = [[n, r.lsl, r.usl, r.first_order, r.second_order, None if r.mc is None else r.mc[0], r.form, r.sorm,
             r.fitted] for n, r in result.rejects.items()]
    parts = [html_table(["output", "LSL", "USL", "first order", "second order", "Monte Carlo", "FORM", "SORM",
                         "fitted tail"], rows, caption="Predicted rejects (ppm)", digits=4)]
    points = [[n, p.side, p.limit, p.beta, 1e6 * p.probability, *(None if v is None else 1e6 * v
                                                                  for v in (p.breitung, p.hohenbichler, p.tvedt))]
              for n, r in result.rejects.items() for p in r.form_points]
    if points:
        parts.append(html_table(["output", "side", "limit", "beta", "FORM", "Breitung", "Hohenbichler", "Tvedt"],
                                points, caption="Design points: FORM and SORM at each (ppm)", digits=4))
    notes = [note for r in result.rejects.values() for note in r.notes]
    if notes:
        parts.append("<ul>" + "".join(f"<li>{html.escape(note)}</li>" for note in notes) + "</ul>")
    for name, cap in (result.capability or {}).items():
        rows = [[m.replace("_", " "), v["cp"], v["cpk"], v["pp"], v["ppk"]] for m, v in cap.methods.items()]
        parts.append(html_table(["method", "Cp", "Cpk", "Pp", "Ppk"], rows, caption=f"Capability of {name}", digits=4))
        if result.mc is not None and result.mc.values is not None:
            parts.append(_img(histogram_figure(result, name), f"histogram of {name}"))
    return _section("Specification limits: rejects and capability", *parts)


def _sobol(result) -> str:
    si = result.sobol
    if si is None:
        return ""
    rows = [[o, src, None if np.isnan(si.dlm[i, j]) else 100 * si.dlm[i, j], 100 * si.first[i, j],
             100 * si.total[i, j]] for i, o in enumerate(si.output_names) for j, src in enumerate(si.sources)]
    parts = [html_table(["output", "source", "DLM (%)", "Sobol first (%)", "Sobol total (%)"], rows,
                        caption=f"Sobol indices, {si.samples:,} rows", digits=4)]
    if si.dlm_missing:
        parts.append(_p(f"No DLM share for {', '.join(si.dlm_missing)}: the first-order model gives "
                        f"{'it' if len(si.dlm_missing) == 1 else 'them'} no variance at all.", "note"))
    if si.flagged:
        parts.append(_p(f"The DLM contributions of {', '.join(si.flagged)} disagree with the Sobol indices by more "
                        "than 10 points: the linear model is not to be trusted there."))
    return _section("Global sensitivity", *parts)


def _cycles(model, cycles, failed: str | None = None) -> list[str]:
    """Each name's share of mechanisms leaving the band anywhere in the cycle: the methods, the notes
    where they disagree, the figure."""
    if failed is not None:
        return [_p(f"The cycle probability failed: {failed}", "note")]
    parts = []
    for name, r in (cycles or {}).items():
        band = f"|deviation| ≤ {r.limit:g}" if r.deviation else "its limits"
        parts.append(html_table(["method", "probability", "", "what it is"], cycle_rows(r),
                                caption=f"The share of mechanisms whose {name} leaves {band} anywhere over {r.input}",
                                digits=4))
        parts += [_p(note, "note") for note in r.notes]
        parts.append(_img(cycle_figure(model, r), f"{name} over the cycle"))
    return parts


def _lockup(band, lockup, failed: str | None = None) -> list[str]:
    """The share of builds that cannot run the whole sweep (a :class:`~mechtol.analysis.lockup.Lockup`), one
    paragraph and its notes; or why it could not be had."""
    if failed is not None:
        return [_p(f"The lock-up share failed: {failed}", "note")]
    if lockup is None:
        return []
    unit = band.sweep.model.inputs[band.input].unit if band is not None else None
    record = lockup_record(lockup)
    return [_p(lockup_line(lockup.input, record, unit))] + [_p(n, "note") for n in record["notes"]]


def _band(model, band, check, failed: str | None = None, cycles=None, cycle_failed: str | None = None,
          lockup=None, lockup_failed: str | None = None) -> str:
    more = _lockup(band, lockup, lockup_failed) + _cycles(model, cycles, cycle_failed)
    if failed is not None:
        return _section("Over the cycle", _p(f"The sweep over the cycle failed: {failed}", "note"), *more)
    if band is None:
        return _section("Over the cycle", *more) if more else ""
    k = int(np.argmax(band.normal_error))
    text = (f"Over {len(band.values)} positions of {band.input} the {band.n:g}-sigma normal error of "
            f"{band.outputs[0][:-2]} runs from {band.normal_error.min():.5g} to {band.normal_error.max():.5g} "
            f"(largest at {band.input} = {band.values[k]:g}); its worst case from {band.worst_case_normal.min():.5g} "
            f"to {band.worst_case_normal.max():.5g}.")
    return _section("Over the cycle", _p(text), _img(band_figure(model, band, check), "the band"), *more)


def _forces(model, result, band) -> str:
    """The efforts checked two ways at the position and, over the sweep, the torque's and the pin
    forces' nominal values and 3-sigma bands, their peaks and the shaking (a model with loads)."""
    if model.statics is None:
        return ""
    checks = effort_check(result.solution)
    rows = [[e.name, e.equilibrium, e.virtual_work, e.difference, e.unit] for e in checks]
    parts = [html_table(["effort", "equilibrium", "virtual work", "difference", "unit"], rows,
                        caption=f"The efforts at {result.solution.compiled.format_at(result.solution.q)}, two ways",
                        digits=10)]
    if band is None:
        return _section("Forces", *parts)
    cycle = band.sweep
    forces = cycle_forces(cycle)
    names = [*forces.efforts, *forces.joints]
    curves = []
    for name in names:
        b = error_band(cycle, outputs=(name,))
        curves.append((name, cycle.output(name), b.normal_error, b.worst_case_normal, model.outputs[name].unit, None))
    rows = [[n, e["signed"], e["at"], e["rms"], model.outputs[n].unit] for n, e in forces.efforts.items()]
    rows += [[n, j["peak"], j["at"], None, "N"] for n, j in forces.joints.items()]
    if forces.shaking is not None:
        sh = forces.shaking
        rows += [["shaking force", sh["force_peak"], sh["force_at"], sh["force_rms"], "N"],
                 ["shaking moment", sh["moment_peak"], sh["moment_at"], sh["moment_rms"], "N*m"]]
    parts.append(html_table(["quantity", "peak", f"at {cycle.input}", "rms", "unit"], rows,
                            caption="Over the cycle (nominal; frictionless)", digits=6))
    parts.append(_img(plots.value_bands(cycle.values, curves, title=f"{model.name}: forces over the cycle",
                                        input_label=cycle.input), "the forces' bands"))
    return _section("Forces", *parts)


def _frame(model, result) -> str:
    """A beam frame (a problem file's [frame]) drawn undeformed and deformed at the position."""
    if model.frame is None:
        return ""
    elements = model.frame.nodes_xy(result.solution)[2]
    at = result.solution.compiled.format_at(result.solution.q)
    return _section("The frame", _p(f"{len(elements)} beam elements, undeformed (dashed) and deformed at {at}."),
                    _img(drawing.mechanism(result.solution), "the frame"))


def _allocation(allocation, failed: str | None = None) -> str:
    if failed is not None:
        return _section("Tolerance allocation", _p(f"The allocation failed: {failed}", "note"))
    if allocation is None:
        return ""
    rows = [[n, allocation.declared.tolerances[n], t, allocation.costs[n]] for n, t in allocation.tolerances.items()]
    parts = [html_table(["parameter", "declared", "allocated", "cost"], rows, caption="Least-cost tolerances", digits=5)]
    rows = [[k, s.kind, s.limit, s.achieved, s.met] for k, s in allocation.specs.items()]
    parts.append(html_table(["spec", "kind", "limit", "achieved", "met"], rows, caption="Specifications", digits=5))
    parts.append(_p(f"Cost {allocation.cost:.5g} against {allocation.declared.cost:.5g} for the declared tolerances."))
    return _section("Tolerance allocation", *parts)


def report_html(result, *, source: str | None = None, source_text: str | None = None, band=None, check=None,
                allocation=None, date: str | None = None, failed: Mapping[str, str] | None = None,
                cycles: Mapping | None = None, lockup=None) -> str:
    """The page (a str of HTML) for a :class:`~mechtol.analysis.comparison.Comparison` and, optionally, the
    band over the sweep with its check and an allocation; ``date`` (none in a reproduction, which
    must regenerate byte for byte) and the problem file's text (for its hash) for the provenance.
    ``failed``: {"band", "cycle" or "allocation": why} for a part that was tried and could not be had; its
    section says so instead of vanishing. ``cycles``: {name: :class:`~mechtol.analysis.cycle.CycleReliability`},
    shown over the band; ``lockup``: the sweep's :class:`~mechtol.analysis.lockup.Lockup` (``failed["lockup"]``
    where it could not be had), shown as one line under the band."""
    failed = dict(failed or {})
    model = result.model
    record = comparison_record(result)
    lines = advice(result, allocation)
    provenance = [["mechtol", __version__], ["problem file", source or "-"],
                  ["problem file SHA-256", hashlib.sha256(source_text.encode("utf-8")).hexdigest() if source_text else "-"],
                  ["Monte Carlo", "-" if result.mc is None else f"{result.mc.samples:,} samples, seed {result.mc.seed}"],
                  ["date", date or "-"]]
    body = [f"<h1>{html.escape(model.name)}</h1>",
            _p(model.description) if model.description else "",
            _problem(model, result), _position(model, result), _sensitivities(model, result, record),
            _worst_case(result), _monte_carlo(result, record), _limits(result), _sobol(result),
            _band(model, band, check, failed.get("band"), cycles, failed.get("cycle"), lockup, failed.get("lockup")),
            _frame(model, result), _forces(model, result, band),
            _allocation(allocation, failed.get("allocation")),
            whatif_section(result, band, source=source) if result.sensitivity.varies else "",
            _section("What to tighten, what to relax",
                     "<ul>" + "".join(f"<li>{html.escape(t)}</li>" for t in lines) + "</ul>" if lines else
                     _p("Nothing varies.")),
            _section("Provenance", html_table(["", ""], provenance))]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(model.name)}: tolerance report</title><style>{CSS}</style></head>\n<body>\n"
            + "\n".join(b for b in body if b) + "\n</body></html>\n")


def csv_tables(result, band=None, allocation=None, failed: Mapping[str, str] | None = None, *,
               cycles: Mapping | None = None) -> dict[str, list[list]]:
    """The page's tables as rows for CSV files (name -> rows, the first row the header); ``failed`` as
    for :func:`report_html`, in a table of its own."""
    sens, model = result.sensitivity, result.model
    out = {"parameters": [["parameter", "nominal", "tol", "sigma", "distribution", "unit"]]
           + [[p.name, p.nominal, p.tol, p.sigma, p.distribution if p.toleranced else "exact", p.unit or ""]
              for p in model.parameters.values()],
           "sensitivity": [["output"] + list(sens.parameter_names)]
           + [[o] + sens.S[i].tolist() for i, o in enumerate(sens.output_names)],
           "stackup": [["output", "worst_case", "rss_sigma"]]
           + [[o, sens.worst_case[i], sens.rss[i]] for i, o in enumerate(sens.output_names)],
           "contribution": [["source"] + list(sens.output_names)]
           + [[s] + sens.source_contribution[:, j].tolist() for j, s in enumerate(sens.sources)]}
    if result.vertices is not None:
        out["worst_case"] = [["output", "dlm", "vertex_min", "vertex_max"]] + [
            [o, sens.worst_case[i], result.vertices.low[i], result.vertices.high[i]] for i, o in enumerate(sens.output_names)]
    if result.mc is not None:
        mc = result.mc
        out["monte_carlo"] = [["output", "mean", "std", "skewness", "kurtosis"]] + [
            [o, mc.mean[k], mc.std[k], mc.skewness[k], mc.kurtosis[k]] for k, o in enumerate(mc.output_names)]
    if result.rejects:
        out["rejects"] = [["output", "lsl", "usl", "first_order", "second_order", "monte_carlo", "form", "sorm",
                           "fitted"]] + [
            [n, r.lsl, r.usl, r.first_order, r.second_order, None if r.mc is None else r.mc[0], r.form, r.sorm, r.fitted]
            for n, r in result.rejects.items()]
    if result.capability:
        out["capability"] = [["output", "method", "cp", "cpk", "pp", "ppk"]] + [
            [n, m, v["cp"], v["cpk"], v["pp"], v["ppk"]] for n, cap in result.capability.items()
            for m, v in cap.methods.items()]
    if band is not None:
        out["band"] = [[band.input, *band.outputs, "normal_error", "worst_case_normal"]] + [
            [v, *p, e, w] for v, p, e, w in zip(band.values, band.path, band.normal_error, band.worst_case_normal)]
    if cycles:
        out["cycle"] = [["name", "method", "probability", "", "what it is"]] + [
            [name, *row] for name, r in cycles.items() for row in cycle_rows(r)]
    if allocation is not None:
        out["allocation"] = [["parameter", "declared", "allocated", "cost"]] + [
            [n, allocation.declared.tolerances[n], t, allocation.costs[n]] for n, t in allocation.tolerances.items()]
    if failed:
        out["failed"] = [["part", "why"]] + [[k, v] for k, v in failed.items()]
    return out
