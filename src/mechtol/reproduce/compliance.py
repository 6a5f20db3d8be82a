"""Compliant mechanisms beyond the constant PRBM (reproduce target ``prbm``): thesis
recommendations 4, 5 and 6.

gamma(n) and K_Theta(n) from the project's own elastica (:func:`mechtol.compliant.prbm.fit_load_ratio`)
against the published values; the end-loaded cantilever at several load ratios by the exact
elastica, the constant PRBM, the load-dependent PRBM and the corotational FE beam; the Chapter 5
parallel mechanism over its input range by the constant PRBM (``parallel_compliant_px.toml``),
the load-dependent PRBM (``parallel_compliant_n.toml``) and the FE model of Appendix B; and the
model-form band of the constant PRBM's gamma and K_Theta beside the fab's variation.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.comparison import compare
from ..analysis.dlm import sensitivity
from ..compliant import beams, prbm
from ..model.frame import Frame
from ..model import prbm_fits
from ..present import plots
from ..solver.assembly import solve, sweep
from .chapter5 import appendix_b
from .target import Target, load_problem

__all__ = ["prbm_study", "TARGETS"]

TABLE_N = (-5.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 5.0, 10.0)
CANTILEVER_N = (-1.0, 0.0, 1.0, 5.0)
DX = (2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
#: the constant PRBM of the cantilever comparison: Howell's n = 0 constants
CONSTANT = (prbm.HOWELL["gamma_0"], prbm.HOWELL["k_theta_0"])


def _prb_tip(alpha2, n, gamma, k_theta):
    """The pseudo-rigid-body tip (x/L, y/L) under the load index alpha^2 = P L^2 / EI at ratio n:
    K_Theta Theta = alpha^2 (cos Theta + n sin Theta), solved for Theta by bisection."""
    lo, hi = 0.0, beams.load_angle_limit(n) - 1e-9
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if k_theta * mid - alpha2 * (math.cos(mid) + n * math.sin(mid)) < 0:
            lo = mid
        else:
            hi = mid
    theta = 0.5 * (lo + hi)
    return (1 - gamma) + gamma * math.cos(theta), gamma * math.sin(theta)


def _fe_cantilever(n, alpha2s):
    """The corotational FE cantilever (60 elements, EI = 1, L = 1) under P (-n, 1), P = alpha^2."""
    f = Frame(f"cantilever, n = {n:g}")
    f.model.parameter("EI", 1.0)
    f.model.input("P", 0.0)
    f.point("root", "0", "0")
    f.point("tip", "1", "0")
    f.line("root", "tip", 60, E="EI", A="1e4", I="1")     # slender: EA L^2 / EI = 1e4
    f.support("root", ux=0, uy=0, rz=0)
    f.load("tip", fx=f"{-n}*P", fy="P")
    f.displacement("u", "tip", "x")
    f.displacement("v", "tip", "y")
    sw = sweep(f.build(), "P", np.concatenate([[0.0], alpha2s]))
    return 1 + sw.output("u")[1:], sw.output("v")[1:]


def _cantilever(n) -> dict:
    thetas = np.radians(np.linspace(2.0, 0.8 * math.degrees(beams.load_angle_limit(n)), 24))
    alpha2, x, y = beams.angled_tips(thetas, n)
    defl = np.hypot(x - 1, y)
    g, k = prbm_fits.gamma_of_n(n), prbm_fits.k_theta_of_n(n)
    models = {"constant PRBM": CONSTANT, "load-dependent PRBM": (g, k)}
    out = {"n": n, "tip_angle_deg": np.degrees(thetas).tolist(), "load_index": alpha2.tolist(),
           "deflection": defl.tolist(), "gamma": g, "k_theta": k, "errors": {}}
    for name, (gm, kt) in models.items():
        tips = np.array([_prb_tip(a, n, gm, kt) for a in alpha2])
        out["errors"][name] = (np.hypot(tips[:, 0] - x, tips[:, 1] - y) / defl).tolist()
    fx, fy = _fe_cantilever(n, alpha2)
    out["errors"]["FE, 60 elements"] = (np.hypot(fx - x, fy - y) / defl).tolist()
    return out


def _parallel() -> dict:
    constant, loaded = load_problem("parallel_compliant_px.toml"), load_problem("parallel_compliant_n.toml")
    fe = appendix_b().model
    rows = []
    for dx in DX:
        row = {"dx": dx}
        for key, model, at, names in (("constant", constant, {"dx": dx}, ("Fx",)),
                                      ("load_dependent", loaded, {"dx": dx}, ("Fx",)),
                                      ("fe", fe, {"assembly": 1.0, "dx": dx}, ("Fx",))):
            sol = solve(model, at=at)
            s = sensitivity(sol)
            row[key] = {"Fx": sol.outputs["Fx"], "dFx_dh2": s.of("Fx")["h2"], "dFx_dL2": s.of("Fx")["L2"]}
        rows.append(row)
    return {"rows": rows}


def _model_form() -> dict:
    model = load_problem("parallel_compliant.toml")
    mf = compare(solve(model), methods=["dlm"]).model_form
    return {"bounds": {k: list(v) for k, v in mf.bounds.items()},
            "outputs": {o: {"band": float(mf.band[i]), "sigma": float(mf.sigma[i]), "fab_sigma": float(mf.fab_sigma[i]),
                            "ratio": float(mf.ratio[i])} for i, o in enumerate(mf.output_names)}}


def prbm_study() -> dict:
    table = [vars(prbm.fit_load_ratio(n)) for n in TABLE_N]
    for row in table:
        row["howell_gamma"] = prbm.howell_gamma(row["n"])
    curve = prbm.load_ratio_table()
    return {"published_n0": prbm.HOWELL, "table": table,
            "curve": {"n": [f.n for f in curve], "gamma": [f.gamma for f in curve], "k_theta": [f.k_theta for f in curve]},
            "cantilever": [_cantilever(n) for n in CANTILEVER_N], "parallel": _parallel(), "model_form": _model_form()}


def _fits_figure(r):
    c = r["curve"]
    n = np.array(c["n"])
    fine = np.linspace(-5, 10, 301)
    series = [("γ, fitted to the elastica (points)", n, c["gamma"], {"ls": "", "marker": "o", "ms": 3, "color": "tab:blue"}),
              ("γ(n), the smooth fit (prbm_gamma)", fine, prbm_fits.gamma_of_n(fine), {"color": "tab:blue"}),
              ("γ(n), Howell and Midha's fit (eq. 39)", fine, [prbm.howell_gamma(v) for v in fine],
               {"color": "tab:gray", "ls": "--"}),
              ("K_Θ / 3, fitted (points)", n, np.array(c["k_theta"]) / 3, {"ls": "", "marker": "s", "ms": 3,
                                                                           "color": "tab:orange"}),
              ("K_Θ(n) / 3, the smooth fit (prbm_ktheta)", fine, prbm_fits.k_theta_of_n(fine) / 3, {"color": "tab:orange"})]
    return plots.curves(series, title="Pseudo-rigid-body constants of the end-loaded cantilever against the load ratio n",
                        xlabel="load ratio n (axial / transverse, > 0 compressive)", ylabel="γ, and K_Θ / 3")


def _cantilever_figure(r):
    series = []
    styles = {"constant PRBM": {"ls": "--"}, "load-dependent PRBM": {"ls": "-"}, "FE, 60 elements": {"ls": ":"}}
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for c, colour in zip(r["cantilever"], colours):
        for name, err in c["errors"].items():
            series.append((f"n = {c['n']:g}, {name}", c["tip_angle_deg"], 100 * np.asarray(err),
                           {**styles[name], "color": colour}))
    return plots.curves(series, title="End-loaded cantilever: tip position error against the exact elastica",
                        xlabel="tip angle θ0 (deg)", ylabel="|tip − exact| / deflection (%)", logy=True)


def _parallel_figure(r):
    rows = r["parallel"]["rows"]
    dx = [row["dx"] for row in rows]
    fe = np.array([row["fe"]["Fx"] for row in rows])
    series = [(f"{label}: Fx error against FE", dx, 100 * (np.array([row[key]["Fx"] for row in rows]) / fe - 1),
               {"marker": "o", "color": colour}) for key, label, colour in
              (("constant", "constant PRBM", "tab:blue"), ("load_dependent", "load-dependent PRBM", "tab:orange"))]
    fe_h = np.array([row["fe"]["dFx_dh2"] for row in rows])
    series += [(f"{label}: dFx/dh2 error against FE", dx,
                100 * (np.array([row[key]["dFx_dh2"] for row in rows]) / fe_h - 1), {"marker": "s", "ls": "--",
                                                                                  "color": colour})
               for key, label, colour in (("constant", "constant PRBM", "tab:blue"),
                                          ("load_dependent", "load-dependent PRBM", "tab:orange"))]
    return plots.curves(series, title="Chapter 5 parallel mechanism: the PRBMs against the FE model",
                        xlabel="coupler point displacement dx (um)", ylabel="relative error (%)")


def _figures(r) -> dict:
    return {"prbm_constants.png": _fits_figure(r), "prbm_cantilever.png": _cantilever_figure(r),
            "prbm_parallel.png": _parallel_figure(r)}


def _readme(r, pngs) -> str:
    pub = r["published_n0"]
    n0 = next(t for t in r["table"] if t["n"] == 0.0)
    rows = "\n".join(f"| {t['n']:g} | {t['gamma']:.4f} | {t['howell_gamma']:.4f} | {t['theta_max_deg']:.1f} | "
                     f"{t['k_theta']:.3f} | {'load direction' if t['limited_by_load'] else '0.5 % error'} |"
                     for t in r["table"])
    cant = []
    names = ("constant PRBM", "load-dependent PRBM", "FE, 60 elements")
    for c in r["cantilever"]:
        e = c["errors"]
        cant.append(f"| {c['n']:g} | {c['gamma']:.4f}, {c['k_theta']:.3f} | {c['tip_angle_deg'][-1]:.0f}° | "
                    + " | ".join(f"{100 * max(e[k]):.2f} % / {100 * e[k][-1]:.2f} %" for k in names) + " |")
    wins_end = all(c["errors"]["load-dependent PRBM"][-1] < c["errors"]["constant PRBM"][-1] for c in r["cantilever"])
    wins_max = all(max(c["errors"]["load-dependent PRBM"]) < max(c["errors"]["constant PRBM"]) for c in r["cantilever"])
    par = []
    for row in r["parallel"]["rows"]:
        fe = row["fe"]
        par.append(f"| {row['dx']:g} | {fe['Fx']:.4f} | "
                   + " | ".join(f"{row[k]['Fx']:.4f} ({100 * (row[k]['Fx'] / fe['Fx'] - 1):+.1f} %)" for k in ("constant", "load_dependent"))
                   + f" | {fe['dFx_dh2']:.3f} | "
                   + " | ".join(f"{row[k]['dFx_dh2']:.3f} ({100 * (row[k]['dFx_dh2'] / fe['dFx_dh2'] - 1):+.1f} %)"
                                for k in ("constant", "load_dependent")) + " |")
    errs = {k: [abs(row[k]["Fx"] / row["fe"]["Fx"] - 1) for row in r["parallel"]["rows"]] for k in ("constant", "load_dependent")}
    mf = r["model_form"]
    mf_rows = "\n".join(f"| {o} | ±{v['band']:.4g} | {v['sigma']:.4g} | {v['fab_sigma']:.4g} | {v['ratio']:.3g} |"
                        for o, v in mf["outputs"].items())
    better = "load-dependent" if max(errs["load_dependent"]) < max(errs["constant"]) else "constant"
    return f"""# Compliant mechanisms beyond the constant pseudo-rigid-body model

`mechtol reproduce prbm` — thesis recommendations 4 (the model's robustness: its sensitivity to γ
and K_Θ), 5 (γ and K_Θ from the load's direction, solved with the equilibrium) and 6 (where the
PRBM follows the nonlinearity, against FEA).

## γ(n) and K_Θ(n) from the project's own elastica

The end-loaded cantilever under P(−n, 1) (Howell's load ratio n, axial over transverse, n > 0
compressive) by quadrature of the elastica's first integral (`mechtol.compliant.beams.angled_tips`; the
transverse case agrees with the elliptic integrals to 1e-11). γ by Howell and Midha's criterion:
the largest pseudo-rigid-body angle Θ_max up to which the pseudo-rigid-body tip stays within 0.5 %
(of the deflection) of the exact tip; where the load's own direction ends the range first (strongly
tensile loads), the γ with the smallest largest error over it. K_Θ: the slope, through the origin,
of the tangential load index α²(cos Θ + n sin Θ) against Θ up to Θ_max.

At n = 0: γ = {n0['gamma']:.4f} (published {pub['gamma_0']}), Θ_max = {n0['theta_max_deg']:.1f}° (published
{pub['theta_max_0_deg']}°), K_Θ = {n0['k_theta']:.3f} (published {pub['k_theta_0']}: {100 * (n0['k_theta'] / pub['k_theta_0'] - 1):+.1f} %; K_Θ depends on
the range it is averaged over, the published value's is not restated here).

| n | γ, this fit | γ, Howell and Midha's eq. 39 | Θ_max (deg) | K_Θ | range ends at |
|---|---|---|---|---|---|
{rows}

For −1.5 ≤ n ≤ 10 the two γ agree within 0.005 (Howell and Midha's own piecewise fit is
discontinuous by that much at n = 0.5). For strongly tensile loads (n ≤ −2) the beam's tip angle is
limited by the load's direction (below 27°), the 0.5 % bound is never reached, and γ is then
nearly free: the criteria part (0.876 here, 0.84–0.88 in their fit), with little consequence, the
pseudo-rigid-body tip being within 0.5 % for a wide range of γ there. The smooth fits `prbm_gamma`,
`prbm_ktheta` (polynomials in the load angle, usable in a CasADi graph) follow the fitted points
within 0.002 and 0.018.

![the constants]({pngs[0]})

## The end-loaded cantilever: where each model holds

Tip position error under the same load, relative to the deflection, over tip angles up to 0.8 of
the load's direction: the largest over the range / at its end (the constant PRBM uses the n = 0
constants γ = {CONSTANT[0]}, K_Θ = {CONSTANT[1]}):

| n | γ(n), K_Θ(n) | up to | constant PRBM | load-dependent PRBM | FE, 60 elements |
|---|---|---|---|---|---|
{chr(10).join(cant)}

At the largest deflections the load-dependent constants are {'the better at every n' if wins_end else 'not always the better'};
over the whole range {'they are too' if wins_max else 'they are not: at small deflections they are worse'}. The errors at small deflection
come from K_Θ, an average over the large-deflection range, against the beam's small-deflection
stiffness (3γ for a transverse load, less under compression): K_Θ(n), fitted over each n's own range
up to Θ_max, grows with n where that stiffness falls. The corotational FE beam is within 0.15 % of
the elastica everywhere: where a design works at small angles, the constant model is the better
compromise; where it works near the end of the range, the load-dependent one.

![the cantilever]({pngs[1]})

## The Chapter 5 parallel mechanism, against the FE model of Appendix B

The coupler point's x prescribed in all three (`parallel_compliant_px.toml`, constant γ = 0.85,
K_Θ = 2.61; `parallel_compliant_n.toml`, load-dependent; the corotational FE model):

| dx (µm) | FE Fx (µN) | constant PRBM | load-dependent PRBM | FE dFx/dh2 | constant PRBM | load-dependent PRBM |
|---|---|---|---|---|---|---|
{chr(10).join(par)}

Largest Fx error against the FE model over 2–60 µm: constant PRBM {100 * max(errs['constant']):.1f} %, load-dependent
{100 * max(errs['load_dependent']):.1f} %: here the {better} model is the closer. The links bend little (Θ below about 20°) while
one is in tension and the other in compression (n ≈ −2 and +2.4 at dx = 10 µm); the load-dependent
K_Θ(n), fitted over each n's whole range up to Θ_max, is stiffer than the small-deflection stiffness
these links work at, while the thesis' constant 2.61 happens to sit near it. As in the cantilever,
the load-dependent model pays only near the end of the deflection range; at the small angles of
this mechanism the constant model, and the DLM on it, are within {100 * max(errs['constant']):.1f} % of the FE model.

![the parallel mechanism]({pngs[2]})

## Model-form robustness

`parallel_compliant.toml` declares `[model_form] gamma = {mf['bounds']['gamma']}`, `Ktheta = {mf['bounds']['Ktheta']}` (the spread of γ(n),
K_Θ(n) over the loads its links see for 2 ≤ dx ≤ 60 µm, and the constants used); `mechtol analyze`
reports their effect apart from the fab's, at dx = 10 µm:

| output | model-form band | model sigma (uniform) | fab sigma | model / fab |
|---|---|---|---|---|
{mf_rows}

Where the ratio is above 1 the model's constants, not the fab, dominate the output's uncertainty:
{', '.join(o for o, v in mf['outputs'].items() if v['ratio'] > 1) or 'none'}; below it the fab does: {', '.join(o for o, v in mf['outputs'].items() if v['ratio'] <= 1)}.
The force's model sigma is {mf['outputs']['Fx']['ratio']:.2f} of its fab sigma. The coupler point is measured from the
characteristic pivot, which γ moves along the link, so γ's doubt moves P.y by ±{mf['outputs']['P.y']['band']:.3g} µm where the
fab's tolerances give it a sigma of {mf['outputs']['P.y']['fab_sigma']:.3g} µm: a designer reading P.y from this model should
read the model-form band first.
"""


TARGETS = [Target("prbm", "Compliant mechanisms beyond the constant PRBM (the project's own)", prbm_study, _readme, _figures)]
