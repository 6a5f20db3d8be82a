"""Paths through a snap: the equilibrium path of a beam frame past its limit points and bifurcations,
the stability of each state, the path quantities of a bistable mechanism and their exact sensitivities.

A beam frame's equilibrium h(U, lambda; X) = 0 under one controlling input lambda (a prescribed
displacement, or a load) is a curve in (U, lambda). :func:`snap_path` follows it by pseudo-arclength
continuation (Keller): a step along the tangent t, [K, h_lambda] t = 0, then Newton on h = 0 together
with t . (z - z_pred) = 0, which stays regular at a limit point of lambda where K = dh/dU is singular.
Each state's stability is the number of negative eigenvalues of the tangent stiffness K on the free
degrees of freedom (:func:`mechtol.stability`); where it changes, the critical eigenvalue is brought
to zero by Brent's method in the arclength (to :data:`DEFAULTS` ``locate`` of the path's span), and the
point is labelled a *limit point* (the tangent's lambda turns: phi . h_lambda != 0) or a *bifurcation*
(phi . h_lambda = 0: a mode the path does not follow appears, the path goes on through it). Where the
controlling input turns back (a fold) the point is a limit point too.

**The principal path** is the one continued from the declared input without imperfection. **The
followed path** is the one a device under this control goes through: the principal path while it is
stable; at a bifurcation where it loses its stability, the branch that leaves it along the critical
modes (Newton from the bifurcation pushed along them, the push grown until it lands off the
principal path on a state with fewer negative eigenvalues); at a limit point or a fold of the input,
a jump to a stable state just past it. Both are reported, each state labelled.

**Path quantities** on the followed path (declared units): ``F_snap``, the first local maximum of the
force (a smooth maximum, or a kink where the path switches branch at a bifurcation), and ``d_snap``
where it is; ``F_min``, the least force after it (negative: the force that pulls the mechanism back),
and ``d_min``; ``d_stable2``, where the force returns to zero rising on a stable stretch (the second
stable position); ``F_bif`` and ``d_bif``, the principal path's first bifurcation. ``bistable``: the
force goes below zero and returns.

**Sensitivities**, exact, from the graph's own derivatives (CasADi's jtimes and jacobian of h):

- at a smooth extremum of F(lambda) (dF/dlambda = 0), the envelope theorem: dF*/dX = dF/dX at fixed
  lambda, the DLM sensitivity there; its place from the extended system h = 0, K v + h_lambda = 0,
  g = F_U v + F_lambda = 0: dlambda*/dX = -(dg/dX)/(dg/dlambda);
- at a zero of the force, dlambda/dX = -(dF/dX)/(dF/dlambda);
- at a bifurcation, the extended system h = 0, K phi = 0, |phi| = 1: K is symmetric, so phi is its own
  left null vector and the critical eigenvalue mu moves by dmu = phi . dK phi (dK along the path, U's
  own derivative the principal path's, K^+ on the complement of phi); dlambda*/dX =
  -(dmu/dX)/(dmu/dlambda), and the force there dF*/dX = F_X + F_U dU/dX + (dF/dlambda) dlambda*/dX;
- at a limit point, the same system is regular (Moore and Spence) and is solved for d(U, lambda, phi)/dX.

Each quantity says which in its ``method``.

Examples
--------
The chevron of problems/bistable_chevron.toml buckles at d = 1.5 um, where its snap force is:

>>> import mechtol
>>> p = snap_path(mechtol.load("problems/bistable_chevron.toml"))          # doctest: +SKIP
>>> round(p.quantities["F_snap"].value, 2), p.bistable                     # doctest: +SKIP
(62.1, True)
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import casadi
import numpy as np
from scipy.optimize import brentq

from ..errors import ArgumentError, ConvergenceError, MechtolError
from ..solver.assembly import solve
from ..solver.newton import RTOL, checkpoint

__all__ = ["DEFAULTS", "Branch", "Event", "PathQuantity", "SnapPath", "snap_path", "SnapYield", "snap_yield"]

log = logging.getLogger(__name__)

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

#: an eigenvalue within this fraction of the largest |eigenvalue| is zero (neither sign)
ZERO = 1e-12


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


@dataclass(frozen=True)
class PathQuantity:
    """A path quantity with its exact sensitivities.

    Parameters
    ----------
    name : str
        ``F_snap``, ``d_snap``, ``F_min``, ``d_min``, ``d_stable2``, ``F_bif`` or ``d_bif``.
    value : float
        Its value (declared unit).
    unit : str or None
        Its unit (the force's or the input's).
    sensitivity : dict
        d(value)/d(parameter) for every toleranced parameter, declared units.
    method : str
        How the sensitivity was had: ``"envelope theorem"``, ``"extended system (bifurcation)"``,
        ``"extended system (limit point)"``, ``"extended system (extremum)"``, ``"implicit function"``.
    where : str
        What kind of point it is (``"smooth maximum"``, ``"bifurcation"``, ``"zero crossing"``, ...).

    Examples
    --------
    >>> PathQuantity("F_snap", 62.0, "uN", {"w": 40.0}, "envelope theorem", "smooth maximum").unit
    'uN'
    """

    name: str
    value: float
    unit: str | None
    sensitivity: dict
    method: str
    where: str


@dataclass(frozen=True)
class SnapPath:
    """The principal and followed paths of a beam frame through its snap, and their quantities.

    Parameters
    ----------
    model : Model
        The model (a beam frame).
    input, force : str
        The controlling input and the followed force output.
    X : ndarray
        The parameters the paths were traced at (internal units).
    principal : Branch
        The path continued from the start without imperfection.
    followed : list of Branch
        The stretches a device goes through, in order (the first one the principal path's start).
    transitions : list of Event
        Where the followed path leaves one stretch for the next (a bifurcation switched, a jump).
    quantities : dict
        name -> :class:`PathQuantity` (those that exist on this path).
    bistable : bool
        The followed force goes below zero and returns to zero on a stable stretch.

    Examples
    --------
    >>> import mechtol
    >>> p = snap_path(mechtol.load("problems/bistable_chevron.toml"))
    >>> [e.kind for e in p.transitions]
    ['bifurcation', 'bifurcation']
    """

    model: object = field(repr=False)
    input: str
    force: str
    X: np.ndarray = field(repr=False)
    principal: Branch
    followed: list
    transitions: list
    quantities: dict
    bistable: bool

    @property
    def bifurcations(self) -> list:
        """The principal path's bifurcations."""
        return [e for e in self.principal.events if e.kind == "bifurcation"]

    def followed_curve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(input, force, stable) along the followed path, its stretches joined (declared units)."""
        d = np.concatenate([b.values for b in self.followed])
        F = np.concatenate([b.force for b in self.followed])
        s = np.concatenate([b.stable for b in self.followed])
        return d, F, s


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
        frame = model.frame
        #: rigid bodies' constraint multipliers: their count is subtracted from the negative count
        self.m = sum(3 for ln in frame.lines if ln.rigid)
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

    def state(self, U, lam, prev_t=None):
        return self.point(U, lam, prev_t)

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


# -- sensitivities ----------------------------------------------------------------------------------

class _Sensitivity:
    """Exact derivatives of path quantities in the parameters X (internal units), at states of the path."""

    def __init__(self, tracer: _Tracer):
        self.t, self.g = tracer, tracer.g

    def _at(self, U, lam):
        g, X = self.g, self.t.X
        q = g.q(self.t.q0, lam)
        h, K, hq, F, FU, Fq = g.step(X, g.full(U), q)
        A, FX = (np.array(m) for m in g.f["first"](X, g.full(U), q))
        return q, K, hq, FU, Fq, A, FX.ravel()

    def force_at(self, U, lam):
        """dF/dX at fixed lambda (the DLM), dU/dX, dU/dlambda, dF/dlambda (internal)."""
        q, K, hq, FU, Fq, A, FX = self._at(U, lam)
        dU = -np.linalg.solve(K, A)
        v = -np.linalg.solve(K, hq)
        return FX + FU @ dU, dU, v, Fq + FU @ v

    def extremum(self, U, lam):
        """(dF*/dX, dlambda*/dX) at a smooth extremum of F(lambda): the envelope theorem and the extended
        system h = 0, K v + h_lambda = 0, g = F_U v + F_lambda = 0."""
        g, X = self.g, self.t.X
        q, K, hq, FU, Fq, A, FX = self._at(U, lam)
        dU = -np.linalg.solve(K, A)
        v = -np.linalg.solve(K, hq)
        eU, eX, eq, gU, gX, gq = (np.array(m) for m in g.f["curvature"](X, g.full(U), q, v, 1.0))
        eU, eq, gU, gX, gq = eU[:, :g.n], eq.ravel(), gU.ravel()[:g.n], gX.ravel(), gq.item()
        dv_dX = -np.linalg.solve(K, eU @ dU + eX)
        dv_dq = -np.linalg.solve(K, eU @ v + eq)
        dg_dX = gX + gU @ dU + FU @ dv_dX
        dg_dq = gq + gU @ v + FU @ dv_dq
        return FX + FU @ dU, -dg_dX / dg_dq

    def zero(self, U, lam):
        """dlambda/dX where F = 0 (the implicit function theorem)."""
        dF, _, _, slope = self.force_at(U, lam)
        return -dF / slope

    def critical(self, e: Event):
        """(dF*/dX, dlambda*/dX) at a bifurcation (the critical eigenvalue's zero on a path that goes on
        through it) or a limit point (Moore and Spence's regular extended system)."""
        g, X = self.g, self.t.X
        p = self.t.point(e.U, e.value)
        crit = _critical(g, p.w, e.multiplicity)
        phi = p.v[:, crit[0]]
        psi = phi * g.us                       # internal coordinates
        q, K, hq, FU, Fq, A, FX = self._at(e.U, e.value)
        eU, eX, eq, *_ = (np.array(m) for m in g.f["curvature"](X, g.full(e.U), q, psi, 0.0))
        eU, eq = eU[:, :g.n], eq.ravel()
        if e.kind == "bifurcation":
            dU = -_projected(g, K, A, crit)
            v = -_projected(g, K, hq, crit)
            dmu_dX = psi @ (eU @ dU + eX)
            dmu_dq = psi @ (eU @ v + eq)
            dlam = -dmu_dX / dmu_dq
            return FX + FU @ dU + (Fq + FU @ v) * dlam, dlam
        # a limit point: [[K, h_lambda, 0], [(K psi)_U, (K psi)_lambda, K], [0, 0, psi^T]] d(U, lambda, psi)/dX
        # = -[A; (K psi)_X; 0]
        n = g.n
        J = np.zeros((2 * n + 1, 2 * n + 1))
        J[:n, :n], J[:n, n] = K, hq
        J[n:2 * n, :n], J[n:2 * n, n], J[n:2 * n, n + 1:] = eU, eq, K
        J[2 * n, n + 1:] = psi
        rhs = -np.vstack([A, eX, np.zeros((1, A.shape[1]))])
        d = np.linalg.lstsq(J, rhs, rcond=1e-14)[0]
        return FX + FU @ d[:n] + Fq * d[n], d[n]


# -- the analysis -----------------------------------------------------------------------------------

def snap_path(model, *, input: str | None = None, force: str | None = None, parameters: dict | None = None,
              options: dict | None = None) -> SnapPath:
    """The principal and the followed equilibrium paths of a beam frame through its snap, with the
    stability of each state, the located critical points and the path quantities with their exact
    sensitivities (module docstring).

    Parameters
    ----------
    model : Model
        A beam frame ([frame] in a problem file) whose controlling input has a sweep (its span).
    input : str, optional
        The controlling input (default: the problem's [path] ``input``, else the one with a sweep).
    force : str, optional
        The force output followed (default: the problem's [path] ``force``).
    parameters : dict, optional
        Parameters away from their means (declared units): one build's path.
    options : dict, optional
        Continuation options, merged over :data:`DEFAULTS`.

    Returns
    -------
    path : SnapPath

    Raises
    ------
    ArgumentError
        Not a beam frame, no force named, or the input has no sweep.
    ConvergenceError
        The start does not solve, or no stable state is found past a critical point.

    Examples
    --------
    >>> import mechtol
    >>> p = snap_path(mechtol.load("problems/bistable_chevron.toml"))          # doctest: +SKIP
    >>> p.bifurcations[0].multiplicity                                          # doctest: +SKIP
    2
    """
    opt = {**DEFAULTS, **(options or {})}
    unknown = set(opt) - set(DEFAULTS)
    if unknown:
        raise ArgumentError(f"unknown path options {', '.join(sorted(unknown))} (known: {', '.join(DEFAULTS)})")
    if getattr(model, "frame", None) is None:
        raise ArgumentError("a path through a snap follows a beam frame's equilibrium ([frame] in a problem "
                            f"file): {model.name} has none")
    spec = model.path_spec
    force = force or (spec.force if spec is not None else None)
    if force is None:
        raise ArgumentError("name the force to follow (force=..., or a [path] table's force)")
    c = model.compiled
    if force not in c.output_names:
        raise ArgumentError(f"'{force}' is not an output of {model.name}")
    input = input or (spec.input if spec is not None else None) or next(
        (i.name for i in model.inputs.values() if i.sweep), None)
    if input is None or input not in model.inputs or not model.inputs[input].sweep:
        raise ArgumentError("the path's input needs a sweep = [start, stop, count] (its span)")
    lo, hi = (float(v) for v in model.inputs[input].sweep[:2])
    if not hi > lo:
        raise ArgumentError(f"the sweep of {input} must rise (from {lo:g} to {hi:g})")
    g = _Graph(model, input, force)
    start = solve(model, at={input: lo}, parameters=parameters)
    X, q0 = start.X, start.q
    tr = _Tracer(g, X, q0, lo, hi, opt)
    first = tr.point(start.U[:g.n], lo)
    principal = tr.trace(first, "principal")
    followed, transitions = [], []
    p = first
    for _ in range(8):
        name = "followed" if not followed else f"followed {len(followed) + 1}"
        # a stretch on the principal path is the principal path's own points (traced once)
        b, e = _principal_stretch(tr, principal, p, name) or tr.trace_until_loss(p, name)
        if e is not None and e.kind == "limit point":
            # a branch that turns back where it meets the principal path again (a bowed branch whose bow
            # vanishes): it rejoins there, at the principal path's located bifurcation
            meet = [x for x in principal.events if x.kind == "bifurcation" and x.after < x.before
                    and abs(x.value - e.value) < 1e-3 * tr.span]
            if meet:
                e = meet[0]
                b = Branch(b.name, np.r_[b.values[:-1], e.value], np.r_[b.force[:-1], e.force], b.negative,
                           np.vstack([b.U[:-1], e.U]), b.events[:-1] + [e], b.ended)
        followed.append(b)
        if e is None:
            break
        nxt = tr.leave(e, principal)
        transitions.append(e)
        if nxt is None:
            if e.value + opt["switch"] * tr.span <= hi:
                raise ConvergenceError(f"no stable state found past the {e.kind} at {input} = {e.value:.6g}")
            break
        p = nxt
    quantities = _quantities(tr, followed, transitions, principal, model, input, force)
    bistable = "F_min" in quantities and quantities["F_min"].value < 0 and "d_stable2" in quantities
    return SnapPath(model, input, force, X, principal, followed, transitions, quantities, bistable)


def _declared(tr: _Tracer, name, value_int_scale, sens, unit, method, where, value):
    c = tr.g.c
    out = {}
    for k, pname in enumerate(c.parameter_names):
        if k < c.toleranced.size and c.toleranced[k]:
            out[pname] = float(sens[k] * c.x_scale[k] / value_int_scale)
    return PathQuantity(name, float(value), unit, out, method, where)


def _quantities(tr: _Tracer, followed, transitions, principal, model, input, force) -> dict:
    """The path quantities of the module docstring, located and differentiated."""
    g = tr.g
    sens = _Sensitivity(tr)
    F_unit, d_unit = model.compiled.model.outputs[force].unit, model.inputs[input].unit
    out = {}
    bif = [e for e in principal.events if e.kind == "bifurcation"]
    if bif:
        dF, dl = sens.critical(bif[0])
        how = "extended system (bifurcation)"
        out["F_bif"] = _declared(tr, "F_bif", g.ys, dF, F_unit, how, "bifurcation", bif[0].force)
        out["d_bif"] = _declared(tr, "d_bif", g.qs, dl, d_unit, how, "bifurcation", bif[0].value)
    # the followed path as one sequence of states: (lambda, F, U, segment, is the transition's event)
    seq = []
    for i, b in enumerate(followed):
        for k in range(len(b.values)):
            seq.append((b.values[k], b.force[k], b.U[k], i, i < len(transitions) and k == len(b.values) - 1))
    if len(seq) < 3:
        return out

    def slope(a, b):
        return (seq[b][1] - seq[a][1]) / ((seq[b][0] - seq[a][0]) or 1e-300)

    def extremum(k, kind):
        """Quantities at seq[k], a local extremum: a transition's event (a kink) or a smooth one located."""
        lam, F, U, seg, is_event = seq[k]
        if is_event:
            e = transitions[seg]
            dF, dl = sens.critical(e)
            return lam, F, dF, dl, f"extended system ({e.kind})", f"{e.kind} (a kink)"
        if k == len(seq) - 1:
            dF, *_ = sens.force_at(U, lam)
            return lam, F, dF, np.zeros_like(dF), "envelope theorem", "the span's end"
        a, b = max(k - 1, 0), min(k + 1, len(seq) - 1)
        lo_, hi_ = seq[a][0], seq[b][0]
        branch = followed[seg]

        def state(l):
            U0 = _interpolate(branch, l)
            U1 = tr.natural(U0 if U0 is not None else U, l)
            if U1 is None:
                raise ConvergenceError(f"no state at {input} = {l:.6g} while locating the {kind}")
            return U1

        def slope_at(l):
            return sens.force_at(state(l), l)[3]
        if seq[a][3] == seq[b][3] == seg and slope_at(lo_) * slope_at(hi_) < 0:
            l = brentq(slope_at, lo_, hi_, xtol=tr.opt["locate"] * tr.span, rtol=4 * np.finfo(float).eps)
            U = state(l)
            dF, dl = sens.extremum(U, l)
            Fl = tr.evaluate(U, l)[3] / g.ys
            return l, Fl, dF, dl, "envelope theorem; its place by the extended system (extremum)", f"smooth {kind}"
        dF, *_ = sens.force_at(U, lam)
        return lam, F, dF, np.zeros_like(dF), "envelope theorem", f"{kind} on the grid (not located)"

    # the first local maximum: the slope turns from rising to falling
    snap = next((k for k in range(1, len(seq) - 1) if slope(k - 1, k) > 0 and slope(k, k + 1) <= 0), None)
    if snap is None:
        return out
    lam, F, dF, dl, how, where = extremum(snap, "maximum")
    out["F_snap"] = _declared(tr, "F_snap", g.ys, dF, F_unit, how, where, F)
    out["d_snap"] = _declared(tr, "d_snap", g.qs, dl, d_unit, how, where, lam)
    rest = range(snap + 1, len(seq))
    kmin = min(rest, key=lambda k: seq[k][1])
    lam, F, dF, dl, how, where = extremum(kmin, "minimum")
    out["F_min"] = _declared(tr, "F_min", g.ys, dF, F_unit, how, where, F)
    out["d_min"] = _declared(tr, "d_min", g.qs, dl, d_unit, how, where, lam)
    if F < 0:
        for k in range(kmin, len(seq) - 1):
            a, b = seq[k], seq[k + 1]
            if a[1] < 0 <= b[1] and a[3] == b[3]:
                branch = followed[a[3]]

                def force_at(l):
                    U0 = _interpolate(branch, l)
                    U1 = tr.natural(U0, l)
                    if U1 is None:
                        raise ConvergenceError(f"no state at {input} = {l:.6g} while locating the zero")
                    return tr.evaluate(U1, l)[3] / g.ys
                l = brentq(force_at, a[0], b[0], xtol=tr.opt["locate"] * tr.span, rtol=4 * np.finfo(float).eps)
                U = tr.natural(_interpolate(branch, l), l)
                if tr.point(U, l).negative == 0:
                    out["d_stable2"] = _declared(tr, "d_stable2", g.qs, sens.zero(U, l), d_unit, "implicit function",
                                                 "zero crossing", l)
                break
    return out


# -- yield over the builds --------------------------------------------------------------------------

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
        The nominal path (:func:`snap_path`).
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
