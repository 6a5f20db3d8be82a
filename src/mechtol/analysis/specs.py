"""Specifications as functions of the tolerances: each spec linearised at the nominal design.

The DLM sensitivities of a spec's quantity, evaluated once per position it applies at and kept
fixed (:mod:`mechtol.analysis.allocation` states the constraints they make): a row of
coefficients per position (a spatial point's normal spec: one per direction of its normal plane),
with what the parameters that are not allocated contribute; a ``cycle`` spec's first-order
process over its sweep (:mod:`mechtol.analysis.cycle`) with the allocated columns apart, whose
bound on the share of mechanisms leaving the band is one smooth expression of the variances, in
numpy for the analyses and in CasADi for the allocation's NLP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi
import numpy as np

from ..errors import AllocationError
from ..solver.assembly import solve, sweep
from .cycle import crossing_rate, levels_of, outside, process, rice_converged
from .dlm import sensitivity, sensitivity_along
from .ellipse import path_normal
from .ellipsoid import normal_plane, normal_spread

__all__ = ["PLANE_DIRECTIONS", "linearise", "linearise_cycle", "with_limits", "bound_of", "cycle_constraint",
           "path_normal_of"]


@dataclass(frozen=True)
class _Linearised:
    """One spec linearised: a row of coefficients per position it applies at."""

    spec: object
    values: np.ndarray          # input value of each row's position (declared units), or [nan]
    g: np.ndarray               # (rows, allocated): d(spec quantity)/dX_j
    fixed: np.ndarray           # (rows,): worst case sum or variance of the others
    stride: int = 1             # rows per position (a spatial point's normal spec: its directions)
    cycle: _Cycle | None = None  # a cycle spec's process
    #: statistical and normal specs with correlated parameters (else None): the allocated parameters'
    #: correlation (n, n) and, per row, their correlation with the others' contributions,
    #: cross = R_ao (g_o sigma_o) (rows, n)
    R: np.ndarray | None = None
    cross: np.ndarray | None = None

    def achieved(self, t, ratios):
        """The spec quantity at each position for tolerances t (a cycle spec: its one probability)."""
        if self.cycle is not None:
            return np.array([self.cycle.probability(self.g, t / ratios)])
        if self.spec.kind == "worst_case":
            return np.abs(self.g) @ t + self.fixed
        if self.R is None:                      # independent: sum_j (g_j t_j / k_j)^2
            return self.spec.sigma_level * np.sqrt((self.g / ratios) ** 2 @ t**2 + self.fixed)
        u = self.g / ratios * t                 # each allocated parameter's g_j sigma_j
        var = np.einsum("pi,ij,pj->p", u, self.R, u) + 2 * np.sum(u * self.cross, axis=1) + self.fixed
        return self.spec.sigma_level * np.sqrt(np.maximum(var, 0.0))


@dataclass(frozen=True)
class _Cycle:
    """A cycle spec's first-order process with the allocated parameters' columns apart: s(t) = g (the
    row's ``g``), ds(t) = ``gd``; the others' fixed variance ``F`` of x, ``Fd`` of x', ``Fc`` their covariance;
    the trapezoid ``weights`` of the fine grid and ``start``, the position whose share outside enters
    the bound (:func:`~mechtol.analysis.cycle.cycle_reliability`'s ``upcrossing_bound``)."""

    gd: np.ndarray
    F: np.ndarray
    Fd: np.ndarray
    Fc: np.ndarray
    mean: np.ndarray
    dmean: np.ndarray
    levels: tuple               # (level, +1 upper | -1 lower), finite ones
    lower: float
    upper: float
    weights: np.ndarray
    start: int

    def probability(self, g, sigma, ops=None):
        """The first-order bound at the allocated sigmas ``sigma`` (numpy, or CasADi ``ops``)."""
        ops = ops or _NUMPY
        s2 = sigma * sigma
        var = ops["dot"](g * g, s2) + self.F
        dvar = ops["dot"](self.gd * self.gd, s2) + self.Fd
        cov = ops["dot"](g * self.gd, s2) + self.Fc
        return self.bound(var, dvar, cov, self.mean, self.dmean, self.levels, self.weights, self.start, ops)

    @staticmethod
    def bound(var, dvar, cov, mean, dmean, levels, weights, start, ops):
        rate = crossing_rate(None, var, dvar, cov, mean=mean, dmean=dmean, levels=levels, sqrt=ops["sqrt"],
                             exp=ops["exp"], ndtr=ops["ndtr"], fmax=ops["fmax"])
        sigma = ops["sqrt"](var + 1e-300)
        p0 = 0.0
        for level, sign in levels:
            p0 = p0 + ops["ndtr"](sign * (mean[start] - level) / sigma[start])
        return p0 + ops["sum"](weights * rate)


def _ndtr(x):
    """Phi(x), numpy's side (scipy.special, imported at the first call)."""
    from scipy import special
    return special.ndtr(x)


_NUMPY = {"dot": lambda A, x: A @ x, "sqrt": np.sqrt, "exp": np.exp, "ndtr": _ndtr, "fmax": np.maximum,
          "sum": np.sum}


def _casadi_ops():
    return {"dot": lambda A, x: casadi.mtimes(A, x), "sqrt": casadi.sqrt, "exp": casadi.exp,
            "ndtr": lambda x: 0.5 * (1 + casadi.erf(x / math.sqrt(2))), "fmax": casadi.fmax,
            "sum": lambda v: casadi.sum1(v)}


def bound_of(spec) -> float:
    """What a spec's quantity must not exceed: its limit, or a cycle spec's probability."""
    return spec.probability if spec.kind == "cycle" else spec.limit


#: a spatial point's normal spec holds along this many directions of its path's normal plane (5
#: degrees apart over a half turn: the largest spread is missed by at most 1 - cos 2.5 deg, 0.1 %)
PLANE_DIRECTIONS = 36


def path_normal_of(model, spec, s, *, plane: bool = False) -> tuple[list[int], np.ndarray]:
    """A normal spec's point (its output indices) and the unit normal of its path at sensitivities s,
    the path traced as the spec's ``over`` input (else the model's driving input) moves.

    A spatial point's path has a normal plane: the direction of its largest spread there
    (:func:`~mechtol.analysis.ellipsoid.normal_spread`), or with ``plane`` the rows of
    :data:`PLANE_DIRECTIONS` directions of the plane, each of which the spec must hold along.
    A planar point: its one normal (one row with ``plane``).
    """
    if not model.inputs:
        raise AllocationError(f"spec '{spec.name}': a 'normal' spec needs an input that moves the point")
    comps = [s.output_names.index(x) for x in model.outputs[spec.point].components]
    tangent = s.dy_dq[comps, s.input_names.index(model.driving_input(spec.over))]
    if len(comps) == 2:
        u = path_normal(tangent)
    else:
        N = normal_plane(tangent)
        angles = np.pi * np.arange(PLANE_DIRECTIONS) / PLANE_DIRECTIONS
        u = (N @ np.stack([np.cos(angles), np.sin(angles)])).T if plane else \
            normal_spread(tangent, s.covariance[np.ix_(comps, comps)])[1]
    if not np.all(np.isfinite(u)):
        raise AllocationError(f"spec '{spec.name}': the point does not move, its path has no normal")
    return comps, (np.atleast_2d(u) if plane else u)


def linearise_cycle(model, spec, names) -> _Linearised:
    """A cycle spec: the first-order process over the spec's sweep, its allocated columns apart."""
    c = model.compiled
    for b in c.blocks:
        if any(c.parameter_names[j] in names for j in b.size[1:] if b.size[0] != "constant"):
            raise AllocationError(f"spec '{spec.name}': a cycle spec does not allocate the sizes of a joint "
                                  f"clearance or zone ({b.name})")
    sw = sweep(model, spec.over)
    proc = process(sw, spec.point or spec.output, limit=spec.limit)
    if not rice_converged(proc):
        # the constraint is the first-order bound: on a grid that misses the crossing rate's peak it
        # bounds nothing, and the allocation would meet a number the mechanism does not
        raise AllocationError(f"spec '{spec.name}': the sweep of {spec.over} ({len(sw)} positions) does not "
                              "resolve the crossing rate of the first-order bound the allocation meets (it "
                              "changes with every other position left out): declare a finer sweep")
    idx = [proc.parameter_names.index(n) for n in names]
    C = proc.covariance
    rest = [k for k in range(len(proc.parameter_names)) if k not in idx]
    if np.any(C[np.ix_(idx, rest)]) or np.any(C[np.ix_(idx, idx)] - np.diag(np.diag(C[np.ix_(idx, idx)]))):
        raise AllocationError(f"spec '{spec.name}': the allocated parameters are correlated; a cycle spec "
                              "allocates independent ones")
    Co = C[np.ix_(rest, rest)]
    so, dso = proc.s[:, rest], proc.ds[:, rest]
    values = proc.values
    weights = np.zeros(len(values))
    step = np.abs(np.diff(values))
    weights[:-1] += step / 2
    weights[1:] += step / 2
    var, _, _ = proc.moments
    start = int(np.argmin(outside(proc.mean, np.sqrt(np.maximum(var, 0)), proc.lower, proc.upper))) \
        if proc.closed else 0
    cyc = _Cycle(proc.ds[:, idx], np.einsum("ti,ij,tj->t", so, Co, so), np.einsum("ti,ij,tj->t", dso, Co, dso),
                 np.einsum("ti,ij,tj->t", so, Co, dso), proc.mean, proc.dmean, levels_of(proc.lower, proc.upper),
                 proc.lower, proc.upper, weights, start)
    return _Linearised(spec, np.array([np.nan]), proc.s[:, idx], np.zeros(1), 1, cyc)


def linearise(model, spec, names) -> _Linearised:
    if spec.kind == "cycle":
        return linearise_cycle(model, spec, names)
    c = model.compiled
    if spec.over is not None:
        sw = sweep(model, spec.over)
        sens_list, values = sensitivity_along(sw), sw.values
    else:
        sens_list, values = [sensitivity(solve(model))], np.array([np.nan])
    idx = [c.parameter_names.index(n) for n in names]
    others = [k for k in range(len(c.parameter_names)) if c.toleranced[k] and c.parameter_names[k] not in names]
    C = sens_list[0].parameter_covariance
    sd = np.sqrt(np.diag(C))
    with np.errstate(invalid="ignore", divide="ignore"):
        R = np.where(np.outer(sd, sd) > 0, C / np.outer(sd, sd), 0.0)
    np.fill_diagonal(R, 1.0)
    g, fixed, at, cross = [], [], [], []
    for s, value in zip(sens_list, values):
        if spec.kind == "normal":     # one row per direction the spec holds along (a spatial point: several)
            comps, U = path_normal_of(model, spec, s, plane=True)
            rows = [u @ s.S[comps] for u in U]
        else:
            rows = [s.S[s.output_names.index(spec.output)]]
        for row in rows:
            gains, extra = _joints(c, row, names, spec.kind == "worst_case")
            g.append(row[idx] + gains)
            if spec.kind == "worst_case":
                fixed.append(float(np.abs(row[others]) @ s.tol[others]) + extra)
            else:       # the others' variance with their correlations, and theirs with the allocated
                ro = row[others]
                fixed.append(float(ro @ s.parameter_covariance[np.ix_(others, others)] @ ro) + extra)
                cross.append(R[np.ix_(idx, others)] @ (ro * sd[others]))
            at.append(value)
    correlated = np.any(R[np.ix_(idx, idx)] != np.eye(len(idx))) or np.any(np.array(cross))
    if spec.kind == "worst_case" or not correlated:
        return _Linearised(spec, np.array(at), np.array(g), np.array(fixed), len(at) // len(values))
    return _Linearised(spec, np.array(at), np.array(g), np.array(fixed), len(at) // len(values), None,
                       R[np.ix_(idx, idx)], np.array(cross).reshape(len(at), len(idx)))


def _joints(c, row, names, worst: bool) -> tuple[np.ndarray, float]:
    """What the joint clearances and zones (blocks) add to a spec's quantity for the row ``row``:
    the coefficient of each allocated tolerance (a joint's diameters, or its radial clearance)
    and the fixed rest (a worst case, or a variance).

    A joint's worst case is c_max ||S_k||, c_max = (mu_hole - mu_pin + t_hole + t_pin)/2, so each
    allocated diameter's tolerance enters with ||S_k||/2. Its variance is E[c^2]/m ||S_k||^2 (m = 2
    on the circle, 4 in the disc), E[c^2] = ((mu_hole - mu_pin)/2)^2 + (s_hole^2 + s_pin^2)/4, so each
    allocated sigma enters with ||S_k|| / (2 sqrt(m)). A radial clearance parameter: ||S_k||, and
    ||S_k|| / sqrt(m). The rest is fixed.
    """
    gains, fixed = np.zeros(len(names)), 0.0
    for b in c.blocks:
        norm = math.hypot(row[b.columns[0]], row[b.columns[1]])
        kind, *where = b.size
        if kind == "constant" or not any(c.parameter_names[j] in names for j in where):
            fixed += b.radius * norm if worst else (b.sigma * norm) ** 2
            continue
        m = 2.0 if b.draw == "contact" else 4.0
        half = 0.5 if kind == "diameters" else 1.0       # dc/d(each diameter) or dc/d(radial)
        mean = (c.nominal[where[0]] - c.nominal[where[1]]) / 2 if kind == "diameters" else c.nominal[where[0]]
        fixed += mean * norm if worst else mean**2 / m * norm**2
        for j in where:
            name = c.parameter_names[j]
            if name in names:
                gains[names.index(name)] += half * norm if worst else half * norm / math.sqrt(m)
            else:
                fixed += half * c.tol[j] * norm if worst else (half * c.sigma[j] * norm) ** 2 / m
    return gains, fixed


def with_limits(rows, limits) -> list[_Linearised]:
    """The rows with each spec's limit (a cycle spec's probability) replaced by ``limits[spec name]``."""
    return [replace(r, spec=replace(r.spec, **{"probability" if r.cycle is not None else "limit": limits[r.spec.name]}))
            for r in rows]


def cycle_constraint(positions, signs, t, params):
    """log(the cycle spec's first-order bound / its probability) <= 0, in the variances t^2 / k^2."""
    n = t.shape[0]
    G, Gd = casadi.SX.sym("G", positions, n), casadi.SX.sym("Gd", positions, n)     # g / k, gd / k
    F, Fd, Fc, mean, dmean, w = (casadi.SX.sym(name, positions) for name in ("F", "Fd", "Fc", "m", "dm", "w"))
    e0 = casadi.SX.sym("e0", positions)
    lv = casadi.SX.sym("levels", len(signs))
    T = casadi.SX.sym("T")
    params += [casadi.vec(G), casadi.vec(Gd), F, Fd, Fc, mean, dmean, w, e0, lv, T]
    tt = t * t
    var = casadi.mtimes(G * G, tt) + F
    dvar = casadi.mtimes(Gd * Gd, tt) + Fd
    cov = casadi.mtimes(G * Gd, tt) + Fc
    ops = _casadi_ops()
    levels = tuple((lv[i], sign) for i, sign in enumerate(signs))
    rate = crossing_rate(None, var, dvar, cov, mean=mean, dmean=dmean, levels=levels, sqrt=ops["sqrt"],
                         exp=ops["exp"], ndtr=ops["ndtr"], fmax=ops["fmax"])
    sigma = casadi.sqrt(var + 1e-300)
    p0 = 0
    for level, sign in levels:
        p0 = p0 + ops["ndtr"](sign * (mean - level) / sigma)
    return casadi.log(casadi.dot(e0, p0) + casadi.dot(w, rate) + 1e-300) - casadi.log(T)
