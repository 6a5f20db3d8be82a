"""Design for precision (reproduce target ``design``): thesis recommendation 2, the DLM with
mechanism synthesis.

``problems/fourbar_fig41_design.toml``: the Figure 4.1 four-bar's ten lengths moved within +-25 %
to lower the largest 3-sigma normal error of the coupler point over the crank cycle, its path
kept within 0.05 cm of today's at 12 crank positions (:func:`mechtol.analysis.design.design`); then design
and allocation together at the allocation study's specification, against allocation alone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..analysis.allocation import allocate
from ..analysis.bands import error_band
from ..analysis.design import design, with_nominals
from ..present import plots
from ..present.records import design_record
from ..solver.assembly import solve, sweep
from .target import Target, load_problem

__all__ = ["design_study", "TARGETS"]

PROBLEM = "fourbar_fig41_design.toml"
THETA6 = 120.0
SAMPLES, SEED = 20_000, 18


def _unit(a_deg):
    a = math.radians(a_deg)
    return np.array([math.cos(a), math.sin(a)])


def _geometry(model) -> dict:
    """The mechanism at theta6 = 120 deg and its coupler curve, for drawing."""
    p = {n: q.nominal for n, q in model.parameters.items()}
    sol = solve(model, at={"theta6": THETA6})
    t = sol.unknowns
    curve = sweep(model, "theta6")
    O2, O4, O6 = np.zeros(2), np.array([p["r1"], 0.0]), np.array([-p["r5"], 0.0])
    A = p["r2"] * _unit(t["theta2"])
    B = A + p["r3"] * _unit(t["theta3"])
    C = O6 + p["r6"] * _unit(THETA6)
    D = p["r8"] * _unit(t["theta2"])
    P = np.array([sol.outputs["P.x"], sol.outputs["P.y"]])
    return {"O2": O2.tolist(), "O4": O4.tolist(), "O6": O6.tolist(), "A": A.tolist(), "B": B.tolist(),
            "C": C.tolist(), "D": D.tolist(), "P": P.tolist(),
            "path": {"x": curve.output("P.x").tolist(), "y": curve.output("P.y").tolist()}}


def design_study() -> dict:
    model = load_problem(PROBLEM)
    result = design(model, samples=SAMPLES, seed=SEED)
    new = with_nominals(model, result.values)
    band_before = error_band(sweep(model, "theta6"), n=3.0)
    both = design(model, dataclasses.replace(model.design_spec, objective="allocation_cost"), samples=SAMPLES,
                  seed=SEED + 1)
    alone = allocate(model)
    return {
        "problem": f"problems/{PROBLEM}",
        "design": design_record(result),
        "band_before": {"values": band_before.values.tolist(), "normal_error": band_before.normal_error.tolist(),
                        "max": float(band_before.normal_error.max())},
        "band_after": {"values": result.verification["values"], "normal_error": result.verification["band"]},
        "with_allocation": {"design": design_record(both), "cost": both.objective["after"],
                            "declared_cost": both.objective["before"], "allocation_alone_cost": alone.cost,
                            "allocation_alone": alone.tolerances, "limit": next(iter(model.specs.values())).limit},
        "_before": _geometry(model), "_after": _geometry(new),
    }


def _mechanism_figure(g, title, other=None):
    paths = [("coupler curve of P", g["path"]["x"], g["path"]["y"])]
    if other is not None:
        paths.append(("today's coupler curve", other["path"]["x"], other["path"]["y"],
                      {"color": "tab:orange", "ls": "--"}))
    arr = {k: np.array(v) for k, v in g.items() if k != "path"}
    return plots.linkage(links=[("r2", arr["O2"], arr["A"]), ("r4", arr["O4"], arr["B"]),
                                ("r6", arr["O6"], arr["C"]), ("r7", arr["C"], arr["D"])],
                         bodies=[("3", [arr["A"], arr["B"], arr["P"]])], pivots=[arr["O2"], arr["O4"], arr["O6"]],
                         points=[("P", arr["P"])], paths=paths, title=title, unit="cm")


def _band_figure(r):
    b0, b1 = r["band_before"], r["band_after"]
    ch = r["design"]["verification"]["mc_check"]
    return plots.band(b1["values"], b1["normal_error"], title="Figure 4.4 before and after the nominal design",
                      input_label="crank angle θ6 (deg)", unit="cm", n=3.0,
                      label="DLM 3σ maximum normal error, the new design",
                      check=(ch["values"], ch["normal_error"], ch["standard_error"], ch["samples"]),
                      more=[("today's design (Figure 4.4)", b0["values"], b0["normal_error"],
                             {"color": "tab:gray", "ls": "--"})])


def _figures(r) -> dict:
    return {"design_before.png": _mechanism_figure(r["_before"], f"Today's Figure 4.1 mechanism at θ6 = {THETA6:g}°"),
            "design_after.png": _mechanism_figure(r["_after"], f"The new design at θ6 = {THETA6:g}°", r["_before"]),
            "design_band.png": _band_figure(r)}


def _readme(r, pngs) -> str:
    d, w = r["design"], r["with_allocation"]
    rows = "\n".join(f"| {k} | {v['before']:.4f} | {v['after']:.4f} | {100 * (v['after'] / v['before'] - 1):+.1f} % | "
                     f"{v['bounds'][0]:g} – {v['bounds'][1]:g} |" for k, v in d["variables"].items())
    at_bounds = [k for k, v in d["variables"].items()
                 if min(abs(v["after"] - v["bounds"][0]), abs(v["after"] - v["bounds"][1])) < 1e-6 * abs(v["after"])]
    c = d["constraints"]
    ch = d["verification"]["mc_check"]
    z = max(abs(v) for v in ch["z"])
    before, after = r["band_before"]["max"], d["verification"]["max_normal_error"]
    tol_rows = "\n".join(f"| {k} | {w['allocation_alone'][k]:.4f} | {t:.4f} |" for k, t in w["design"]["tolerances"].items())
    return f"""# Design for precision: the nominal dimensions, not only the tolerances

`mechtol reproduce design` — thesis recommendation 2, "use of DLM in combination with mechanism
synthesis". `mechtol design` ({r['problem']}) moves the Figure 4.1 mechanism's ten lengths within
±25 % to lower the largest 3σ normal error of the coupler point P over the crank cycle: one IPOPT
problem over all 100 positions at once, the DLM at each a CasADi expression of the lengths and the
position's unknowns (exact derivatives, no finite differences), {len(d['starts'])} starts
({', '.join(s['status'] for s in d['starts'])}).

| length (cm) | today | new | change | bounds |
|---|---|---|---|---|
{rows}

The largest 3σ normal error over the cycle falls from {before:.5f} to {after:.5f} cm
({100 * (after / before - 1):+.1f} %) with the same tolerances (r1..r4 ± 0.03 cm), by the nominal design
alone. {', '.join(at_bounds) or 'No length'} end{'s' if len(at_bounds) == 1 else ''} at a bound{' and the path constraint is active' if c['path']['max_deviation'] >= 0.999 * c['path']['within'] else ''}: {'these' if at_bounds else 'the constraints'}, not the error, stop it. Checked
through the nonlinear equations: the new design swept by continuation has a largest normal error
of {after:.6f} cm (the NLP's linear model at its own solution: {d['objective']['after']:.6f}); its
path, solved at the 12 crank positions θ6 = 0, 30, …, 330°, stays within {c['path']['max_deviation']:.4f} cm of
today's (limit {c['path']['within']}); det(dh/dU) stays at least {c['toggle']['smallest']:.2f} of today's at every
position (limit {c['toggle']['margin']}: away from the toggles); Monte Carlo at {len(ch['values'])} positions
({ch['samples']:,} samples each) agrees with the band within {z:.1f} standard errors.

![today]({pngs[0]})

![the new design]({pngs[1]})

![the bands]({pngs[2]})

## Design and allocation together

The allocation study's specification (3σ normal error of P within {w['limit']} cm over the cycle, the
costs of `[allocation]`): with today's nominal design the least-cost tolerances cost
{w['allocation_alone_cost']:.4f} (the declared ±0.03 cm cost {w['declared_cost']:.4f}); moving the nominal design with
them, under the same path and toggle constraints, {w['cost']:.4f}: {100 * (1 - w['cost'] / w['allocation_alone_cost']):.1f} % less
than allocation alone, {100 * (1 - w['cost'] / w['declared_cost']):.1f} % less than today.

| tolerance (cm) | allocation alone | with the design |
|---|---|---|
{tol_rows}
"""


TARGETS = [Target("design", "Design for precision: the nominal dimensions (the project's own)", design_study, _readme,
                  _figures)]
