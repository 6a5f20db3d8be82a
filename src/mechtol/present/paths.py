"""A path through a snap (:mod:`mechtol.analysis.path`) as a record, as text and as a figure.

Examples
--------
The quantities a record carries, in the order the text prints them:

>>> QUANTITIES[:3]
('F_snap', 'd_snap', 'F_min')
"""

from __future__ import annotations

import numpy as np

from .records import number

__all__ = ["path_record", "yield_record", "path_text", "path_figure"]

#: the path quantities in the order they are printed
QUANTITIES = ("F_snap", "d_snap", "F_min", "d_min", "d_stable2", "F_bif", "d_bif")


def _stretch(b) -> dict:
    return {"d": [number(v) for v in b.values], "F": [number(v) for v in b.force],
            "negative": [int(v) for v in b.negative]}


def _event(c, e) -> dict:
    mode = np.abs(np.asarray(e.mode))
    # the unknowns the mode moves most (within 0.3 of its largest entry), largest first
    order = [k for k in np.argsort(-mode) if mode[k] >= 0.3 * mode.max()]
    return {"kind": e.kind, "d": number(e.value), "F": number(e.force), "before": e.before, "after": e.after,
            "multiplicity": e.multiplicity, "mode": [c.unknown_names[k] for k in order]}


def path_record(p) -> dict:
    """``{"problem", "input", "force", "units", "path", "principal", "followed", "transitions"}``: ``path``
    holds the quantities (declared units), ``bifurcations`` (the principal path's: d, F, the negative counts
    either side, how many modes at once and the unknowns its mode moves most), ``bistable``, and each
    quantity's ``sensitivity`` (d quantity / d parameter), ``method`` and ``where``."""
    c = p.model.compiled
    q = p.quantities
    path = {name: number(q[name].value) if name in q else None for name in QUANTITIES}
    path["bistable"] = bool(p.bistable)
    path["bifurcations"] = [_event(c, e) for e in p.bifurcations]
    path["sensitivity"] = {name: {k: number(v) for k, v in q[name].sensitivity.items()} for name in QUANTITIES if name in q}
    path["method"] = {name: q[name].method for name in QUANTITIES if name in q}
    path["where"] = {name: q[name].where for name in QUANTITIES if name in q}
    return {
        "problem": p.model.name, "input": p.input, "force": p.force,
        "units": {"input": p.model.inputs[p.input].unit, "force": p.model.outputs[p.force].unit},
        "path": path,
        "principal": _stretch(p.principal),
        "followed": [_stretch(b) for b in p.followed],
        "transitions": [_event(c, e) for e in p.transitions],
    }


def yield_record(y) -> dict:
    """The shares of :class:`~mechtol.analysis.path_yield.SnapYield`, each labelled by its method."""
    return {"samples": y.samples, "traced": y.traced, "untraced": y.untraced, "lsl": number(y.lsl),
            "usl": number(y.usl),
            "monte_carlo": {"bistable": number(y.bistable), "in_spec": number(y.in_spec), "both": number(y.both),
                            "standard_error": number(y.standard_error)},
            "first_order": {k: number(v) for k, v in y.first_order.items()},
            "F_snap": {"mean": number(np.mean(y.F_snap)) if y.traced else None,
                       "std": number(np.std(y.F_snap, ddof=1)) if y.traced > 1 else None}}


def _stability_text(b, d_unit) -> str:
    parts, start = [], 0
    for k in range(1, len(b.values) + 1):
        if k == len(b.values) or b.negative[k] != b.negative[start]:
            n = b.negative[start]
            label = "stable" if n == 0 else f"unstable ({n} negative eigenvalue{'s' if n > 1 else ''})"
            parts.append(f"{label} {b.values[start]:.6g} to {b.values[k - 1]:.6g}")
            start = k
    return "; ".join(parts) + (f" {d_unit}" if d_unit else "")


def path_text(model, record) -> str:
    """The record of :func:`path_record` (and its ``yield``) as text."""
    u = record["units"]
    d_unit, F_unit = u["input"] or "", u["force"] or ""
    lines = [f"{record['problem']}: the path of {record['force']} ({F_unit}) over {record['input']} ({d_unit}), "
             "displacement control", ""]
    pr = record["principal"]
    lines.append(f"principal path: {len(pr['d'])} states")
    for e in record["path"]["bifurcations"]:
        lines.append(f"  bifurcation at {record['input']} = {e['d']:.7g} {d_unit}, {record['force']} = {e['F']:.7g} "
                     f"{F_unit}: {e['before']} -> {e['after']} negative eigenvalues ({e['multiplicity']} mode"
                     f"{'s' if e['multiplicity'] > 1 else ''} at once; moving {', '.join(e['mode'][:4])}"
                     f"{', ...' if len(e['mode']) > 4 else ''})")
    lines.append("followed path:")
    for k, b in enumerate(record["followed"]):
        how = "from the start" if k == 0 else (
            f"after the {record['transitions'][k - 1]['kind']} at {record['transitions'][k - 1]['d']:.7g}")
        lines.append(f"  stretch {k + 1} ({how}): {b['d'][0]:.6g} to {b['d'][-1]:.6g} {d_unit}, "
                     f"{'stable' if max(b['negative'][:-1] or [0]) == 0 else 'not stable throughout'}")
    lines.append("")
    p = record["path"]
    params = list(dict.fromkeys(k for s in p["sensitivity"].values() for k in s))      # declared order
    head = f"{'quantity':<10}{'value':>14}  {'unit':<5}" + "".join(f"{'d/d' + n:>12}" for n in params) + "  method"
    lines.append(head)
    for name in QUANTITIES:
        if p.get(name) is None:
            continue
        unit = F_unit if name.startswith("F") else d_unit
        row = f"{name:<10}{p[name]:>14.7g}  {unit:<5}" + "".join(f"{p['sensitivity'][name][n]:>12.5g}" for n in params)
        lines.append(row + f"  {p['method'][name]}")
    lines.append(f"bistable: {'yes' if p['bistable'] else 'no'} (the force goes below zero and returns on a stable stretch)")
    lines.append("sensitivities per unit of each parameter's declared unit")
    y = record.get("yield")
    if y is not None:
        spec = f"[{'-inf' if y['lsl'] is None else format(y['lsl'], 'g')}, {'inf' if y['usl'] is None else format(y['usl'], 'g')}]"
        mc, fo = y["monte_carlo"], y["first_order"]
        lines += ["", f"yield over {y['samples']} builds ({y['traced']} traced through the path, {y['untraced']} not "
                      "followed: counted apart)",
                  f"  still bistable:            Monte Carlo {mc['bistable']:.4f}   first order {fo['bistable']:.4f}",
                  f"  snap force within {spec}:  Monte Carlo {mc['in_spec']:.4f}   first order {fo['in_spec']:.4f}",
                  f"  both:                      Monte Carlo {mc['both']:.4f}",
                  f"  (Monte Carlo's standard error at most {mc['standard_error']:.4f})"]
    return "\n".join(lines)


def path_figure(model, p, y=None):
    """The principal and followed paths, stable solid and unstable dashed, the bifurcations marked; with a
    yield, the band of the followed path over the builds and the snap force's distribution beside it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d_unit = model.inputs[p.input].unit or ""
    F_unit = model.outputs[p.force].unit or ""
    fig, axes = plt.subplots(1, 2 if y is not None else 1, figsize=(11 if y is not None else 7, 4.2),
                             gridspec_kw={"width_ratios": [2.2, 1]} if y is not None else None)
    ax = axes[0] if y is not None else axes

    def draw(b, color, label):
        st = b.negative == 0
        for k in range(len(b.values) - 1):
            ax.plot(b.values[k:k + 2], b.force[k:k + 2], color=color, lw=1.6 if st[k] and st[k + 1] else 1.0,
                    ls="-" if st[k] and st[k + 1] else "--", label=label if k == 0 else None)
    draw(p.principal, "0.55", "principal path (dashed: unstable)")
    for k, b in enumerate(p.followed):
        draw(b, "C0", "followed path" if k == 0 else None)
    for e in p.bifurcations:
        ax.plot(e.value, e.force, "o", color="C3", ms=5)
    if y is not None and y.traced:
        cols = np.isfinite(y.force).any(axis=0)        # grid points some builds have (the others lie past
        F = y.force[:, cols]                            # their own transitions)
        lo, hi = np.nanpercentile(F, [0.135, 99.865], axis=0) if y.traced > 1 else (F[0], F[0])
        ax.fill_between(y.grid[cols], lo, hi, color="C0", alpha=0.2, lw=0, label=f"builds' band ({y.traced} builds)")
    q = p.quantities
    for name, marker in (("F_snap", "^"), ("F_min", "v")):
        if name in q:
            ax.plot(q["d_snap" if name == "F_snap" else "d_min"].value, q[name].value, marker, color="k", ms=6,
                    label=name)
    if "d_stable2" in q:
        ax.plot(q["d_stable2"].value, 0.0, "s", color="C2", ms=5, label="second stable position")
    ax.axhline(0.0, color="k", lw=0.5)
    if "F_snap" in q and "F_min" in q:
        # the snap's scale: past the second stable position the force climbs an order of magnitude higher
        top = max(q["F_snap"].value, np.max(p.principal.force[p.principal.values <= q["d_snap"].value * 4 + 1e-300],
                                            initial=q["F_snap"].value))
        ax.set_ylim(min(1.8 * q["F_min"].value, -0.1 * top), 1.6 * top)
    ax.set_xlabel(f"{p.input} ({d_unit})")
    ax.set_ylabel(f"{p.force} ({F_unit})")
    ax.set_title(f"{model.name}: through the snap")
    ax.legend(fontsize=8, loc="upper right")
    if y is not None:
        ax2 = axes[1]
        if y.traced:
            ax2.hist(y.F_snap, bins=min(30, max(5, y.traced // 8)), color="C0", alpha=0.7)
        for lim in (y.lsl, y.usl):
            if lim is not None:
                ax2.axvline(lim, color="C3", lw=1)
        ax2.set_xlabel(f"snap force F_snap ({F_unit})")
        ax2.set_ylabel("builds")
        ax2.set_title(f"in spec: {y.in_spec:.3f} (MC), {y.first_order['in_spec']:.3f} (first order)", fontsize=9)
    fig.tight_layout()
    return fig
