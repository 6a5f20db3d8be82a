"""Joints with play and geometric tolerance zones: 2-D vectors in the vector loops.

The thesis (Section 2.3) names joint clearance "usually the largest cause of mechanical
error" in rigid linkages and leaves it out. A revolute joint with clearance puts the pin's
centre a vector v from the hole's, |v| = r <= c, with c = (D_hole - D_pin) / 2 the
difference of two toleranced diameters; every loop through the joint carries v as one more
vector. A position tolerance zone of a feature (GD&T, ASME Y14.5) is the same kind of
vector: the feature lies v from its true position, |v| <= t/2. Chase, Gao, Magleby and
Sorensen (1996, "Including geometric feature variations in tolerance analysis of mechanical
assemblies", IIE Transactions 28) add such variations to 2-D vector loops as small
translations; a flatness or profile zone is the one-dimensional case, an offset along the
surface's normal within -+t/2 (an ordinary parameter, declared by :meth:`~mechtol.model.model.Model.feature`).

How the pin sits in its hole is chosen per joint (:data:`~mechtol.model.declarations.CLEARANCE_MODELS`):

``random``   random contact: r = c, at a direction phi uniform on the circle. First order,
             E[v] = 0 and Cov(v) = E[c^2] / 2 I, E[c^2] = E[c]^2 + Var(c).
``free``     the direction and the radius are free, r <= c; the worst case takes them where
             they hurt. Its statistics: v uniform in the disc, Cov(v) = E[c^2] / 4 I.
``force``    force-closed: the pin bears on the hole along the joint's reaction F (the force
             the pin exerts on the hole), v = c F / |F|, F being the model's own unknowns. The
             contact direction is then determined by the same implicit system: there is no
             random vector, and the diameters are ordinary parameters of the graph.

A position zone is ``uniform`` in its disc (Cov = R^2/4 I, R = t/2) or ``normal`` with 3
sigma at its edge (Cov = (R/3)^2 I).

The random vectors (``random`` and ``free`` joints, position zones) are **blocks**: two
columns of X each, ``NAME.x`` and ``NAME.y``, nominal 0. Their first-order covariance makes
them part of the RSS and the ellipse (:mod:`mechtol.analysis.dlm`); their worst case is the support
function of the disc, ``radius * ||S_block||``; Monte Carlo draws each from two standard
normals (:func:`draw`); vertex enumeration puts each on a grid of directions at its worst-case
radius, and the optimisation worst case constrains each to its disc.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("pin")
>>> _ = m.parameter("pin", 5.97, tol=0.01); _ = m.parameter("hole", 6.02, tol=0.01)
>>> _ = m.clearance("J", pin="pin", hole="hole")
>>> _ = m.unknown("x", 0.0); _ = m.unknown("y", 0.0)
>>> _ = m.loop(["x @ 0", "y @ 90deg", "-J"])        # the pin's centre, seen from the hole's
>>> _ = m.output("x", "x")
>>> b = m.compiled.blocks[0]
>>> b.name, b.columns, round(b.radius, 6)           # worst case: (6.03 - 5.96) / 2
('J', (2, 3), 0.035)
>>> round(b.sigma**2, 10) == round((0.025**2 + (0.01/3)**2 / 2) / 2, 10)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import MechtolError, ProblemError, located
from .expression import parse

__all__ = ["Block", "planar_names", "vector_terms", "blocks", "draw", "refuse", "ideal"]

#: how a block is drawn: on its circle (random contact), uniform in its disc, bivariate normal
DRAWS = ("contact", "disc", "normal")


@dataclass(frozen=True)
class Block:
    """A random 2-D vector of X: a joint's clearance or a feature's position zone.

    Attributes
    ----------
    name : str
        The joint or feature.
    draw : {"contact", "disc", "normal"}
        How Monte Carlo draws it (see the module's table).
    columns : tuple of int
        Its two columns in X, ``NAME.x`` and ``NAME.y``.
    radius : float
        Its worst-case radius (length units): c_max = (hole_max - pin_min) / 2, or t/2.
    sigma : float
        The standard deviation of each component, first order: Cov(v) = sigma^2 I.
    size : tuple
        How its clearance c follows X: ``("diameters", hole, pin)`` (indices in X),
        ``("parameter", k)`` or ``("constant", value)``.
    """

    name: str
    draw: str
    columns: tuple[int, int]
    radius: float
    sigma: float
    size: tuple

    def clearance(self, X):
        """c for parameter sets X (numpy, n_parameters or n_parameters x N), not below 0."""
        kind = self.size[0]
        if kind == "diameters":
            c = (X[self.size[1]] - X[self.size[2]]) / 2.0
        elif kind == "parameter":
            c = X[self.size[1]]
        else:
            c = np.full(np.shape(X)[1:], self.size[1])
        return np.maximum(c, 0.0)


def planar_names(model) -> list[str]:
    """The names of the model's blocks, in their order in X: random and free joints, then position zones."""
    return ([n for n, cl in model.clearances.items() if cl.planar]
            + [n for n, f in model.features.items() if f.kind == "position"])


def _clearance_sx(cl, lookup):
    """c = (hole - pin) / 2, or the radial clearance, as an SX expression of X."""
    for key in ("pin", "hole") + (("radial",) if isinstance(cl.radial, str) else ()):
        name = getattr(cl, key)
        if name is not None and name not in lookup.parameters:
            raise ProblemError(f"{key} = '{name}' is not a declared parameter")
    if cl.pin is not None:
        return (lookup(cl.hole) - lookup(cl.pin)) / 2.0
    return lookup(cl.radial) if isinstance(cl.radial, str) else casadi.SX(float(cl.radial))


def vector_terms(model, lookup, block_symbols, on_angle) -> dict:
    """NAME -> (v_x, v_y), the SX vector each clearance and feature puts in a loop.

    ``block_symbols``: NAME -> (x, y) symbols of the blocks. ``lookup.parameters`` names the
    declared parameters (a diameter must be one).
    """
    terms = dict(block_symbols)
    for name, cl in model.clearances.items():
        with located("clearances", name):
            c = _clearance_sx(cl, lookup)
            if cl.model != "force":
                continue
            try:
                F = [parse(f, lookup, candidates=lookup.names) for f in cl.reaction]
            except ProblemError as err:
                if model.equations:
                    raise
                raise ProblemError(f"{err}; a force-closed joint (model = \"force\") bears along the force "
                                   "through it, and this model has no [equations] that balance forces: write "
                                   "the equilibrium in [equations] with the joint's force among the [unknowns], "
                                   "or give the joint model = \"random\"") from None
            if all(f.is_zero() for f in F):
                raise ProblemError("reaction = [\"0\", \"0\"]: a force-closed joint needs a force through it "
                                   "to take its contact direction from")
            # v = c F / |F|: the pin's centre lies along the force it exerts on the hole
            scale = casadi.fmax(c, 0.0) / casadi.sqrt(F[0] * F[0] + F[1] * F[1])
            terms[name] = (scale * F[0], scale * F[1])
    for name, feat in model.features.items():
        if feat.kind == "position":
            continue
        with located("features", name):
            n = parse(feat.normal, lookup, candidates=lookup.names, on_angle=on_angle)
            on_angle(n)
            delta = lookup(name)
            terms[name] = (delta * casadi.cos(n), delta * casadi.sin(n))
    return terms


def blocks(model, first: int, mean, tol, covariance, units) -> tuple[Block, ...]:
    """The model's blocks, their columns from ``first`` on, and their statistics.

    ``mean``, ``tol``, ``covariance``: the declared parameters' (internal units); ``units``:
    each declared parameter's unit, to refuse a diameter in degrees.
    """
    names = list(model.parameters)
    out = []
    for k, name in enumerate(planar_names(model)):
        cols = (first + 2 * k, first + 2 * k + 1)
        if name in model.features:
            feat = model.features[name]
            R = feat.zone / 2.0
            out.append(Block(name, "disc" if feat.distribution == "uniform" else "normal", cols, R,
                             R / 2.0 if feat.distribution == "uniform" else R / 3.0, ("constant", R)))
            continue
        cl = model.clearances[name]
        with located("clearances", name):
            if cl.pin is not None:
                h, p = names.index(cl.hole), names.index(cl.pin)
                for j in (h, p):
                    if units[j] == "deg":
                        raise ProblemError(f"'{names[j]}' is an angle (unit = \"deg\"), not a diameter")
                for j, key in ((p, "pin"), (h, "hole")):
                    if not mean[j] > 0:
                        raise ProblemError(f"{key} = '{names[j]}': a diameter must be positive, "
                                           f"its nominal is {mean[j]:.6g}")
                mu = (mean[h] - mean[p]) / 2.0
                var = (covariance[h, h] + covariance[p, p] - 2 * covariance[h, p]) / 4.0
                c_max, size = (mean[h] + tol[h] - mean[p] + tol[p]) / 2.0, ("diameters", h, p)
            elif isinstance(cl.radial, str):
                j = names.index(cl.radial)
                mu, var, c_max, size = mean[j], covariance[j, j], mean[j] + tol[j], ("parameter", j)
            else:
                mu, var, c_max, size = float(cl.radial), 0.0, float(cl.radial), ("constant", float(cl.radial))
            if mu < 0:
                raise ProblemError(f"the mean clearance is negative ({mu:.4g}): the pin is larger than its hole")
            if cl.pin is not None and c_max > mean[p] / 2.0:
                unit = f" {model.length_unit}" if model.length_unit else ""
                raise ProblemError(f"the clearance reaches {c_max:.6g}{unit}, more than the pin's radius "
                                   f"({mean[p] / 2.0:.6g}{unit}): a hole over twice its pin is not a pin joint; "
                                   f"check pin = '{cl.pin}' and hole = '{cl.hole}'")
            second = mu * mu + var        # E[c^2]
            share = 2.0 if cl.model == "random" else 4.0     # on the circle, or uniform in the disc
            out.append(Block(name, "contact" if cl.model == "random" else "disc", cols, float(max(c_max, 0.0)),
                             math.sqrt(second / share), size))
    return tuple(out)


def draw(blocks_: tuple[Block, ...], X: np.ndarray, u: np.ndarray) -> None:
    """Fill the blocks' rows of X (n_parameters x N, the declared rows drawn) from standard normals
    u (2 per block, 2 n_blocks x N): the direction 2 pi Phi(u_1), the radius c, or c sqrt(Phi(u_2))
    uniform in the disc; a normal block is sigma (u_1, u_2)."""
    from scipy import special
    for k, b in enumerate(blocks_):
        u1, u2 = u[2 * k], u[2 * k + 1]
        ix, iy = b.columns
        if b.draw == "normal":
            X[ix], X[iy] = b.sigma * u1, b.sigma * u2
            continue
        c = b.clearance(X)
        r = c if b.draw == "contact" else c * np.sqrt(special.ndtr(u2))
        phi = 2.0 * math.pi * special.ndtr(u1)
        X[ix], X[iy] = r * np.cos(phi), r * np.sin(phi)


def refuse(c, what: str) -> None:
    """Raise if the model has blocks, which ``what`` cannot handle."""
    if c.blocks:
        raise MechtolError(f"{what} does not handle joint clearances or position zones "
                           f"({', '.join(b.name for b in c.blocks)}): use Monte Carlo")


def ideal(model):
    """The same mechanism with every clearance closed (radial 0) and every zone at its true
    position: what the nominal would be without play. Its name says so."""
    new = model.copy(name=f"{model.name} (no clearance)")
    for name, cl in model.clearances.items():
        new.clearances[name] = type(cl)(name, cl.model, None, None, 0.0, cl.reaction)
    return new
