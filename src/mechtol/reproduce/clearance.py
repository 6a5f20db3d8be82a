"""Joint clearances: how much of a mechanism's error budget its pins take (reproduce target ``clearance``).

The thesis (Section 2.3) calls joint clearance "usually the largest cause of mechanical error"
and leaves it out. This study puts it back in the thesis' own mechanisms: the Figure 4.1 four-bar
with a stated fit at the four joints of its r1-r4 loop (``problems/fourbar_fig41_clearance.toml``
beside ``fourbar_fig41.toml``), at theta6 = 120 deg (Figure 4.5's position) and over the crank
cycle (Figure 4.4's band, and its worst case: the mobility band); the offset slider-crank with
a crank-pin clearance, random and force-closed; and the Chapter 5 parallel mechanism with its
ground pins force-closed by its own PRBM springs.
"""

from __future__ import annotations

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.comparison import compare
from ..analysis.dlm import Sensitivity, sensitivity
from ..analysis.ellipse import ellipse, path_normal
from ..analysis.montecarlo import monte_carlo
from ..analysis.worstcase import optimize, vertices
from ..model import clearances
from ..present import plots
from ..solver.assembly import solve, sweep
from .target import Target, load_problem

__all__ = ["clearance_study", "TARGETS"]

WITHOUT, WITH = "fourbar_fig41.toml", "fourbar_fig41_clearance.toml"
POINT = ("P.x", "P.y")
THETA6 = 120.0
#: Monte Carlo of the point with its pins, and the band's check: samples, positions, seed
SAMPLES, CHECK_SAMPLES, CHECK_POSITIONS, SEED = 100_000, 20_000, 6, 14


def _share_of_pins(sens: Sensitivity, row: np.ndarray) -> dict:
    """The pins' share of the variance and of the worst case of ``row @ dX`` (an output, or u^T S)."""
    cols = [j for b in sens.blocks for j in b.columns]
    var = float(row @ sens.parameter_covariance @ row)
    pins_var = float(row[cols] @ sens.parameter_covariance[np.ix_(cols, cols)] @ row[cols])
    worst = sens.worst_case_of(row)
    links = float(np.abs(row) @ sens.tol)
    return {"variance_share": pins_var / var, "worst_case": worst, "worst_case_links": links,
            "worst_case_share": (worst - links) / worst,
            "per_joint": {b.name: float(b.sigma**2 * (row[b.columns[0]] ** 2 + row[b.columns[1]] ** 2) / var)
                          for b in sens.blocks}}


def _fourbar_point() -> dict:
    """At theta6 = 120 deg: every method, with and without the pins."""
    out, idx = {}, None
    for key, problem in (("without", WITHOUT), ("with", WITH)):
        model = load_problem(problem)
        sol = solve(model, at={"theta6": THETA6})
        sens = sensitivity(sol)
        idx = [sens.output_names.index(o) for o in POINT]
        e = ellipse(sens, [sol.outputs[o] for o in POINT], POINT)
        opt = optimize(sol, outputs=POINT)
        vert = vertices(sol)
        dev = vert.deviations[:, idx]
        u = path_normal(sens.dy_dq[idx, 0])
        out[key] = {
            "problem": f"problems/{problem}",
            "dlm_box": [float(sens.worst_case[i]) for i in idx],
            "rss_sigma": [float(sens.rss[i]) for i in idx],
            "ellipse": {"sigma1": e.sigma1, "sigma2": e.sigma2, "theta_R_deg": float(np.degrees(e.theta_R))},
            "optimize": {"deviation": opt.deviation.tolist(), "magnitude": opt.magnitude, "status": opt.status},
            "vertices": {"count": len(dev), "failed": vert.failed, "low": dev.min(axis=0).tolist(),
                         "high": dev.max(axis=0).tolist(), "max_magnitude": float(np.linalg.norm(dev, axis=1).max())},
            "normal": u.tolist(),
            "_contours": {n: e.contour(n) - e.center for n in (3.0, 6.0)},
        }
        if key == "with":
            out["pins"] = {o: _share_of_pins(sens, sens.S[i]) for o, i in zip(POINT, idx)}
            out["pins"]["normal"] = _share_of_pins(sens, u @ sens.S[idx])
            mc = monte_carlo(sol, samples=SAMPLES, seed=SEED, levels=(3.0,), ellipse_outputs=POINT,
                             keep_samples=True)
            frac, lo, hi = mc.inside[3.0]
            out["mc"] = {"samples": mc.samples, "seed": mc.seed, "solved": mc.solved, "failed": mc.failed,
                         "std": mc.std[idx].tolist(), "inside_3sigma": [frac, lo, hi]}
            out["_cloud"] = mc.values[:, idx] - mc.nominal[idx]
            out["fits"] = {n: {"mean_clearance": (model.parameters[cl.hole].mean - model.parameters[cl.pin].mean) / 2,
                               "c_max": b.radius, "sigma_per_axis": b.sigma}
                           for (n, cl), b in zip(model.clearances.items(), sens.blocks)}
    return out


def _fourbar_band() -> dict:
    """Over the crank cycle: the 3-sigma normal error and its worst case, with and without the pins."""
    out = {}
    for key, problem in (("without", WITHOUT), ("with", WITH)):
        band = error_band(sweep(load_problem(problem), "theta6"), n=3.0)
        out[key] = {"normal_error_3sigma": band.normal_error.tolist(),
                    "worst_case_normal": band.worst_case_normal.tolist()}
        out["input_deg"] = band.values.tolist()
        if key == "with":
            picks = np.linspace(0, len(band.values) - 1, CHECK_POSITIONS).round().astype(int)
            check = check_band(band, picks, samples=CHECK_SAMPLES, seed=SEED + 1)
            out["mc_check"] = {"input_deg": check.values.tolist(), "normal_error_3sigma": check.normal_error.tolist(),
                               "standard_error": check.standard_error.tolist(), "samples": check.samples,
                               "failed": check.failed,
                               "z": ((check.normal_error - band.normal_error[picks]) / check.standard_error).tolist()}
    w0, w1 = np.array(out["without"]["normal_error_3sigma"]), np.array(out["with"]["normal_error_3sigma"])
    c0, c1 = np.array(out["without"]["worst_case_normal"]), np.array(out["with"]["worst_case_normal"])
    out["pins_variance_share"] = [float(1 - (w0 / w1).max() ** 2), float(1 - (w0 / w1).min() ** 2)]
    out["pins_worst_case_share"] = [float(1 - (c0 / c1).max()), float(1 - (c0 / c1).min())]
    return out


def _slider_crank() -> dict:
    """The offset slider-crank at theta2 = 60 deg: the crank pin random, then force-closed."""
    random_model = load_problem("slider_crank_clearance.toml")
    sol = solve(random_model, at={"theta2": 60})
    sens = sensitivity(sol)
    k = sens.output_names.index("x")
    opt = optimize(sol, outputs=["x"], objective="direction", direction=[1.0])
    force = compare(solve(load_problem("slider_crank_clearance_force.toml"), at={"theta2": 60}), methods=["dlm"])
    fs = force.sensitivity
    kf = fs.output_names.index("x")
    pins = [fs.parameter_names.index(n) for n in ("d_pin", "d_hole")]
    return {"random": {"x": sol.outputs["x"], **_share_of_pins(sens, sens.S[k]),
                       "rss": float(sens.rss[k]), "optimize_x": float(opt.deviation[0])},
            "force": {"x": force.solution.outputs["x"], "ideal_x": force.ideal.outputs["x"],
                      "shift_x": force.shift["x"], "rss": float(fs.rss[kf]),
                      "worst_case": float(fs.worst_case[kf]),
                      "diameters_variance_share": float(fs.contribution[kf, pins].sum())}}


def _parallel() -> dict:
    """The Chapter 5 mechanism, its ground pins force-closed: the pins' share of the force's variance."""
    model = load_problem("parallel_compliant_pins.toml")
    result = compare(solve(model), methods=["dlm"])
    sens = result.sensitivity
    k = sens.output_names.index("Fx")
    share = dict(zip(sens.sources, sens.source_contribution[k].tolist()))
    pins = {n for cl in model.clearances.values() for n in (cl.pin, cl.hole)}
    material = {"E"}
    groups = {"pins": sum(v for n, v in share.items() if n in pins),
              "material": sum(v for n, v in share.items() if n in material),
              "dimensions": sum(v for n, v in share.items() if n not in pins | material)}
    plain = sensitivity(solve(load_problem("parallel_compliant.toml")))
    kp = plain.output_names.index("Fx")
    return {"Fx": result.solution.outputs["Fx"], "ideal_Fx": result.ideal.outputs["Fx"], "shift_Fx": result.shift["Fx"],
            "rss_Fx": float(sens.rss[k]), "rss_Fx_without_pins": float(plain.rss[kp]),
            "variance_share": groups, "pins": {n: share[n] for n in sorted(pins)}}


def clearance_study() -> dict:
    """Every number of results/clearance/ (arrays for the figures under ``_`` keys)."""
    ideal = clearances.ideal(load_problem(WITH))     # the pins closed: the same mechanism as fourbar_fig41
    same = solve(ideal, at={"theta6": THETA6}).outputs
    plain = solve(load_problem(WITHOUT), at={"theta6": THETA6}).outputs
    return {"theta6_deg": THETA6, "point": _fourbar_point(), "band": _fourbar_band(), "slider_crank": _slider_crank(),
            "parallel": _parallel(),
            "closed_pins_match_plain_model": float(max(abs(same[o] - plain[o]) for o in POINT))}


def _point_figure(result):
    p = result["point"]
    return plots.point_errors(
        title=f"Figure 4.5 with pin clearances at O2, A, B, O4 (θ6 = {result['theta6_deg']:g}°)", unit="cm",
        names=POINT,
        boxes=[("DLM worst case, links only", p["without"]["dlm_box"]),
               ("DLM worst case with the pins (+ c_max ‖S_joint‖)", p["with"]["dlm_box"])],
        contours=[("3σ ellipse, links only", p["without"]["_contours"][3.0]),
                  ("3σ ellipse with the pins", p["with"]["_contours"][3.0]),
                  ("6σ ellipse with the pins", p["with"]["_contours"][6.0])],
        optimum=np.array(p["with"]["optimize"]["deviation"]), cloud=p["_cloud"],
        extra_points=[("optimisation, links only", p["without"]["optimize"]["deviation"], "kx")])


def _band_figure(result):
    b = result["band"]
    ch = b["mc_check"]
    return plots.band(b["input_deg"], b["with"]["normal_error_3sigma"],
                      title="Figure 4.4 with pin clearances: normal error over the crank cycle",
                      input_label="crank angle θ6 (deg)", unit="cm", n=3.0,
                      label="DLM 3σ maximum normal error, with the pins",
                      check=(ch["input_deg"], ch["normal_error_3sigma"], ch["standard_error"], ch["samples"]),
                      more=[("DLM 3σ, links only (Figure 4.4)", b["input_deg"], b["without"]["normal_error_3sigma"],
                             {"color": "tab:blue", "ls": "--"}),
                            ("worst case with the pins (the mobility band)", b["input_deg"],
                             b["with"]["worst_case_normal"], {"color": "tab:purple"}),
                            ("worst case, links only", b["input_deg"], b["without"]["worst_case_normal"],
                             {"color": "tab:purple", "ls": "--"})])


def _figures(result) -> dict:
    return {"clearance_point.png": _point_figure(result), "clearance_band.png": _band_figure(result)}


def _pct(x, digits=1):
    return f"{100 * x:.{digits}f} %"


def _readme(r, pngs) -> str:
    p, b, s, q = r["point"], r["band"], r["slider_crank"], r["parallel"]
    pins = p["pins"]
    fit = next(iter(p["fits"].values()))
    rows = "\n".join(
        f"| {o} | {p['without']['dlm_box'][k]:.5f} | {p['with']['dlm_box'][k]:.5f} | {_pct(pins[o]['worst_case_share'])} "
        f"| {p['without']['rss_sigma'][k]:.5f} | {p['with']['rss_sigma'][k]:.5f} | {_pct(pins[o]['variance_share'])} |"
        for k, o in enumerate(POINT))
    joints = ", ".join(f"{n} {_pct(v)}" for n, v in pins["normal"]["per_joint"].items())
    ch = b["mc_check"]
    z = np.abs(np.array(ch["z"]))
    frac, lo, hi = p["mc"]["inside_3sigma"]
    return f"""# Joint clearances: the pins' share of the error budget

`mechtol reproduce clearance` — the thesis leaves joint clearances out (Section 2.3: "usually the
largest cause of mechanical error", "a basis for further research"); here they go back into its
mechanisms. Each joint's pin and hole diameters are toleranced parameters and the pin's centre
lies a vector v from the hole's, |v| = c = (hole − pin)/2 (`mechtol.model.clearances`).

## The Figure 4.1 four-bar with pins at O2, A, B and O4

`problems/fourbar_fig41_clearance.toml`: the links of `fourbar_fig41.toml` (r1..r4 ± 0.03 cm,
σ = 0.01 cm) and, at the four joints of the r1–r4 loop, 5 mm pins in an ISO 286 H9/d9 free
running fit (hole 5.000–5.030 mm, pin 4.940–4.970 mm, normal with σ = tol/3): a radial
clearance of mean {10 * fit['mean_clearance']:.3f} mm, at most {10 * fit['c_max']:.4f} mm, random
contact (the pin touches its hole at a direction uniform on the circle). With the pins closed the
file is the Figure 4.1 mechanism to {r['closed_pins_match_plain_model']:.1e} cm.

At θ6 = {r['theta6_deg']:g}° (Figure 4.5's position), cm:

| output | DLM worst case, links | with the pins | pins' share | RSS σ, links | with the pins | pins' share of the variance |
|---|---|---|---|---|---|---|
{rows}

Along the path normal the pins take {_pct(pins['normal']['worst_case_share'])} of the worst case and
{_pct(pins['normal']['variance_share'])} of the variance ({joints}). The worst case grows by
c_max ‖S_joint‖ per joint, the support function of its disc; the variance by E[c²]/2 ‖S_joint‖².
The pins weigh more in the worst case than in the variance: a worst case adds every source's
extreme linearly, a variance adds squares, in which the small terms shrink (a joint's σ per axis,
√(E[c²]/2) = {fit['sigma_per_axis']:.5f} cm, is a fifth of a link's 0.01 cm). The play at O2 and A
moves P almost only along its path, where the normal error does not see it; B and O4 move it
across. Through the nonlinear equations the
optimisation worst case (IPOPT, the joints' vectors constrained to their discs) reaches
|ΔP| = {p['with']['optimize']['magnitude']:.5f} cm against {p['without']['optimize']['magnitude']:.5f} cm
without the pins; the {p['with']['vertices']['count']:,} vertices (2⁴ link vertices × 8 directions
per joint at c_max) reach {p['with']['vertices']['max_magnitude']:.5f} cm. Monte Carlo
({p['mc']['samples']:,} samples, seed {p['mc']['seed']}, the directions drawn, {p['mc']['solved']:,}
assembled) gives σ = {p['mc']['std'][0]:.5f}, {p['mc']['std'][1]:.5f} cm against the DLM's
{p['with']['rss_sigma'][0]:.5f}, {p['with']['rss_sigma'][1]:.5f}, and {_pct(frac, 3)} inside the
3σ ellipse (95 % CI {_pct(lo, 3)} – {_pct(hi, 3)}; the linear model's 98.889 %).

![the point's errors with the pins]({pngs[0]})

Over the crank cycle the pins add {_pct(b['pins_variance_share'][0])} to {_pct(b['pins_variance_share'][1])}
of the variance along the path normal and take {_pct(b['pins_worst_case_share'][0])} to
{_pct(b['pins_worst_case_share'][1])} of the normal worst case (the "mobility band" of Garrett and
Hall, 1969). The 3σ band with the pins is checked by Monte Carlo at {len(ch['input_deg'])} positions
({ch['samples']:,} samples each, directions drawn): largest disagreement {z.max():.1f} standard errors.

![the band with the pins]({pngs[1]})

## The offset slider-crank, crank-pin clearance

`problems/slider_crank_clearance.toml` (r2 = 20 ± 0.05, r3 = 70 ± 0.10, e = 10 ± 0.05 mm; pin
5.970 ± 0.010, hole 6.020 ± 0.010 mm), θ2 = 60°: the pin takes {_pct(s['random']['worst_case_share'])} of
the slider's worst case ({s['random']['worst_case']:.5f} mm against {s['random']['worst_case_links']:.5f}
mm from the links; IPOPT through the nonlinear equations {s['random']['optimize_x']:.5f} mm) and
{_pct(s['random']['variance_share'])} of its variance (σ = {s['random']['rss']:.5f} mm).
Force-closed (`slider_crank_clearance_force.toml`: a 50 N preload keeps the two-force coupler in
compression, so the pin bears along it and shortens it by c) the nominal itself moves: x as built
{s['force']['x']:.6f} mm against {s['force']['ideal_x']:.6f} mm for the ideal mechanism, a shift of
{s['force']['shift_x']:.6f} mm (the closed form is x(r3 − 0.025 mm) − x(r3)); what varies about it is
the diameters' {_pct(s['force']['diameters_variance_share'])} of the variance (σ = {s['force']['rss']:.5f} mm,
worst case ± {s['force']['worst_case']:.5f} mm): the direction no longer varies, only c.

## The Chapter 5 parallel mechanism, ground pins force-closed by its springs

`problems/parallel_compliant_pins.toml`: the PRBM of Chapter 5 with its two ground pin joints
(pin 4.0 µm, hole 5.0 µm, each σ = 0.1 µm: mean radial clearance 0.5 µm), the pins bearing on
their holes along the ground's reaction forces F12, F14 from the model's own equilibrium. The
force as built is {q['Fx']:.5f} µN against {q['ideal_Fx']:.5f} µN without play (shift
{q['shift_Fx']:+.5f} µN, {_pct(q['shift_Fx'] / q['ideal_Fx'])}: the two pivots take up their play in
opposite directions, which tilts the coupler and deflects both springs, with θ2 held as in the
thesis' model). Of the variance of Fx (σ = {q['rss_Fx']:.5f} µN as built, {q['rss_Fx_without_pins']:.5f}
µN for `parallel_compliant.toml` without the pins, the smaller force as built being the less
sensitive) the pins' diameters take {_pct(q['variance_share']['pins'], 2)}, the dimensions
{_pct(q['variance_share']['dimensions'])} and Young's modulus {_pct(q['variance_share']['material'])}.
Force-closed pins move the nominal force but hardly add to its spread: their direction is fixed by
the load, and only the size of the clearance varies.
"""


TARGETS = [Target("clearance", "Joint clearances: the pins' share of the error budget (the project's own)",
                  clearance_study, _readme, _figures)]
