"""Chapter 4 and Appendix A of the thesis: the crank-driven four-bar of Figure 4.1.

One function per table or figure computes and returns numbers (``appendix_a``,
``fig4_2`` ... ``fig4_5``); its target (``TARGETS``) names the figure and README it writes. The
mechanism is ``problems/fourbar_fig41.toml`` (dimensions reconstructed from
Appendix A, see ``problems/fig41_reconstruction.md``), at theta6 = 120 deg.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.dlm import sensitivity
from ..analysis.ellipse import contour_yield, ellipse
from ..analysis.montecarlo import monte_carlo
from ..analysis.reliability import importance_sampling
from ..analysis.worstcase import optimize, vertices
from ..present import plots
from ..solver.assembly import solve, sweep
from . import thesis
from .target import Target, drawing, load_problem

__all__ = ["appendix_a", "fig4_2", "fig4_3", "fig4_4", "fig4_5", "TARGETS"]

PROBLEM = "fourbar_fig41.toml"
#: crank angle of Appendix A and Figures 4.2, 4.3, 4.5
THETA6 = 120.0


def appendix_a() -> dict:
    """The sensitivity matrix of Appendix A at theta6 = 120 deg, beside the published one.

    Returns
    -------
    dict
        ``rows``, ``columns``, ``S`` (computed), ``thesis_S``, ``max_abs_diff``,
        the pose (``unknowns_deg``, ``P``), the DLM worst-case half-widths of
        the Chapter 4 tolerances, and the coupler curve over a crank revolution.
    """
    model = load_problem(PROBLEM)
    sol = solve(model, at={"theta6": THETA6})
    sens = sensitivity(sol)
    rows, cols = thesis.APPENDIX_A_ROWS, thesis.APPENDIX_A_COLUMNS
    S = np.array([[sens.S[sens.output_names.index(r), sens.parameter_names.index(c)] for c in cols]
                  for r in rows])
    published = np.array(thesis.APPENDIX_A_S)
    cycle = sweep(model, "theta6")
    return {
        "problem": model.name,
        "theta6_deg": THETA6,
        "rows": list(rows),
        "columns": list(cols),
        "S": S.tolist(),
        "thesis_S": published.tolist(),
        "max_abs_diff": float(np.max(np.abs(S - published))),
        "published_rounding": thesis.APPENDIX_A_ROUNDING,
        "unknowns_deg": sol.unknowns,
        "P": [sol.outputs["P.x"], sol.outputs["P.y"]],
        "worst_case": dict(zip(sens.output_names, sens.worst_case.tolist())),
        "parameters": {n: model.parameters[n].nominal for n in sens.parameter_names},
        "coupler_path": {"theta6_deg": cycle.values.tolist(), "x": cycle.output("P.x").tolist(),
                         "y": cycle.output("P.y").tolist()},
    }


def _unit_vector(angle_deg: float) -> np.ndarray:
    a = math.radians(angle_deg)
    return np.array([math.cos(a), math.sin(a)])


def figure_a1(result: dict):
    """Figure A.1 (reconstructed): the mechanism at theta6 = 120 deg and its coupler curve."""
    p, t = result["parameters"], result["unknowns_deg"]
    O2, O4, O6 = np.zeros(2), np.array([p["r1"], 0.0]), np.array([-p["r5"], 0.0])
    A = p["r2"] * _unit_vector(t["theta2"])            # link 2 meets link 3
    B = A + p["r3"] * _unit_vector(t["theta3"])         # link 3 meets link 4
    C = O6 + p["r6"] * _unit_vector(result["theta6_deg"])  # crank pin
    D = p["r8"] * _unit_vector(t["theta2"])            # coupler r7 meets link 2
    P = np.array(result["P"])
    path = result["coupler_path"]
    return plots.linkage(
        links=[("r2", O2, A), ("r4", O4, B), ("r6", O6, C), ("r7", C, D)],
        bodies=[("3", [A, B, P])],
        pivots=[O2, O4, O6],
        points=[("P", P)],
        paths=[("coupler curve of P, full crank revolution", path["x"], path["y"])],
        title=f"Figure A.1 (reconstructed): the mechanism at θ6 = {result['theta6_deg']:g}°",
        unit="cm")


def _readme_a(result: dict, pngs: list[str]) -> str:
    cols = result["columns"]
    head = "| | " + " | ".join(cols) + " |\n|---|" + "---|" * len(cols) + "\n"
    body = ""
    for r, row, pub in zip(result["rows"], result["S"], result["thesis_S"]):
        body += f"| {r} mechtol | " + " | ".join(f"{v:.4f}" for v in row) + " |\n"
        body += f"| {r} thesis | " + " | ".join(f"{v:.3f}" for v in pub) + " |\n"
    t = result["unknowns_deg"]
    wc = result["worst_case"]
    return f"""# Appendix A: the sensitivity matrix at θ6 = {result['theta6_deg']:g}°

`mechtol reproduce appendix-a` — mechanism `problems/fourbar_fig41.toml`
({result['problem']}).

[S] = [C − D B⁻¹ A] (the thesis prints [C − E B⁻¹ A]; it means D), rows P.x, P.y,
columns the ten dimensions (cm/cm). mechtol's values come from the exact CasADi
Jacobians of the loop equations at the assembled position; the thesis' are printed
to three decimals.

{head}{body}
Largest difference: **{result['max_abs_diff']:.5f}**, within the published rounding
(±{result['published_rounding']}) in every entry.

The thesis' Figure 4.1 with the dimensions did not survive into its text; the
dimensions here were reconstructed from this very matrix (see
`problems/fig41_reconstruction.md`), so the agreement checks the reconstruction,
the loop equations and the DLM together, not the thesis independently. What it does
fix: every linear result of Chapter 4 depends only on S, for instance the DLM
worst-case box for r1..r4 at ±0.03 cm: ±{wc['P.x']:.4f} cm in x and
±{wc['P.y']:.4f} cm in y.

Pose at θ6 = {result['theta6_deg']:g}°: θ2 = {t['theta2']:.4f}°, θ3 = {t['theta3']:.4f}°,
θ4 = {t['theta4']:.4f}°, θ7 = {t['theta7']:.4f}°; P = ({result['P'][0]:.4f}, {result['P'][1]:.4f}) cm.

![Figure A.1, reconstructed]({pngs[0]})
"""


POINT = ("P.x", "P.y")


def _at_120():
    model = load_problem(PROBLEM)
    sol = solve(model, at={"theta6": THETA6})
    sens = sensitivity(sol)
    return model, sol, sens


def _thesis_dlm_box() -> list[float]:
    """The DLM half-widths (4.17) from the thesis' own printed matrix (Appendix A), r1..r4."""
    cols = [thesis.APPENDIX_A_COLUMNS.index(n) for n in thesis.CHAPTER4_TOLERANCED]
    return [sum(abs(row[j]) for j in cols) * thesis.CHAPTER4_TOL for row in thesis.APPENDIX_A_S]


def _worst_case(sol, sens):
    """The vertices, the IPOPT optimum, the vertices' deviations of P and the DLM box of P."""
    vert = vertices(sol)
    opt = optimize(sol, outputs=POINT)
    dev = vert.deviations[:, [vert.output_names.index(o) for o in POINT]]
    box = [float(sens.worst_case[sens.output_names.index(o)]) for o in POINT]
    return vert, opt, dev, box


def fig4_2() -> dict:
    """Figure 4.2: worst case by DLM (box), vertex analysis (16 points) and optimisation."""
    model, sol, sens = _at_120()
    vert, opt, dev, box = _worst_case(sol, sens)
    mags = np.linalg.norm(dev, axis=1)
    outside = int(np.count_nonzero((np.abs(dev[:, 0]) > box[0]) | (np.abs(dev[:, 1]) > box[1])))
    # the line the vertices cluster about: their principal direction
    w, v = np.linalg.eigh(np.cov(dev, rowvar=False))
    major = v[:, np.argmax(w)]
    return {
        "problem": model.name, "theta6_deg": THETA6,
        "toleranced": list(sens.toleranced_names),
        "dlm_box": box,
        "thesis_dlm_box": _thesis_dlm_box(),
        "vertices": dev.tolist(),
        "vertex_signs": vert.signs.tolist(),
        "vertices_failed": vert.failed,
        "vertices_outside_dlm_box": outside,
        "vertex_cluster_angle_deg": float(np.degrees(np.arctan2(major[1], major[0])) % 180),
        "optimize": {
            "deviation": opt.deviation.tolist(), "magnitude": opt.magnitude,
            "best_vertex_magnitude": float(mags.max()),
            "best_vertex_signs": vert.signs[int(np.argmax(mags))].tolist(),
            "at_vertex": opt.at_vertex, "status": opt.status, "parameters": opt.parameters,
            "starts": [{"status": st, "objective": val} for st, val in opt.starts],
        },
    }


def figure_4_2(result: dict):
    return plots.point_errors(
        title="Figure 4.2: predicted position error by deterministic methods (θ6 = 120°)",
        unit="cm", names=POINT,
        boxes=[("DLM worst case, Σ|S|tol (4.17)", result["dlm_box"])],
        vertices=np.array(result["vertices"]), optimum=np.array(result["optimize"]["deviation"]))


def fig4_3(samples: int = thesis.FIG_4_3_SAMPLES, seed: int = 43, large: int = 1_000_000) -> dict:
    """Figure 4.3: RSS box, 3-sigma ellipse and Monte Carlo through the nonlinear equations.

    Besides the thesis' 100,000 samples, a run of ``large`` samples resolves how far the
    nonlinear fraction inside the ellipse sits from the linear model's 98.889 % (0 to skip).
    """
    model, sol, sens = _at_120()
    idx = [sens.output_names.index(o) for o in POINT]
    e = ellipse(sens, [sol.outputs[o] for o in POINT], POINT)
    mc = monte_carlo(sol, samples=samples, seed=seed, levels=(3.0,), ellipse_outputs=POINT, keep_samples=True)
    frac, lo, hi = mc.inside[3.0]
    big = None
    if large:
        run = monte_carlo(sol, samples=large, seed=seed + 1, levels=(3.0,), ellipse_outputs=POINT)
        big = {"samples": run.samples, "seed": run.seed, "solved": run.solved, "failed": run.failed,
               "inside_3sigma": list(run.inside[3.0]),
               "mean_deviation": (run.mean - run.nominal)[idx].tolist()}
    return {
        "problem": model.name, "theta6_deg": THETA6,
        "mc_large": big,
        "rss_box": [float(3 * sens.rss[i]) for i in idx],
        "rss_sigma": [float(sens.rss[i]) for i in idx],
        "ellipse": {"covariance": e.covariance.tolist(), "V1": e.V1, "V2": e.V2, "sigma1": e.sigma1,
                    "sigma2": e.sigma2, "theta_R_deg": float(np.degrees(e.theta_R))},
        "mc": {"samples": mc.samples, "seed": mc.seed, "solved": mc.solved, "failed": mc.failed,
               "recovered": mc.recovered,
               "mean_deviation": (mc.mean - mc.nominal)[idx].tolist(), "std": mc.std[idx].tolist(),
               "covariance": mc.covariance[np.ix_(idx, idx)].tolist()},
        "inside_3sigma": [frac, lo, hi],
        "expected_3sigma": contour_yield(3.0),
        "thesis_inside_3sigma": thesis.FIG_4_3_MC_INSIDE,
        "thesis_expected_3sigma": thesis.FIG_4_3_EXPECTED,
        "_cloud": (mc.values[:, idx] - mc.nominal[idx]),
        "_contour": e.contour(3.0) - e.center,
    }


def figure_4_3(result: dict):
    return plots.point_errors(
        title="Figure 4.3: comparison of statistical methods (θ6 = 120°)", unit="cm", names=POINT,
        boxes=[("RSS, ±3σ (4.18)", result["rss_box"])],
        contours=[("bivariate normal, 3σ ellipse (4.25)", result["_contour"])],
        cloud=result["_cloud"])


def fig4_4(check_positions: int = 10, samples: int = 20_000, seed: int = 44) -> dict:
    """Figure 4.4: 3-sigma maximum normal error over a crank cycle (100 positions), MC-checked."""
    model = load_problem(PROBLEM)
    band = error_band(sweep(model, "theta6"), n=3.0)
    picks = np.linspace(0, len(band.values) - 1, check_positions).round().astype(int)
    check = check_band(band, picks, samples=samples, seed=seed)
    z = (check.normal_error - band.normal_error[picks]) / check.standard_error
    return {
        "problem": model.name,
        "input_deg": band.values.tolist(),
        "max_normal_error_3sigma": band.normal_error.tolist(),
        "path": band.path.tolist(),
        "mc_check": {"input_deg": check.values.tolist(), "normal_error_3sigma": check.normal_error.tolist(),
                     "standard_error": check.standard_error.tolist(), "samples": check.samples,
                     "seed": seed, "failed": check.failed,
                     "z": z.tolist()},
        "range": [float(band.normal_error.min()), float(band.normal_error.max())],
    }


def figure_4_4(result: dict):
    ch = result["mc_check"]
    return plots.band(result["input_deg"], result["max_normal_error_3sigma"],
                      title="Figure 4.4: maximum normal position error over a complete crank cycle",
                      input_label="crank angle θ6 (deg)", unit="cm", n=3.0,
                      check=(ch["input_deg"], ch["normal_error_3sigma"], ch["standard_error"], ch["samples"]))


#: importance sampling of the rare events of Figure 4.5: samples and seed
RARE_SAMPLES = 200_000
RARE_SEED = 45


def _rare_events(sol, e, levels):
    """P(outside the n-sigma ellipse) through the nonlinear equations, by importance sampling.

    The event has no single most probable point (it surrounds the nominal), so the proposal
    is the standard normal widened to N(0, (n/1.5)^2 I), which puts about a third of the
    samples outside the contour; the weights are exact.
    """
    Vi = np.linalg.inv(e.covariance)
    out = []
    for j, n in enumerate(levels):
        def outside(y, n=n):
            d = y[:2] - e.center[:, None]
            return np.einsum("ik,ij,jk->k", d, Vi, d) > n * n
        r = importance_sampling(sol, outside, samples=RARE_SAMPLES, seed=(RARE_SEED, j), scale=n / 1.5)
        linear = 1.0 - contour_yield(n)
        out.append({"n": float(n), "linear": linear, "importance_sampling": r.probability,
                    "standard_error": r.standard_error, "ratio": r.probability / linear,
                    "samples": r.samples, "hits": r.hits, "failed": r.failed, "proposal": r.proposal})
    return out


def fig4_5() -> dict:
    """Figure 4.5: the 3, 4.5 and 6 sigma ellipses with the deterministic results."""
    model, sol, sens = _at_120()
    e = ellipse(sens, [sol.outputs[o] for o in POINT], POINT)
    vert, opt, dev, box = _worst_case(sol, sens)
    levels = [e.sigma_level(e.center + d) for d in dev]
    opt_level = e.sigma_level(e.center + opt.deviation)
    corner = [e.sigma_level(e.center + np.array([sx * box[0], sy * box[1]])) for sx in (-1, 1) for sy in (-1, 1)]
    return {
        "problem": model.name, "theta6_deg": THETA6,
        "contours": [{"n": n, "yield": contour_yield(n), "thesis_yield": thesis.FIG_4_5_YIELDS[n],
                      "points": (e.contour(n) - e.center).tolist()} for n in (3.0, 4.5, 6.0)],
        "dlm_box": box,
        "vertices": dev.tolist(),
        "optimize": {"deviation": opt.deviation.tolist(), "magnitude": opt.magnitude},
        "optimum_sigma_level": opt_level,
        "optimum_probability_outside": 1.0 - contour_yield(opt_level),
        "thesis_optimum_sigma_level": thesis.OPTIMUM_SIGMA_LEVEL,
        "thesis_optimum_probability": thesis.OPTIMUM_PROBABILITY,
        "max_vertex_sigma_level": float(max(levels)),
        "dlm_box_corner_sigma_level": float(max(corner)),
        "rare_events": _rare_events(sol, e, (4.5, 6.0, opt_level)),
    }


def figure_4_5(result: dict):
    return plots.point_errors(
        title="Figure 4.5: deterministic and probabilistic methods (θ6 = 120°)", unit="cm", names=POINT,
        boxes=[("DLM worst case (4.17)", result["dlm_box"])],
        contours=[(f"{c['n']:g}σ ellipse, yield {100 * c['yield']:.8g} %", np.array(c["points"]))
                  for c in result["contours"]],
        vertices=np.array(result["vertices"]), optimum=np.array(result["optimize"]["deviation"]))


def _pct(x, digits=3):
    return f"{100 * x:.{digits}f} %"


def _readme_4_2(r, pngs):
    o = r["optimize"]
    tb = r["thesis_dlm_box"]
    return f"""# Figure 4.2: predicted position error by deterministic methods

`mechtol reproduce fig4.2` — `problems/fourbar_fig41.toml` at θ6 = {r['theta6_deg']:g}°,
{', '.join(r['toleranced'])} at ±0.03 cm (the other dimensions exact, as in Chapter 4).

![Figure 4.2]({pngs[0]})

| | mechtol | from the thesis |
|---|---|---|
| DLM worst case ΔP.x (4.17) | ±{r['dlm_box'][0]:.4f} cm | ±{tb[0]:.4f} cm (Σ\\|S\\|·0.03 with Appendix A's printed S) |
| DLM worst case ΔP.y | ±{r['dlm_box'][1]:.4f} cm | ±{tb[1]:.4f} cm |
| vertices outside the DLM box | {r['vertices_outside_dlm_box']} of {len(r['vertices'])} | "almost all the points lie within this box" |
| optimisation worst case \\|ΔP\\| | {o['magnitude']:.6f} cm ({o['status']}) | (figure only) |
| best vertex \\|ΔP\\| | {o['best_vertex_magnitude']:.6f} cm | "the optimization corresponds with one of the extreme values" |
| optimum at a vertex | {'yes' if o['at_vertex'] else 'no'}, signs {o['best_vertex_signs']} of r1..r4 | yes |

The vertex points are the nonlinear equations (4.3)-(4.8) solved at every combination of the
extreme tolerances (one batched CasADi call); the optimum is IPOPT maximising |ΔP| subject to the
loop equations and the tolerance box, started off-centre at the vertices along the leading DLM
directions ({len(o['starts'])} starts, all {', '.join(sorted(set(s['status'] for s in o['starts'])))}).
{_optimum_remark(o)} The vertices cluster about a line at {r['vertex_cluster_angle_deg']:.0f}° from
the x axis (the thesis sees "a sloped line of about 45 degrees": on a plot scaled to the box,
which is twice as tall as it is wide, a line from corner to corner looks like 45°).
"""


def _optimum_remark(o) -> str:
    gap = o["magnitude"] - o["best_vertex_magnitude"]
    if o["at_vertex"] and abs(gap) <= 1e-9 * o["magnitude"]:
        return (f"The optimum lands on the best vertex (their magnitudes differ by {abs(gap):.1e} cm), "
                "as the thesis found.")
    return (f"Unlike the thesis' finding, the optimum is {'at' if o['at_vertex'] else 'not at'} a vertex "
            f"and exceeds the best vertex by {gap:.3e} cm.")


def _readme_4_3(r, pngs):
    e, mc = r["ellipse"], r["mc"]
    f, lo, hi = r["inside_3sigma"]
    fails = sum(mc["failed"].values())
    return f"""# Figure 4.3: comparison of statistical methods

`mechtol reproduce fig4.3` — `problems/fourbar_fig41.toml` at θ6 = {r['theta6_deg']:g}°,
r1..r4 normal with σ = 0.01 cm.

![Figure 4.3]({pngs[0]})

| | mechtol | thesis |
|---|---|---|
| RSS 3σ half-widths (4.18) | ±{r['rss_box'][0]:.4f}, ±{r['rss_box'][1]:.4f} cm | (figure only) |
| 3σ ellipse: σ1, σ2 (4.21)-(4.22) | {e['sigma1']:.5f}, {e['sigma2']:.5f} cm | (figure only) |
| θR (4.23, with atan2) | {e['theta_R_deg']:.2f}° from +y to the major axis | (figure only) |
| Monte Carlo inside the 3σ ellipse | {_pct(f)} (95 % Wilson interval {_pct(lo)} – {_pct(hi)}) | {_pct(r['thesis_inside_3sigma'])} |
| expected (χ², 2 degrees of freedom) | {_pct(r['expected_3sigma'])} | {_pct(r['thesis_expected_3sigma'])} |

Monte Carlo: {mc['samples']:,} samples (seed {mc['seed']}), every one assembled with the nonlinear
loop equations ({mc['solved']:,} solved, {fails} failed). Its standard deviations
{mc['std'][0]:.5f} and {mc['std'][1]:.5f} cm against RSS {r['rss_sigma'][0]:.5f} and
{r['rss_sigma'][1]:.5f} cm; mean offset from nominal ({mc['mean_deviation'][0]:+.1e},
{mc['mean_deviation'][1]:+.1e}) cm, the second-order shift the linear model leaves out. The thesis'
{_pct(r['thesis_inside_3sigma'])} lies {_within(r['thesis_inside_3sigma'], lo, hi)} the interval of this run and the linear
model's {_pct(r['expected_3sigma'])} {_within(r['expected_3sigma'], lo, hi)} it: with {mc['samples']:,} samples the fraction
is known to about ±{50 * (hi - lo):.3f} %.

{_large_remark(r)}

The ellipse is the contour Δᵀ V⁻¹ Δ = 9 of the DLM covariance V = S diag(σ²) Sᵀ (4.19-4.20; the
thesis prints (4.20) with S_ij S_ji, meaning S_xj S_yj). The RSS box is what the ellipse becomes if
the covariance is ignored: it predicts the extent of the errors, not their yield.
"""


def _within(x, lo, hi) -> str:
    return "inside" if lo <= x <= hi else "outside"


def _large_remark(r) -> str:
    big = r.get("mc_large")
    if not big:
        return ""
    f, lo, hi = big["inside_3sigma"]
    e = r["expected_3sigma"]
    where = "inside" if lo <= e <= hi else ("above" if e > hi else "below")
    return (f"A run of {big['samples']:,} samples (seed {big['seed']}, {sum(big['failed'].values())} failed) "
            f"narrows the interval: {_pct(f)} inside (95 % interval {_pct(lo)} – {_pct(hi)}), "
            f"so the linear model's {_pct(e)} lies {where} the interval"
            + (": the nonlinear equations put slightly fewer points inside the linear ellipse than the "
               f"linear model predicts, by about {100 * (e - f):.3f} %, through the mean shift "
               "and the slightly wider spread of the nonlinear solutions." if where == "above" else
               f": at this size Monte Carlo and the linear model agree to within ±{50 * (hi - lo):.3f} %. "
               "Any difference between them is smaller than that; telling a difference of 0.01 % "
               "from chance takes about 10⁷ samples."))


def _readme_4_4(r, pngs):
    ch = r["mc_check"]
    z = np.abs(np.array(ch["z"]))
    rows = "\n".join(f"| {v:g} | {r['max_normal_error_3sigma'][r['input_deg'].index(v)]:.5f} | {e:.5f} ± {s:.5f} |"
                     for v, e, s in zip(ch["input_deg"], ch["normal_error_3sigma"], ch["standard_error"]))
    return f"""# Figure 4.4: maximum normal position error over a crank cycle

`mechtol reproduce fig4.4` — `problems/fourbar_fig41.toml`, r1..r4 normal with σ = 0.01 cm,
θ6 swept over a full revolution in {len(r['input_deg'])} positions (as the thesis does).

![Figure 4.4]({pngs[0]})

At each position the 3σ maximum normal error is the largest distance of the 3σ ellipse from the
tangent of the coupler path, from (4.26)-(4.27) with the path tangent dP/dθ6 of the exact
linearisation (it equals 3 √(uᵀVu) for the unit normal u, which the tests check). Over the
cycle it runs from {r['range'][0]:.4f} to {r['range'][1]:.4f} cm. The thesis' figure survives
without its numbers, so there is nothing to set these beside; instead the band is checked by Monte
Carlo through the nonlinear equations at {len(ch['input_deg'])} positions (the same {ch['samples']:,} samples
at each): 3 × the standard deviation of the deviation along the path normal.

| θ6 (deg) | DLM (cm) | Monte Carlo (cm, ± standard error) |
|---|---|---|
{rows}

Largest disagreement {z.max():.1f} standard errors.
"""


def _readme_4_5(r, pngs):
    rows = "\n".join(f"| {c['n']:g} | {100 * c['yield']:.7f} % | {100 * c['thesis_yield']:.8g} % |"
                     for c in r["contours"])
    return f"""# Figure 4.5: deterministic and probabilistic methods together

`mechtol reproduce fig4.5` — `problems/fourbar_fig41.toml` at θ6 = {r['theta6_deg']:g}°.

![Figure 4.5]({pngs[0]})

| n | yield of the nσ contour, χ²(n², 2) | thesis |
|---|---|---|
{rows}

**The sigma level of the optimisation worst case.** The thesis writes that the absolute maximum
found by optimisation has "a sigma level of 7.42", a probability of "about 1.1 in a trillion".
That does not follow from this linear model: the optimum's deviation
({r['optimize']['deviation'][0]:+.4f}, {r['optimize']['deviation'][1]:+.4f}) cm lies at a Mahalanobis
distance of **{r['optimum_sigma_level']:.3f}** from the nominal position on the bivariate model, a
probability of {r['optimum_probability_outside']:.2e} of lying beyond its contour (the thesis:
{r['thesis_optimum_sigma_level']}, {r['thesis_optimum_probability']:.1e}). With four normal
tolerances at 3σ no vertex can lie further out than about 6σ on the bivariate model (here the
farthest vertex, through the nonlinear equations, is at {r['max_vertex_sigma_level']:.3f}σ), so 7.42
must come from a different model than the one the chapter describes. mechtol reports what it computes.

{_six_sigma_remark(r)}

**The rare events, reached.** The yields of the 4.5σ and 6σ contours and the probability beyond
the optimum's level are far too small for plain Monte Carlo. Importance sampling through the
nonlinear equations ({r['rare_events'][0]['samples']:,} samples each from the standard normal
widened to N(0, (n/1.5)² I), exact weights) reaches them:

| beyond the contour at | linear model (χ², 2 dof) | importance sampling, nonlinear | ratio |
|---|---|---|---|
{chr(10).join(f"| {x['n']:.3g}σ | {x['linear']:.3e} | {x['importance_sampling']:.3e} ± {x['standard_error']:.1e} | {x['ratio']:.2f} |" for x in r['rare_events'])}

The orders of magnitude hold, but the nonlinear tails are heavier: beyond 6σ the probability is
about {r['rare_events'][1]['ratio']:.1f} times the linear model's (on a linear twin of the mechanism
with the same S the same estimator reproduces χ² within its error, see the tests), so the yield of
the 6σ contour is {100 * (1 - r['rare_events'][1]['importance_sampling']):.7f} % rather than
{100 * (1 - r['rare_events'][1]['linear']):.7f} %. The probability of lying beyond the optimisation
worst case's level is {r['rare_events'][2]['importance_sampling']:.1e}, about one in
{1 / r['rare_events'][2]['importance_sampling']:.2g}, not the thesis' 1.1 in a trillion.
"""


def _six_sigma_remark(r) -> str:
    """What the 6-sigma contour encloses, worded from the numbers (not assumed)."""
    far = r["max_vertex_sigma_level"]
    if far <= 6.0:
        return ("The thesis' conclusion holds: the 6σ contour encloses every deterministic result, the "
                "vertices and the optimum included, while following the shape of the error zone.")
    return (f"On the linear model no vertex can lie beyond 6σ (a vertex is ±3σ in each of four "
            f"independent standard normals, and its deviation a projection of that vector of length 6). "
            f"Through the nonlinear equations the farthest vertex, which is also the optimum, lands at "
            f"{far:.3f}σ, just outside the 6σ contour: the linearisation error that the thesis calls "
            f"statistically insignificant, visible here as the star sitting on the 6σ ellipse. The 6σ "
            f"contour still follows the shape of the error zone far better than the DLM box, whose "
            f"corners lie at {r['dlm_box_corner_sigma_level']:.1f}σ.")


TARGETS = [
    Target("appendix-a", "Appendix A: sensitivity matrix of the Figure 4.1 mechanism", appendix_a, _readme_a,
           drawing("fig_a1", figure_a1)),
    Target("fig4.2", "Figure 4.2: worst case by DLM, vertices and optimisation", fig4_2, _readme_4_2,
           drawing("fig4_2", figure_4_2)),
    Target("fig4.3", "Figure 4.3: RSS, 3-sigma ellipse and Monte Carlo", fig4_3, _readme_4_3,
           drawing("fig4_3", figure_4_3)),
    Target("fig4.4", "Figure 4.4: 3-sigma normal error band over a crank cycle", fig4_4, _readme_4_4,
           drawing("fig4_4", figure_4_4)),
    Target("fig4.5", "Figure 4.5: sigma contours with the deterministic results", fig4_5, _readme_4_5,
           drawing("fig4_5", figure_4_5)),
]
