"""Plain-data views of results: dictionaries of names to numbers, ready for JSON.

These are the shapes of ``mechtol ... --json`` (the CLI contract); values are
in declared units. A number that does not exist (the contribution to an output
with zero variance) is None, never NaN.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.cycle import FLOOR
from ..analysis.dlm import Sensitivity
from ..analysis.forces import effort_check
from ..analysis.precision import intervals, needed_for_fraction, needed_for_mean, needed_for_std
from ..solver.assembly import Solution

__all__ = ["lockup_record", "solution_record", "sensitivity_record", "monte_carlo_record", "comparison_record", "ellipsoid_record",
           "band_record", "cycle_record", "fits_record", "fit_record", "process_shares",
           "allocation_record", "spec_result_record", "baseline_record", "check_record",
           "rejects_record", "capability_record", "sobol_record", "design_record", "number"]


def number(x) -> float | None:
    """A float for JSON: None for NaN or infinity."""
    x = float(x)
    return x if math.isfinite(x) else None


def _row(names, values):
    return {n: number(v) for n, v in zip(names, np.asarray(values).tolist())}


def fit_record(f, tol: float | None = None) -> dict:
    """One distribution fitted to measurements (:class:`~mechtol.model.fits.Fit`): what was chosen and why."""
    return {"source": f.source, "family": f.family, "n": f.n,
            "params": None if f.family == "empirical" else [number(v) for v in f.params],
            "mean": number(f.mean), "std": number(f.std), "skewness": number(f.skewness),
            "kurtosis": number(f.kurtosis), "aic": {k: None if v is None else number(v) for k, v in f.criteria.items()},
            "p_value": None if f.p_value is None else number(f.p_value), "reason": f.reason,
            **({} if tol is None else {"tol": number(tol)})}


def fits_record(model) -> dict:
    """``"fits"`` of every command's JSON for a problem with parameters fitted to measurements."""
    return {p.name: fit_record(p.fit, p.tol) for p in model.parameters.values() if p.fit is not None}


def solution_record(solution: Solution) -> dict:
    """``{"problem", "at", "unknowns", "outputs"}`` of a solved position; with forces, also
    ``"effort_check"``: each effort from the equilibrium and by virtual work (mechtol.effort_check)."""
    record = {
        "problem": solution.model.name,
        "at": {k: number(v) for k, v in solution.at.items()},
        "unknowns": {k: number(v) for k, v in solution.unknowns.items()},
        "outputs": {k: number(v) for k, v in solution.outputs.items()},
    }
    if solution.model.statics is not None:
        record["effort_check"] = {e.name: {"unit": e.unit, "equilibrium": number(e.equilibrium),
                                           "virtual_work": number(e.virtual_work), "difference": number(e.difference),
                                           "agrees": e.agrees} for e in effort_check(solution)}
    return record


def sensitivity_record(sens: Sensitivity, offsets: dict | None = None) -> dict:
    """Sensitivities and first-order stack-ups of every output (DLM, Section 4.3).

    A joint clearance or a position zone (a block) has two sensitivity columns, ``NAME.x`` and
    ``NAME.y``, and one contribution entry, ``NAME``. ``offsets``: a model's shared process offsets
    (``Model.offset_of``, parameter -> (offset, level, dimension)); then
    ``"contribution_by_process"`` sums the shares by offset, by level, and of the dimensions' own.
    """
    names, share = sens.sources, sens.source_contribution
    extra = {"contribution_by_process": process_shares(names, share, sens.output_names, offsets)} if offsets else {}
    return {**extra,
        "sensitivity": {o: _row(sens.parameter_names, sens.S[i]) for i, o in enumerate(sens.output_names)},
        "worst_case": _row(sens.output_names, sens.worst_case),
        "rss": _row(sens.output_names, sens.rss),
        "covariance": {"names": list(sens.output_names),
                       "matrix": [[number(v) for v in row] for row in sens.covariance.tolist()]},
        "contribution": {o: _row(names, share[i]) for i, o in enumerate(sens.output_names)},
        **({"contribution_correlated": {
            o: _row([f"{sens.parameter_names[j]}*{sens.parameter_names[k]}" for j, k in sens.correlated_pairs],
                    sens.correlation_contribution[i]) for i, o in enumerate(sens.output_names)}}
           if sens.correlated_pairs else {}),
    }


def process_shares(names, share, outputs, offsets: dict) -> dict:
    """{output: {"offsets": {offset: share}, "levels": {level: share}, "dimensions": {name: share}}}: each
    source's variance share summed over the parameters of each shared process offset, of each level, and
    the rest (the dimensions' own variation)."""
    out = {}
    for i, o in enumerate(outputs):
        by = {"offsets": {}, "levels": {}, "dimensions": {}}
        for name, v in zip(names, share[i]):
            v = 0.0 if not math.isfinite(v) else float(v)
            if name in offsets:
                offset, level, _ = offsets[name]
                by["offsets"][offset] = by["offsets"].get(offset, 0.0) + v
                by["levels"][level] = by["levels"].get(level, 0.0) + v
            else:
                by["dimensions"][name] = v
        out[o] = by
    return out


def _key(n: float) -> str:
    """A sigma level as a JSON key: 3.0 -> "3", 4.5 -> "4.5"."""
    return f"{n:g}"


def monte_carlo_record(mc) -> dict:
    """``{"samples", "solved", "failed", "recovered", "seed", "mean", "std", "inside", "expected",
    "no_assembly", "sampling", "skewness", "kurtosis", "intervals", "samples_for"}``;
    ``no_assembly`` is None when every sample assembled, else where the failed ones lie
    (:attr:`mechtol.analysis.montecarlo.MonteCarlo.no_assembly`); ``intervals`` the 95 % intervals of
    each output's mean, std, skewness and kurtosis, ``samples_for`` the samples its std to 1 % and
    its mean to 1 % of its std would need (:mod:`mechtol.analysis.precision`)."""
    return {
        "samples": mc.samples,
        "solved": mc.solved,
        "failed": dict(mc.failed),
        "recovered": dict(mc.recovered),
        "seed": mc.seed if isinstance(mc.seed, int) else list(mc.seed),
        "mean": _row(mc.output_names, mc.mean),
        "std": _row(mc.output_names, mc.std),
        "ellipse_outputs": list(mc.ellipse_outputs),
        "inside": {_key(n): [number(v) for v in triple] for n, triple in mc.inside.items()},
        "expected": {_key(n): number(p) for n, p in mc.expected.items()},
        "no_assembly": mc.no_assembly,
        "sampling": mc.sampling,
        "skewness": _row(mc.output_names, mc.skewness),
        "kurtosis": _row(mc.output_names, mc.kurtosis),
        "intervals": {o: {k: (list(v) if k == "assumed" else [number(x) for x in v]) for k, v in ci.items()}
                      for o, ci in intervals(mc).items()},
        "samples_for": {o: {"std_1pct": needed_for_std(0.01, float(b2)) if math.isfinite(b2) else None,
                            "mean_1pct_of_std": needed_for_mean(0.01)}
                        for o, b2 in zip(mc.output_names, mc.kurtosis)},
    }


def comparison_record(result) -> dict:
    """The ``mechtol analyze --json`` object: the foundation's keys plus every method's."""
    record = {**solution_record(result.solution), **sensitivity_record(result.sensitivity, result.model.offset_of)}
    if fits_record(result.model):
        record["fits"] = fits_record(result.model)
    if result.ideal is not None:      # force-closed clearances: the nominal as built against the ideal
        record["clearance"] = {"ideal": _row(result.ideal.outputs, result.ideal.outputs.values()),
                               "shift": _row(result.shift, result.shift.values())}
    v = result.vertices
    record["vertex"] = None if v is None else {
        o: [number(lo), number(hi)] for o, lo, hi in zip(v.output_names, v.low, v.high)}
    if v is not None:
        record["vertex_failed"] = dict(v.failed)
    o = result.optimum
    record["optimize"] = None if o is None else {
        "objective": o.objective,
        "max_magnitude": number(o.magnitude),
        "deviation": _row(o.output_names, o.deviation),
        "parameters": {k: number(x) for k, x in o.parameters.items()},
        "at_vertex": o.at_vertex,
        "status": o.status,
    }
    e = result.ellipse
    record["ellipse"] = None if e is None else {
        "outputs": list(e.names), "sigma1": number(e.sigma1), "sigma2": number(e.sigma2),
        "theta_R_deg": number(math.degrees(e.theta_R))}
    if result.ellipsoid is not None:
        record["ellipsoid"] = ellipsoid_record(result.ellipsoid, result.levels)
    record["mc"] = None if result.mc is None else monte_carlo_record(result.mc)
    if result.rejects:
        record["rejects"] = {name: rejects_record(r) for name, r in result.rejects.items()}
    if result.capability:
        record["capability"] = {name: capability_record(c) for name, c in result.capability.items()}
    if result.sobol is not None:
        record.update(sobol_record(result.sobol))
    mf = result.model_form
    if mf is not None:
        record["model_form"] = {
            "bounds": {k: list(v) for k, v in mf.bounds.items()},
            "outputs": {o: {"sensitivity": _row(mf.constants, mf.sensitivity[i]), "band": number(mf.band[i]),
                            "sigma": number(mf.sigma[i]), "fab_sigma": number(mf.fab_sigma[i]),
                            "ratio": number(mf.ratio[i])} for i, o in enumerate(mf.output_names)}}
    record["timing_s"] = {k: number(t) for k, t in result.timing_s.items()}
    record["skipped"] = dict(result.skipped)
    return record


def ellipsoid_record(e, levels=(3.0,)) -> dict:
    """A spatial point's error ellipsoid: principal sigmas (largest first), their axes (unit
    vectors, one per sigma) and the normal model's yield inside each n-sigma ellipsoid
    (chi-square, 3 degrees of freedom)."""
    return {"outputs": list(e.names), "sigmas": [number(v) for v in e.sigmas],
            "axes": [[number(v) for v in axis] for axis in e.axes.T],
            "yields": {_key(n): number(e.yield_(n)) for n in sorted({1.0, 2.0, 3.0, *levels})}}


def band_record(band, check=None) -> dict:
    """``mechtol sweep --json``: the path, its n-sigma maximum normal error and the worst case of its
    normal deviation (the DLM's, with any clearances: the mobility band) at each position."""
    record = {
        "problem": band.sweep.model.name,
        "input": band.input,
        "values": [number(v) for v in band.values],
        "outputs": list(band.outputs),
        "n": band.n,
        "path": {o: [number(v) for v in band.path[:, k]] for k, o in enumerate(band.outputs)},
        "max_normal_error": [number(v) for v in band.normal_error],
        "worst_case_normal_error": [number(v) for v in band.worst_case_normal],
        "stopped": list(band.stopped),
    }
    if check is not None:
        record["mc_check"] = {
            "values": [number(v) for v in check.values],
            "max_normal_error": [number(v) for v in check.normal_error],
            "standard_error": [number(v) for v in check.standard_error],
            "samples": check.samples,
            "failed": check.failed,
        }
    return record


def cycle_forces_record(f) -> dict:
    """Forces over a sweep (mechtol.cycle_forces): efforts' peaks and RMS, joint forces' peaks, shaking."""
    def clean(d):
        return None if d is None else {k: number(v) for k, v in d.items()}

    return {"input": f.input, "efforts": {k: clean(v) for k, v in f.efforts.items()},
            "joints": {k: clean(v) for k, v in f.joints.items()}, "shaking": clean(f.shaking)}


def lockup_record(r) -> dict:
    """``mechtol sweep --samples N --json``'s ``"lockup"``: the share of builds that cannot run the whole
    sweep (fractions), by Monte Carlo with its 95 % interval and to first order (None where the
    mechanism is not a chain of dyads: the notes say why), and where most of them cannot assemble."""
    return {
        "monte_carlo": number(r.monte_carlo), "monte_carlo_ci": [number(v) for v in r.monte_carlo_ci],
        "first_order": None if r.first_order is None else number(r.first_order),
        "worst_position": None if r.worst_position is None else number(r.worst_position),
        "notes": list(r.notes),
        "samples": r.samples, "seed": r.seed, "locked": r.locked, "counts": dict(r.counts),
        "slack": None if r.slack is None else number(r.slack),
        "slack_position": None if r.slack_position is None else number(r.slack_position),
        "slack_sigma": None if r.slack_sigma is None else number(r.slack_sigma),
        "closure": r.closure, "positions": int(len(r.positions)), "refined_positions": r.refined,
    }


def cycle_record(r) -> dict:
    """``mechtol sweep --limit NAME=EPS --json``'s ``"cycle": {NAME: ...}``: the share of mechanisms that
    leave the band somewhere along the sweep (fractions), each method's, with what each one is, and the
    first-order and Monte Carlo shares along the sweep's positions."""
    k = np.arange(0, len(r.values), 2)
    # the first-order probabilities: below FLOOR, null with "below": {method: FLOOR}, not round-off's digits
    first = {key: getattr(r, key) for key in ("normal", "upcrossing", "upcrossing_bound", "pointwise_max")}
    below = {key: FLOOR for key, p in first.items() if p < FLOOR}
    first = {key: None if key in below else number(p) for key, p in first.items()}
    record = {
        "limit": number(r.limit) if r.limit is not None else None,
        "lsl": None if r.deviation else number(r.lower), "usl": None if r.deviation else number(r.upper),
        "input": r.input, "closed": r.closed,
        "monte_carlo": None if r.monte_carlo is None else number(r.monte_carlo),
        "monte_carlo_ci": None if r.monte_carlo_ci is None else [number(v) for v in r.monte_carlo_ci],
        "normal": first["normal"], "normal_standard_error": number(r.normal_standard_error),
        "upcrossing": first["upcrossing"], "upcrossing_bound": first["upcrossing_bound"],
        "pointwise_max": first["pointwise_max"], "worst_position": number(r.worst_position),
        "samples": r.samples, "seed": r.seed if r.samples else None, "directions": r.directions,
        "rejects": r.rejects, "refinement": r.refinement, "methods": dict(r.METHODS), "notes": list(r.notes),
        "along": {"values": [number(v) for v in r.values[k]], "pointwise": [number(v) for v in r.pointwise[k]],
                  "sigma": [number(v) for v in r.sigma[k]]},
    }
    if below:
        record["below"] = below
    if r.normal_unclipped is not None:
        record["normal_unclipped"] = number(r.normal_unclipped)
    if r.monte_carlo_pointwise is not None:
        record["along"]["monte_carlo_pointwise"] = [number(v) for v in r.monte_carlo_pointwise]
        record["along"]["monte_carlo_first_passage"] = [number(v) for v in r.monte_carlo_first_passage]
    return record


def allocation_record(allocation, verification=None) -> dict:
    """``mechtol allocate --json``: the allocated tolerances, costs, specs, baselines and checks."""
    record = {
        "tolerances": {k: number(v) for k, v in allocation.tolerances.items()},
        "cost": number(allocation.cost),
        "costs": {k: number(v) for k, v in allocation.costs.items()},
        "specs": {k: spec_result_record(s) for k, s in allocation.specs.items()},
        "effective_limits": {k: number(v) for k, v in allocation.effective_limits.items()},
        "iterations": allocation.iterations,
        "verified": allocation.verified,
        "unverified": allocation.unverified,
        "notes": list(allocation.notes),
        "status": allocation.status,
        "declared": {"tolerances": allocation.declared.tolerances, "cost": allocation.declared.cost,
                     "specs": {k: spec_result_record(s) for k, s in allocation.declared.specs.items()}},
        "baseline_costs": {k: (None if v is None else number(v)) for k, v in allocation.baseline_costs.items()},
        "baselines": {k: baseline_record(b) for k, b in allocation.baselines.items()},
    }
    if verification is not None:
        record["verification"] = {k: check_record(v) for k, v in verification.items()}
    return record


def spec_result_record(s) -> dict:
    """``{"type", "limit", "achieved", "met", "where"}`` of one spec."""
    return {"type": s.kind, "limit": s.limit, "achieved": s.achieved, "met": s.met, "where": s.where}


def baseline_record(b) -> dict:
    """``{"feasible": true, "factor", "tolerances", "cost", "saving"}``, or ``{"feasible": false, "why"}``."""
    if not b.feasible:
        return {"feasible": False, "why": b.why}
    return {"feasible": True, "factor": b.factor, "tolerances": b.tolerances, "cost": b.cost, "saving": b.saving}


def check_record(v) -> dict:
    """One spec's check through the nonlinear equations (:func:`mechtol.analysis.allocation.verify`)."""
    if v.method == "vertex enumeration":
        return {"method": v.method, "limit": v.limit, "nonlinear_worst": v.nonlinear_worst, "passed": v.passed,
                "positions": v.positions}
    if v.method == "Monte Carlo over the cycle":
        return {"method": v.method, "samples": v.samples, "seed": v.seed, "target": v.target, "limit": v.limit,
                "probability": number(v.probability), "interval": [number(x) for x in v.interval],
                "rejects": v.rejects, "passed": v.passed}
    return {"method": v.method, "samples": v.samples, "seed": v.seed, "target": v.target, "limit": v.limit,
            "worst_position": v.worst_position, "inside": v.inside, "interval": list(v.interval),
            "passed": v.passed,
            "positions": [{"at": r.at, "inside": r.inside, "low": r.low, "high": r.high, "failed": r.failed}
                          for r in v.positions]}


def _ppm(p):
    return None if p is None else number(1e6 * p)


def rejects_record(r) -> dict:
    """``{"first_order": ppm, "second_order": ppm, "mc": [ppm, lo, hi], "form": ppm, "sorm": ppm, ...}``:
    every design point in ``form_points`` (FORM's and SORM's probabilities in ppm), and each method
    Monte Carlo contradicts in ``disagreements``."""
    return {
        "lsl": r.lsl, "usl": r.usl,
        "first_order": number(r.first_order),
        "second_order": None if r.second_order is None else number(r.second_order),
        "mc": None if r.mc is None else [number(v) for v in r.mc],
        "form": None if r.form is None else number(r.form),
        "sorm": None if r.sorm is None else number(r.sorm),
        "form_points": [{"limit": p.limit, "side": p.side, "beta": number(p.beta),
                         "probability": number(p.probability), "parameters": p.parameters,
                         "breitung": _ppm(p.breitung), "hohenbichler": _ppm(p.hohenbichler), "tvedt": _ppm(p.tvedt),
                         "curvatures": None if p.curvatures is None else [number(k) for k in p.curvatures]}
                        for p in r.form_points],
        "disagreements": [{k: (number(v) if isinstance(v, float) else v) for k, v in d.items()}
                          for d in r.disagreements],
        "saddles": [{**s, "beta": number(s["beta"])} for s in r.saddles],
        "notes": list(r.notes),
        "fitted": None if r.fitted is None else number(r.fitted),
        "fitted_family": r.fitted_family,
        # the Monte Carlo samples its reject rate to 10 % of itself would need (mechtol.analysis.precision)
        "samples_for_10pct": None if r.mc is None else needed_for_fraction(0.1, r.mc[0] / 1e6),
    }


def sobol_record(si) -> dict:
    """``{"sobol": {output: {source: {"first", "total", "first_ci", "total_ci", "dlm"}}}, "sobol_run":
    {...}}``: the indices, each beside the source's first-order DLM share, and how they were had."""
    return {
        "sobol": {o: {src: {"first": number(si.first[i, j]), "total": number(si.total[i, j]),
                            "first_ci": [number(v) for v in si.first_ci[i, j]],
                            "total_ci": [number(v) for v in si.total_ci[i, j]], "dlm": number(si.dlm[i, j])}
                      for j, src in enumerate(si.sources)} for i, o in enumerate(si.output_names)},
        "sobol_run": {"samples": si.samples, "evaluations": si.evaluations, "failed": dict(si.failed),
                      "dropped": si.dropped, "seed": si.seed, "confidence": si.confidence,
                      "replicates": si.replicates,
                      "disagreement": _row(si.output_names, si.disagreement), "flagged": list(si.flagged),
                      "dlm_missing": list(si.dlm_missing)},
    }


def capability_record(cap) -> dict:
    """One output's capability: the first-order ``cp``, ``cpk``, ``pp``, ``ppk`` at the top, the
    Monte Carlo ``skewness`` and ``kurtosis``, each method's in ``method`` and the Johnson fit."""
    def clean(d):
        return {k: (clean(v) if isinstance(v, dict) else [number(x) for x in v] if isinstance(v, list)
                    else v if isinstance(v, str) or v is None else number(v)) for k, v in d.items()
                if not k.startswith("_")}
    return {"lsl": cap.lsl, "usl": cap.usl, "cp": None if cap.cp is None else number(cap.cp),
            "cpk": None if cap.cpk is None else number(cap.cpk), "pp": None if cap.pp is None else number(cap.pp),
            "ppk": None if cap.ppk is None else number(cap.ppk),
            "skewness": None if cap.skewness is None else number(cap.skewness),
            "kurtosis": None if cap.kurtosis is None else number(cap.kurtosis),
            "method": clean(cap.methods), "fitted": None if cap.fitted is None else clean(cap.fitted)}


def design_record(d) -> dict:
    """``mechtol design --json``'s "design": the variables before and after, the objective before
    and after (the NLP's linear model), the constraints verified on the solved mechanism, IPOPT's
    status, the starts, the allocated tolerances (with objective allocation_cost) and the new
    design's band and its Monte Carlo check."""
    v = d.verification
    return {
        "variables": {k: {"before": number(x["before"]), "after": number(x["after"]), "bounds": x["bounds"]}
                      for k, x in d.variables.items()},
        "objective": {"kind": d.objective["kind"], "before": number(d.objective["before"]),
                      "after": number(d.objective["after"])},
        "constraints": d.constraints,
        "status": d.status,
        "starts": [{"status": s, "objective": None if o is None else number(o)} for s, o in d.starts],
        "tolerances": {k: number(t) for k, t in d.tolerances.items()},
        "verification": {"max_normal_error": number(v["max_normal_error"]),
                         "mean_normal_error": number(v["mean_normal_error"]), "mc_check": v["mc_check"]},
    }
