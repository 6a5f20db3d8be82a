"""The project's own study of inputs as the shop and the fab know them (reproduce target ``measured``).

Two parts. The thesis' Figure 4.1 four-bar with its links measured (problems/fourbar_fig41_measured.toml,
80 synthetic parts in problems/data/fig41_links.csv): the fits mechtol chooses, and how the measured
distributions move the answers of the declared ±0.03 cm normal ones (problems/fourbar_fig41.toml). And
the Chapter 3 force gauge with its width h and length L moved by one shared etch offset
(problems/force_gauge_process.toml), set beside the independent parameters of Table 3.3
(problems/force_gauge.toml) and beside its correlated-parameter equivalent: the same second moments,
another worst case.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.bands import error_band
from ..analysis.dlm import sensitivity
from ..analysis.montecarlo import monte_carlo
from ..model.problem import loads
from ..present import plots
from ..present.records import fit_record, process_shares
from ..solver.assembly import solve, sweep
from .target import Target, load_problem, problem_file

__all__ = ["measured_study", "TARGETS", "correlated_gauge"]

SAMPLES = 50_000
SEED = 29
AT = {"theta6": 120.0}


def correlated_gauge():
    """problems/force_gauge_process.toml without its offsets: h and L with the totals' sigmas and the
    covariance the shared levels give them, Cov(h, L) = (-2)(2)(wafer^2 + die^2)."""
    process = load_problem("force_gauge_process.toml")
    offset = process.processes["overetch"]
    coef = dict(offset.applies)
    levels = dict(offset.levels)
    var = {d: process.parameters[d].sigma ** 2 + c * c * sum(s * s for s in levels.values()) for d, c in coef.items()}
    shared = sum(s * s for lv, s in levels.items() if lv != "within")
    text = problem_file("force_gauge_process.toml").read_text()
    text = text[:text.index("[process]")] + text[text.index("[inputs]"):]
    for d in coef:
        text = text.replace(f"sigma = {process.parameters[d].sigma!r},", f"sigma = {math.sqrt(var[d])!r},")
    rho = coef["h"] * coef["L"] * shared / math.sqrt(var["h"] * var["L"])
    return loads(text + f'\n[correlation]\npairs = [["h", "L", {rho!r}]]\n', source="force_gauge (correlated)")


def _four_bar(model, samples, seed):
    sol = solve(model, AT)
    s = sensitivity(sol)
    mc = monte_carlo(sol, samples=samples, seed=seed)
    band = error_band(sweep(model, "theta6"))
    k = [s.output_names.index(o) for o in ("P.x", "P.y")]
    return {"P": [sol.outputs["P.x"], sol.outputs["P.y"]], "rss": s.rss[k].tolist(),
            "mc_std": mc.std[k].tolist(), "mc_skewness": mc.skewness[k].tolist(),
            "mc_kurtosis": mc.kurtosis[k].tolist(), "inside_3sigma": list(mc.inside[3.0]),
            "expected_3sigma": mc.expected[3.0], "failed": sum(mc.failed.values()),
            "band_max": float(np.nanmax(band.normal_error)), "band_min": float(np.nanmin(band.normal_error))}


def _gauge(model, samples, seed):
    from scipy import special
    sol = solve(model)
    s = sensitivity(sol)
    i, j, k = (s.output_names.index(o) for o in ("F", "S", "margin"))
    mc = monte_carlo(sol, samples=samples, seed=seed, keep_samples=True)
    broken = int(np.count_nonzero(mc.values[:, k] < 0))
    return {"F": sol.outputs["F"], "sigma_F": float(s.rss[i]),
            "percent_error": float(100 * s.rss[i] / sol.outputs["F"]),
            "worst_case_F": float(s.worst_case[i]), "sigma_S": float(s.rss[j]),
            "fracture_first_order": float(special.ndtr(-sol.outputs["margin"] / s.rss[k])),
            "fracture_mc": broken / mc.solved, "samples": mc.solved,
            "by_process": process_shares(s.sources, s.source_contribution, s.output_names, model.offset_of)
            if model.offset_of else None}


def _uncorrelated(model):
    """The measured model with the data's correlations left out (what they do, by difference)."""
    m = model.copy(name=f"{model.name}, uncorrelated")
    m.correlations = {}
    return m


def measured_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """The fits of the measured links and their effect on the Fig. 4.1 point; the gauge three ways."""
    declared, measured = load_problem("fourbar_fig41.toml"), load_problem("fourbar_fig41_measured.toml")
    fits = {n: {**fit_record(p.fit, p.tol), "nominal": p.nominal, "declared_sigma": declared.parameters[n].sigma}
            for n, p in measured.parameters.items() if p.fit is not None}
    gauges = {"independent": load_problem("force_gauge.toml"), "process": load_problem("force_gauge_process.toml"),
              "correlated": correlated_gauge()}
    offset = gauges["process"].processes["overetch"]
    return {"samples": samples, "seed": seed, "at": AT, "fits": fits,
            "correlation": {f"{a}, {b}": r for (a, b), r in measured.correlations.items()},
            "four_bar": {"declared": _four_bar(declared, samples, seed), "measured": _four_bar(measured, samples, seed),
                         "uncorrelated": _four_bar(_uncorrelated(measured), samples, seed)},
            "rows": next(iter(fits.values()))["n"],
            "gauge": {k: _gauge(m, samples, seed) for k, m in gauges.items()},
            "offset": {"levels": dict(offset.levels), "applies": dict(offset.applies), "unit": offset.unit},
            "_measured": measured}


def _figures(r) -> dict:
    model = r["_measured"]
    from ..model.fits import read_columns, numeric_column

    header, cells = read_columns(problem_file("data/fig41_links.csv"))
    panels = []
    for name, p in model.parameters.items():
        if p.fit is None:
            continue
        values = numeric_column(cells[name], name)
        x = np.linspace(values.min() - 0.3 * np.ptp(values), values.max() + 0.3 * np.ptp(values), 300)
        panels.append((name, values, x, p.fit.pdf(x), f"{p.fit.family} (fitted)", p.nominal))
    return {"measured_links.png": plots.measurements(panels, title="The Fig. 4.1 links as measured (80 parts) "
                                                                     "and the fits mechtol chose", unit="cm")}


def _pct(v):
    return f"{100 * v:.3f} %"


def _readme(r, pngs) -> str:
    f, fb, g = r["fits"], r["four_bar"], r["gauge"]
    fit_rows = "\n".join(
        f"| {n} | {e['nominal']:g} | {e['mean']:.5f} ({e['mean'] - e['nominal']:+.5f}) | {e['std']:.5f} "
        f"(declared {e['declared_sigma']:g}) | {e['skewness']:.2f} | {e['kurtosis']:.2f} | {e['family']} | "
        f"{e['p_value']:.2f} |" for n, e in f.items())
    d, m, u = fb["declared"], fb["measured"], fb["uncorrelated"]

    def pair(v, key, digits=5):
        return f"{v[key][0]:.{digits}f}, {v[key][1]:.{digits}f}"

    fb_rows = "\n".join([
        f"| P at θ6 = 120° | ({pair(d, 'P')}) | ({pair(m, 'P')}) | ({pair(u, 'P')}) |",
        f"| RSS σ of P.x, P.y (cm) | {pair(d, 'rss')} | {pair(m, 'rss')} | {pair(u, 'rss')} |",
        f"| Monte Carlo σ of P.x, P.y | {pair(d, 'mc_std')} | {pair(m, 'mc_std')} | {pair(u, 'mc_std')} |",
        f"| Monte Carlo kurtosis of P.x, P.y (3 for a normal) | {pair(d, 'mc_kurtosis', 2)} | "
        f"{pair(m, 'mc_kurtosis', 2)} | {pair(u, 'mc_kurtosis', 2)} |",
        f"| inside the 3σ ellipse (Monte Carlo; χ² {100 * d['expected_3sigma']:.3f} %) | "
        f"{_pct(d['inside_3sigma'][0])} | {_pct(m['inside_3sigma'][0])} | {_pct(u['inside_3sigma'][0])} |",
        f"| 3σ normal error over the cycle (DLM, cm) | {d['band_min']:.4f}–{d['band_max']:.4f} | "
        f"{m['band_min']:.4f}–{m['band_max']:.4f} | {u['band_min']:.4f}–{u['band_max']:.4f} |"])
    se = 1 / math.sqrt(r["rows"] - 1)
    strong = {k: v for k, v in r["correlation"].items() if abs(v) > 2 * se}
    weak = max((abs(v) for k, v in r["correlation"].items() if k not in strong), default=0.0)
    labels = {"independent": "independent (Table 3.3, force_gauge.toml)",
              "process": "a shared etch offset (force_gauge_process.toml)",
              "correlated": "its correlated-parameter equivalent"}
    g_rows = "\n".join(
        f"| {labels[k]} | {v['sigma_F']:.3f} | {v['percent_error']:.3f} % | {v['worst_case_F']:.1f} | "
        f"{v['sigma_S']:.3f} | {_pct(v['fracture_first_order'])} | {_pct(v['fracture_mc'])} |" for k, v in g.items())
    gauge_header = ("| parameters | σ_F (µN) | %error | worst case F ± (µN) | σ_S (MPa) | P[fracture], first order "
                    "| P[fracture], Monte Carlo |\n|---|---|---|---|---|---|---|")
    by = g["process"]["by_process"]
    share_rows = "\n".join(f"| {kind[:-1]} {n} | {100 * by['F'][kind][n]:.2f} % | {100 * by['S'][kind][n]:.2f} % |"
                           for kind in ("offsets", "levels") for n in by["F"][kind])
    ind, proc = g["independent"], g["process"]
    levels = ", ".join(f"{lv} {s:g}" for lv, s in r["offset"]["levels"].items())
    applies = ", ".join(f"{dim} {c:+g}" for dim, c in r["offset"]["applies"].items())
    corr = ", ".join(f"{k} {v:.3f}" for k, v in strong.items())
    figures = "\n\n".join(f"![{png.removesuffix('.png')}]({png})" for png in pngs)
    return f"""# Measured: inputs as the shop and the fab know them

`mechtol reproduce measured` — the project's own study (issue 29). Monte Carlo: {r['samples']:,} samples,
seed {r['seed']}.

## The Fig. 4.1 four-bar with its links measured

`problems/data/fig41_links.csv` holds CMM readings of the four links of 80 parts, synthetic and generated by
`problems/data/fig41_links.py` (seed 2026) from processes the script states: r1 normal and 0.004 cm long, r2
ground from oversize stock (skewed), r3 and r4 off one fixture (correlated 0.6), r4 with heavier tails.
mechtol fits each column (maximum likelihood; the family by AIC, the normal kept within 2 of the best, then
an Anderson-Darling test whose p-value allows for the estimated parameters, `mechtol fit`):

| link | drawing | fitted mean (shift) | fitted σ | skewness | excess kurtosis | family | A-D p |
|---|---|---|---|---|---|---|---|
{fit_rows}

It finds what the script put in: r1 and r3 normal, r2 skewed and r4 heavy-tailed (both Johnson SU), and
the copula's correlation from the columns' ranks: {corr}; the other pairs' (at most {weak:.2f}) lie within
two standard errors of none for {r['rows']} parts (1/√(n − 1) = {se:.2f}), and mechtol carries them all, as
the data give them. Against the declared ±0.03 cm normal links (`problems/fourbar_fig41.toml`), and the
measured ones without their correlation (what it does, by difference):

| | declared | measured | measured, uncorrelated |
|---|---|---|---|
{fb_rows}

The fitted means move P (the analyses centre there). The sigmas the linear model gives are right (RSS
against Monte Carlo) but the shape is not normal: the heavy tails put fewer mechanisms inside the 3σ
ellipse than the χ² yield promises. The correlation of the links matters as much as their own spread:
without it the band over the cycle runs {u['band_min']:.4f}–{u['band_max']:.4f} cm, with it
{m['band_min']:.4f}–{m['band_max']:.4f} cm.

## The force gauge with a shared etch offset

One over-etch narrows every beam and undercuts every root: `applies = {{ {applies} }}` (h − 2e, L + 2e),
its sigma by level {levels} µm, the within-die part one offset per dimension. h and L keep Table 3.1's total
variances (the etch explains 68 % of h's), so the only change from Table 3.3 is the shared part, which
correlates h and L. At d = 20 µm:

{gauge_header}
{g_rows}

How much the shared offset changes the answer: σ_F by {100 * (proc['sigma_F'] / ind['sigma_F'] - 1):+.2f} %
and P[fracture] from {_pct(ind['fracture_first_order'])} to {_pct(proc['fracture_first_order'])} (first
order) — little, because the force and the stress depend on h far more than on L, and an over-etch moves
both the same way in F (narrower and longer: softer) so their covariance adds a little. The process form and
its correlated equivalent have the same second moments to round-off (σ_F, σ_S, P[fracture]), while their
worst cases differ by {100 * (proc['worst_case_F'] / g['correlated']['worst_case_F'] - 1):.0f} %: the
worst case adds each source's extremes, and the offset splits h's and L's variation into several sources
(own, wafer, die, within) whose half-widths sum to more than the half-width of their root-sum-square, and it
moves h and L together with the sign the process gives them.

The force's and the stress's variance by offset and by level:

| source | F | S |
|---|---|---|
{share_rows}

{figures}
"""


TARGETS = [Target("measured", "Measured: inputs from measurements and shared process offsets (the project's own)",
                  measured_study, _readme, _figures)]
