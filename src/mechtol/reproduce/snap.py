"""The project's own study of a bistable mechanism (reproduce target ``snap``): the chevron of
problems/bistable_chevron.toml traced through its snap, its path quantities with their exact
sensitivities, and the share of builds that stay bistable and snap within the spec, two ways.

Two inclined beams (L = 1000 um, theta0 = 2 deg, w = 4 +- 0.1, t = 25 +- 0.5 um, E = 169 +- 5 GPa, an
over-etch b of 0 +- 0.05 um narrowing both by 2b; 3 sigma) are pushed at their shuttle by d under
displacement control (mechtol.analysis.path): the straight beams buckle together (a bifurcation of
two modes), the device follows their bowed branch, which rejoins the straight path past the anchors'
line, and the force returns to zero at the second stable position.

Examples
--------
>>> r = snap_study(samples=2)
>>> r["path"]["bistable"], r["yield"]["samples"]
(True, 2)
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.path import snap_path
from ..analysis.path_yield import snap_yield
from ..present.paths import path_figure, path_record, yield_record
from .target import Target, load_problem

__all__ = ["snap_study", "TARGETS"]

PROBLEM = "bistable_chevron.toml"
SAMPLES = 200
SEED = 41


def snap_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """The principal and followed paths with their stability, the path quantities and sensitivities, and the
    yield by Monte Carlo through the path (``samples`` builds) beside first order; the first-order spread
    of the snap force beside the builds'."""
    model = load_problem(PROBLEM)
    p = snap_path(model)
    y = snap_yield(p, samples=samples, seed=seed)
    out = path_record(p)
    out["yield"] = yield_record(y)
    c = model.compiled
    names = list(p.quantities["F_snap"].sensitivity)
    idx = [c.parameter_names.index(n) for n in names]
    cov = c.parameter_covariance[np.ix_(idx, idx)] / np.outer(c.x_scale[idx], c.x_scale[idx])
    spread = {}
    for name, values in (("F_snap", y.F_snap), ("F_min", y.F_min), ("d_stable2", y.d_stable2)):
        s = np.array([p.quantities[name].sensitivity[n] for n in names])
        ok = values[np.isfinite(values)]
        spread[name] = {"first_order_std": float(math.sqrt(s @ cov @ s)),
                        "mc_mean": float(np.mean(ok)), "mc_std": float(np.std(ok, ddof=1)),
                        "nominal": p.quantities[name].value}
    out["spread"] = spread
    out["samples"], out["seed"] = samples, seed
    out["_figure"] = (model, p, y)
    return out


def _figures(r) -> dict:
    model, p, y = r["_figure"]
    return {"path.png": path_figure(model, p, y)}


def _readme(r, pngs) -> str:
    p, y = r["path"], r["yield"]
    u = r["units"]
    rows = []
    for name in ("F_snap", "d_snap", "F_min", "d_min", "d_stable2", "F_bif", "d_bif"):
        if p.get(name) is None:
            continue
        s = p["sensitivity"][name]
        unit = u["force"] if name.startswith("F") else u["input"]
        rows.append(f"| {name} | {p[name]:.7g} {unit} | " + " | ".join(f"{s[n]:.5g}" for n in s)
                    + f" | {p['method'][name]} ({p['where'][name]}) |")
    params = list(p["sensitivity"]["F_snap"])
    bif = "\n".join(f"- {e['kind']} at d = {e['d']:.7g} µm, F = {e['F']:.7g} µN: {e['before']} → {e['after']} "
                    f"negative eigenvalues, {e['multiplicity']} modes at once (moving {', '.join(e['mode'][:3])}, …)"
                    for e in p["bifurcations"])
    spread = "\n".join(f"| {k} | {v['nominal']:.6g} | {v['mc_mean']:.6g} | {v['first_order_std']:.4g} | "
                       f"{v['mc_std']:.4g} | {100 * (v['mc_std'] / v['first_order_std'] - 1):+.1f} % |"
                       for k, v in r["spread"].items())
    se = 1 / math.sqrt(2 * (y["traced"] - 1)) if y["traced"] > 1 else math.nan
    mc, fo = y["monte_carlo"], y["first_order"]
    figures = "\n\n".join(f"![{q.removesuffix('.png')}]({q})" for q in pngs)
    return f"""# Snap: a bistable chevron through its snap

`mechtol reproduce snap` — the project's own study (issue 41). `problems/bistable_chevron.toml`: two
inclined silicon beams (L = 1000 µm at θ0 = 2°, w = 4 ± 0.1 µm, t = 25 ± 0.5 µm, E = 169 ± 5 GPa, an
over-etch b = 0 ± 0.05 µm narrowing both beams by 2b; 3σ), 40 corotational elements each, clamped at
their anchors and joined at a guided shuttle pushed down by d (displacement control). F is the force
the actuator applies along +d.

## The paths

The principal path (continued from d = 0 without imperfection, pseudo-arclength) and the path the
device follows, each state's stability the negative count of the tangent stiffness:

{bif}

The followed path leaves the principal one at the first bifurcation along the two critical modes
(both beams bow), stays stable under displacement control, and rejoins the straight path where the
bow vanishes; bistable: **{'yes' if p['bistable'] else 'no'}**.

## Path quantities and their sensitivities

Per unit of each parameter's declared unit; exact, from the graph's own derivatives (the method of
each named). Checked in tests/analysis/test_path.py against an independent corotational model
(values 1e-6, sensitivities 1e-4 against its central differences).

| quantity | value | {' | '.join('d/d' + n for n in params)} | method |
|---|---|{'---|' * len(params)}---|
{chr(10).join(rows)}

## Over the builds

{y['samples']} builds (seed {r['seed']}), each traced through the path ({y['traced']} traced, {y['untraced']} not
followed and counted apart):

| share | Monte Carlo through the path | first order |
|---|---|---|
| still bistable | {mc['bistable']:.4f} | {fo['bistable']:.4f} |
| snap force within [{y['lsl']:g}, {y['usl']:g}] µN | {mc['in_spec']:.4f} | {fo['in_spec']:.4f} |
| both | {mc['both']:.4f} | |

Monte Carlo's binomial standard error is at most {mc['standard_error']:.4f}. The spread of each
quantity, first order (s^T Σ s) beside the builds' (a standard deviation's relative sampling error
is about {se:.3f} here):

| quantity | nominal | builds' mean | first-order σ | builds' σ | difference |
|---|---|---|---|---|---|
{spread}

{figures}
"""


TARGETS = [Target("snap", "Snap: a bistable chevron through its snap, its yield two ways (the project's own)",
                  snap_study, _readme, _figures)]
