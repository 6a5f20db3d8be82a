"""The project's own studies beyond the thesis: tolerance allocation (reproduce target ``allocation``).

Each study allocates the least-cost tolerances of a problem file's
``[allocation]`` against its ``[specs]``, sets the result beside the two
baselines, and checks it through the nonlinear equations.
"""

from __future__ import annotations

from ..analysis.allocation import allocate, verify
from ..analysis.bands import error_band
from ..present import plots
from ..present.records import baseline_record, check_record
from ..solver.assembly import sweep
from .target import Target, load_problem

__all__ = ["STUDIES", "allocation_studies", "TARGETS"]

#: (name, problem file, what it asks) of each study
STUDIES = (
    ("fourbar_r1_r4", "fourbar_fig41.toml",
     "r1..r4 so that the 3-sigma normal error of P's path stays within 0.05 cm over the whole crank cycle"),
    ("fourbar_all_ten", "fourbar_fig41_all10.toml",
     "all ten lengths, the same specification"),
    ("force_gauge", "force_gauge.toml",
     "the process sigmas of w, h and the deflection reading so that the 1-sigma force error at d = 20 um "
     "is within 5 % (55.45 uN)"),
    ("slider_crank", "slider_crank.toml",
     "r2, r3, e so that the slider is within +-0.1 mm of nominal (worst case) at every crank angle"),
)
#: re-allocations against limits tightened by the nonlinear check
ITERATIONS = 3
SAMPLES = 20_000
SEED = 6


def allocation_studies(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """Run every study: allocation, baselines, nonlinear verification. Returns the summary."""
    studies = []
    for name, problem, what in STUDIES:
        model = load_problem(problem)
        result = allocate(model, iterations=ITERATIONS, samples=samples, seed=seed)
        checked = verify(model, result, samples=samples, seed=seed + 1000)
        spec_name = next(iter(result.specs))
        spec = model.specs[spec_name]
        check = check_record(checked[spec_name])
        study = {
            "name": name, "problem": f"problems/{problem}", "asks": what,
            "spec": {"name": spec_name, "type": spec.kind, "output": spec.output, "point": spec.point,
                     "limit": spec.limit, "sigma_level": spec.sigma_level, "over": spec.over,
                     "achieved": result.specs[spec_name].achieved,
                     "effective_limit": result.effective_limits[spec_name]},
            "tolerances": result.tolerances,
            "declared_tolerances": result.declared.tolerances,
            "cost": result.cost,
            "declared_cost": result.declared.cost,
            "baseline_costs": result.baseline_costs,
            "baselines": {k: baseline_record(b) for k, b in result.baselines.items()},
            "iterations": result.iterations,
            "verification": check,
        }
        if spec.kind == "normal":
            declared = error_band(sweep(model.with_tolerances(result.declared.tolerances), spec.over),
                                  n=spec.sigma_level)
            allocated = error_band(sweep(model.with_tolerances(result.tolerances), spec.over), n=spec.sigma_level)
            study["_band"] = (declared.values, declared.normal_error, allocated.normal_error)
        studies.append(study)
    return {"studies": studies}


def _figure(study):
    values, declared, allocated = study["_band"]
    limit, effective = study["spec"]["limit"], study["spec"]["effective_limit"]
    series = [(f"declared tolerances (cost {study['declared_cost']:.3f})", values, declared, {"color": "0.5"}),
              (f"allocated tolerances (cost {study['cost']:.3f})", values, allocated, {"color": "tab:blue"}),
              ("specification", [values[0], values[-1]], [limit, limit], {"color": "tab:red", "ls": "--"})]
    if study["iterations"]:
        series.append((f"limit re-allocated for ({study['iterations']}× tightened by the nonlinear check)",
                       [values[0], values[-1]], [effective, effective], {"color": "tab:blue", "ls": ":"}))
    return plots.curves(series, title=f"Allocation, {study['name']}: 3σ normal error of P over the crank cycle",
                        xlabel="crank angle θ6 (deg)", ylabel="3σ maximum normal error (cm)")


def _row(s):
    b = s["baselines"]
    v = s["verification"]
    if v["method"] == "vertex enumeration":
        check = f"vertex enumeration: nonlinear worst case {v['nonlinear_worst']:.6g} ≤ {v['limit']:g}"
    else:
        lo, hi = v["interval"]
        check = (f"Monte Carlo ({v['samples']:,} per position): worst {100 * v['inside']:.3f} % within the limit "
                 f"(95 % CI {100 * lo:.3f}–{100 * hi:.3f} %), target {100 * v['target']:.3f} %")
    saving = ", ".join(f"{k.replace('_', ' ')} {b[k]['cost']:.4g} ({100 * b[k]['saving']:+.1f} % saved)"
                       if b[k]["feasible"] else f"{k}: infeasible" for k in ("scaled", "equal_contribution"))
    tols = ", ".join(f"{k} {v:.4g}" for k, v in s["tolerances"].items())
    return (f"| {s['name']} | {s['asks']} | {tols} | {s['cost']:.4g} | {saving} | {check}: "
            f"**{'passed' if v['passed'] else 'failed'}** |")


def _figures(result) -> dict:
    """The band of each study with a normal spec, declared against allocated tolerances: NAME.png."""
    return {f"{s['name']}.png": _figure(s) for s in result["studies"] if "_band" in s}


def _readme(result, pngs) -> str:
    figures = [f"![{png.removesuffix('.png')}]({png})" for png in pngs]
    rows = "\n".join(_row(s) for s in result["studies"])
    iterated = [s for s in result["studies"] if s["iterations"]]
    text = f"""# Tolerance allocation studies

`mechtol reproduce allocation` — least-cost tolerances under worst-case and statistical
specifications (`mechtol.analysis.allocation`), each beside two baselines (the declared tolerances scaled
by one common factor until the specification is met, and tolerances that make every parameter
contribute equally where it matters most) and checked through the nonlinear equations. Costs in
the relative units of each problem file's `[allocation]`.

| study | asks | allocated tolerances | cost | baselines | check through the nonlinear equations |
|---|---|---|---|---|---|
{rows}

The allocation rests on the DLM: the sensitivities are evaluated once per position, at the nominal
design, and held fixed. Where the nonlinear check found a limit exceeded, the study re-allocated
against a limit tightened by that ratio (up to {ITERATIONS} times; the baselines are held to the same
tightened limits): {', '.join(f"{s['name']} {s['iterations']}×, effective limit {s['spec']['effective_limit']:.5g}" for s in iterated) or 'none was needed'}.
In the four-bar with all ten lengths toleranced this matters most: the crank-loop lengths r5..r8
move P along its path only, so the linear model lets them go to their process limit, and their
second-order effect on the normal error is what the re-allocation pays for.

{chr(10).join(figures)}
"""
    return text


TARGETS = [Target("allocation", "Tolerance allocation studies (the project's own)", allocation_studies, _readme,
                  _figures)]
