"""Paths through a snap: the equilibrium path of a beam frame past its limit points and bifurcations,
the stability of each state, the path quantities of a bistable mechanism and their exact sensitivities.

A beam frame's equilibrium h(U, lambda; X) = 0 under one controlling input lambda (a prescribed
displacement, or a load) is a curve in (U, lambda). :func:`snap_path` follows it by pseudo-arclength
continuation (Keller): a step along the tangent t, [K, h_lambda] t = 0, then Newton on h = 0 together
with t . (z - z_pred) = 0, which stays regular at a limit point of lambda where K = dh/dU is singular.
Each state's stability is the number of negative eigenvalues of the tangent stiffness K on the free
degrees of freedom (:func:`mechtol.stability`); where it changes, the critical eigenvalue is brought
to zero by Brent's method in the arclength (to :data:`~mechtol.analysis.continuation.DEFAULTS` ``locate`` of the path's span), and the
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
from dataclasses import dataclass, field

import numpy as np

from ..errors import ArgumentError, ConvergenceError
from ..solver.assembly import solve
from ..tables import summarized
from .continuation import DEFAULTS, Branch, Event, _critical, _Graph, _interpolate, _principal_stretch, _projected, _Tracer
from .stability import stability

__all__ = ["DEFAULTS", "Branch", "Event", "PathQuantity", "SnapPath", "snap_path"]

log = logging.getLogger(__name__)

@summarized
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


@summarized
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
    start : Solution, optional
        The state the paths start from (its inputs are the other inputs' values); :meth:`solution`
        needs it.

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
    start: object = field(default=None, repr=False)

    @property
    def bifurcations(self) -> list:
        """The principal path's bifurcations."""
        return [e for e in self.principal.events if e.kind == "bifurcation"]

    def solution(self, value: float):
        """The state a device driven from the path's start to ``value`` rests in: on the followed path.

        Newton from the followed path's states at ``value`` (interpolated between the two traced states
        around it, on a stable stretch), checked stable and on that stretch.

        Parameters
        ----------
        value : float
            The path's input (declared unit), within its span.

        Returns
        -------
        solution : Solution
            At the path's parameters and its other inputs, as :func:`mechtol.solve` returns one.

        Raises
        ------
        ArgumentError
            ``value`` is outside the followed path, or on none of its stable stretches (within a snap).
        ConvergenceError
            Newton does not reach a stable state on the followed path there.

        Examples
        --------
        >>> import mechtol
        >>> p = snap_path(mechtol.load("problems/bistable_chevron.toml"))   # doctest: +SKIP
        >>> round(p.solution(30.0).outputs["F"], 4)                           # doctest: +SKIP
        8.7386
        """
        value = float(value)
        if self.start is None:
            raise ArgumentError("this path was built without its start state (SnapPath from snap_path has one)")
        for b, nxt in zip(self.followed, self.followed[1:] + [None]):
            v, ok = b.values, b.stable
            for i in range(len(v) - 1):
                if ok[i] and ok[i + 1] and min(v[i], v[i + 1]) <= value <= max(v[i], v[i + 1]):
                    t = (value - v[i]) / (v[i + 1] - v[i]) if v[i + 1] != v[i] else 0.0
                    near = (b.U[i + 1], b.U[i]) if t > 0.5 else (b.U[i], b.U[i + 1])
                    return self._newton(value, (b.U[i] + t * (b.U[i + 1] - b.U[i]), *near), b.U[i + 1] - b.U[i])
            # just past a switch, before the next stretch's first traced state: from that state
            if nxt is not None and nxt.stable[0] and min(v[-1], nxt.values[0]) <= value <= max(v[-1], nxt.values[0]):
                t = (value - v[-1]) / (nxt.values[0] - v[-1]) if nxt.values[0] != v[-1] else 1.0
                return self._newton(value, (b.U[-1] + t * (nxt.U[0] - b.U[-1]), nxt.U[0]), nxt.U[0] - b.U[-1])
        d, _, s = self.followed_curve()
        raise ArgumentError(f"{self.input} = {value:g} is on no stable stretch of the followed path (it runs from "
                            f"{d.min():g} to {d.max():g} {self.model.inputs[self.input].unit or ''}, stable on "
                            f"{int(s.sum())} of its {s.size} states): within a snap no device rests")

    def _newton(self, value, guesses, stride):
        """Newton at ``value`` from each of ``guesses`` in turn (the interpolation first, then the traced
        states around it: near a critical point Newton's basin is small); the first stable state within
        half a stride of the first guess is the answer."""
        c, n = self.model.compiled, len(guesses[0])
        declared = {p: float(x) for p, x in zip(c.parameter_names, self.X / c.x_scale) if p in self.model.parameters}
        at = {**self.start.at, self.input: value}
        why = "no guess converged"
        for U0 in guesses:
            try:
                sol = solve(self.model, at, parameters=declared,
                            guess=np.concatenate([U0, np.zeros(c.U.shape[0] - n)]) / c.u_scale)
            except ConvergenceError as err:
                why = str(err)
                continue
            if stability(sol).negative == 0 and np.abs(sol.U[:n] - guesses[0]).max() <= 0.5 * max(np.abs(stride).max(), 1e-12):
                return sol
            why = "Newton reached a state off the followed path (unstable, or on another branch)"
        raise ConvergenceError(f"no state on the followed path found at {self.input} = {value:g}: {why}")

    def followed_curve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(input, force, stable) along the followed path, its stretches joined (declared units)."""
        d = np.concatenate([b.values for b in self.followed])
        F = np.concatenate([b.force for b in self.followed])
        s = np.concatenate([b.stable for b in self.followed])
        return d, F, s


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
        Continuation options, merged over :data:`~mechtol.analysis.continuation.DEFAULTS`.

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
    input = path_input(model, input)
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
    return SnapPath(model, input, force, X, principal, followed, transitions, quantities, bistable, start)


def path_input(model, input: str | None = None) -> str | None:
    """The input a path is traced along: ``input``, else the ``[path]`` table's, else the first swept input."""
    spec = model.path_spec
    return input or (spec.input if spec is not None else None) or next(
        (i.name for i in model.inputs.values() if i.sweep), None)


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
            from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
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
                from scipy.optimize import brentq      # here: scipy.optimize takes a quarter of a second to import
                l = brentq(force_at, a[0], b[0], xtol=tr.opt["locate"] * tr.span, rtol=4 * np.finfo(float).eps)
                U = tr.natural(_interpolate(branch, l), l)
                if tr.point(U, l).negative == 0:
                    out["d_stable2"] = _declared(tr, "d_stable2", g.qs, sens.zero(U, l), d_unit, "implicit function",
                                                 "zero crossing", l)
                break
    return out
