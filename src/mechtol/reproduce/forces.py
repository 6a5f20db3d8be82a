"""The project's own study of forces (reproduce target ``forces``): the driving torque and the pin
forces of three mechanisms over a crank turn, and how much they vary from build to build.

problems/slider_crank_forces.toml (quasi-static, a 500 N press load), slider_crank_dynamics.toml
(the same at 100 rad/s with masses and gravity) and fourbar_load.toml (a crank-rocker lifting
100 N on its coupler). Each link's Newton-Euler equations are solved with the position in the graph
(mechtol.model.forces), so the torque's and the pin forces' 3-sigma bands over the cycle are the
DLM's along the sweep, checked by Monte Carlo through the nonlinear equations at some positions.
The torque is checked two more ways: by virtual work at every position (d'Alembert's principle
where the mechanism moves), and, for the quasi-static slider-crank, by its closed form
-F . dx_B/dtheta2 with x_B = r cos(theta) + sqrt(l^2 - (r sin(theta) - e)^2).

Examples
--------
The closed form at the drawing (60 deg), the torque ``mechtol solve`` prints for it:

>>> round(float(closed_form_torque(60)), 6)
-19.418637
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.dlm import sensitivity_along
from ..analysis.forces import cycle_forces
from ..present import plots
from ..solver.assembly import sweep
from .target import Target, load_problem

__all__ = ["forces_study", "closed_form_torque", "TARGETS"]

PROBLEMS = ("slider_crank_forces.toml", "slider_crank_dynamics.toml", "fourbar_load.toml")
CHECK_POSITIONS = 5
SAMPLES = 10_000
SEED = 39


def closed_form_torque(theta_deg, r=40.0, l=120.0, e=10.0, force=-500.0) -> np.ndarray:
    """The quasi-static slider-crank's torque by virtual work in closed form, -F dx_B/dtheta (N*m;
    lengths in mm, the force along x in N)."""
    t = np.radians(np.asarray(theta_deg, dtype=float))
    lever = r * np.sin(t) - e
    dxb = -r * np.sin(t) - lever * r * np.cos(t) / np.sqrt(l**2 - lever**2)
    return -force * dxb * 1e-3


def _study(name: str, samples: int, seed) -> dict:
    model = load_problem(name)
    cycle = sweep(model, "theta2")
    c = model.compiled
    forces = cycle_forces(cycle)
    joints = [o for o, _, _ in model.statics.outputs if o.endswith(".F")]
    quantities = ["effort_theta2", *joints]
    sens = sensitivity_along(cycle)
    toleranced = [n for n, p in model.parameters.items() if p.toleranced]
    cols = [c.index("parameters", n) for n in toleranced]
    sigma = c.sigma[cols] / c.x_scale[cols]
    picks = np.unique(np.linspace(0, len(cycle.values) - 1, CHECK_POSITIONS).round().astype(int))
    out = {"problem": model.name, "file": name, "dynamic": bool(c.dynamic), "values": cycle.values.tolist(),
           "quantities": {}, "shaking": forces.shaking,
           "virtual_work_difference": forces.efforts["effort_theta2"]["virtual_work_difference"]}
    for k, q in enumerate(quantities):
        band = error_band(cycle, outputs=(q,))
        nominal = cycle.output(q)
        peak = int(np.argmax(np.abs(nominal)))
        i = c.index("outputs", q)
        row = sens[peak].S[i, cols] * sigma
        shares = row**2 / max(float(np.sum(row**2)), 1e-300)
        check = check_band(band, picks, samples=samples, seed=(seed, k))
        z = (check.normal_error - band.normal_error[picks]) / check.standard_error
        out["quantities"][q] = {
            "unit": model.outputs[q].unit, "nominal": nominal.tolist(), "band": band.normal_error.tolist(),
            "worst_case": band.worst_case_normal.tolist(), "peak": float(nominal[peak]), "at": float(cycle.values[peak]),
            "band_at_peak": float(band.normal_error[peak]),
            "relative_at_peak": float(band.normal_error[peak] / abs(nominal[peak])),
            "worst_case_at_peak": float(band.worst_case_normal[peak]),
            "rms": float(math.sqrt(np.trapezoid(nominal**2, cycle.values) / (cycle.values[-1] - cycle.values[0]))),
            "shares_at_peak": dict(zip(toleranced, shares.tolist())),
            "mc_check": {"values": check.values.tolist(), "band": check.normal_error.tolist(),
                         "standard_error": check.standard_error.tolist(), "z": z.tolist(), "failed": check.failed}}
        out.setdefault("_checks", {})[q] = (check.values, check.normal_error, check.standard_error, check.samples)
    if name == "slider_crank_forces.toml":
        exact = closed_form_torque(cycle.values)
        out["closed_form_difference"] = float(np.max(np.abs(cycle.output("effort_theta2") - exact)))
        out["closed_form_peak"] = float(exact[int(np.argmax(np.abs(exact)))])
    return out


def forces_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """For each of the three problems: the torque's and each pin force's nominal value, 3-sigma band
    (DLM) and worst case over the cycle, their peaks and what drives their variation there, a Monte
    Carlo check of each band, the shaking force and moment, and the torque's agreement with
    virtual work (and, quasi-static, with its closed form)."""
    return {"samples": samples, "seed": seed,
            "studies": {name.removesuffix(".toml"): _study(name, samples, (seed, k)) for k, name in enumerate(PROBLEMS)}}


def _figures(r) -> dict:
    figures = {}
    for key, s in r["studies"].items():
        x = np.array(s["values"])
        curves = [(q, np.array(v["nominal"]), np.array(v["band"]), np.array(v["worst_case"]), v["unit"],
                   s["_checks"][q]) for q, v in s["quantities"].items()]
        figures[f"{key}.png"] = plots.value_bands(
            x, curves, title=f"{s['problem']}: over the cycle", input_label="theta2 (deg)")
    return figures


def _top(shares: dict, k: int = 2) -> str:
    ranked = sorted(shares.items(), key=lambda kv: -kv[1])[:k]
    return ", ".join(f"{n} {100 * v:.0f} %" for n, v in ranked)


def _readme(r, pngs) -> str:
    sections = []
    for key, s in r["studies"].items():
        rows = []
        for q, v in s["quantities"].items():
            rows.append(f"| {q} | {v['peak']:.5g} {v['unit']} at {v['at']:.4g}° | {v['rms']:.4g} {v['unit']} | "
                        f"±{v['band_at_peak']:.3g} ({100 * v['relative_at_peak']:.2f} %) | ±{v['worst_case_at_peak']:.3g} | "
                        f"{_top(v['shares_at_peak'])} | {max(abs(z) for z in v['mc_check']['z']):.2f} |")
        torque = s["quantities"]["effort_theta2"]
        checks = [f"by virtual work (d'Alembert's principle)" if s["dynamic"] else "by virtual work",
                  f"the largest difference over the cycle {s['virtual_work_difference']:.2g} N·m against a peak of "
                  f"{abs(torque['peak']):.4g} N·m"]
        line = f"The torque {checks[0]}: {checks[1]}."
        if "closed_form_difference" in s:
            line += (f" Its closed form -F dx_B/dθ2 peaks at {s['closed_form_peak']:.5g} N·m (mechtol "
                     f"{torque['peak']:.5g}); the largest difference over the cycle {s['closed_form_difference']:.2g} N·m.")
        sh = s["shaking"]
        shaking = (f"The shaking force on the ground peaks at {sh['force_peak']:.4g} N ({sh['force_at']:.4g}°, RMS "
                   f"{sh['force_rms']:.4g} N), the shaking moment about its origin at {sh['moment_peak']:.4g} N·m "
                   f"({sh['moment_at']:.4g}°).")
        sections.append(f"""## {s['problem']}

`problems/{s['file']}`{' (100 rad/s, masses and gravity)' if s['dynamic'] else ' (quasi-static)'}.

| quantity | peak (signed) | RMS | 3σ there (DLM) | worst case there | largest shares there | largest \\|z\\| of the check |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

{line} {shaking}

![{key}]({key}.png)
""")
    return f"""# Forces: the driving torque and the pin forces under tolerances

`mechtol reproduce forces` — the project's own study (issue 39). Each moving link's Newton-Euler
equations (sum F = m a_G, sum M_G = I α, the accelerations the graph's second time derivatives at
the crank's declared speed; none declared: quasi-static) are solved with the position, so the
torque on the crank (`effort_theta2`, counter-clockwise positive) and the pin forces (`J.F`, the
force on each joint's second link from its first) are outputs like any other, with exact
sensitivities. Frictionless. Their 3σ bands over the crank turn are the DLM's along the sweep
(73 positions), each checked by Monte Carlo through the nonlinear equations ({r['samples']:,} samples
at {CHECK_POSITIONS} positions, seeded); "largest shares" are the tolerances' DLM variance shares
at the quantity's peak. The suite (tests/model/test_forces.py) holds every effort and pin force
at every 30° to an independent Newton-Euler solution written in numpy, to 1e-9.

{chr(10).join(sections)}"""


TARGETS = [Target("forces", "Forces: torque and pin-force bands over the cycle (the project's own)",
                  forces_study, _readme, _figures)]
