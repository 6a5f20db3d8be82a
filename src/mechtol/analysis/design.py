"""Design for precision: choose the nominal dimensions, not only the tolerances.

Thesis recommendation 2, the DLM with mechanism synthesis. The sensitivities depend on the
nominal dimensions, so an error can often be removed for nothing by moving the design. One NLP
on the mechanism's own graph, solved by IPOPT, holds every position of the sweep at once (the
simultaneous approach): its variables are the design variables d (parameters whose nominal may
move, within bounds), the unknowns U_k at every position k, and an epigraph level t; its
constraints are h(X(d), U_k, q_k) = 0 at every position; the objective is built from the DLM at
each position, S_k = C - D B^-1 A and the path's tangent dP/dq = G_q - D B^-1 H_q, all of them
CasADi expressions of (d, U_k), so IPOPT gets exact first and second derivatives through them:

- ``max_normal_error``: minimise t subject to n sqrt(u_k^T S_k Sigma S_k^T u_k) <= t at every
  position, u_k the path's unit normal: the largest n-sigma normal error over the cycle;
- ``mean_normal_error``: its mean over the positions;
- ``allocation_cost``: design and tolerance allocation together: the tolerances of
  ``[allocation]`` are variables too, the objective their cost, and every ``normal`` or
  ``statistical`` spec of ``[specs]`` a constraint at every position (as :mod:`mechtol.analysis.allocation`
  writes them).

The mechanism must still do its job: a point's path passes within ``within`` of its current path
at the positions ``at`` (|P_k(d) - P_k(today)| <= within), and the mechanism keeps away from its
toggles, det B_k(d) >= margin det B_k(today) at every position (B = dh/dU of the positions; today's
sign kept).
Several starts (today's design, and seeded points of the box) are tried and the best converged
optimum kept; IPOPT's status is checked. The answer is then verified through the nonlinear
equations: the new design is swept by continuation, its band recomputed, its path constraints
evaluated on the solved mechanism, and the band checked by Monte Carlo at some positions.

The ``[design]`` table of a problem file declares it (``docs/problem-format.md``).
"""

from __future__ import annotations

import dataclasses
import logging
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi
import numpy as np

from .. import solver_options
from ..errors import ArgumentError, MechtolError, ProblemError, SolveError
from ..model.declarations import DESIGN_OBJECTIVES, DesignSpec
from ..model.model import Model
from ..solver.assembly import solve, sweep
from ..solver.sampling import seed_sequence
from ..tables import summarized
from .allocation import _ratios
from .bands import check_band, error_band

__all__ = ["DesignSpec", "Design", "design", "with_nominals", "write_nominals", "OBJECTIVES"]

logger = logging.getLogger(__name__)

OBJECTIVES = DESIGN_OBJECTIVES


@summarized
@dataclass(frozen=True)
class Design:
    """The result of :func:`design` (declared units).

    ``variables``: name -> {"before", "after", "bounds"}; ``objective``: {"before", "after"} of
    the NLP (the linear model); ``constraints``: the path's largest deviation and the toggle
    margin, on the NLP and ``verified`` through the solved mechanism; ``status``: IPOPT's of the
    best start; ``starts``: (status, objective) of each; ``tolerances``: the allocated
    tolerances (allocation_cost only); ``verification``: the band of the new design by
    continuation and its Monte Carlo check.
    """

    spec: DesignSpec
    variables: dict
    objective: dict
    constraints: dict
    status: str
    starts: list
    tolerances: dict = field(default_factory=dict)
    verification: dict = field(default_factory=dict)

    @property
    def values(self) -> dict[str, float]:
        return {k: v["after"] for k, v in self.variables.items()}


def with_nominals(model: Model, values: Mapping[str, float], *, name: str | None = None) -> Model:
    """A copy of ``model`` with other nominal values (declared units), everything else its own."""
    new = model.copy(name=name)
    for k, v in values.items():
        if k not in new.parameters:
            raise ProblemError(f"'{k}' is not a declared parameter")
        new.parameters[k] = dataclasses.replace(new.parameters[k], nominal=float(v))
    return new


def write_nominals(text: str, values: Mapping[str, float]) -> str:
    """The problem file ``text`` with the nominal values of ``values`` written in place, comments kept.

    The lines changed are its [parameters] lines ``name = number`` or ``name = { nominal = number }``
    (other keys of the table kept)."""
    lines, section, done = text.splitlines(keepends=True), None, set()
    for k, line in enumerate(lines):
        head = re.match(r"\s*\[([^\]]+)\]", line)
        if head:
            section = head.group(1).strip()
            continue
        if section != "parameters":
            continue
        m = re.match(r"(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)(.*)$", line.rstrip("\n"))
        if not m or m.group(2) not in values:
            continue
        name, rest, value = m.group(2), m.group(4), repr(round(float(values[m.group(2)]), 10))
        if rest.lstrip().startswith("{"):
            rest, n = re.subn(r"(nominal\s*=\s*)[-+0-9.eE]+", lambda g: g.group(1) + value, rest, count=1)
        else:
            rest, n = re.subn(r"^[-+0-9.eE]+", value, rest.lstrip(), count=1)
        if n:
            lines[k] = f"{m.group(1)}{name}{m.group(3)}{rest}" + ("\n" if line.endswith("\n") else "")
            done.add(name)
    missing = set(values) - done
    if missing:
        raise ProblemError(f"cannot find the [parameters] line of {', '.join(sorted(missing))} to write")
    return "".join(lines)


def _check(model: Model, spec: DesignSpec) -> tuple[str, tuple[str, ...]]:
    if spec.objective not in OBJECTIVES:
        raise ArgumentError(f"unknown design objective {spec.objective!r} (one of {', '.join(OBJECTIVES)})")
    over, point = model.check_design(spec)
    return over, model.outputs[point].components


class _NLP:
    """The simultaneous NLP over the design, every position's unknowns and the epigraph level."""

    def __init__(self, model: Model, spec: DesignSpec, over: str, comps, q_sweep, q_path, ref):
        c = model.compiled
        self.model, self.spec, self.c = model, spec, c
        names = list(spec.variables)
        self.idx = [c.index("parameters", n) for n in names]
        alloc = spec.objective == "allocation_cost"
        self.tol_names = tuple(model.costs) if alloc else ()
        d = casadi.SX.sym("d", len(names))
        t_tol = casadi.SX.sym("t", len(self.tol_names))
        X = casadi.SX(c.nominal)
        for j, k in enumerate(self.idx):
            X[k] = d[j] * c.x_scale[k]
        k_in = c.index("inputs", over)
        point = [c.index("outputs", o) for o in comps]
        n_u = c.U.shape[0]
        Us, g, lbg, ubg = [], [], [], []
        errors, allocation_rows = [], []
        Sigma = casadi.DM(c.parameter_covariance)
        for k, q in enumerate(q_sweep):
            U = casadi.SX.sym(f"U{k}", n_u)
            Us.append(U)
            h, y, A, B, C, D, Hq, Gq, _ = c.linearization(X, U, q)
            g.append(h)
            lbg += [0.0] * n_u
            ubg += [0.0] * n_u
            S = C - casadi.mtimes(D, casadi.solve(B, A))
            tangent = (Gq - casadi.mtimes(D, casadi.solve(B, Hq)))[point, k_in]
            u = casadi.vertcat(-tangent[1], tangent[0]) / casadi.norm_2(tangent)
            row = casadi.mtimes(u.T, S[point, :])
            if alloc:
                allocation_rows.append(row)
            else:
                errors.append(spec.sigma_level * casadi.sqrt(casadi.mtimes(casadi.mtimes(row, Sigma), row.T)))
            # the assembly's sense: the motion's closures only (a force system has no assembly to keep)
            g.append(casadi.det(B[:c.n_positions, :c.n_positions]) / ref["det"][k])
            lbg.append(spec.margin)
            ubg.append(casadi.inf)
        for k, q in enumerate(q_path):
            U = casadi.SX.sym(f"V{k}", n_u)
            Us.append(U)
            g.append(c.residual(X, U, q))
            lbg += [0.0] * n_u
            ubg += [0.0] * n_u
            P = c.output(X, U, q)[point]
            dev = P - casadi.DM(ref["path"][k])
            g.append(casadi.dot(dev, dev))
            lbg.append(-casadi.inf)
            ubg.append(spec.within**2 if spec.within is not None else casadi.inf)
        level = casadi.SX.sym("level")
        if alloc:
            objective, extra = self._allocation(t_tol, allocation_rows, g, lbg, ubg)
        elif spec.objective == "max_normal_error":
            for e in errors:
                g.append(e - level)
                lbg.append(-casadi.inf)
                ubg.append(0.0)
            objective, extra = level, level
        else:
            objective, extra = sum(errors) / len(errors), level
        self.errors = casadi.Function("errors", [d, *Us], [casadi.vertcat(*errors)] if errors else [casadi.SX(0, 1)])
        self.x = casadi.vertcat(d, t_tol, *Us, extra)
        self.sizes = (len(names), len(self.tol_names), n_u, len(q_sweep) + len(q_path))
        self.lbg, self.ubg = np.array(lbg, dtype=float), np.array(ubg, dtype=float)
        self.g = casadi.Function("g", [self.x], [casadi.vertcat(*g)])
        self.f = casadi.Function("f", [self.x], [objective])
        self.solver = casadi.nlpsol("design", "ipopt", {"x": self.x, "f": objective, "g": casadi.vertcat(*g)},
                                    solver_options.DESIGN)

    def _allocation(self, t_tol, rows, g, lbg, ubg):
        model, c = self.model, self.c
        cost = sum(model.costs[n](t_tol[j]) for j, n in enumerate(self.tol_names))
        ratios = _ratios(model, self.tol_names)
        cols = [c.index("parameters", n) for n in self.tol_names]
        others = [k for k in np.flatnonzero(c.toleranced) if c.parameter_names[k] not in self.tol_names]
        for spec in model.specs.values():
            if spec.kind not in ("normal", "statistical"):
                raise MechtolError(f"design with allocation takes normal and statistical specs, not '{spec.kind}'")
            limit2 = (spec.limit / spec.sigma_level) ** 2
            for row in rows:
                var = sum((row[k] * t_tol[j] / ratios[j]) ** 2 for j, k in enumerate(cols))
                var += sum((row[k] * c.sigma[k]) ** 2 for k in others)
                g.append(var)
                lbg.append(-casadi.inf)
                ubg.append(limit2)
        return cost, casadi.SX(0, 1)

    def bounds(self, spec, tol_bounds):
        lo = [v[0] for v in spec.variables.values()] + [b[0] for b in tol_bounds]
        hi = [v[1] for v in spec.variables.values()] + [b[1] for b in tol_bounds]
        n_u, m = self.sizes[2], self.sizes[3]
        extra = 0 if spec.objective == "allocation_cost" else 1
        return (np.array(lo + [-np.inf] * (n_u * m) + [-np.inf] * extra),
                np.array(hi + [np.inf] * (n_u * m) + [np.inf] * extra))


def _positions(model, over, values):
    c = model.compiled
    k_in = c.index("inputs", over)
    qs = []
    for v in values:
        q = c.input_values.copy()
        q[k_in] = v * c.q_scale[k_in]
        qs.append(q)
    return qs


def design(model: Model, spec: DesignSpec | None = None, *, starts: int = 4, seed: int = 0, samples: int = 20_000,
           check_positions: int = 6) -> Design:
    """Optimise the nominal design of ``model`` (its ``[design]`` table, or ``spec``) and verify it.

    Raises
    ------
    ProblemError
        No design table, or one that does not fit the model.
    SolveError
        IPOPT converged from no start.
    """
    spec = spec or model.design_spec
    if spec is None:
        raise ProblemError("the problem has no [design] table", table="design")
    # a point's precision is the motion's: loads and masses (mechtol.model.forces) play no part in it
    model = model.without_statics()
    over, comps = _check(model, spec)
    c = model.compiled
    today = sweep(model, over)
    values = today.values
    at = list(spec.at) if spec.at else []
    path = [solve(model, {over: v}, guess=today.solution(int(np.argmin(np.abs(values - v)))).unknowns)
            for v in at]
    n = c.n_positions
    ref = {"det": [float(np.linalg.det(np.array(c.linearization(today.X, today.U[k], today.q[k])[3])[:n, :n]))
                   for k in range(len(values))],
           "path": [np.array([p.outputs[o] for o in comps]) for p in path]}
    nlp = _NLP(model, spec, over, comps, [today.q[k] for k in range(len(values))],
               [p.q for p in path], ref)
    tol_bounds = [(model.costs[n].t_min, model.costs[n].t_max) for n in nlp.tol_names]
    lbx, ubx = nlp.bounds(spec, tol_bounds)
    names = list(spec.variables)
    rng = np.random.default_rng(seed_sequence(seed))
    points = [np.array([model.parameters[n].nominal for n in names])]
    for _ in range(max(starts - 1, 0)):
        lo, hi = np.array([b[0] for b in spec.variables.values()]), np.array([b[1] for b in spec.variables.values()])
        mid = points[0]
        points.append(mid + rng.uniform(-0.5, 0.5, len(names)) * (hi - lo) / 2)
    t0 = [min(max(model.parameters[n].tol, b[0]), b[1]) for n, b in zip(nlp.tol_names, tol_bounds)]
    best, record = None, []
    for start in points:
        try:
            trial = model if start is points[0] else with_nominals(model, dict(zip(names, start)))
            sw = today if start is points[0] else sweep(trial, over)
            path_u = [solve(trial, {over: v}, guess=sw.solution(int(np.argmin(np.abs(sw.values - v)))).unknowns).U
                      for v in at]
        except MechtolError as err:
            record.append(("did not assemble", None))
            logger.info("design start %s skipped: %s", start, err)
            continue
        U0 = np.concatenate([sw.U[k] for k in range(len(values))] + path_u)
        level0 = [0.0] if spec.objective != "allocation_cost" else []
        x0 = np.concatenate([start, t0, U0, level0])
        if spec.objective != "allocation_cost":
            x0[-1] = float(np.max(np.array(nlp.errors(start, *[sw.U[k] for k in range(len(values))], *path_u))))
        sol, status = solver_options.ipopt(nlp.solver, x0=x0, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        value = float(sol["f"])
        record.append((status, value if status == "Solve_Succeeded" else None))
        if status == "Solve_Succeeded" and (best is None or value < best[0]):
            best = (value, np.array(sol["x"], dtype=float).ravel(), status, x0)
    if best is None:
        raise SolveError("the design did not converge from any start: IPOPT returned "
                         + ", ".join(s for s, _ in record))
    value, x, status, _ = best
    x0 = np.concatenate([points[0], t0, np.concatenate([today.U[k] for k in range(len(values))]
                                                       + [p.U for p in path]),
                         [0.0] if spec.objective != "allocation_cost" else []])
    if spec.objective == "max_normal_error":
        x0[-1] = float(np.max(np.array(nlp.errors(points[0], *[today.U[k] for k in range(len(values))],
                                                  *[p.U for p in path]))))
    before = float(nlp.f(x0))
    after_d = np.clip(x[:len(names)], lbx[:len(names)], ubx[:len(names)])
    tolerances = dict(zip(nlp.tol_names, x[len(names):len(names) + len(nlp.tol_names)].tolist()))
    variables = {n: {"before": model.parameters[n].nominal, "after": float(v), "bounds": list(spec.variables[n])}
                 for n, v in zip(names, after_d)}
    verification, constraints = _verify(model, spec, over, comps, dict(zip(names, after_d)), tolerances, ref, at,
                                        samples, check_positions, seed)
    return Design(spec, variables, {"kind": spec.objective, "before": before, "after": value}, constraints, status,
                  record, tolerances, verification)


def _verify(model, spec, over, comps, values, tolerances, ref, at, samples, check_positions, seed):
    """The new design through the nonlinear equations: swept by continuation, its band, its path at
    ``at`` and its toggle margin on the solved mechanism, and a Monte Carlo check of the band."""
    new = with_nominals(model, values)
    if tolerances:
        new = new.with_tolerances(tolerances)
    band = error_band(sweep(new, over), n=spec.sigma_level)
    c = new.compiled
    n = c.n_positions
    dets = [float(np.linalg.det(np.array(c.linearization(band.sweep.X, band.sweep.U[k], band.sweep.q[k])[3])[:n, :n]))
            for k in range(len(band.values))]
    margin = min(d / r for d, r in zip(dets, ref["det"]))
    deviations = []
    for v, p0 in zip(at, ref["path"]):
        k = int(np.argmin(np.abs(band.values - v)))
        sol = solve(new, {over: v}, guess=band.sweep.solution(k).unknowns)
        deviations.append(float(np.linalg.norm(np.array([sol.outputs[o] for o in comps]) - p0)))
    picks = np.unique(np.concatenate([np.linspace(0, len(band.values) - 1, check_positions).round().astype(int),
                                      [int(np.argmax(band.normal_error))]]))
    check = check_band(band, picks, samples=samples, seed=seed + 7)
    z = (check.normal_error - band.normal_error[picks]) / check.standard_error
    verification = {
        "max_normal_error": float(band.normal_error.max()), "mean_normal_error": float(band.normal_error.mean()),
        "band": band.normal_error.tolist(), "values": band.values.tolist(),
        "mc_check": {"values": check.values.tolist(), "normal_error": check.normal_error.tolist(),
                     "standard_error": check.standard_error.tolist(), "samples": check.samples,
                     "failed": check.failed, "z": z.tolist()}}
    constraints = {
        "path": {"within": spec.within, "max_deviation": max(deviations) if deviations else None,
                 "deviations": deviations, "at": list(at),
                 # IPOPT holds the squared distance to 1e-10: a hair above the limit is the limit
                 "met": bool(spec.within is None or max(deviations or [0.0]) <= spec.within + 1e-8)},
        "toggle": {"margin": spec.margin, "smallest": margin, "met": bool(margin >= spec.margin * (1 - 1e-6))}}
    return verification, constraints
