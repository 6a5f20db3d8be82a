"""Continuation of a beam frame's equilibrium path past its limit points and bifurcations (the machinery
of :mod:`mechtol.analysis.path`).

``_Tracer`` follows h(U, lambda; X) = 0 in pseudo-arclength (Keller): a step along the tangent t,
[K, h_lambda] t = 0 (a bordered solve), then Newton on h = 0 with t . (z - z_pred) = 0, regular at a limit
point. Each state's stability is the negative count of the congruent stiffness S K S; where it changes,
the critical eigenvalue is located and the point labelled a bifurcation or a limit point (:class:`Event`);
``_Tracer.leave`` finds the stable state a device reaches past one. The graph's Functions
(``_Graph``) are built once per model and evaluated through numpy buffers.

Examples
--------
The options every trace takes, merged over by :func:`mechtol.snap_path`'s ``options``:

>>> DEFAULTS["step"], DEFAULTS["locate"]
(0.025, 1e-12)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi
import numpy as np

from ..errors import ArgumentError, ConvergenceError
from ..solver.newton import RTOL, checkpoint
from ..solver.inertia import ZERO, constraints
from ..tables import summarized

__all__ = ["DEFAULTS", "Event", "Branch"]

#: continuation options (fractions of the input's span where a length)
DEFAULTS = {
    "step": 1 / 40,          # the first arclength step
    "max_step": 1 / 50,      # the largest
    "min_step": 1e-7,        # below this the path ends (a singular point it cannot pass)
    "max_points": 3000,      # a branch's most points
    "locate": 1e-12,         # critical points located to this fraction of the span
    "switch": 1e-3,          # how far past a bifurcation the new branch is first solved
    "iterations": 12,        # Newton iterations of a corrector
    "angle": 0.15,           # the most a step may turn the tangent (rad): no stepping across to another branch
}


@summarized
@dataclass(frozen=True)
class Event:
    """A point on a branch where the stability changes or the controlling input turns.

    Parameters
    ----------
    kind : str
        ``"bifurcation"`` (the path goes on through it; a mode it does not follow appears) or
        ``"limit point"`` (the input turns back, or the critical mode is along the load).
    value : float
        The input there (declared unit).
    force : float
        The followed force there (declared unit).
    before, after : int
        The number of negative eigenvalues either side.
    mode : ndarray
        The critical mode over the positions' unknowns (declared units, largest entry 1).
    multiplicity : int
        How many eigenvalues reach zero there together (2: two identical beams buckling at once).
    U : ndarray
        The state there (internal units).

    Examples
    --------
    >>> import numpy as np
    >>> Event("bifurcation", 1.5, 62.0, 0, 2, np.ones(3), 2, np.zeros(3)).kind
    'bifurcation'
    """

    kind: str
    value: float
    force: float
    before: int
    after: int
    mode: np.ndarray
    multiplicity: int
    U: np.ndarray = field(repr=False)


@summarized
@dataclass(frozen=True)
class Branch:
    """The states along one branch of the equilibrium path, in path order.

    Parameters
    ----------
    name : str
        ``"principal"``, or the followed path's segment (``"followed"``).
    values : ndarray
        The input at each state (declared unit).
    force : ndarray
        The followed force at each state (declared unit).
    negative : ndarray
        The number of negative eigenvalues of the tangent stiffness at each state (0: stable).
    U : ndarray
        The states, one row each (internal units, the positions' unknowns).
    events : list of Event
        Where the stability changes or the input turns, located.
    ended : str
        Why it ends: ``"end"`` (the sweep's end reached), ``"returned"`` (back before the start),
        ``"singular"`` (a point the continuation cannot pass), ``"points"`` (the most points).

    Examples
    --------
    >>> import numpy as np
    >>> b = Branch("principal", np.r_[0.0, 1.0], np.r_[0.0, 2.0], np.r_[0, 1], np.zeros((2, 1)), [], "end")
    >>> b.stable.tolist()
    [True, False]
    """

    name: str
    values: np.ndarray
    force: np.ndarray
    negative: np.ndarray
    U: np.ndarray = field(repr=False)
    events: list
    ended: str

    @property
    def stable(self) -> np.ndarray:
        return self.negative == 0


# -- the graph's functions --------------------------------------------------------------------------

class _Graph:
    """The functions of a frame's path under one input, built once per model (memo), and its units."""

    def __init__(self, model, input: str, force: str):
        c = model.compiled
        self.c, self.model = c, model
        n = c.n_positions
        self.n, self.pad = n, c.U.shape[0] - n
        self.k = c.input_names.index(input)
        self.j = c.output_names.index(force)
        self.us = c.u_scale[:n]
        self.qs = float(c.q_scale[self.k])
        self.ys = float(c.y_scale[self.j])
        #: rigid bodies' constraint multipliers: their count is subtracted from the negative count
        self.m = constraints(model.frame)
        self.f = c.memo(("path", input, force), lambda: _functions(c, n, self.k, self.j))

    def full(self, U):
        return np.concatenate([U, np.zeros(self.pad)]) if self.pad else U

    def q(self, q0, lam):
        q = np.array(q0, dtype=float)
        q[self.k] = lam * self.qs
        return q

    def step(self, X, U, q):
        """h, K, h_lambda (internal), F (internal), F_U, F_lambda."""
        h, K, hq, F, FU, Fq = self.f["step"](X, U, q)
        return h.ravel(), K, hq.ravel(), F.item(), FU.ravel(), Fq.item()

    def sizes(self, X, U, q):
        """The yardstick of each equation's residual (the size of its terms), as mechtol's solve checks it."""
        return self.f["size"](X, self.full(U), q)[0].ravel()

    def stable(self, K) -> bool:
        """Whether K is positive definite on the free degrees of freedom (a Cholesky factorisation: a
        fifth of the eigenvalues' cost; with rigid bodies' constraints, their inertia)."""
        if self.m:
            return self.inertia(K)[0] == 0
        Kc = self.us[:, None] * K * self.us[None, :]
        try:
            np.linalg.cholesky(0.5 * (Kc + Kc.T))
        except np.linalg.LinAlgError:
            return False
        return True

    def inertia(self, K):
        """(negative count, zero count, eigenvalues, eigenvectors) of the congruent stiffness S K S (declared
        units: the inertia is the same, Sylvester's law)."""
        Kc = self.us[:, None] * K * self.us[None, :]
        w, v = np.linalg.eigh(0.5 * (Kc + Kc.T))
        tol = ZERO * np.abs(w).max()
        return max(int(np.sum(w < -tol)) - self.m, 0), int(np.sum(np.abs(w) <= tol)), w, v


class _Buffered:
    """A casadi.Function evaluated through bound numpy buffers (its outputs dense): converting a
    234 x 234 DM to numpy costs 25 times the evaluation itself."""

    def __init__(self, function: casadi.Function):
        self.function = function
        self.args = [np.zeros(function.size_in(i), order="F") for i in range(function.n_in())]
        self.res = [np.zeros(function.size_out(i), order="F") for i in range(function.n_out())]
        self.buf, self.run = function.buffer()
        for i, a in enumerate(self.args):
            self.buf.set_arg(i, memoryview(a.reshape(-1, order="F")))
        for i, r in enumerate(self.res):
            self.buf.set_res(i, memoryview(r.reshape(-1, order="F")))

    def __getstate__(self):
        raise TypeError("a buffered Function does not pickle")

    def __call__(self, *args):
        for a, v in zip(self.args, args):
            a.reshape(-1, order="F")[:] = np.ravel(v, order="F")
        self.run()
        return [r.copy(order="C") for r in self.res]


def _critical(g: "_Graph", w, mult: int) -> np.ndarray:
    """The indices of the ``mult`` eigenvalues nearest zero (past the constraints' negatives)."""
    order = np.argsort(np.abs(w[g.m:]))[:max(mult, 1)]
    return np.sort(order + g.m)


def _projected(g, K, b, critical):
    """K^+ b on the complement of the critical modes: the principal path's own derivative through a
    bifurcation (its right-hand sides have no component along them: phi . h_X = phi . h_lambda = 0).
    In the declared congruence S K S, whose eigenvectors are the modes."""
    us = g.us
    Kc = us[:, None] * K * us[None, :]
    w, v = np.linalg.eigh(0.5 * (Kc + Kc.T))
    keep = np.ones(w.size, dtype=bool)
    keep[critical] = False
    bc = us[:, None] * (b if b.ndim == 2 else b[:, None])
    x = v[:, keep] @ ((v[:, keep].T @ bc) / w[keep][:, None])
    x = us[:, None] * x
    return x if b.ndim == 2 else x.ravel()


def _functions(c, n, k, j) -> dict:
    """casadi.Functions of the path (named inputs), built once: its step (h, K, h_lambda, F and its
    derivatives), the curvature terms of the extended systems (second derivatives of h and F)."""
    X, U, q = c.X, c.U[:n], c.q
    h = c.h[:n]
    rest = c.U[n:]
    F = c.y[j]
    if rest.shape[0] and (casadi.depends_on(h, rest) or casadi.depends_on(F, rest)):
        raise ArgumentError("the path follows a frame's positions: its equations and its force depend on rates")
    qk = q[k]
    K = casadi.jacobian(h, U)
    hq = casadi.jacobian(h, qk)
    FU = casadi.jacobian(F, U)
    Fq = casadi.jacobian(F, qk)
    full = casadi.vertcat(U, rest)
    dense = casadi.densify
    step = casadi.Function("path_step", [X, full, q], [dense(h), dense(K), dense(hq), dense(F), dense(FU), dense(Fq)],
                           ["X", "U", "q"], ["h", "K", "h_lambda", "F", "F_U", "F_lambda"])
    # e = K v + h_lambda w, g = F_U v + F_lambda w: their derivatives in U, X and lambda (second ones of h, F)
    v, w = casadi.SX.sym("v", n), casadi.SX.sym("w")
    e = casadi.mtimes(K, v) + hq * w
    g = casadi.mtimes(FU, v) + Fq * w
    curvature = casadi.Function(
        "path_curvature", [X, full, q, v, w],
        [dense(casadi.jacobian(e, U)), dense(casadi.jacobian(e, X)), dense(casadi.jacobian(e, qk)),
         dense(casadi.jacobian(g, U)), dense(casadi.jacobian(g, X)), dense(casadi.jacobian(g, qk))],
        ["X", "U", "q", "v", "w"], ["e_U", "e_X", "e_lambda", "g_U", "g_X", "g_lambda"])
    first = casadi.Function("path_first", [X, full, q], [dense(casadi.jacobian(h, X)), dense(casadi.jacobian(F, X))],
                            ["X", "U", "q"], ["A", "F_X"])
    size = casadi.Function("path_size", [X, full, q], [dense(c.size[:n])], ["X", "U", "q"], ["size"])
    return {"step": _Buffered(step), "curvature": _Buffered(curvature), "first": _Buffered(first),
            "size": _Buffered(size)}


# -- continuation -----------------------------------------------------------------------------------

@dataclass
class _Point:
    lam: float              # declared
    U: np.ndarray           # internal
    t: np.ndarray           # unit tangent in (U declared, lambda declared)
    F: float                # declared
    negative: int
    w: np.ndarray           # eigenvalues (declared congruence)
    v: np.ndarray           # eigenvectors


class _Tracer:
    def __init__(self, g: _Graph, X, q0, lo, hi, options):
        self.g, self.X, self.q0, self.opt = g, X, q0, options
        self.lo, self.hi = lo, hi
        self.span = abs(hi - lo) or 1.0
        #: the arclength's metric: the unknowns' RMS beside the input (each node's motion counts once
        #: in n, not n times): z = (U declared / sqrt(n), lambda declared); the unknowns in U internal
        self.zs = g.us * math.sqrt(max(g.n, 1))

    def _z(self, U, lam):
        return np.concatenate([U / self.zs, [lam]])

    def _unz(self, z):
        return z[:-1] * self.zs, float(z[-1])

    def evaluate(self, U, lam):
        q = self.g.q(self.q0, lam)
        h, K, hq, F, FU, Fq = self.g.step(self.X, self.g.full(U), q)
        return h, K, hq, F

    def jacobian(self, K, hq):
        """dh/dz: [K S sqrt(n), h_lambda q_s]."""
        return np.hstack([K * self.zs[None, :], (hq * self.g.qs)[:, None]])

    def tangent(self, K, hq, prev=None, forward=True):
        """The unit tangent: [J; b^T] t = [0; 1] with the border b the previous tangent (the input's axis
        at a start), regular at a limit point; its sense kept along the previous one (or forward)."""
        J = self.jacobian(K, hq)
        border = prev if prev is not None else np.r_[np.zeros(J.shape[0]), 1.0]
        M = np.vstack([J, border[None, :]])
        scale = np.abs(M).max(axis=1) + 1e-300
        rhs = np.zeros(M.shape[0])
        rhs[-1] = 1.0
        try:
            t = np.linalg.solve(M / scale[:, None], rhs / scale)
        except np.linalg.LinAlgError:
            _, _, vt = np.linalg.svd(J)
            t = vt[-1]
        t = t / np.linalg.norm(t)
        if prev is not None:
            if float(t @ prev) < 0:
                t = -t
        elif (t[-1] < 0) == forward:
            t = -t
        return t

    def point(self, U, lam, prev_t=None, forward=True):
        h, K, hq, F = self.evaluate(U, lam)
        t = self.tangent(K, hq, prev_t, forward)
        neg, _, w, v = self.g.inertia(K)
        return _Point(lam, U, t, F / self.g.ys, neg, w, v)

    def natural(self, U0, lam, critical=None):
        """Newton on h(U, lambda) = 0 at fixed lambda from U0 (None where it fails); ``critical``: the
        indices of modes the steps leave out (at a bifurcation: the principal path's state). Converged
        when the scaled residual is a thousandth of mechtol's tolerance (RTOL) and a step changes nothing
        (quadratic convergence: a step past that one)."""
        U = U0.copy()
        q = self.g.q(self.q0, lam)
        for _ in range(self.opt["iterations"] + 8):
            h, K, hq, F = self.evaluate(U, lam)
            if not np.all(np.isfinite(h)):
                return None
            size = self.g.sizes(self.X, U, q)
            if np.max(np.abs(h) / (size + 1e-300)) <= 1e-3 * RTOL:
                return U
            try:
                dU = (np.linalg.solve(K * self.g.us[None, :], -h) * self.g.us if critical is None
                      else -_projected(self.g, K, h, critical))
            except np.linalg.LinAlgError:
                return None
            U = U + dU
            if not np.all(np.isfinite(U)):
                return None
            if np.max(np.abs(dU / self.g.us)) <= 1e-13 * (1 + np.max(np.abs(U / self.g.us))):
                break
        return U if self._converged(U, lam) else None

    def _converged(self, U, lam):
        q = self.g.q(self.q0, lam)
        h = self.evaluate(U, lam)[0]
        size = self.g.sizes(self.X, U, q)
        return bool(np.all(np.isfinite(h)) and np.max(np.abs(h) / (size + 1e-300)) <= RTOL)

    def corrector(self, z_pred, t):
        """Newton on [h = 0, t . (z - z_pred) = 0] from z_pred (None where it does not converge)."""
        z = z_pred.copy()
        for it in range(self.opt["iterations"]):
            U, lam = self._unz(z)
            h, K, hq, F = self.evaluate(U, lam)
            J = np.vstack([self.jacobian(K, hq), t[None, :]])
            r = np.concatenate([h, [t @ (z - z_pred)]])
            scale = np.concatenate([np.abs(J[:-1]).max(axis=1) + 1e-300, [1.0]])
            try:
                dz = np.linalg.solve(J / scale[:, None], -r / scale)
            except np.linalg.LinAlgError:
                return None, it
            z = z + dz
            if not np.all(np.isfinite(z)):
                return None, it
            if np.max(np.abs(dz)) <= 1e-10 * (1.0 + np.max(np.abs(z))):
                U, lam = self._unz(z)
                return ((U, lam) if self._converged(U, lam) else None), it
        U, lam = self._unz(z)
        return ((U, lam) if self._converged(U, lam) else None), self.opt["iterations"]

    def advance(self, p: _Point, ds):
        """The point an arclength ds along from p (None where the corrector fails)."""
        z0 = self._z(p.U, p.lam)
        got, its = self.corrector(z0 + ds * p.t, p.t)
        if got is None:
            return None, its
        return self.point(got[0], got[1], p.t), its

    def trace(self, start: _Point, name: str, stop: bool = False) -> Branch:
        """Follow the branch from ``start`` (its tangent's way) to the span's end, locating every change;
        ``stop``: end at the first event that costs a stable state its stability or turns the input."""
        opt = self.opt
        pts = [start]
        events = []
        ds = opt["step"] * self.span
        ended = "points"
        while len(pts) < opt["max_points"]:
            checkpoint()
            p = pts[-1]
            nxt, its = self.advance(p, ds)
            if nxt is None or abs(nxt.lam - p.lam) > opt["max_step"] * self.span * 1.5 or \
                    float(nxt.t @ p.t) < math.cos(opt["angle"]):
                ds *= 0.5
                if ds < opt["min_step"] * self.span:
                    ended = "singular"
                    break
                continue
            # a step over a change of the input's direction or of stability: located, then on from there
            turned = (nxt.t[-1] > 0) != (p.t[-1] > 0) and abs(nxt.t[-1]) + abs(p.t[-1]) > 0
            if nxt.negative != p.negative or turned:
                found = self._locate(p, nxt, ds, turned)
                if stop:
                    lost = [e for e in found if (e.before == 0 and e.after > 0) or e.kind == "limit point"]
                    if lost and lost[0].value <= self.hi:
                        events += found[:found.index(lost[0]) + 1]
                        pts.append(self.point(lost[0].U, lost[0].value, p.t))
                        ended = "critical"
                        break
                events += found
            past = nxt.lam > self.hi if start.t[-1] >= 0 else nxt.lam < self.lo
            if past:
                # the end: the state at the span's end by the corrector in lambda alone
                end_lam = self.hi if nxt.lam > self.hi else self.lo if nxt.lam < self.lo else nxt.lam
                U = self.natural(p.U + (nxt.U - p.U) * ((end_lam - p.lam) / (nxt.lam - p.lam or 1.0)), end_lam)
                if U is not None and (self.lo <= end_lam <= self.hi):
                    pts.append(self.point(U, end_lam, p.t))
                else:
                    pts.append(nxt)
                ended = "end"
                break
            if (nxt.lam < self.lo - 1e-9 * self.span and start.t[-1] >= 0) or \
                    (nxt.lam > self.hi + 1e-9 * self.span and start.t[-1] < 0):
                ended = "returned"
                break
            pts.append(nxt)
            if its <= 4:
                ds = min(ds * 1.5, opt["max_step"] * self.span)
            elif its >= 8:
                ds *= 0.6
        return self._branch(name, pts, events, ended)

    def _branch(self, name, pts, events, ended):
        return Branch(name, np.array([p.lam for p in pts]), np.array([p.F for p in pts]),
                      np.array([p.negative for p in pts]), np.array([p.U for p in pts]), events, ended)

    def _refine(self, c: _Point, mult: int) -> _Point:
        """A bifurcation brought to the solver's tolerance: Newton on the critical eigenvalue mu(lambda) = 0
        along the path, dmu/dlambda = psi . (d(K psi)/dU dU/dlambda + d(K psi)/dlambda) exact (K psi by
        the graph's jtimes). Each state is a full Newton solve at its lambda while mu is well away from 0
        (there Newton fixes the state's component along the critical mode too: on the principal path);
        once mu is a 1e-7th of where it started, the last step is taken along the path's tangent without a
        solve (near the singular point a solve leaves that component undetermined to the residual's cube
        root: an imperfect state whose own mu is zero elsewhere)."""
        g = self.g
        mu0 = None
        for _ in range(12):
            crit = _critical(g, c.w, mult)
            mu = c.w[crit[0]]
            mu0 = abs(mu) if mu0 is None else mu0
            psi = c.v[:, crit[0]] * g.us
            q = g.q(self.q0, c.lam)
            h, K, hq, F = self.evaluate(c.U, c.lam)
            v = -_projected(g, K, hq, crit)
            eU, _, eq, *_ = g.f["curvature"](self.X, g.full(c.U), q, psi, 0.0)
            dmu = psi @ (eU[:, :g.n] @ v + eq.ravel())
            if not (np.isfinite(dmu) and dmu != 0):
                break
            step = -mu / dmu                                # internal units of lambda
            lam = c.lam + step / g.qs
            if abs(mu) <= 1e-7 * mu0 or abs(step / g.qs) <= 1e-14 * self.span:
                return self.point(c.U + v * step, lam, c.t)
            U = self.natural(c.U + v * step, lam)
            if U is None:
                break
            c = self.point(U, lam, c.t)
        return c

    def _locate(self, p: _Point, nxt: _Point, ds, turned) -> list:
        """The events between p and nxt (an arclength ds apart): the critical eigenvalue's zero, or the
        input's turn, by Brent's method in the arclength from p."""
        cache = {}

        def at(s):
            if s not in cache:
                got, _ = self.corrector(self._z(p.U, p.lam) + s * p.t, p.t)
                if got is None:
                    raise ConvergenceError("the corrector failed while locating a critical point")
                cache[s] = self.point(got[0], got[1], p.t)
            return cache[s]

        xtol = self.opt["locate"] * self.span
        events = []
        if nxt.negative != p.negative:
            grow = nxt.negative > p.negative
            # the eigenvalue that crosses: the smallest non-negative one before (growing), the largest
            # negative one before (shrinking); the constraint multipliers' negatives come first
            idx = self.g.m + (p.negative if grow else p.negative - 1)

            def mu(s):
                return at(s).w[idx] if s > 0 else p.w[idx]
            try:
                from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
                s_star = brentq(mu, 0.0, ds, xtol=xtol, rtol=4 * np.finfo(float).eps) if mu(0.0) * mu(ds) < 0 else ds
            except (ValueError, ConvergenceError):
                s_star = ds
            c = at(s_star) if s_star > 0 else p
            # how many eigenvalues reach zero here together: those within a thousandth of the crossing
            # one's distance from zero at the bracket's start (two identical beams buckle at once)
            near = max(1e-3 * abs(p.w[idx]), ZERO * np.abs(c.w).max())
            mult = max(int(np.sum(np.abs(c.w[self.g.m:]) <= near)), 1)
            mult = min(mult, abs(nxt.negative - p.negative))
            after = p.negative + (mult if grow else -mult)
            mode = c.v[:, idx]
            mode = mode / mode[np.argmax(np.abs(mode))]
            # phi . h_lambda: 0 at a bifurcation (the path passes), not at a limit point
            _, K, hq, _ = self.evaluate(c.U, c.lam)
            psi = c.v[:, idx] * self.g.us
            along = abs(psi @ hq) / (np.linalg.norm(psi) * np.linalg.norm(hq) + 1e-300)
            kind = "bifurcation" if along < 1e-6 and abs(c.t[-1]) > 1e-6 else "limit point"
            if kind == "bifurcation":
                # from the bracket's clean start, not Brent's last point: near the singular point every
                # corrector solve amplifies round-off along the critical mode (an imperfection that moves
                # the crossing); the refinement's steps leave that mode out
                c = self._refine(p, mult)
                crit = _critical(self.g, c.w, mult)
                mode = c.v[:, crit[0]] / c.v[np.argmax(np.abs(c.v[:, crit[0]])), crit[0]]
            events.append(Event(kind, c.lam, c.F, p.negative, after, mode, mult, c.U))
        if turned:
            def tl(s):
                return at(s).t[-1] if s > 0 else p.t[-1]
            try:
                from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
                s_star = brentq(tl, 0.0, ds, xtol=xtol) if tl(0.0) * tl(ds) < 0 else ds
            except (ValueError, ConvergenceError):
                s_star = ds
            c = at(s_star)
            if not any(e.kind == "limit point" and abs(e.value - c.lam) < 1e-6 * self.span for e in events):
                mode = c.v[:, self.g.m + min(c.negative, c.w.size - 1)]
                events.append(Event("limit point", c.lam, c.F, p.negative, nxt.negative, mode / mode[np.argmax(np.abs(mode))],
                                    1, c.U))
        return events

    # -- the followed path --------------------------------------------------------------------------

    def trace_until_loss(self, start: _Point, name: str) -> tuple[Branch, Event | None]:
        """Follow from ``start`` while stable: up to the first event that costs the stability or turns
        the input back (that event's state the branch's last point), or the span's end."""
        b = self.trace(start, name, stop=True)
        return b, (b.events[-1] if b.ended == "critical" else None)

    def leave(self, e: Event, principal: Branch) -> _Point | None:
        """The stable state just past event ``e`` a device reaches: along the critical modes off the
        principal path (a bifurcation), else a stable state of the principal path there, else a push
        along the modes from the event's state (a jump)."""
        lam1 = e.value + self.opt["switch"] * self.span
        if lam1 > self.hi:
            return None
        here = self.point(e.U, e.value)
        candidates = []
        guess = _interpolate(principal, lam1)
        if guess is not None:           # the principal path, where it is stable there (rejoined, or jumped to)
            candidates.append(guess)
        # the critical modes (declared coordinates), pushed both ways, the push grown
        modes = here.v[:, _critical(self.g, here.w, e.multiplicity)]
        push = modes.sum(axis=1)
        push = push / np.abs(push).max()
        for a in (1e-3, 1e-2, 1e-1, 0.5):
            for sign in (1.0, -1.0):
                candidates.append(e.U + sign * a * self.span * push * self.g.us)
        for U0 in candidates:
            U = self.natural(U0, lam1)
            for _ in range(4):          # still unstable: pushed along its own negative modes again
                if U is None:
                    break
                p = self.point(U, lam1)
                if p.negative == 0:
                    break
                neg = p.v[:, self.g.m: self.g.m + p.negative].sum(axis=1)
                U = self.natural(U + 0.1 * self.span * neg / np.abs(neg).max() * self.g.us, lam1)
            if U is None:
                continue
            p = self.point(U, lam1)
            if p.negative == 0:
                return self.point(U, lam1, None, forward=True)
        return None


def _principal_stretch(tr: _Tracer, principal: Branch, p: _Point, name: str):
    """(the principal path's stretch from state p up to its next loss of stability, that event), where p
    is on the principal path and it goes forward there; else None."""
    U = _interpolate(principal, p.lam)
    if U is None or np.max(np.abs((U - p.U) / tr.g.us)) > 1e-4 * tr.span or p.t[-1] <= 0:
        return None
    k0 = int(np.searchsorted(principal.values, p.lam, side="right"))
    if np.any(np.diff(principal.values[:k0 + 1]) <= 0):
        return None                                 # the principal path folds before p: not a plain stretch
    lost = next((e for e in principal.events if e.value > p.lam and
                 ((e.before == 0 and e.after > 0) or e.kind == "limit point")), None)
    end = lost.value if lost is not None else np.inf
    ks = [k for k in range(k0, len(principal.values)) if principal.values[k] < end]
    if ks and np.any(np.diff(principal.values[ks]) <= 0):
        return None
    values = np.r_[p.lam, principal.values[ks]]
    force = np.r_[p.F, principal.force[ks]]
    negative = np.r_[p.negative, principal.negative[ks]]
    Us = [p.U] + [principal.U[k] for k in ks]
    events = [e for e in principal.events if p.lam < e.value < end]
    if lost is not None:
        # the event's own state is reached stable (it is critical: its count is the one before)
        values, force, negative = np.r_[values, lost.value], np.r_[force, lost.force], np.r_[negative, lost.before]
        Us.append(lost.U)
        events.append(lost)
    return Branch(name, values, force, negative, np.array(Us), events, "critical" if lost else principal.ended), lost


def _interpolate(branch: Branch, lam):
    """The branch's state at ``lam`` by linear interpolation of its nearest points (None outside)."""
    v = branch.values
    for k in range(len(v) - 1):
        a, b = v[k], v[k + 1]
        if min(a, b) <= lam <= max(a, b) and a != b:
            s = (lam - a) / (b - a)
            return branch.U[k] + s * (branch.U[k + 1] - branch.U[k])
    return None
