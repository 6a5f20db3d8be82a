"""Chapter 5 and Appendix B of the thesis: the partially compliant parallel mechanism.

The pseudo-rigid-body model with force equilibrium is
``problems/parallel_compliant.toml`` (theta2 held, as the thesis) and
``problems/parallel_compliant_px.toml`` (the coupler point's x displacement
prescribed, as the FE model). The nonlinear beam FE model of Appendix B is
:func:`appendix_b`, built with :mod:`mechtol.compliant.fea`. ``table5_1``, ``table5_2`` and
``fig5_5`` compute; their targets (``TARGETS``) name the figure and README they write.
"""

from __future__ import annotations

import numpy as np

from ..analysis.dlm import sensitivity
from ..model.frame import Frame
from ..present import plots
from ..solver.assembly import solve
from . import thesis
from .target import Target, drawing, load_problem

__all__ = ["appendix_b", "table5_1", "table5_2", "fig5_5", "TARGETS"]

PROBLEM = "parallel_compliant.toml"
PROBLEM_PX = "parallel_compliant_px.toml"
#: the coupler point's displacement of Tables 5.1 and 5.2
DX = 10.0
#: the FE model's load steps: the assembly (the second ground pin moved to r1), then dx
LOADED = {"assembly": 1.0, "dx": DX}
#: which of the primary variables are lengths (central-difference step 0.1 um) and which E
LENGTHS = ("r1", "L2", "r3", "L4", "a3", "b3", "w2", "h2", "w4", "h4")
#: the outputs of Table 5.2 in the PRBM problems and in the FE model
OUTPUTS = {"F_x": ("Fx", "Fx"), "P_y": ("P.y", "Py"), "theta3": ("theta3", "theta3")}


def appendix_b(flexible: int = 50, rigid: int = 5) -> Frame:
    """The parallel mechanism as the ANSYS batch file of Appendix B builds it.

    Keypoints K1 (ground pin of link 2), K2, K3, K4 (ground pin of link 4, moved to
    (r1, 0) by the assembly load step) and K1000 (the coupler point, 20 um above
    the rigid link: the FE model's b3); links 2 and 4 flexible (``flexible``
    elements each, w x h sections), link 3 and the coupler triangle rigid
    (``rigid`` elements per segment, 30 x 40 um sections). Pinned ground nodes;
    the coupler point's x displacement prescribed (input ``dx``); outputs: the
    reaction force F_x there, its position P_y and its rotation theta3 (deg).
    Inputs ``assembly`` and ``dx`` are declared 0: the undeformed, unassembled
    geometry, from which the solve walks to the loaded state (the load steps).
    (The batch file's keypoint 5 is never defined; its line is left out.)
    """
    f = Frame("Parallel mechanism, nonlinear beam FE (thesis Appendix B)", length_unit="um")
    m = f.model
    for name, nominal in {"r1": 200, "L2": 200, "r3": 200, "L4": 200, "a3": 100, "b3": 20}.items():
        m.parameter(name, nominal, unit="um")
    for name, nominal in {"w2": 2.0, "h2": 3.0, "w4": 2.0, "h4": 3.0}.items():
        m.parameter(name, nominal, unit="um")
    m.parameter("E", 162000.0, unit="MPa")
    for name, angle in {"theta2o": 90, "theta3o": 0, "theta4o": 90}.items():
        m.parameter(name, angle, unit="deg")
    m.input("assembly", 0.0)
    m.input("dx", 0.0, unit="um")
    for name, expr in {"K2x": "L2*cos(theta2o)", "K2y": "L2*sin(theta2o)",
                       "K3x": "K2x + r3*cos(theta3o)", "K3y": "K2y + r3*sin(theta3o)",
                       "K4x": "K3x - L4*cos(theta4o)", "K4y": "K3y - L4*sin(theta4o)"}.items():
        m.derived(name, expr)
    f.point("K1", 0, 0)
    f.point("K2", "K2x", "K2y")
    f.point("K3", "K3x", "K3y")
    f.point("K4", "K4x", "K4y")
    f.point("K1000", "K2x + a3*cos(theta3o) + b3*cos(theta3o + 90deg)",
            "K2y + a3*sin(theta3o) + b3*sin(theta3o + 90deg)")
    stiff = dict(E="E", A="30*40", I="30*40^3/12")
    f.line("K1", "K2", flexible, E="E", A="w2*h2", I="w2*h2^3/12")
    f.line("K3", "K4", flexible, E="E", A="w4*h4", I="w4*h4^3/12")
    f.line("K2", "K3", rigid, **stiff)
    f.line("K2", "K1000", rigid, **stiff)
    f.line("K3", "K1000", rigid, **stiff)
    f.support("K1", ux=0, uy=0)
    f.support("K4", ux="assembly*(r1 - K4x)", uy="assembly*(0 - K4y)")
    f.support("K1000", ux="dx")
    f.reaction("Fx", "K1000", "x", unit="uN")
    f.position("Py", "K1000", "y", unit="um")
    f.displacement("theta3", "K1000", "rz", unit="deg")
    f.build()
    return f


def _pick(sens, output, names):
    row = sens.of(output)
    return {n: row[n] for n in names}


def _held_theta2(model) -> float:
    """The held crank angle (deg) at DX: the problem file's derived theta2, r2 = gamma L2 = 170 um."""
    theta2o = np.radians(model.parameters["theta2o"].nominal)
    return float(np.degrees(np.arccos(np.cos(theta2o) + DX / 170.0)))


def table5_1() -> dict:
    """Table 5.1: DLM (PRBM) sensitivities of F_x and P_y to the 13 primary variables, % variance."""
    model = load_problem(PROBLEM)
    sol = solve(model, at={"dx": DX})
    sens = sensitivity(sol)
    cols = thesis.TABLE_5_1_COLUMNS
    out = {"problem": model.name, "dx": DX, "columns": list(cols),
           "state": {"theta2_deg": _held_theta2(model), **sol.unknowns},
           "outputs": sol.outputs}
    for key, name in (("F_x", "Fx"), ("P_y", "P.y")):
        i = sens.output_names.index(name)
        comp = dict(zip(sens.parameter_names, sens.contribution[i]))
        out[key] = {"sensitivity": _pick(sens, name, cols),
                    "percent_variance": {n: (100 * float(comp[n]) if model.parameters[n].toleranced else None)
                                         for n in cols}}
    # what sigma of r1 would give the thesis' 7.4 % with the other sigmas as stated
    i = sens.output_names.index("Fx")
    var = sens.variance_components[i]
    r1 = sens.parameter_names.index("r1")
    others = float(var.sum() - var[r1])
    share = thesis.TABLE_5_1["F_x"]["percent_variance"][0] / 100
    out["sigma_r1_for_thesis_share"] = float(np.sqrt(share / (1 - share) * others) / abs(sens.S[i, r1]))
    out["thesis"] = {k: {kk: list(vv) for kk, vv in v.items()} for k, v in thesis.TABLE_5_1.items()}
    return out


def _central(model, sol, name, step):
    """dy/dX_name by central differences of the full nonlinear solve (with the load steps)."""
    nominal = model.parameters[name].nominal
    outs = [solve(model, at=dict(sol.at), parameters={name: nominal + s * step}).outputs for s in (1, -1)]
    return {k: (outs[0][k] - outs[1][k]) / (2 * step) for k in outs[0]}


def table5_2() -> dict:
    """Table 5.2: sensitivities by the DLM (theta2 held, and x prescribed), by the FE model
    (central differences with the thesis' steps, and exactly: the DLM step on the FE residual)."""
    rows = thesis.TABLE_5_2_ROWS
    prbm = load_problem(PROBLEM)
    prbm_px = load_problem(PROBLEM_PX)
    s_dlm = sensitivity(solve(prbm, at={"dx": DX}))
    s_px = sensitivity(solve(prbm_px, at={"dx": DX}))
    frame = appendix_b()
    fe = frame.model
    sol_fe = solve(fe, at=LOADED)
    s_fe = sensitivity(sol_fe)
    steps = {"fea_central": thesis.FEA_STEPS, "fea_central_fine": thesis.FEA_STEPS_FINE}
    central = {}
    for key, st in steps.items():
        central[key] = {n: _central(fe, sol_fe, n, st["length"] if n in LENGTHS else st["modulus"]) for n in rows}
    out = {"problems": [prbm.name, prbm_px.name, fe.name], "dx": DX, "rows": list(rows),
           "fe_unknowns": len(fe.compiled.unknown_names), "fe_outputs": sol_fe.outputs}
    for key, (prbm_name, fe_name) in OUTPUTS.items():
        out[key] = {
            "dlm": _pick(s_dlm, prbm_name, rows),
            "fea_central": {n: central["fea_central"][n][fe_name] for n in rows},
            "fea_central_fine": {n: central["fea_central_fine"][n][fe_name] for n in rows},
            "fea_exact": _pick(s_fe, fe_name, rows),
            "dlm_px_prescribed": _pick(s_px, prbm_name, rows),
        }
    out["steps"] = steps
    out["thesis"] = {k: {kk: list(vv) for kk, vv in v.items()} for k, v in thesis.TABLE_5_2.items()}
    return out


def fig5_5() -> dict:
    """Figure 5.5: the FE model, undeformed and at the loaded state."""
    frame = appendix_b()
    sol = solve(frame.model, at=LOADED)
    xy0, xy1, elements = frame.nodes_xy(sol)
    prbm = solve(load_problem(PROBLEM), at={"dx": DX})
    return {"problem": frame.model.name, "dx": DX, "nodes": len(xy0), "elements": len(elements),
            "unknowns": len(frame.model.compiled.unknown_names), "outputs": sol.outputs,
            "prbm_Fx": prbm.outputs[OUTPUTS["F_x"][0]],
            "initial": xy0.tolist(), "deformed": xy1.tolist(), "connectivity": elements}


def figure_5_5(result):
    return plots.frame(np.array(result["initial"]), np.array(result["deformed"]), result["connectivity"],
                       title=f"Figure 5.5: the FE model of Appendix B, coupler point moved {result['dx']:g} µm in x",
                       unit="µm")


def _fmt(v, digits=3):
    if v is None:
        return "—"
    if abs(v) < 1e-12:          # a zero up to round-off
        return f"{0:.{digits}f}"
    if abs(v) < 1e-3:
        return f"{v:.3g}"
    return f"{v:.{digits}f}"


def _readme_5_1(r, pngs):
    cols = r["columns"]
    lines = []
    for key, label in (("F_x", "F_x (µN per unit)"), ("P_y", "P_y (µm per unit)")):
        t = r["thesis"][key]
        lines.append(f"| {label}, sensitivity | " + " | ".join(
            f"{_fmt(r[key]['sensitivity'][c])} / {_fmt(p)}" for c, p in zip(cols, t["sensitivity"])) + " |")
        lines.append(f"| {label}, % variance | " + " | ".join(
            f"{_fmt(r[key]['percent_variance'][c], 1)} / {_fmt(p, 1)}" for c, p in zip(cols, t["percent_variance"]))
            + " |")
    head = "| | " + " | ".join(cols) + " |\n|---|" + "---|" * len(cols)
    share = r["F_x"]["percent_variance"]["r1"]
    return f"""# Table 5.1: DLM sensitivities of force and position

`mechtol reproduce table5.1` — `problems/parallel_compliant.toml`: the pseudo-rigid-body model of
the partially compliant parallel mechanism with the kinematic loop (5.2)-(5.3), the nine
equilibrium equations (5.15)-(5.23) and the PRBM relations (5.24)-(5.27), 15 unknowns (5.28);
the coupler point moved {r['dx']:g} µm in x with θ2 held. Each cell: mechtol / thesis (— where the
thesis' text lost the value). Units: µm, MPa; sensitivities per µm, per MPa, per unit of γ and K_Θ.

{head}
{chr(10).join(lines)}

Every sensitivity agrees with the thesis to the printed three decimals (dF_x/dE = {r['F_x']['sensitivity']['E']:.3g},
the text's 3.46E-05). The percent variances use the sigmas of Table 3.1 (lengths 0.1 µm, thickness
w 0.06 µm, in-plane width h 0.05 µm, E 7143 MPa; γ and K_Θ exact).

**The percent variance of r1 does not follow.** With σ = 0.1 µm, r1 contributes {share:.2f} % of
the variance of F_x, not the thesis' 7.4 %; every other share is then a little larger than the
thesis' (E {r['F_x']['percent_variance']['E']:.1f} % against 47.9 %), and the thesis' shares are what
the stated sigmas give once r1 takes 7.4 % of the total. That needs σ(r1) ≈ {r['sigma_r1_for_thesis_share']:.2f} µm,
not 0.1 µm: the thesis appears to have used another sigma for r1 than it states.
"""


def _readme_5_2(r, pngs):
    rows = r["rows"]
    blocks = []
    for key, label in (("F_x", "F_x"), ("P_y", "P_y"), ("theta3", "θ3 (deg/µm)")):
        t = r["thesis"][key]
        lines = [f"## {label}", "", "| | DLM θ2 held | thesis DLM | FE exact | FE central (0.1 µm, 2000 MPa) | "
                 "FE central (0.001 µm, 1 MPa) | thesis FEA | DLM x prescribed |", "|---|---|---|---|---|---|---|---|"]
        for k, n in enumerate(rows):
            d = r[key]
            lines.append(f"| {n} | {_fmt(d['dlm'][n])} | {_fmt(t['dlm'][k], 2)} | {_fmt(d['fea_exact'][n])} | "
                         f"{_fmt(d['fea_central'][n])} | {_fmt(d['fea_central_fine'][n])} | {_fmt(t['fea'][k], 2)} | "
                         f"{_fmt(d['dlm_px_prescribed'][n])} |")
        blocks.append("\n".join(lines))
    f = r["F_x"]
    gap = {n: f["fea_exact"][n] - f["dlm"][n] for n in ("L2", "L4")}
    closed = {n: (f["dlm_px_prescribed"][n] - f["dlm"][n]) / gap[n] for n in ("L2", "L4")}
    cross = max(abs(f["fea_exact"][n] / f["dlm"][n] - 1) for n in ("w2", "h2", "w4", "h4", "E"))
    return f"""# Table 5.2: sensitivities by DLM and by FEA

`mechtol reproduce table5.2` — the PRBM problems `problems/parallel_compliant.toml` (θ2 held) and
`problems/parallel_compliant_px.toml` (the coupler point's x prescribed), and the nonlinear beam FE
model of Appendix B (`mechtol.compliant.fea`, {r['fe_unknowns']} unknowns: 50 corotational Euler-Bernoulli
elements per flexible link, 5 per rigid segment; the assembly load step, then the coupler point
moved {r['dx']:g} µm in x). The FE sensitivities come three ways: exactly (the DLM step S = C − D B⁻¹ A
on the FE residual, i.e. implicit differentiation of the converged equilibrium) and by central
differences with the thesis' two sets of steps.

![Figure 5.5](../fig5.5/fig5_5.png)

{(chr(10) * 2).join(blocks)}

The FE model reproduces the thesis' ANSYS column to its printed digits, and its exact sensitivities
agree with the central differences (with the fine steps to 1e-6 or better; with the coarse ones
the cubed section heights show their curvature in the fourth digit).

**What explains the gaps.** The cross-section and modulus sensitivities of F_x differ between PRBM
and FEA by at most {100 * cross:.1f} %: the pseudo-rigid-body spring law (γ K_Θ E I / L) itself. For L2
and L4 the gap is larger, and part of it is the boundary condition, not the model: the DLM holds θ2
while the FEA prescribes the coupler point's x. With x prescribed the PRBM gives
{f['dlm_px_prescribed']['L2']:.3f} and {f['dlm_px_prescribed']['L4']:.3f} (θ2 held: {f['dlm']['L2']:.3f}, {f['dlm']['L4']:.3f};
FE: {f['fea_exact']['L2']:.3f}, {f['fea_exact']['L4']:.3f}), closing {100 * closed['L2']:.0f} % and
{100 * closed['L4']:.0f} % of the gap; the rest is the pseudo-rigid-body model (the pivot at γL and
the constant spring law).
"""


def _readme_5_5(r, pngs):
    o = r["outputs"]
    return f"""# Figure 5.5: the FE model of the parallel mechanism

`mechtol reproduce fig5.5` — `mechtol.reproduce.chapter5.appendix_b()`: {r['nodes']} nodes,
{r['elements']} corotational beam elements, {r['unknowns']} unknowns, built from the ANSYS batch file of
Appendix B; shown undeformed and with the coupler point moved {r['dx']:g} µm in x (not magnified).
There the force holding the coupler point is F_x = {o['Fx']:.4f} µN (PRBM: {r['prbm_Fx']:.4f} µN).

![Figure 5.5]({pngs[0]})
"""


TARGETS = [
    Target("table5.1", "Table 5.1: DLM (PRBM) sensitivities of force and position", table5_1, _readme_5_1),
    Target("table5.2", "Table 5.2: sensitivities by DLM and by nonlinear FEA", table5_2, _readme_5_2),
    Target("fig5.5", "Figure 5.5: the FE model of the parallel mechanism", fig5_5, _readme_5_5,
           drawing("fig5_5", figure_5_5)),
]
