"""The project's own study of motion (reproduce target ``motion``): how manufacturing variation moves
the Fig. 4.1 coupler point's speed and acceleration over the crank cycle, beside its position.

problems/fourbar_fig41_motion.toml turns the crank at a steady 60 rpm; the speed and the
acceleration of P are time derivatives of the solution taken in the graph. Their 3-sigma bands over
the cycle come from the DLM along the sweep (one batched linearization), checked by Monte Carlo
through the nonlinear equations at some positions; which tolerances drive each is read from the
DLM's variance shares, the position's along the path normal.
"""

from __future__ import annotations

import numpy as np

from ..analysis.bands import check_band, error_band
from ..analysis.dlm import sensitivity_along
from ..present import plots
from ..solver.assembly import sweep
from .target import Target, load_problem

__all__ = ["motion_study", "TARGETS"]

PROBLEM = "fourbar_fig41_motion.toml"
CHECK_POSITIONS = 6
SAMPLES = 20_000
SEED = 27


def motion_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """The bands of P's position (normal error), speed and acceleration over the cycle, their Monte
    Carlo checks, and each one's variance shares by tolerance (at its worst position and over the cycle)."""
    model = load_problem(PROBLEM)
    cycle = sweep(model, "theta6")
    bands = {"position": error_band(cycle, outputs=("P.x", "P.y")), "speed": error_band(cycle, outputs=("speed",)),
             "acceleration": error_band(cycle, outputs=("accel",))}
    picks = np.unique(np.linspace(0, len(cycle.values) - 1, CHECK_POSITIONS).round().astype(int))
    sens = sensitivity_along(cycle)
    c = model.compiled
    toleranced = [n for n, p in model.parameters.items() if p.toleranced]
    cols = [c.index("parameters", n) for n in toleranced]
    sigma = c.sigma[cols] / c.x_scale[cols]
    out = {"problem": model.name, "crank_speed_rpm": model.inputs["theta6"].speed, "samples": samples,
           "seed": seed, "values": cycle.values.tolist(), "quantities": {}}
    for k, (name, band) in enumerate(bands.items()):
        check = check_band(band, picks, samples=samples, seed=(seed, k))
        if name == "position":
            rows = [(band.normal[j] @ s.S[[c.index("outputs", o) for o in band.outputs]][:, cols]) for j, s in
                    enumerate(sens)]
            nominal = None                      # a normal error has no value to be relative to
            unit = model.length_unit
        else:
            i = c.index("outputs", band.outputs[0])
            rows = [s.S[i, cols] for s in sens]
            nominal = cycle.output(band.outputs[0])
            unit = model.outputs[band.outputs[0]].unit
        shares = np.array([(r * sigma) ** 2 / max(np.sum((r * sigma) ** 2), 1e-300) for r in rows])
        worst = int(np.argmax(band.normal_error))
        z = (check.normal_error - band.normal_error[picks]) / check.standard_error
        q = {"outputs": list(band.outputs), "unit": unit, "band": band.normal_error.tolist(),
             "worst_case": band.worst_case_normal.tolist(), "largest": float(band.normal_error[worst]),
             "at": float(cycle.values[worst]), "smallest": float(band.normal_error.min()),
             "shares_at_largest": dict(zip(toleranced, shares[worst].tolist())),
             "shares_over_cycle": dict(zip(toleranced, shares.mean(axis=0).tolist())),
             "mc_check": {"values": check.values.tolist(), "band": check.normal_error.tolist(),
                          "standard_error": check.standard_error.tolist(), "z": z.tolist(),
                          "failed": check.failed}}
        if name != "position":
            q["nominal"] = nominal.tolist()
            q["relative_largest"] = float(np.max(band.normal_error / np.abs(nominal)))
            q["relative_at_largest"] = float(band.normal_error[worst] / abs(nominal[worst]))
        out["quantities"][name] = q
        out.setdefault("_checks", {})[name] = (check.values, check.normal_error, check.standard_error, check.samples)
    return out


_LABELS = {"position": "P's 3σ normal error", "speed": "P's speed, 3σ", "acceleration": "P's acceleration, 3σ"}


def _figures(r) -> dict:
    figures = {}
    for name, q in r["quantities"].items():
        figures[f"{name}.png"] = plots.band(
            np.array(r["values"]), np.array(q["band"]), n=3.0, check=r["_checks"][name],
            title=f"{r['problem']}: {_LABELS[name]} over the cycle", input_label="theta6 (deg)", unit=q["unit"],
            quantity="maximum normal error" if name == "position" else f"error of {q['outputs'][0]}",
            more=[("DLM worst case", np.array(r["values"]), np.array(q["worst_case"]),
                   {"color": "tab:gray", "ls": "--"})])
    return figures


def _top(shares: dict, k: int = 2) -> str:
    ranked = sorted(shares.items(), key=lambda kv: -kv[1])[:k]
    return ", ".join(f"{n} {100 * v:.0f} %" for n, v in ranked)


_HEADER = ("| quantity | 3σ band over the cycle | largest at θ6 | relative size there | largest shares there "
           "| shares over the cycle | largest \\|z\\| of the check |")


def _readme(r, pngs) -> str:
    qs = r["quantities"]
    rows = []
    for name, q in qs.items():
        rel = "" if name == "position" else f"{100 * q['relative_at_largest']:.2f} % of its value there"
        rows.append(f"| {name} | {q['smallest']:.4g} to {q['largest']:.4g} {q['unit']} | {q['at']:.4g}° | {rel} | "
                    f"{_top(q['shares_at_largest'])} | {_top(q['shares_over_cycle'])} | "
                    f"{max(abs(z) for z in q['mc_check']['z']):.2f} |")
    drivers = {name: max(q["shares_over_cycle"], key=q["shares_over_cycle"].get) for name, q in qs.items()}
    same = len(set(drivers.values())) == 1
    verdict = ("the same one, so tightening for a precise path also buys a precise motion" if same else
               "not the same ones, so tightening for a precise path does not buy a precise motion in proportion")
    zmax = max(max(abs(z) for z in q["mc_check"]["z"]) for q in qs.values())
    v = np.abs(np.array(qs["speed"]["nominal"]))
    band = np.array(qs["speed"]["band"])
    dips = [i for i in range(len(v)) if v[i] < v[i - 1] and v[i] < v[(i + 1) % len(v)]]   # the cycle is closed
    slow = "; ".join(f"{v[i]:.3g} cm/s at θ6 = {r['values'][i]:.4g}°, its error {band[i]:.2g} cm/s" for i in dips)
    figures = "\n\n".join(f"![{p.removesuffix('.png')}]({p})" for p in pngs)
    return f"""# Motion: the speed and acceleration of the Fig. 4.1 coupler point

`mechtol reproduce motion` — the project's own study (issue 27). `problems/fourbar_fig41_motion.toml`
turns the crank of the thesis' Figure 4.1 mechanism at a steady {r['crank_speed_rpm']:g} rpm; the velocity and the
acceleration of the coupler point P are time derivatives of the solution taken in the CasADi graph
(the loops differentiated, dt(h) = 0 and dt2(h) = 0, solve the unknowns' rates: exact, and every
method takes them). r1–r4 at ±0.03 cm (σ 0.01 cm) as in Chapter 4. The bands are the DLM's along
the cycle (100 positions, one batched linearization), checked by Monte Carlo through the nonlinear
equations ({r['samples']:,} samples at {len(qs['speed']['mc_check']['values'])} positions, seeded).

{_HEADER}
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

The position's band is the 3σ error normal to P's path (Figure 4.4); the speed's and the
acceleration's are the 3σ errors of the magnitudes |v_P| and |a_P|. Their shares are each
quantity's own DLM variance shares (the position's along the path normal). Over the cycle the
tolerance that drives the most variance is {drivers['position']} for the position, {drivers['speed']} for the speed and
{drivers['acceleration']} for the acceleration: {verdict}.
Every Monte Carlo check lies within {zmax:.2f} standard errors of its band.
The speed's band dips where P slows down ({slow}; against
{v.max():.3g} cm/s at its fastest): the speed's error is small with the speed there.

{figures}
"""


TARGETS = [Target("motion", "Motion: speed and acceleration bands of the Fig. 4.1 point (the project's own)",
                  motion_study, _readme, _figures)]
