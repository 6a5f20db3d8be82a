"""What drives the variation when the model is not linear (reproduce target ``sensitivity``).

The DLM's percent contributions (the thesis' Section 3.3.4) are first order. Three problems set
them beside the Sobol indices through the nonlinear model (:mod:`mechtol.analysis.sobol`): the Ishigami
function, whose indices are known in closed form; the Figure 4.1 four-bar at theta6 = 120 deg,
where the two should agree; and a toggle press at its dead centre, where they do not, with its
capability, histogram and reject rates by every method.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..analysis.comparison import compare
from ..analysis.sobol import sobol
from ..present.records import capability_record, rejects_record
from ..present.render import histogram_figure, pareto_figure
from ..solver.assembly import solve
from .target import Target, load_problem

__all__ = ["sensitivity_study", "ishigami_indices", "TARGETS"]

SOBOL_SAMPLES, SEED, MC_SAMPLES = 16384, 16, 200_000


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> dict:
    """The Ishigami function's Sobol indices in closed form (Ishigami and Homma, 1990)."""
    V1 = (1 + b * math.pi**4 / 5) ** 2 / 2
    V2 = a * a / 8
    V13 = 8 * b * b * math.pi**8 / 225
    V = V1 + V2 + V13
    return {"variance": V, "first": [V1 / V, V2 / V, 0.0], "total": [(V1 + V13) / V, V2 / V, V13 / V]}


def _indices(si, i=0) -> dict:
    return {src: {"dlm": float(si.dlm[i, j]), "first": float(si.first[i, j]), "total": float(si.total[i, j]),
                  "first_ci": si.first_ci[i, j].tolist(), "total_ci": si.total_ci[i, j].tolist()}
            for j, src in enumerate(si.sources)}


def sensitivity_study() -> dict:
    """Every number of results/sensitivity/ (figures' objects under ``_`` keys)."""
    out = {}
    model = load_problem("ishigami.toml")
    result = compare(solve(model), methods=["dlm", "mc", "sobol"], samples=MC_SAMPLES, seed=SEED,
                     sobol_options={"samples": SOBOL_SAMPLES, "seed": SEED})
    si, exact = result.sobol, ishigami_indices()
    out["ishigami"] = {"indices": _indices(si), "exact": exact, "samples": si.samples, "evaluations": si.evaluations,
                       "std": float(result.mc.std[0]), "std_exact": math.sqrt(exact["variance"]),
                       "inside": [bool(si.first_ci[0, j, 0] <= exact["first"][j] <= si.first_ci[0, j, 1]
                                       and si.total_ci[0, j, 0] <= exact["total"][j] <= si.total_ci[0, j, 1])
                                  for j in range(3)],
                       "flagged": list(si.flagged), "_result": result}
    model = load_problem("fourbar_fig41.toml")
    sol = solve(model, at={"theta6": 120})
    si = sobol(sol, samples=SOBOL_SAMPLES, seed=SEED + 1)
    out["fourbar"] = {"theta6_deg": 120.0, "indices": {o: _indices(si, i) for i, o in enumerate(si.output_names)},
                      "max_difference": float(np.abs(np.concatenate([si.first - si.dlm, si.total - si.dlm])).max()),
                      "interactions": (1 - si.first.sum(axis=1)).tolist(), "flagged": list(si.flagged),
                      "samples": si.samples,
                      "_result": replace(compare(sol, methods=["dlm"]), sobol=si)}
    model = load_problem("toggle_press.toml")
    result = compare(solve(model), methods=["dlm", "mc", "sobol"], samples=MC_SAMPLES, seed=SEED + 2,
                     sobol_options={"samples": SOBOL_SAMPLES, "seed": SEED + 2})
    si, mc = result.sobol, result.mc
    out["toggle"] = {"indices": _indices(si), "flagged": list(si.flagged),
                     "std": float(mc.std[0]), "rss": float(result.sensitivity.rss[0]),
                     "skewness": float(mc.skewness[0]), "kurtosis": float(mc.kurtosis[0]),
                     "rejects": rejects_record(result.rejects["x"]),
                     "capability": capability_record(result.capability["x"]), "_result": result}
    return out


def _figures(r) -> dict:
    return {"ishigami_contributions.png": pareto_figure(r["ishigami"]["_result"]),
            "fourbar_contributions.png": pareto_figure(r["fourbar"]["_result"]),
            "toggle_contributions.png": pareto_figure(r["toggle"]["_result"]),
            "toggle_histogram.png": histogram_figure(r["toggle"]["_result"], "x")}


def _pct(x, digits=1):
    return f"{100 * x:.{digits}f} %"


def _readme(r, pngs) -> str:
    ish, fb, tg = r["ishigami"], r["fourbar"], r["toggle"]
    rows = "\n".join(
        f"| {src} | {_pct(v['dlm'])} | {_pct(v['first'])} ({_pct(v['first_ci'][0])} – {_pct(v['first_ci'][1])}) | "
        f"{_pct(ish['exact']['first'][j])} | {_pct(v['total'])} ({_pct(v['total_ci'][0])} – {_pct(v['total_ci'][1])}) | "
        f"{_pct(ish['exact']['total'][j])} |" for j, (src, v) in enumerate(ish["indices"].items()))
    fb_rows = "\n".join(f"| {o} | {src} | {_pct(v['dlm'], 2)} | {_pct(v['first'], 2)} | {_pct(v['total'], 2)} |"
                        for o, per in fb["indices"].items() for src, v in per.items())
    tg_rows = "\n".join(f"| {src} | {_pct(v['dlm'])} | {_pct(v['first'])} ({_pct(v['first_ci'][0])} – "
                        f"{_pct(v['first_ci'][1])}) | {_pct(v['total'])} |" for src, v in tg["indices"].items())
    rej, cap = tg["rejects"], tg["capability"]
    lows = [p for p in rej["form_points"] if p["side"] == "lower"]
    points = "\n".join(f"| {k + 1} | {p['side']} | {p['beta']:.4f} | {round(p['parameters']['dtheta'], 4) + 0.0:+.4f} | "
                       f"{p['parameters']['r2']:.5f}, {p['parameters']['r3']:.5f} | {1e6 * p['probability']:,.0f} | "
                       f"{p['tvedt']:,.0f} |" for k, p in enumerate(rej["form_points"]))
    lower, betas = len(lows), ", ".join(f"{p['beta']:.4f}" for p in lows)
    saddles = ", ".join(f"{s['beta']:.3f}" for s in rej["saddles"] if s["side"] == "lower")
    flagged = ", ".join(f"{d['method'].replace('_', ' ')} ({d['ppm']:,.4g} ppm)" for d in rej["disagreements"]) or "none"
    caps = "\n".join(f"| {name.replace('_', ' ')} | {m['cp']:.3f} | {m['cpk']:.3f} | {m['pp']:.3f} | {m['ppk']:.3f} |"
                     for name, m in cap["method"].items())
    return f"""# What drives the variation when the model is not linear

`mechtol reproduce sensitivity` — the DLM's percent contributions (thesis Section 3.3.4,
S_ij² σ_j² / σ_i²) beside the Sobol indices through the nonlinear model: first order (the share
a source explains alone) and total (with its interactions), {SOBOL_SAMPLES:,} rows each, in 8
independently scrambled Sobol sequences, 95 % intervals Student's t over them
(`mechtol.analysis.sobol`).

## The Ishigami function (`problems/ishigami.toml`)

f = sin x1 + 7 sin² x2 + 0.1 x3⁴ sin x1, x1..x3 uniform on ±π; {ish['evaluations']:,} evaluations.

| source | DLM | Sobol first order (95 % CI) | closed form | Sobol total (95 % CI) | closed form |
|---|---|---|---|---|---|
{rows}

Every closed-form index lies inside its interval: {', '.join(src + (' yes' if ok else ' no') for src, ok in zip(ish['indices'], ish['inside']))}.
The DLM gives x1 all of the variance (the slopes to x2 and x3 vanish at the nominal point); the
Sobol indices give it {_pct(ish['indices']['x1']['first'])} alone and {_pct(ish['indices']['x1']['total'])} with its
interaction with x3, and x2 {_pct(ish['indices']['x2']['first'])}, which the DLM cannot see. Monte Carlo σ = {ish['std']:.4f} against the closed form's {ish['std_exact']:.4f}.

![Ishigami]({pngs[0]})

## The Figure 4.1 four-bar at θ6 = 120°

Near linear over its ±0.03 cm tolerances: the largest difference between a Sobol index and the
DLM's share is {_pct(fb['max_difference'], 2)} (of the variance), and interactions take
{', '.join(_pct(v, 2) for v in fb['interactions'])} of P.x's and P.y's (1 − Σ first order, within the
estimates' noise). The thesis' contributions hold here.

| output | source | DLM | Sobol first order | Sobol total |
|---|---|---|---|---|
{fb_rows}

![Figure 4.1]({pngs[1]})

## A toggle press at its dead centre (`problems/toggle_press.toml`)

The ram's position x has no slope to the crank's angular error (±2°) or the guide's offset at the
dead centre, and falls quadratically with both. The DLM gives the crank error nothing; the Sobol
indices give it {_pct(tg['indices']['dtheta']['first'])}:

| source | DLM | Sobol first order (95 % CI) | Sobol total |
|---|---|---|---|
{tg_rows}

**Flagged**: {', '.join(tg['flagged']) or 'none'} (a source's index more than 10 points from its DLM
share). Monte Carlo σ = {tg['std']:.5f} mm against the DLM's {tg['rss']:.5f}; the output is skewed
({tg['skewness']:.2f}) and heavy-tailed (kurtosis {tg['kurtosis']:.2f}). Against its ±0.01 mm limits:

| rejects (ppm) | first order | second order | Monte Carlo (95 % CI) | FORM | SORM | fitted tail ({rej['fitted_family'].replace('_', ' ')}) |
|---|---|---|---|---|---|---|
| x | {rej['first_order']:.4g} | {rej['second_order']:.4g} | {rej['mc'][0]:.4g} ({rej['mc'][1]:.4g} – {rej['mc'][2]:.4g}) | {rej['form']:.4g} | {rej['sorm']:.4g} | {rej['fitted']:.4g} |

| design point | side | β | dθ (deg) | r2, r3 (mm) | FORM (ppm) | SORM, Tvedt (ppm) |
|---|---|---|---|---|---|---|
{points}

| capability | Cp | Cpk | Pp | Ppk |
|---|---|---|---|---|
{caps}

The first-order model would pass this press at Cpk {cap['cpk']:.2f}; the second-order moments and Monte
Carlo put it at {cap['method']['monte_carlo']['cpk']:.2f}, and the percentile Ppk, which sees the long lower tail, at
{cap['method']['monte_carlo']['ppk']:.2f}. The four-moment fit's tail gives {rej['fitted']:,.0f} ppm against Monte Carlo's {rej['mc'][0]:,.0f}
({'inside' if rej['mc'][1] <= rej['fitted'] <= rej['mc'][2] else 'outside'} its interval). FORM finds
{lower} design points of the lower limit, one on each side of the crank's error (β {betas}), and refuses
the first-order design point (dθ = 0, β {saddles}), a saddle of the distance to the limit: its
union is {rej['form']:,.0f} ppm, {100 * (rej['form'] / rej['mc'][0] - 1):+.1f} % from Monte Carlo, and SORM, from the
exact curvatures there, {rej['sorm']:,.0f} ppm ({100 * (rej['sorm'] / rej['mc'][0] - 1):+.1f} %). Flagged, because Monte
Carlo's interval excludes them by more than a factor two: {flagged}.

![toggle press]({pngs[2]})

![toggle press histogram]({pngs[3]})
"""


TARGETS = [Target("sensitivity", "Global sensitivity, capability and fitted tails (the project's own)",
                  sensitivity_study, _readme, _figures)]
