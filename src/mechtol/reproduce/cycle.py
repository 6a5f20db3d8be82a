"""The project's own study of reliability over the whole motion (reproduce target ``cycle``): the share
of mechanisms that leave the band anywhere in the cycle, set beside the worst single position's.

Figure 4.4 answers "how large is the 3-sigma error at each crank angle"; a quality engineer asks
what share of the mechanisms built will, somewhere in the turn, move the point further than a limit.
For the thesis' Figure 4.1 mechanism (problems/fourbar_fig41.toml) at |e| <= 0.05 cm: Monte Carlo
with common samples through the nonlinear equations, the first-order (Gaussian-process) answers and
the worst position's, and the first-order answers at other limits; for contrast a crank pin on a
loosely located pivot (problems/crank_pivot.toml), whose error direction turns with the crank and
whose answers are known in closed form; and the tolerances allocated against a cycle spec
(problems/fourbar_fig41_cycle.toml), verified by the same Monte Carlo.
"""

from __future__ import annotations

import math


from ..analysis.allocation import allocate
from ..analysis.cycle import cycle_reliability
from ..present.records import cycle_record
from ..present.sweeps import cycle_figure
from ..solver.assembly import sweep
from .target import Target, load_problem

__all__ = ["cycle_study", "TARGETS"]

LIMIT = 0.05                     # cm: the Done means of issue 28
LIMITS = (0.03, 0.04, 0.05, 0.06)
SAMPLES = 100_000
SEED = 1
PIVOT_LIMIT = 0.25               # mm, 2.5 sigma of the pivot
ITERATIONS = 3


def cycle_study(samples: int = SAMPLES, seed: int = SEED) -> dict:
    """The Fig. 4.1 point's cycle probability every way at 0.05 cm, the first-order answers at other
    limits, the loose pivot's against its closed forms, and an allocation against a cycle spec."""
    from scipy import special
    fig41 = load_problem("fourbar_fig41.toml")
    cycle = sweep(fig41, "theta6")
    main = cycle_reliability(cycle, "P", limit=LIMIT, samples=samples, seed=seed)
    limits = {f"{eps:g}": cycle_record(cycle_reliability(cycle, "P", limit=eps, seed=seed)) for eps in LIMITS}
    for rec in limits.values():
        rec.pop("along")
    pivot_model = load_problem("crank_pivot.toml")
    pivot = cycle_reliability(sweep(pivot_model, "theta"), "P", limit=PIVOT_LIMIT, samples=samples, seed=seed)
    u = PIVOT_LIMIT / pivot_model.parameters["x0"].sigma
    closed = {"cycle": math.exp(-u * u / 2), "upcrossing": 1 - math.exp(-2 * math.exp(-u * u / 2)),
              "pointwise_max": float(2 * special.ndtr(-u))}
    spec_model = load_problem("fourbar_fig41_cycle.toml")
    alloc = allocate(spec_model, iterations=ITERATIONS, samples=samples, seed=seed)
    check = alloc.checks["cycle"]
    spec = spec_model.specs["cycle"]
    allocation = {"limit": spec.limit, "probability": spec.probability, "tolerances": alloc.tolerances,
                  "declared": alloc.declared.tolerances, "cost": alloc.cost, "declared_cost": alloc.declared.cost,
                  "baseline_costs": alloc.baseline_costs, "bound": alloc.specs["cycle"].achieved,
                  "asked": alloc.effective_limits["cycle"], "iterations": alloc.iterations,
                  "verified": alloc.verified, "unverified": alloc.unverified,
                  "check": {"samples": check.samples, "seed": check.seed, "probability": check.probability,
                            "interval": list(check.interval), "rejects": check.rejects, "passed": check.passed}}
    return {"problem": fig41.name, "limit": LIMIT, "samples": samples, "seed": seed,
            "fig41": cycle_record(main), "limits": limits,
            "pivot": {"problem": pivot_model.name, "limit": PIVOT_LIMIT, "closed_form": closed, **cycle_record(pivot)},
            "allocation": allocation,
            "_figures": {"fig41": (fig41, main), "pivot": (pivot_model, pivot)}}


def _figures(r) -> dict:
    return {f"cycle_{name}.png": cycle_figure(model, result) for name, (model, result) in r["_figures"].items()}


def _z(r) -> float:
    se = math.hypot(math.sqrt(max(r["monte_carlo"], 1 / r["samples"]) / r["samples"]), r["normal_standard_error"])
    return (r["monte_carlo"] - r["normal"]) / se


def _ppm(p) -> str:
    return f"{1e6 * p:,.0f}"


def _readme(r, pngs) -> str:
    f, p, a = r["fig41"], r["pivot"], r["allocation"]
    ratio = f["normal"] / f["pointwise_max"]
    rows = "\n".join(
        f"| {eps} cm | {_ppm(rec['pointwise_max'])} | {_ppm(rec['normal'])} ± {_ppm(rec['normal_standard_error'])} "
        f"| {rec['normal'] / rec['pointwise_max']:.3f} "
        f"| {_ppm(rec['upcrossing'])} | {_ppm(rec['upcrossing_bound'])} |" for eps, rec in r["limits"].items())
    lo, hi = f["monte_carlo_ci"]
    plo, phi = p["monte_carlo_ci"]
    c = p["closed_form"]
    alloc_rows = "\n".join(f"| {n} | {a['declared'][n]:.4g} | {t:.4g} |" for n, t in a["tolerances"].items())
    ch = a["check"]
    verdict = ("passes" if a["verified"] else f"does not pass ({a['unverified']})")
    again = ("The first allocation, at the bound the spec asks for, needed no re-allocation:" if not a["iterations"]
             else
             f"After {a['iterations']} re-allocation{'s' * (a['iterations'] > 1)} against a tightened bound "
             f"({a['asked']:.4g}),")
    figures = "\n\n".join(f"![{png.removesuffix('.png')}]({png})" for png in pngs)
    command = (f"`mechtol sweep problems/fourbar_fig41.toml --limit P={r['limit']:g} --samples {r['samples']} "
               f"--seed {r['seed']}`")
    refine = f["refinement"]
    main_rows = "\n".join([
        f"| Monte Carlo, {r['samples']:,} common samples through the nonlinear equations | {f['monte_carlo']:.5f} "
        f"(95 % CI {lo:.5f}–{hi:.5f}) | {_ppm(f['monte_carlo'])} | exact on the grid of {len(f['along']['values'])} "
        f"positions, refined between them ({refine['candidates']} samples solved there, {refine['added']} added) |",
        f"| first order (Gaussian process), directional simulation | {f['normal']:.5f} ± "
        f"{f['normal_standard_error']:.1g} | {_ppm(f['normal'])} | the linear model, exact on the fine grid |",
        f"| Rice's upcrossing rate | {f['upcrossing']:.5f} | {_ppm(f['upcrossing'])} | an approximation |",
        f"| first-order upper bound | {f['upcrossing_bound']:.5f} | {_ppm(f['upcrossing_bound'])} | the smallest "
        "single-position share plus the expected entries into the failure region |",
        f"| worst single position (θ6 = {f['worst_position']:.4g}°) | {f['pointwise_max']:.5f} | "
        f"{_ppm(f['pointwise_max'])} | a lower bound |"])
    pivot_rows = "\n".join([
        f"| Monte Carlo, {p['samples']:,} samples | {p['monte_carlo']:.5f} (95 % CI {plo:.5f}–{phi:.5f}) | "
        f"exp(−u²/2) = {c['cycle']:.5f} |",
        f"| first order | {p['normal']:.5f} | {c['cycle']:.5f} (short by the fine grid's 2.5° spacing: "
        f"{100 * (1 - p['normal'] / c['cycle']):.2f} %) |",
        f"| Rice's upcrossing rate | {p['upcrossing']:.5f} | 1 − exp(−2 exp(−u²/2)) = {c['upcrossing']:.5f} |",
        f"| worst single position | {p['pointwise_max']:.5f} | 2Φ(−u) = {c['pointwise_max']:.5f} |"])
    declared_ppm = _ppm(r["limits"][f"{a['limit']:g}"]["normal"])
    found = f"{ch['probability']:.5f} (95 % CI {ch['interval'][0]:.5f}–{ch['interval'][1]:.5f})"
    return f"""# Cycle: the share of mechanisms that leave the band anywhere in the cycle

`mechtol reproduce cycle` — the project's own study (issue 28). Figure 4.4's band answers, position by
position, how large the 3σ error is; this asks what share of the mechanisms built move the coupler point
P further than {r['limit']:g} cm from its path (along the path normal) **somewhere** in the crank's turn,
a first-passage probability, and sets it beside the worst single position's share, the Figure 4.4 view.
{command} prints the same.

## The thesis' Figure 4.1 mechanism, |e| ≤ {r['limit']:g} cm

| method | share | ppm | what it is |
|---|---|---|---|
{main_rows}

**How far apart the two questions are here: hardly at all.** The share that leaves the band anywhere is
{ratio:.3f} times the worst position's by the first-order model. The four link tolerances move P along
the path normal alike at every crank angle: a mechanism that is outside at one position is, nearly
always, outside at the worst one, so the failures of the positions nest. Monte Carlo through the
nonlinear equations agrees with the first-order answer within {abs(_z(f)):.1f} standard errors. Rice's
upcrossing approximation, {f['upcrossing']:.5f}, is *below* the worst single position's share, which
the cycle's can never be: the failing samples stay outside over long stretches of the turn and cross
the limit seldom, and on a closed cycle the approximation has no initial term to count them. The
first-order bound, which has one, is {f['upcrossing_bound'] / f['normal']:.3f} times the first-order answer.

The first-order answers at other limits (ppm; the cycle's with the standard error of its directional
simulation, which is all that puts a ratio below 1):

| limit | worst position | cycle (first order) | ratio | Rice | bound |
|---|---|---|---|---|---|
{rows}

## For contrast: a crank pin on a loosely located pivot

`problems/crank_pivot.toml`: the pivot's x0 and y0 normal (σ 0.1 mm), the crank exact. The error
along the path normal, dx0 cos θ + dy0 sin θ, **turns with the crank**: each position fails in other
samples, and the largest |e| over a turn is |(dx0, dy0)|, Rayleigh distributed. At |e| ≤ {p['limit']:g} mm:

| method | share | closed form |
|---|---|---|
{pivot_rows}

Here the cycle's share is {p['normal'] / p['pointwise_max']:.2f} times the worst position's, and Rice's
approximation is {p['upcrossing'] / p['normal']:.2f} times the truth: every sample that crosses +ε half a
turn later crosses −ε, the pairs the Poisson assumption counts twice. Which case a mechanism is, the
band cannot tell; the cycle probability can.

## Allocating against the whole cycle

`problems/fourbar_fig41_cycle.toml` asks that at most {a['probability']:g} of the mechanisms leave
|e| ≤ {a['limit']:g} cm anywhere in the turn (a `cycle` spec). The allocation holds the first-order bound
in the NLP and checks the tolerances by Monte Carlo with {ch['samples']:,} common samples (seed {ch['seed']}):

| parameter | declared | allocated |
|---|---|---|
{alloc_rows}

Cost {a['cost']:.4g} (the declared tolerances {a['declared_cost']:.4g}, which leave {declared_ppm} ppm
outside anywhere; the declared tolerances scaled to meet the spec {a['baseline_costs']['scaled']:.4g}, equal
contributions {a['baseline_costs']['equal_contribution']:.4g}). {again} Monte Carlo finds {found}
leaving the band: the allocation {verdict}.

{figures}
"""


TARGETS = [Target("cycle", "Cycle: the share of mechanisms that leave the band anywhere (the project's own)",
                  cycle_study, _readme, _figures)]
