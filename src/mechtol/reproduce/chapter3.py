"""Chapter 3 of the thesis: the large-deflection cantilever and the micro force gauge.

One function per table or figure computes and returns numbers; its target
(``TARGETS``) names the figures and README it writes. The gauge is ``problems/force_gauge.toml``
(Table 3.1 read as DESIGN.md explains: w = 3.5, h = 3.0, Np = 6, Ns = 1); the
exact solution is :mod:`mechtol.compliant.beams`.
"""

from __future__ import annotations

import numpy as np

from ..analysis.dlm import sensitivity, sensitivity_along
from ..analysis.reliability import interference, probability_below
from ..compliant import beams
from ..present import plots
from ..solver.assembly import solve, sweep
from . import thesis
from .target import Target, drawing, load_problem

__all__ = ["table3_2", "table3_3", "fig3_1", "fig3_2", "fig3_5", "fig3_6", "TARGETS"]

PROBLEM = "force_gauge.toml"
#: the thesis' names of the gauge's random variables -> the problem's parameters
NAMES = {"E": "E", "w": "w", "h": "h", "delta": "d_err", "l": "L"}
#: Monte Carlo check of P[fracture]
FRACTURE_SAMPLES = 200_000


def _exact(model, d: float) -> tuple[float, float]:
    """F and S of the gauge at deflection d by the exact cantilever (Bisshopp-Drucker)."""
    p = {n: prm.nominal for n, prm in model.parameters.items()}
    l, delta = p["L"] / 2, d / (2 * p["Ns"])
    EI = p["E"] * p["w"] * p["h"] ** 3 / 12
    c = beams.end_deflected(delta, l, EI)
    return 2 * p["Np"] * c.load, c.root_stress(p["w"], p["h"])


def table3_2(samples: int = FRACTURE_SAMPLES, seed: int = 32) -> dict:
    """Table 3.2: force and stress with their first-order uncertainty, and P[fracture], by deflection."""
    model = load_problem(PROBLEM)
    rows = {k: [] for k in ("F_elliptic", "F", "sigma_F", "pct_error_F", "S_elliptic", "S", "sigma_S",
                            "pct_error_S", "P_fracture", "P_fracture_mc")}
    for d in thesis.TABLE_3_2["d"]:
        sol = solve(model, at={"d": d})
        sens = sensitivity(sol)
        F_ell, S_ell = _exact(model, d)
        F, S = sol.outputs["F"], sol.outputs["S"]
        sF, sS = (float(sens.rss[sens.output_names.index(o)]) for o in ("F", "S"))
        fracture = probability_below(sol, "margin", 0.0,
                                     samples=samples if d == max(thesis.TABLE_3_2["d"]) else 0, seed=seed)
        for key, value in (("F_elliptic", F_ell), ("F", F), ("sigma_F", sF), ("pct_error_F", 100 * sF / F),
                           ("S_elliptic", S_ell), ("S", S), ("sigma_S", sS), ("pct_error_S", 100 * sS / S),
                           ("P_fracture", fracture.first_order), ("P_fracture_mc", fracture.mc)):
            rows[key].append(value)
    i = thesis.TABLE_3_2["d"].index(20)
    return {
        "problem": model.name, "d": list(thesis.TABLE_3_2["d"]), **rows,
        "P_fracture_mc_samples": samples, "P_fracture_mc_seed": seed,
        "S_max_largest_difference": max(abs(a / b - 1) for a, b in zip(rows["S"], thesis.TABLE_3_2["S"])),
        "eps_S_at_20": _eps_s(model, 20.0, rows["S"][i], rows["S_elliptic"][i], thesis.TABLE_3_2["S"][i]),
        # the interference formula with the thesis' own printed stress at d = 20 um
        "P_fracture_from_thesis_stress": interference(thesis.TABLE_3_2["S"][i], thesis.TABLE_3_2["sigma_S"][i],
                                                      model.parameters["Sy"].nominal,
                                                      model.parameters["Sy"].sigma),
        "thesis": {k: list(v) for k, v in thesis.TABLE_3_2.items()},
    }


def _eps_s(model, d: float, S: float, S_exact: float, S_thesis: float) -> dict:
    """eps_S at deflection d: the printed fit's, the exact one, and the one the thesis' S_max needs.

    (3.10) is S = S_linear / (1 + eps_S), so S_linear = S (1 + eps_printed).
    """
    p = {n: prm.nominal for n, prm in model.parameters.items()}
    x = (d / (2 * p["Ns"])) / (p["L"] / 2)
    printed = float(beams.error_function([p[f"cS{k}"] for k in range(1, 5)], x))
    linear = S * (1 + printed)
    return {"x": x, "printed": printed, "exact": linear / S_exact - 1, "needed": linear / S_thesis - 1}


def table3_3(d: float = 20.0) -> dict:
    """Table 3.3: variance components and contributions of force and stress at d = 20 um."""
    model = load_problem(PROBLEM)
    sol = solve(model, at={"d": d})
    sens = sensitivity(sol)
    i = thesis.TABLE_3_2["d"].index(d)
    # the thesis' S_max of Table 3.2 against mechtol's, squared: what its stress variances carry
    out = {"problem": model.name, "d": d, "S": sol.outputs["S"], "S_thesis": thesis.TABLE_3_2["S"][i],
           "stress_factor": (thesis.TABLE_3_2["S"][i] / sol.outputs["S"]) ** 2}
    for o in ("F", "S"):
        i = sens.output_names.index(o)
        comp = dict(zip(sens.parameter_names, sens.variance_components[i].tolist()))
        total = float(sens.rss[i] ** 2)
        names = list(thesis.TABLE_3_3[o])
        out[f"variance_{o}"] = {n: comp[NAMES[n]] for n in names}
        out[f"contribution_{o}"] = {n: comp[NAMES[n]] / total for n in names}
        out[f"total_{o}"] = total
    out["thesis"] = {o: {n: list(v) for n, v in t.items()} for o, t in thesis.TABLE_3_3.items()}
    out["thesis_total"] = dict(thesis.TABLE_3_3_TOTAL)
    return out


def _fits() -> dict:
    fit = beams.fit_error_functions(thesis.FIT_RANGE, sampling="tip angle")
    alt = beams.fit_error_functions(thesis.FIT_RANGE, sampling="deflection")
    x, eP_ours, eS_ours = beams.corrected_errors(fit.coefficients_P, fit.coefficients_S, thesis.FIT_RANGE)
    _, eP_th, eS_th = beams.corrected_errors(thesis.EPS_P, thesis.EPS_S, thesis.FIT_RANGE)
    return {"fit": fit, "alt": alt, "x": x, "err": {"P": (eP_ours, eP_th), "S": (eS_ours, eS_th)}}


def _fig(which: str) -> dict:
    f = _fits()
    fit, alt = f["fit"], f["alt"]
    ours, th = f["err"][which]
    c = fit.coefficients_P if which == "P" else fit.coefficients_S
    result = {
        "quantity": "force" if which == "P" else "stress",
        "range": [0.0, thesis.FIT_RANGE],
        "sampling": "tip angle, equal steps of 1 deg",
        "coefficients": c.tolist(),
        "r_squared": fit.r_squared_P if which == "P" else fit.r_squared_S,
        "max_error_pct": 100 * float(np.abs(ours).max()),
        "thesis_coefficients": list(thesis.EPS_P if which == "P" else thesis.EPS_S),
        "thesis_r_squared": thesis.R_SQUARED_P if which == "P" else thesis.R_SQUARED_S,
        "thesis_coefficients_max_error_pct": 100 * float(np.abs(th).max()),
        "thesis_claim_max_error_pct": thesis.MAX_ERROR_PCT_P if which == "P" else thesis.MAX_ERROR_PCT_S,
        "coefficients_sampled_in_deflection": (alt.coefficients_P if which == "P" else alt.coefficients_S).tolist(),
        "_x": fit.x, "_eps": fit.eps_P if which == "P" else fit.eps_S,
    }
    if which == "P":
        result["linear_limit_1pct"] = beams.linear_limit(0.01, thesis.FIT_RANGE)
        result["thesis_linear_limit_1pct"] = thesis.LINEAR_LIMIT_1PCT
    return result


def fig3_1() -> dict:
    """Figure 3.1: the error eps_P of the linear force (3.2) against delta/L, and its fit (3.5)."""
    return _fig("P")


def fig3_2() -> dict:
    """Figure 3.2: the error eps_S of the linear stress (3.6), and its fit (3.8)."""
    return _fig("S")


def _figure_fit(r):
    x = np.linspace(0, r["range"][1], 200)
    name = "P" if r["quantity"] == "force" else "S"
    return plots.curves(
        [("exact (elliptic integrals), every 1° of tip angle", r["_x"], 100 * r["_eps"],
          {"ls": "", "marker": "o", "ms": 3.5, "color": "k"}),
         ("mechtol's fit", x, 100 * beams.error_function(r["coefficients"], x), {"color": "tab:blue"}),
         ("thesis' fit, eq. (3.5)" if name == "P" else "thesis' fit, eq. (3.8)", x,
          100 * beams.error_function(r["thesis_coefficients"], x), {"color": "tab:red", "ls": "--"})],
        title=f"Figure 3.{1 if name == 'P' else 2}: percent error of the linear {r['quantity']} formula",
        xlabel="δ/L", ylabel=f"ε_{name} (%)  =  100 ({name}_linear − {name}_exact) / {name}_exact",
        note=f"fit: c = {', '.join(f'{v:.5f}' for v in r['coefficients'])};  R² = {r['r_squared']:.6f}")


def _curves() -> dict:
    model = load_problem(PROBLEM)
    cycle = sweep(model, "d")
    sens = sensitivity_along(cycle)
    i = model.compiled.output_names.index("F")
    F = cycle.output("F")
    names = ["delta", "h", "w", "E", "l"]
    error = {n: [] for n in names}
    for s in sens:
        comp = dict(zip(s.parameter_names, np.sqrt(s.variance_components[i])))
        for n in names:
            error[n].append(float(comp[NAMES[n]]))
    total = np.array([float(s.rss[i]) for s in sens])
    without_d = np.sqrt(total**2 - np.array(error["delta"]) ** 2) / F
    return {"problem": model.name, "d": cycle.values.tolist(), "F": F.tolist(),
            "force_error": {n: v for n, v in error.items()}, "force_error_total": total.tolist(),
            "pct_force_error": {n: (100 * np.array(v) / F).tolist() for n, v in error.items()},
            "pct_force_error_total": (100 * total / F).tolist(),
            "pct_force_error_without_d": [100 * float(without_d.min()), 100 * float(without_d.max())],
            "thesis_pct_force_error_without_d": thesis.FORCE_ERROR_WITHOUT_D_PCT}


def fig3_5() -> dict:
    """Figure 3.5: the force error by source (|dF/dx| sigma) against the gauge deflection."""
    return _curves()


def fig3_6() -> dict:
    """Figure 3.6: the percent force error by source against the gauge deflection."""
    return _curves()


_LABELS = {"delta": "δ (deflection reading)", "h": "h (in-plane width)", "w": "w (thickness)",
           "E": "E (Young's modulus)", "l": "l (length)"}


def _figure_curves(r, pct: bool):
    key = "pct_force_error" if pct else "force_error"
    series = [("total", r["d"], r[f"{key}_total"], {"color": "k", "lw": 2.4})]
    series += [(f"from {_LABELS[n]}", r["d"], v, {}) for n, v in r[key].items() if n != "l"]
    return plots.curves(series, title=("Figure 3.6: percent force error and its sources" if pct else
                                       "Figure 3.5: force error and its sources"),
                        xlabel="gauge deflection d (µm)",
                        ylabel="σ_F / F (%)" if pct else "σ_F (µN)",
                        note=("without the deflection reading: " + _span(*r["pct_force_error_without_d"])
                              if pct else "l omitted: its contribution is nearly zero"))


#: relative allowance beside the rounding of the last printed digit: the thesis' own inputs
#: (F = 1108.93, E = 162 GPa ...) are printed to 5-6 significant digits
RELATIVE = 1e-5


def agrees(value: float, printed: float, digits: int) -> bool:
    """value agrees with a number printed to ``digits`` decimals (half a unit, or 1e-5 of it)."""
    return abs(value - printed) <= max(0.5 * 10.0**-digits, RELATIVE * abs(printed)) * (1 + 1e-9)


def _mark(value, printed, digits) -> str:
    return "✓" if agrees(value, printed, digits) else "✗"


def _readme_3_2(r, pngs):
    t, e = r["thesis"], r["eps_S_at_20"]
    rows = []
    spec = [("F_elliptic", "F elliptic (µN)", 2), ("F", "F, eq. (3.9) (µN)", 2), ("sigma_F", "σ_F (µN)", 2),
            ("pct_error_F", "%Error F", 1), ("S_elliptic", "S elliptic (MPa)", 2), ("S", "S_max, eq. (3.10) (MPa)", 2),
            ("sigma_S", "σ_S (MPa)", 2), ("pct_error_S", "%Error S", 1)]
    for key, label, digits in spec:
        cells = [f"{v:.{digits}f} / {p:.{digits}f} {_mark(v, p, digits)}" for v, p in zip(r[key], t[key])]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = [f"{100 * v:.3f} / {p:.3f} {_mark(100 * v, p, 3)}" for v, p in zip(r["P_fracture"], t["P_fracture_pct"])]
    rows.append("| P[fracture] (%) | " + " | ".join(cells) + " |")
    mc = r["P_fracture_mc"][-1]
    return f"""# Table 3.2: force and stress by deflection

`mechtol reproduce table3.2` — `problems/force_gauge.toml`. Each cell: mechtol / thesis, ✓ where
they agree to the printed digits (half a unit of the last one, or 1e-5 of the value where the
thesis' own rounded inputs allow that much).

| | d = 2 µm | 10 µm | 15 µm | 20 µm |
|---|---|---|---|---|
{chr(10).join(rows)}

- **F elliptic, S elliptic** are the exact large-deflection solution (Bisshopp-Drucker elliptic
  integrals, `mechtol.compliant.beams`) of the cantilever of length l = L/2 with tip deflection δ = d/(2 Ns):
  all eight agree with the thesis to the printed digits.
- **F and σ_F** come from the explicit formula (3.9) with the thesis' fitted ε_P and first-order
  propagation (3.11) through the same DLM code as every mechanism (a problem with no unknowns):
  they agree to the printed digits.
- **S_max and σ_S do not follow from the thesis' printed ε_S.** Formula (3.10) with the
  coefficients of (3.8) gives S_max = {r['S'][-1]:.2f} MPa at d = 20 µm, not {t['S'][-1]:.2f}; the table's
  values would need ε_S(δ/l = {e['x']:.4f}) ≈ {e['needed']:.5f}, where the printed coefficients give {e['printed']:.5f}
  and the exact solution {e['exact']:.5f}. The difference (up to {100 * r['S_max_largest_difference']:.2f} %) is far inside the fit's own
  0.32 % error, and the percent errors agree to the printed digits; the thesis must have
  computed the table with other coefficients than the ones it prints.
- **P[fracture]** is stress-strength interference: the problem's output `margin = Sy − S` with
  the strength Sy ~ N(1560, 128) MPa as one more parameter, P(margin < 0) by first order. With
  the thesis' own S_max and σ_S at 20 µm the same formula gives
  {100 * r['P_fracture_from_thesis_stress']:.3f} % (the thesis: {t['P_fracture_pct'][-1]:.3f} %); mechtol's
  {100 * r['P_fracture'][-1]:.3f} % differs only through the stress above. Monte Carlo through the
  formulas ({r['P_fracture_mc_samples']:,} samples, seed {r['P_fracture_mc_seed']}) gives {100 * mc[0]:.3f} %
  (95 % interval {100 * mc[1]:.3f} – {100 * mc[2]:.3f} %).
"""


def _readme_3_3(r, pngs):
    t, tt = r["thesis"], r["thesis_total"]
    lines = ["| | force: mechtol / thesis (µN²) | contribution | stress: mechtol / thesis (MPa²) | contribution |",
             "|---|---|---|---|---|"]
    for n in ("E", "w", "h", "delta", "l"):
        cells = []
        for o in ("F", "S"):
            if n in t[o]:
                v, c = r[f"variance_{o}"][n], 100 * r[f"contribution_{o}"][n]
                pv, pc = t[o][n]
                cells += [f"{v:.2f} / {pv:.2f} {_mark(v, pv, 2)}", f"{c:.2f} / {pc:.2f} % {_mark(c, pc, 2)}"]
            else:
                cells += ["n/a", "n/a"]
        lines.append(f"| Var_{n} | " + " | ".join(cells) + " |")
    lines.append(f"| total | {r['total_F']:.2f} / {tt['F']:.2f} | | {r['total_S']:.2f} / {tt['S']:.2f} | |")
    table = "\n".join(lines)
    ratios = ", ".join(f"{n} ×{t['S'][n][0] / r['variance_S'][n]:.4f}" for n in t["S"])
    return f"""# Table 3.3: variance components at d = 20 µm

`mechtol reproduce table3.3` — `problems/force_gauge.toml` at d = {r['d']:g} µm: the terms of
(3.11) and (3.12), the DLM's S_ij² σ_j², and each one's share of the variance. ✓ where they agree to
the printed digits (half a unit of the last one, or 1e-5 of the value).

{table}

- Force: Var_E, Var_w, Var_h and Var_l agree; Var_δ comes out {r['variance_F']['delta']:.2f} against the
  printed {t['F']['delta'][0]:.2f} ({100 * abs(r['variance_F']['delta'] / t['F']['delta'][0] - 1):.2f} %; so the total and the δ share differ in the last digit), which
  no reading of (3.16) tried here reproduces.
- Stress: every component is larger in the thesis ({ratios}). E and h are larger by
  {r['stress_factor']:.4f} = ({r['S_thesis']:.2f}/{r['S']:.2f})²: they carry the stress of Table 3.2 that does not
  follow from the printed ε_S (see table3.2). δ and l are larger still, which that does not explain
  (no more than the force's Var_δ is explained).
- The order of importance, the thesis' point, is the same: h and E dominate, l is negligible.
"""


def _readme_fit(r, pngs):
    n = 1 if r["quantity"] == "force" else 2
    eq = "3.5" if n == 1 else "3.8"
    rows = "\n".join(f"| c{k + 1} | {a:.5f} | {b:.5f} | {c:.5f} |" for k, (a, b, c) in
                     enumerate(zip(r["coefficients"], r["thesis_coefficients"],
                                   r["coefficients_sampled_in_deflection"])))
    extra = ""
    if n == 1:
        extra = (f"\nThe uncorrected linear force (3.2) is within 1 % of the exact one up to δ/L = "
                 f"{r['linear_limit_1pct']:.4f} (the thesis: \"less than about 0.1\").\n")
    return f"""# Figure 3.{n}: the error function of the linear {r['quantity']} formula

`mechtol reproduce fig3.{n}` — the exact end-loaded cantilever (`mechtol.compliant.beams`) against the linear
{r['quantity']} formula, ε = linear / exact − 1 as a function of δ/L, fitted by a quartic without
constant term on 0 < δ/L < {r['range'][1]:g} (equation {eq}).

![Figure 3.{n}]({pngs[0]})

| | mechtol (sampled every 1° of tip angle) | thesis ({eq}) | mechtol (sampled every 0.001 of δ/L) |
|---|---|---|---|
{rows}
| R² | {r['r_squared']:.6f} | {r['thesis_r_squared']:.5f} | |

The coefficients depend on where the exact solution is sampled, which the thesis does not say;
sampling at equal steps of the tip angle, the natural parameter of the elliptic-integral
solution, comes closest to the thesis' values. R² agrees to the printed digits.

Accuracy of the corrected formula (linear / (1 + ε)) against the exact solution over
0 < δ/L < {r['range'][1]:g}: largest error {r['max_error_pct']:.3f} % with mechtol's coefficients,
{r['thesis_coefficients_max_error_pct']:.3f} % with the thesis' (the thesis claims less than
{r['thesis_claim_max_error_pct']:g} %).
{extra}"""


def _span(lo: float, hi: float) -> str:
    """'6.886 %' when both ends round alike to three decimals, else '6.886 – 6.912 %'."""
    return f"{lo:.3f} %" if f"{lo:.3f}" == f"{hi:.3f}" else f"{lo:.3f} – {hi:.3f} %"


def _range(lo: float, hi: float) -> str:
    """'at 6.886 %' when both ends round alike, else 'between 6.8 and 6.9 %'."""
    if f"{lo:.3f}" == f"{hi:.3f}":
        return f"at {lo:.3f} % (from {lo:.6f} to {hi:.6f} %)"
    return f"between {lo:.3f} and {hi:.3f} %"


def _readme_curves(r, pngs, pct: bool):
    n = 6 if pct else 5
    lo, hi = r["pct_force_error_without_d"]
    return f"""# Figure 3.{n}: {'percent ' if pct else ''}force error of the gauge and its sources

`mechtol reproduce fig3.{n}` — `problems/force_gauge.toml`, d swept from 2 to 20 µm; each source's
share is |∂F/∂x| σ_x {'divided by F ' if pct else ''}from the DLM (the square roots of the terms of 3.11).

![Figure 3.{n}]({pngs[0]})

{'Without the deflection reading (σ_d = 0) the percent force error stays ' + _range(lo, hi) + f' over the range, the thesis: "a constant value of {r["thesis_pct_force_error_without_d"]} %".' if pct else 'The error from h, w and E grows linearly with d, the one from the deflection reading nonlinearly (the gauge stiffens), as the thesis describes; the length contributes nearly nothing and is left off the plot.'}
At small deflections the deflection reading dominates; at large ones h and E do.
"""


TARGETS = [
    Target("table3.2", "Table 3.2: force gauge force and stress by deflection", table3_2, _readme_3_2),
    Target("table3.3", "Table 3.3: variance components at d = 20 um", table3_3, _readme_3_3),
    Target("fig3.1", "Figure 3.1: error function of the linear force formula", fig3_1, _readme_fit,
           drawing("fig3_1", _figure_fit)),
    Target("fig3.2", "Figure 3.2: error function of the linear stress formula", fig3_2, _readme_fit,
           drawing("fig3_2", _figure_fit)),
    Target("fig3.5", "Figure 3.5: force error of the gauge by source", fig3_5,
           lambda r, pngs: _readme_curves(r, pngs, False), drawing("fig3_5", lambda r: _figure_curves(r, False))),
    Target("fig3.6", "Figure 3.6: percent force error of the gauge by source", fig3_6,
           lambda r, pngs: _readme_curves(r, pngs, True), drawing("fig3_6", lambda r: _figure_curves(r, True))),
]
