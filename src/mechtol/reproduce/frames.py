"""The project's own study of compliant frames in files (reproduce target ``frames``): the
fixed-guided flexure of problems/fixed_guided.toml, its force-deflection curve and root stress under
tolerances, beside an independent elastica.

The beam frame (40 corotational elements, mechtol.model.frame) is one more h(X, U; q) = 0 read
from the file's ``[frame]`` table, so at d = 20 um its force and root stress, their DLM sensitivities
to w, t and E and their Monte Carlo spread come from the same graph as for any mechanism. The
independent reference is the elastica of two cantilevers of L/2 each deflected d/2 at the inflection
point (mechtol.compliant.beams, elliptic integrals), and for the sensitivities the small-deflection
laws F = E t w^3 d / L^3 and sigma = 3 E w d / L^2 (F ~ E t w^3: dF/dw = 3F/w; sigma ~ E w, free of t).

Examples
--------
The elastica's force at d = 20 um, the reference the README sets the frame's beside:

>>> round(elastica(20.0)["force"], 2)
84.64
"""

from __future__ import annotations

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.dlm import sensitivity
from ..analysis.montecarlo import monte_carlo
from ..compliant.beams import end_deflected
from ..present import plots
from ..solver.assembly import solve, sweep
from .target import Target, load_problem

__all__ = ["frames_study", "elastica", "TARGETS"]

PROBLEM = "fixed_guided.toml"
AT = 20.0
SAMPLES = 20_000
SEED = 40
CHECK_POSITIONS = 5


def elastica(d: float, L: float = 500.0, w: float = 5.0, t: float = 25.0, E: float = 169000.0) -> dict:
    """The fixed-guided beam (free along its guided end) as two half cantilevers, exact: its force
    (uN) and root stress (MPa, M c / I with the root moment P a of each half) at deflection d (um)."""
    EI = E * t * w**3 / 12
    half = end_deflected(d / 2, L / 2, EI)
    return {"force": half.load, "root_stress": half.root_moment * (w / 2) / (t * w**3 / 12)}


def frames_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """At d = 20 um: the frame's force and root stress beside the elastica's, their DLM sensitivities
    beside the small-deflection laws', their RSS and Monte Carlo spread; over d: the force-deflection
    band and the stress margin's, checked by Monte Carlo."""
    model = load_problem(PROBLEM)
    c = model.compiled
    sol = solve(model, at={"d": AT})
    s = sensitivity(sol)
    mc = monte_carlo(sol, samples=samples, seed=seed)
    p = {n: model.parameters[n].nominal for n in ("L", "w", "t", "E")}
    ref = elastica(AT, **p)
    force, stress = -sol.outputs["tip.Ry"], sol.outputs["flexure.stress"]
    laws = {"force": {"w": 3 * force / p["w"], "t": force / p["t"], "E": force / p["E"]},
            "stress": {"w": stress / p["w"], "t": 0.0, "E": stress / p["E"]}}
    out = {"problem": model.name, "at": AT, "samples": samples, "seed": seed,
           "elements": sum(ln.elements for ln in model.frame.lines),
           "force": {"frame": force, "elastica": ref["force"], "linear": 12 * p["E"] * p["t"] * p["w"]**3 / 12 * AT / p["L"]**3},
           "root_stress": {"frame": stress, "at": sol.outputs["flexure.stress_at"], "elastica": ref["root_stress"]},
           "stiffness": -sol.outputs["k"], "margin": sol.outputs["flexure.margin"], "quantities": {}}
    for key, name, sign in (("force", "tip.Ry", -1.0), ("stress", "flexure.stress", 1.0)):
        i = mc.output_names.index(name)
        out["quantities"][key] = {
            "output": name, "unit": model.outputs[name].unit,
            "sensitivity": {n: sign * s.of(name)[n] for n in ("w", "t", "E")},
            "small_deflection_law": laws[key],
            "rss": float(s.rss[c.index("outputs", name)]), "mc_std": float(mc.std[i]),
            "contribution": {n: float(s.contribution[c.index("outputs", name), c.index("parameters", n)])
                             for n in ("w", "t", "E")}}
    out["mc_failed"] = dict(mc.failed)
    cycle = sweep(model, "d")
    bands = {}
    # not at d = 0, where nothing is loaded and every spread is 0
    picks = np.unique(np.linspace(1, len(cycle.values) - 1, CHECK_POSITIONS).round().astype(int))
    for k, name in enumerate(("tip.Ry", "flexure.margin")):
        band = error_band(cycle, outputs=(name,))
        check = check_band(band, picks, samples=samples // 4, seed=(seed, k))
        z = (check.normal_error - band.normal_error[picks]) / check.standard_error
        bands[name] = {"nominal": cycle.output(name).tolist(), "band": band.normal_error.tolist(),
                       "worst_case": band.worst_case_normal.tolist(), "unit": model.outputs[name].unit,
                       "mc_z": z.tolist()}
        out.setdefault("_checks", {})[name] = (check.values, check.normal_error, check.standard_error, check.samples)
    out["values"] = cycle.values.tolist()
    out["elastica_curve"] = [elastica(v, **p)["force"] if v > 0 else 0.0 for v in cycle.values]
    out["bands"] = bands
    out["_shape"] = model.frame.nodes_xy(sol)
    return out


def _figures(r) -> dict:
    x = np.array(r["values"])
    curves = [(name, np.array(b["nominal"]), np.array(b["band"]), np.array(b["worst_case"]), b["unit"],
               r["_checks"][name]) for name, b in r["bands"].items()]
    figures = {"bands.png": plots.value_bands(x, curves, title=f"{r['problem']}: over the deflection d",
                                              input_label="d (um)")}
    initial, moved, elements = r["_shape"]
    figures["shape.png"] = plots.frame(initial, moved, elements, equal=False, unit="um",
                                       title=f"{r['problem']} at d = {r['at']:g} um (y exaggerated)")
    return figures


def _readme(r, pngs) -> str:
    f, s = r["force"], r["root_stress"]
    rows = []
    for key, q in r["quantities"].items():
        for n in ("w", "t", "E"):
            rows.append(f"| {key} | {n} | {q['sensitivity'][n]:.5g} | {q['small_deflection_law'][n]:.5g} |")
    spread = "\n".join(f"| {key} | {q['rss']:.4g} {q['unit']} | {q['mc_std']:.4g} {q['unit']} | "
                       f"{100 * (q['mc_std'] / q['rss'] - 1):+.2f} % |" for key, q in r["quantities"].items())
    zmax = max(max(abs(z) for z in b["mc_z"]) for b in r["bands"].values())
    figures = "\n\n".join(f"![{p.removesuffix('.png')}]({p})" for p in pngs)
    return f"""# Frames: a fixed-guided flexure in a problem file

`mechtol reproduce frames` — the project's own study (issue 40). `problems/fixed_guided.toml`
describes a silicon flexure (L = 500 µm, w = 5 ± 0.1, t = 25 ± 0.5 µm, E = 169 ± 5 GPa, at 3σ) as a
`[frame]`: {r['elements']} corotational beam elements, the root fixed, the other end guided (held
from turning, free along the beam) and pushed across by d. Its force is the guided end's reaction
and its stress the largest |N|/A + |M|c/I over the beam's sections, outputs of the same graph as
any mechanism's.

## At d = {r['at']:g} µm, beside the elastica

| quantity | frame | elastica (two half cantilevers) | difference |
|---|---|---|---|
| force (µN) | {f['frame']:.7g} | {f['elastica']:.7g} | {100 * (f['frame'] / f['elastica'] - 1):+.4f} % |
| root stress (MPa) | {s['frame']:.7g} (at {s['at']:g} µm) | {s['elastica']:.7g} | {100 * (s['frame'] / s['elastica'] - 1):+.4f} % |

The small-deflection force 12 E I d / L³ is {f['linear']:.6g} µN; the stiffness dF/dd from the graph
{r['stiffness']:.5g} µN/µm; the stress margin to 1200 MPa {r['margin']:.5g} MPa.

Sensitivities (DLM, per unit of each parameter) beside the small-deflection laws' (F ∝ E t w³,
σ ∝ E w):

| quantity | parameter | DLM | small-deflection law |
|---|---|---|---|
{chr(10).join(rows)}

Spread, the RSS beside Monte Carlo through the nonlinear equations ({r['samples']:,} samples, seeded;
failed: {sum(r['mc_failed'].values())}):

| quantity | RSS σ | Monte Carlo σ | difference |
|---|---|---|---|
{spread}

## Over the deflection

The force-deflection curve (the guided end's reaction, tip.Ry = −F) and the stress margin with
their 3σ bands (DLM) and worst cases over d = 0 to 50 µm, each band checked by Monte Carlo at
{CHECK_POSITIONS} positions (largest |z| {zmax:.2f}).

{figures}
"""


TARGETS = [Target("frames", "Frames: a fixed-guided flexure in a file beside its elastica (the project's own)",
                  frames_study, _readme, _figures)]
