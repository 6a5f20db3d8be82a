"""The yield of a bistable mechanism over its builds (issue 41): the share that stays bistable and snaps
within a spec, by Monte Carlo through the nonlinear path (:mod:`mechtol.analysis.path`) and to first order
from the path quantities' sensitivities.

Examples
--------
The first-order share of a quantity within limits, from its sensitivities and the parameters' covariance
(a snap force of 59.4 uN moving 43 uN per um of w, sigma_w = 1/30 um, inside [56, 64] uN):

>>> import numpy as np
>>> q = PathQuantity("F_snap", 59.4, "uN", {"w": 43.0}, "envelope theorem", "bifurcation")
>>> round(_normal_share(q, np.array([[1 / 900]]), ["w"], 56.0, 64.0), 4)
0.9905
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ArgumentError, ConvergenceError, MechtolError
from ..solver.assembly import solve
from ..solver.newton import checkpoint
from ..tables import summarized
from .continuation import DEFAULTS, _Graph, _Tracer
from .path import PathQuantity, SnapPath, _Sensitivity, snap_path

__all__ = ["SnapYield", "snap_yield"]

log = logging.getLogger(__name__)

@summarized
@dataclass(frozen=True)
class SnapYield:
    """The share of builds that stay bistable and snap within a spec, two ways.

    Parameters
    ----------
    samples : int
        Monte Carlo builds drawn.
    traced : int
        Builds whose path was followed through (the others, ``untraced``, are counted apart: their
        continuation could not follow the path; never a number from a failed solve).
    untraced : int
        ``samples - traced``.
    bistable, in_spec, both : float
        By Monte Carlo through the nonlinear path, shares of the traced builds: still bistable (the
        force goes below zero and returns), the snap force within [lsl, usl], and both.
    standard_error : float
        The binomial standard error of the smallest of those shares' estimates.
    first_order : dict
        The same shares to first order from the sensitivities (normal F_min and F_snap with the
        parameters' covariance): ``{"bistable": ..., "in_spec": ...}``.
    lsl, usl : float or None
        The snap force's limits used (declared unit).
    F_snap, F_min, d_stable2 : ndarray
        Each traced build's quantities (NaN where a build has none: d_stable2 of a build that is no
        longer bistable).
    grid : ndarray
        The input's values where every build's force was solved along the followed path.
    force : ndarray
        The builds' forces there (traced builds x grid; NaN where a build has no state there).

    Examples
    --------
    >>> import numpy as np
    >>> y = SnapYield(10, 10, 0, 1.0, 0.9, 0.9, 0.09, {}, 50.0, 75.0, np.zeros(10), -np.ones(10), np.ones(10),
    ...               np.zeros(2), np.zeros((10, 2)))
    >>> y.both
    0.9
    """

    samples: int
    traced: int
    untraced: int
    bistable: float
    in_spec: float
    both: float
    standard_error: float
    first_order: dict
    lsl: float | None
    usl: float | None
    F_snap: np.ndarray = field(repr=False)
    F_min: np.ndarray = field(repr=False)
    d_stable2: np.ndarray = field(repr=False)
    grid: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)


def _normal_share(q: PathQuantity, cov, names, lo, hi) -> float:
    """P(lo <= q <= hi) with q normal: its value, its variance s^T Sigma s (declared units)."""
    from scipy.stats import norm
    s = np.array([q.sensitivity.get(n, 0.0) for n in names])
    sd = float(np.sqrt(max(s @ cov @ s, 0.0)))
    lo = -np.inf if lo is None else lo
    hi = np.inf if hi is None else hi
    if sd == 0:
        return float(lo <= q.value <= hi)
    return float(norm.cdf((hi - q.value) / sd) - norm.cdf((lo - q.value) / sd))


def snap_yield(path: SnapPath, *, samples: int = 200, seed: int = 0, lsl: float | None = None,
               usl: float | None = None, progress=None) -> SnapYield:
    """The share of builds still bistable and snapping within [lsl, usl], by Monte Carlo through the nonlinear
    path and to first order from the path quantities' sensitivities.

    Each build is traced along the nominal's followed path: its states solved at the nominal's points of each
    stretch (Newton from the nominal's state moved by its first-order change), its stability checked at each,
    each bifurcation where the nominal switches located anew for the build (Newton on its critical
    eigenvalue), its force's minimum and zero located on its own curve. A build whose solve fails, or whose
    states lose their stability where the nominal's do not, is counted apart as untraced.

    Parameters
    ----------
    path : SnapPath
        The nominal path (:func:`~mechtol.analysis.path.snap_path`).
    samples : int, default 200
        Monte Carlo builds.
    seed : int, default 0
        The random stream's seed (mechtol.analysis.montecarlo.sample).
    lsl, usl : float, optional
        The snap force's limits (declared unit); default the problem's [path] ``snap_force``.
    progress : callable, optional
        Called as ``progress(done, total, untraced)`` after each build.

    Returns
    -------
    yield_ : SnapYield

    Raises
    ------
    ArgumentError
        The path has no snap or no minimum (nothing to count), or samples < 1.

    Examples
    --------
    >>> import mechtol
    >>> y = snap_yield(snap_path(mechtol.load("problems/bistable_chevron.toml")), samples=2)
    >>> y.traced + y.untraced
    2
    """
    from .montecarlo import sample

    if not isinstance(samples, int) or samples < 1:
        raise ArgumentError(f"samples must be a positive whole number, got {samples!r}")
    Q = path.quantities
    if "F_snap" not in Q or "F_min" not in Q:
        raise ArgumentError("the path has no snap (no local maximum of its force) and no minimum after it: "
                            "there is no bistability to count")
    model = path.model
    spec = model.path_spec
    lsl = lsl if lsl is not None else (spec.snap_lsl if spec is not None else None)
    usl = usl if usl is not None else (spec.snap_usl if spec is not None else None)
    c = model.compiled
    X_all = sample(model, samples, seed)
    plan = _Plan(path)
    out = {"F_snap": [], "F_min": [], "d_stable2": [], "force": []}
    untraced = 0
    for i in range(samples):
        checkpoint()
        try:
            r = plan.build(X_all[:, i])
        except (MechtolError, np.linalg.LinAlgError, ValueError) as err:
            log.info("build %d not traced: %s", i, err)
            r = None
        if r is None:
            untraced += 1
        else:
            for k in out:
                out[k].append(r[k])
        if progress is not None:
            progress(i + 1, samples, untraced)
    traced = samples - untraced
    Fs, Fm, d2 = (np.array(out[k], dtype=float) for k in ("F_snap", "F_min", "d_stable2"))
    force = np.array(out["force"], dtype=float).reshape(traced, -1)
    bist = (Fm < 0) & np.isfinite(d2)
    ok = np.ones(traced, dtype=bool)
    if lsl is not None:
        ok &= Fs >= lsl
    if usl is not None:
        ok &= Fs <= usl
    shares = [float(np.mean(x)) if traced else math.nan for x in (bist, ok, bist & ok)]
    se = max(math.sqrt(p * (1 - p) / traced) if traced else math.nan for p in shares)
    names = [n for k, n in enumerate(c.parameter_names) if k < c.toleranced.size and c.toleranced[k]]
    idx = [c.parameter_names.index(n) for n in names]
    cov = c.parameter_covariance[np.ix_(idx, idx)] / np.outer(c.x_scale[idx], c.x_scale[idx])
    first = {"bistable": _normal_share(Q["F_min"], cov, names, None, 0.0),
             "in_spec": _normal_share(Q["F_snap"], cov, names, lsl, usl)}
    return SnapYield(samples, traced, untraced, shares[0], shares[1], shares[2], se, first, lsl, usl, Fs, Fm, d2,
                     plan.grid, force)


class _Plan:
    """The nominal path's structure, replayed for one build at a time (see :func:`snap_yield`)."""

    def __init__(self, path: SnapPath):
        self.path = path
        model = path.model
        self.g = _Graph(model, path.input, path.force)
        lo, hi = (float(v) for v in model.inputs[path.input].sweep[:2])
        self.lo, self.hi = lo, hi
        start = solve(model, at={path.input: lo})
        self.q0 = start.q
        self.nominal = _Tracer(self.g, path.X, self.q0, lo, hi, DEFAULTS)
        if any(e.kind != "bifurcation" for e in path.transitions):
            self.general = True         # a jump at a limit point: each build traced in full
        else:
            self.general = False
        # each stretch's inner points (its ends are transitions), with the nominal's first-order change
        self.stretches = []
        sens = _Sensitivity(self.nominal)
        for b in path.followed:
            ks = [k for k in range(len(b.values)) if not any(abs(b.values[k] - e.value) < 1e-9 * self.nominal.span
                                                               for e in path.transitions)]
            pts = [(b.values[k], b.U[k], sens.force_at(b.U[k], b.values[k])[1]) for k in ks]
            self.stretches.append(pts)
        self.grid = np.array([lam for pts in self.stretches for lam, _, _ in pts])
        # where each transition is located from: the principal path's last point before it (its state
        # well-conditioned there), with its first-order change
        self.brackets = []
        pr = path.principal
        for e in path.transitions:
            k = int(np.searchsorted(pr.values, e.value)) - 1
            k = max(min(k, len(pr.values) - 1), 0)
            self.brackets.append((pr.values[k], pr.U[k], sens.force_at(pr.U[k], pr.values[k])[1]))

    def build(self, X) -> dict | None:
        path, g = self.path, self.g
        if self.general:
            params = {n: float(v) for n, v in zip(g.c.parameter_names, X / g.c.x_scale)
                      if n in path.model.parameters}
            p = snap_path(path.model, input=path.input, force=path.force, parameters=params)
            return _quantities_of(p, self.grid)
        tr = _Tracer(g, X, self.q0, self.lo, self.hi, DEFAULTS)
        dX = X - path.X
        events = []                     # the build's own transitions first: they bound its stretches
        for (lam, U, dU), e in zip(self.brackets, path.transitions):
            U1 = tr.natural(U + dU @ dX, lam)
            if U1 is None:
                return None
            c = tr._refine(tr.point(U1, lam), e.multiplicity)
            events.append((c.lam, c.F, c.U))
        bounds = [self.lo] + [lam for lam, _, _ in events] + [self.hi]
        margin = 1e-3 * tr.span
        curves = []
        for i, pts in enumerate(self.stretches):
            curve = []
            for lam, U, dU in pts:
                if not bounds[i] + margin <= lam <= bounds[i + 1] - margin and not (i == 0 and lam == self.lo):
                    curve.append((lam, math.nan, None))   # past this build's own transition: not its stretch here
                    continue
                U1 = tr.natural(U + dU @ dX, lam)
                if U1 is None:
                    return None
                h, K, hq, F = tr.evaluate(U1, lam)
                if not g.stable(K):
                    return None             # unstable where the nominal is stable: not this path
                curve.append((lam, F / g.ys, U1))
            curves.append(curve)
        # the build's followed path: stretch, transition, stretch, ...
        seq = []
        for i, curve in enumerate(curves):
            seq += [(lam, F, U, i, False) for lam, F, U in curve if U is not None]
            if i < len(events):
                seq.append((*events[i], i, True))
        seq.sort(key=lambda r: r[0])
        Fs = np.array([r[1] for r in seq])
        snap = next((k for k in range(1, len(seq) - 1) if Fs[k] > Fs[k - 1] and Fs[k + 1] <= Fs[k]), None)
        if snap is None:
            return None
        F_snap = self._extremum(tr, seq, curves, snap, +1)
        kmin = snap + 1 + int(np.argmin(Fs[snap + 1:]))
        F_min = self._extremum(tr, seq, curves, kmin, -1)
        d2 = math.nan
        for k in range(kmin, len(seq) - 1):
            if Fs[k] < 0 <= Fs[k + 1]:
                a, b = seq[k], seq[k + 1]

                def force(l):
                    U1 = tr.natural(a[2] + (b[2] - a[2]) * (l - a[0]) / (b[0] - a[0]), l)
                    if U1 is None:
                        raise ConvergenceError("no state while locating the zero")
                    return tr.evaluate(U1, l)[3] / g.ys
                from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
                d2 = brentq(force, a[0], b[0], xtol=DEFAULTS["locate"] * tr.span)
                break
        grid = np.array([F for curve in curves for _, F, _ in curve])
        return {"F_snap": F_snap, "F_min": F_min, "d_stable2": d2, "force": grid}

    def _extremum(self, tr, seq, curves, k, sign):
        """The force at the build's local extremum near seq[k]: a transition's value, else located on its
        curve by Brent's method on the force's slope (a fixed-lambda derivative from the graph)."""
        lam, F, U, seg, is_event = seq[k]
        if is_event or k in (0, len(seq) - 1):
            return F
        a, b = seq[k - 1], seq[k + 1]
        if a[4] or b[4]:
            return F            # beside a transition: no smooth extremum to locate between them
        sens = _Sensitivity(tr)

        def state(l):
            ref = a if l < lam else b
            U1 = tr.natural(U + (ref[2] - U) * (l - lam) / (ref[0] - lam), l)
            if U1 is None:
                raise ConvergenceError("no state while locating an extremum")
            return U1

        def slope(l):
            return sens.force_at(state(l) if l != lam else U, l)[3]
        if slope(a[0]) * slope(b[0]) >= 0:
            return F
        from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
        l = brentq(slope, a[0], b[0], xtol=DEFAULTS["locate"] * tr.span)
        return tr.evaluate(state(l), l)[3] / tr.g.ys


def _quantities_of(p: SnapPath, grid) -> dict | None:
    q = p.quantities
    if "F_snap" not in q or "F_min" not in q:
        return None
    d, F, _ = p.followed_curve()
    return {"F_snap": q["F_snap"].value, "F_min": q["F_min"].value,
            "d_stable2": q["d_stable2"].value if "d_stable2" in q else math.nan,
            "force": np.interp(grid, d, F)}
