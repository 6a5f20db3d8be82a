"""Spatial mechanisms (reproduce target ``spatial``): the thesis' first recommendation, the DLM in 3-D.

Two spatial problems with independent references: the RSSR four-bar of ``problems/rssr.toml``
(a Freudenstein-type closed form) at theta = 60 deg and over its crank turn, and the 6-6
Stewart-Gough platform of ``problems/stewart.toml`` (its explicit inverse kinematics): the pose's
error budget, which tolerances dominate it.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.comparison import compare
from ..analysis.montecarlo import monte_carlo
from ..present import plots
from ..present.render import ellipsoid_outlines
from ..solver.assembly import solve, sweep
from .target import Target, load_problem

__all__ = ["spatial_study", "rssr_closed_form", "TARGETS"]

POINT = ("M.x", "M.y", "M.z")
THETA = 60.0
SAMPLES, SEED = 100_000, 21
CHECK_POSITIONS, CHECK_SAMPLES = 7, 20_000


def rssr_closed_form(theta_deg: float, a: float, b: float, c: float, d: float, h: float) -> dict:
    """phi (deg) and the coupler midpoint M of the RSSR, from K1 cos phi + K2 sin phi = K3."""
    t = math.radians(theta_deg)
    K1, K2 = -2 * a * b * math.sin(t), 2 * h * b
    K3 = c * c - a * a - b * b - d * d - h * h + 2 * a * d * math.cos(t)
    phi = math.atan2(K2, K1) - math.acos(K3 / math.hypot(K1, K2))
    return {"phi_deg": (math.degrees(phi) + 180) % 360 - 180,
            "M": [(a * math.cos(t) + d) / 2, (a * math.sin(t) + b * math.cos(phi)) / 2, (h + b * math.sin(phi)) / 2]}


def _rssr() -> dict:
    model = load_problem("rssr.toml")
    sol = solve(model, at={"theta": THETA})
    result = compare(sol, methods=["dlm", "vertex", "optimize"])
    mc = monte_carlo(sol, samples=SAMPLES, seed=SEED, levels=(1.0, 2.0, 3.0), ellipse_outputs=POINT,
                     keep_samples=True)
    e, sens = result.ellipsoid, result.sensitivity
    idx = [sens.output_names.index(o) for o in POINT]
    nominal = {p.name: p.nominal for p in model.parameters.values()}
    closed = rssr_closed_form(THETA, **nominal)
    band = error_band(sweep(model, "theta"), n=3.0)
    # evenly spaced positions and the band's two peaks (the rocker's dwells), where it is least linear
    half = len(band.values) // 2
    peaks = [int(np.argmax(band.normal_error[:half])), half + int(np.argmax(band.normal_error[half:]))]
    picks = np.unique(np.concatenate([np.linspace(0, len(band.values) - 1, CHECK_POSITIONS).round().astype(int),
                                      peaks]))
    check = check_band(band, picks, samples=CHECK_SAMPLES, seed=SEED + 1)
    phi_sweep = band.sweep.output("phi")
    phi_closed = [rssr_closed_form(v, **nominal)["phi_deg"] for v in band.values]
    return {
        "problem": "problems/rssr.toml", "theta_deg": THETA,
        "phi_deg": sol.outputs["phi"], "M": [sol.outputs[o] for o in POINT], "closed_form": closed,
        "phi_over_the_turn_max_difference_deg": float(np.abs((phi_sweep - np.array(phi_closed) + 180) % 360 - 180).max()),
        "dlm_box": sens.worst_case[idx].tolist(), "rss": sens.rss[idx].tolist(),
        "ellipsoid": {"sigmas": e.sigmas.tolist(), "axes": e.axes.T.tolist()},
        "vertices": {"count": len(result.vertices.signs), "low": result.vertices.low[idx].tolist(),
                     "high": result.vertices.high[idx].tolist()},
        "optimize": {"deviation": result.optimum.deviation.tolist(), "magnitude": result.optimum.magnitude,
                     "status": result.optimum.status},
        "mc": {"samples": mc.samples, "seed": mc.seed, "solved": mc.solved, "failed": mc.failed,
               "std": mc.std[idx].tolist(),
               "inside": {f"{n:g}": list(v) for n, v in mc.inside.items()},
               "expected": {f"{n:g}": v for n, v in mc.expected.items()}},
        "band": {"input_deg": band.values.tolist(), "normal_error_3sigma": band.normal_error.tolist(),
                 "worst_case_normal": band.worst_case_normal.tolist(),
                 "range": [float(band.normal_error.min()), float(band.normal_error.max())],
                 "peaks_deg": [float(band.values[k]) for k in peaks],
                 "mc_check": {"input_deg": check.values.tolist(), "normal_error_3sigma": check.normal_error.tolist(),
                              "standard_error": check.standard_error.tolist(), "samples": check.samples,
                              "failed": check.failed,
                              "z": ((check.normal_error - band.normal_error[picks]) / check.standard_error).tolist()}},
        "_cloud": mc.values[:, idx] - mc.nominal[idx],
        "_outlines": {n: ellipsoid_outlines(e, n) for n in (3.0,)},
        "_vertices": result.vertices.deviations[:, idx],
    }


def _group(name: str) -> str:
    return {"L": "leg lengths", "b": "base joints", "t": "platform joints"}[name[0]]


def _stewart() -> dict:
    model = load_problem("stewart.toml")
    result = compare(solve(model), methods=["dlm", "vertex", "optimize", "mc"], samples=SAMPLES, seed=SEED + 2)
    sens, mc = result.sensitivity, result.mc
    outputs = ("p.x", "p.y", "p.z", "alpha", "beta", "gamma")
    budget = {}
    for o in outputs:
        k = sens.output_names.index(o)
        share = dict(zip(sens.sources, sens.source_contribution[k].tolist()))
        groups = {}
        for name, v in share.items():
            groups[_group(name)] = groups.get(_group(name), 0.0) + v
        top = sorted(share.items(), key=lambda kv: -kv[1])[:3]
        budget[o] = {"rss": float(sens.rss[k]), "worst_case": float(sens.worst_case[k]),
                     "mc_std": float(mc.std[k]), "groups": groups, "largest": [[n, v] for n, v in top]}
    # to first order a joint moves the pose only through its leg's length (by its displacement's
    # projection on the leg, whose variance is sigma^2 whatever the leg's direction): every pose
    # component then splits its variance as the legs' sigma_L^2 : sigma_b^2 : sigma_t^2
    var = {g: 0.0 for g in ("leg lengths", "base joints", "platform joints")}
    for name, p in model.parameters.items():
        if p.toleranced and name[0] in "Lbt":
            var[_group(name)] += p.sigma**2 / (1 if name[0] == "L" else 3)
    predicted = {g: v / sum(var.values()) for g, v in var.items()}
    return {"problem": "problems/stewart.toml", "toleranced": int(sens.toleranced.sum()),
            "predicted_groups": predicted,
            "unknowns": len(sens.unknown_names), "budget": budget,
            "optimize": {"magnitude": result.optimum.magnitude, "deviation": result.optimum.deviation.tolist(),
                         "status": result.optimum.status},
            "skipped": dict(result.skipped),
            "mc": {"samples": mc.samples, "seed": mc.seed, "solved": mc.solved, "failed": mc.failed}}


def spatial_study() -> dict:
    """Every number of results/spatial/ (arrays for the figures under ``_`` keys)."""
    return {"rssr": _rssr(), "stewart": _stewart()}


def _ellipsoid_figure(result):
    r = result["rssr"]
    return plots.projections(
        title=f"Spatial RSSR at θ = {r['theta_deg']:g}°: the coupler midpoint's error ellipsoid, seen along each axis",
        unit="mm", names=POINT,
        boxes=[("DLM worst case", r["dlm_box"]), ("RSS ±3σ", [3 * s for s in r["rss"]])],
        contours=[("3σ ellipsoid's outline", r["_outlines"][3.0])],
        vertices=r["_vertices"], optimum=np.array(r["optimize"]["deviation"]), cloud=r["_cloud"])


def _band_figure(result):
    b = result["rssr"]["band"]
    ch = b["mc_check"]
    return plots.band(b["input_deg"], b["normal_error_3sigma"],
                      title="Spatial RSSR: the coupler midpoint's error normal to its path over the crank turn",
                      input_label="crank angle θ (deg)", unit="mm", n=3.0,
                      label="DLM, 3σ error in the normal plane (its ellipse's largest extent)",
                      check=(ch["input_deg"], ch["normal_error_3sigma"], ch["standard_error"], ch["samples"]),
                      more=[("DLM worst case in the normal plane", b["input_deg"], b["worst_case_normal"],
                             {"color": "tab:purple"})])


def _figures(result) -> dict:
    return {"rssr_ellipsoid.png": _ellipsoid_figure(result), "rssr_band.png": _band_figure(result)}


def _pct(x, digits=1):
    return f"{100 * x:.{digits}f} %"


def _readme(result, pngs) -> str:
    r, s = result["rssr"], result["stewart"]
    cf = r["closed_form"]
    inside = "\n".join(f"| {n}σ | {_pct(r['mc']['expected'][n], 3)} | {_pct(v[0], 3)} ({_pct(v[1], 3)} – {_pct(v[2], 3)}) |"
                       for n, v in r["mc"]["inside"].items())
    ch = r["band"]["mc_check"]
    z = np.abs(np.array(ch["z"]))
    outside = [n for n, v in r["mc"]["inside"].items() if not v[1] <= r["mc"]["expected"][n] <= v[2]]
    linearity = ("The χ² value lies inside every interval: at ±3σ of its tolerances the RSSR is as linear as "
                 "the model assumes." if not outside else
                 f"At {', '.join(n + 'σ' for n in outside)} the χ² value lies outside the interval: the nonlinear "
                 "mechanism holds a little less near its centre than the normal linear model, which the "
                 "Monte Carlo resolves at this sample size.")
    rows = []
    for o, b in s["budget"].items():
        unit = "deg" if o in ("alpha", "beta", "gamma") else "mm"
        g = b["groups"]
        top = ", ".join(f"{n} {_pct(v)}" for n, v in b["largest"])
        rows.append(f"| {o} ({unit}) | {b['rss']:.5f} | {b['mc_std']:.5f} | {b['worst_case']:.5f} | "
                    f"{_pct(g.get('leg lengths', 0))} | {_pct(g.get('base joints', 0))} | "
                    f"{_pct(g.get('platform joints', 0))} | {top} |")
    return f"""# Spatial mechanisms: the DLM in three dimensions

`mechtol reproduce spatial` — the thesis' first recommendation for further research, "application
of DLM to three-dimensional kinematic linkages". A spatial loop closes in three equations, its
vectors given by rotations or components (`mechtol.model.spatial`); a spatial point's error is an
ellipsoid (`mechtol.analysis.ellipsoid`) whose n-σ contour holds χ²(3 dof) at n², and the error normal to
a spatial path is the largest extent of the 2-D ellipse in the plane normal to it.

## The RSSR four-bar (`problems/rssr.toml`)

At θ = {r['theta_deg']:g}°: φ = {r['phi_deg']:.9f}° (closed form K1 cos φ + K2 sin φ = K3:
{cf['phi_deg']:.9f}°), the coupler midpoint M = ({', '.join(f'{v:.9f}' for v in r['M'])}) mm (closed form
({', '.join(f'{v:.9f}' for v in cf['M'])})). Over the whole crank turn the solved φ stays within
{r['phi_over_the_turn_max_difference_deg']:.1e}° of the closed form. (The tests also check every
sensitivity, stack-up and vertex against the closed form.)

DLM worst case of M: ±{', ±'.join(f'{v:.5f}' for v in r['dlm_box'])} mm; RSS σ {', '.join(f'{v:.5f}' for v in r['rss'])} mm;
the {r['vertices']['count']} vertices span {', '.join(f'{lo:+.5f} … {hi:+.5f}' for lo, hi in zip(r['vertices']['low'], r['vertices']['high']))} mm;
IPOPT's largest |ΔM| is {r['optimize']['magnitude']:.5f} mm ({r['optimize']['status']}). The error ellipsoid's
principal σ are {', '.join(f'{v:.5f}' for v in r['ellipsoid']['sigmas'])} mm: a needle along
({', '.join(f'{v:.3f}' for v in r['ellipsoid']['axes'][0])}).

Monte Carlo through the nonlinear equations ({r['mc']['samples']:,} samples, seed {r['mc']['seed']},
{r['mc']['solved']:,} assembled): σ = {', '.join(f'{v:.5f}' for v in r['mc']['std'])} mm, and inside the
n-σ ellipsoids:

| ellipsoid | χ², 3 dof (the normal linear model) | Monte Carlo (95 % CI) |
|---|---|---|
{inside}

{linearity}

![the RSSR's error ellipsoid]({pngs[0]})

Over the crank turn the 3σ error normal to M's path runs from {r['band']['range'][0]:.4f} to
{r['band']['range'][1]:.4f} mm, with peaks at θ = {' and '.join(f"{v:g}°" for v in r['band']['peaks_deg'])}. Monte Carlo at {len(ch['input_deg'])} positions, the peaks among them ({ch['samples']:,} samples
each; 3 × the largest standard deviation in the normal plane), agrees within {z.max():.1f} standard
errors.

![the RSSR's band]({pngs[1]})

## The Stewart-Gough platform (`problems/stewart.toml`)

A 6-6 platform of 250 / 150 mm joint circles at a pose near (10, −5, 310) mm, (2, −3, 5)°:
{s['unknowns']} unknowns (the pose and each leg's direction), {s['toleranced']} toleranced parameters (six
legs ±0.05 mm, 36 joint coordinates ±0.02 mm). Its forward solve gives back the six legs through the
explicit inverse kinematics, and its DLM's pose sensitivities to the legs are the inverse of the
inverse kinematics' Jacobian (both checked in the tests). The pose error budget (σ from the DLM and
from Monte Carlo, {s['mc']['samples']:,} samples, {s['mc']['solved']:,} assembled; shares of the variance):

| pose | RSS σ | Monte Carlo σ | DLM worst case ± | legs | base joints | platform joints | largest single sources |
|---|---|---|---|---|---|---|---|
{chr(10).join(rows)}

Vertex enumeration: {s['skipped'].get('vertex', 'ran')}. IPOPT's worst |Δp| is {s['optimize']['magnitude']:.5f} mm
({s['optimize']['status']}).

Every pose component splits its variance alike. To first order a joint moves the platform only
through its leg's length, by the projection of its displacement on the leg, whose variance is σ²
whatever the leg's direction; so each leg counts σ_L² + σ_b² + σ_t², and the shares are those of the
declared sigmas: {', '.join(f'{g} {_pct(v)}' for g, v in s['predicted_groups'].items())}, as the DLM
finds for every output. Within the legs, which leg matters most depends on the pose component. To
halve the pose error, the actuators (three quarters of the variance) are where precision pays;
the plates' 36 coordinates together weigh a quarter.
"""


TARGETS = [Target("spatial", "Spatial mechanisms: RSSR ellipsoid and band, Stewart platform budget (the project's own)",
                  spatial_study, _readme, _figures)]
