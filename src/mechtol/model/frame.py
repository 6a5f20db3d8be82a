"""A geometrically nonlinear planar beam finite-element model, as one more h(X, U; q) = 0.

A :class:`Frame` is built from keypoints, lines meshed into beam elements,
supports (pinned, fixed, prescribed displacements), point loads and the
outputs wanted (reactions, displacements, positions). :meth:`Frame.build`
turns it into an ordinary :class:`~mechtol.model.model.Model`: the unknowns U are the
free nodal degrees of freedom (u, v, rotation), the equations are nodal
equilibrium f_int(U; X) - f_ext = 0, and keypoint coordinates, section
properties and prescribed displacements are expressions of the parameters X
and inputs q. So everything mechtol does applies unchanged: the solve with
continuation (load stepping: each input is walked from its declared value),
the residual check, and the exact sensitivities by the DLM step
S = C - D B^-1 A on the FE residual, which is implicit differentiation of the
converged equilibrium.

Elements: Euler-Bernoulli beams in a corotational formulation (Crisfield,
*Non-linear Finite Element Analysis of Solids and Structures*, vol. 1, ch. 7):
the element's chord rotates and stretches rigidly with its nodes, and in the
chord's frame the small-strain beam gives N = EA (L - L0) / L0 and the end
moments M1, M2 = (EI / L0)(4, 2; 2, 4)(theta1, theta2) of the nodal rotations
relative to the chord. Large rotations are exact; strains are small; with
enough elements the elastica is reproduced (tested against the exact
cantilever of :mod:`mechtol.compliant.beams`).

Examples
--------
A cantilever of 50 elements with its tip pushed down by 30 % of its length:

>>> f = Frame("cantilever", length_unit="um")
>>> _ = f.model.parameter("L", 200.0); _ = f.model.parameter("E", 162000.0)
>>> _ = f.model.input("delta", 0.0, unit="um")
>>> f.point("root", "0", "0"); f.point("tip", "L", "0")
>>> f.line("root", "tip", 50, E="E", A="2*3", I="2*3^3/12")
>>> f.support("root", ux=0, uy=0, rz=0)
>>> f.support("tip", uy="-delta")
>>> f.reaction("P", "tip", "y", unit="uN")
>>> model = f.build()
>>> import mechtol
>>> P = -mechtol.solve(model, at={"delta": 60.0}).outputs["P"]
>>> from mechtol.compliant.beams import end_deflected
>>> exact = end_deflected(60.0, 200.0, 162000.0 * 2 * 27 / 12).load
>>> abs(P / exact - 1) < 1e-3
True
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import ProblemError
from .expression import parse
from .model import Model

__all__ = ["Frame", "element_forces", "CONDITION_LIMIT"]

#: a frame couples members of very different stiffness (a rigid coupler beside flexures):
#: its dh/dU is legitimately far worse conditioned than a linkage's
CONDITION_LIMIT = 1e14

_COMPONENTS = {"x": 0, "y": 1, "rz": 2}


def element_forces(x1, y1, x2, y2, d, E, A, I):
    """Internal forces (6) of a corotational beam element on its end displacements d (u1 v1 r1 u2 v2 r2).

    Works on numbers and on CasADi expressions alike.
    """
    return section_forces(x1, y1, x2, y2, d, E, A, I)[0]


def section_forces(x1, y1, x2, y2, d, E, A, I):
    """(the 6 nodal forces, N, M1, M2) of a corotational element: its axial force (tension positive)
    and the end moments in the chord's frame, from which its sections' stresses follow."""
    u1, v1, r1, u2, v2, r2 = d
    dx0, dy0 = x2 - x1, y2 - y1
    du, dv = u2 - u1, v2 - v1
    L0 = casadi.sqrt(dx0 * dx0 + dy0 * dy0)
    dx, dy = dx0 + du, dy0 + dv
    L = casadi.sqrt(dx * dx + dy * dy)
    # written so that nothing cancels: stretch and chord rotation from the displacement
    # differences directly, not as differences of nearly equal lengths and angles (a stiff
    # member would otherwise put round-off of its full force scale into every residual)
    stretch = (du * (2 * dx0 + du) + dv * (2 * dy0 + dv)) / (L + L0)
    alpha = casadi.atan2(dx0 * dv - dy0 * du, dx0 * dx0 + dy0 * dy0 + dx0 * du + dy0 * dv)
    t1, t2 = r1 - alpha, r2 - alpha
    N = E * A * stretch / L0
    k = E * I / L0
    M1, M2 = k * (4 * t1 + 2 * t2), k * (2 * t1 + 4 * t2)
    c, s = dx / L, dy / L
    shear = (M1 + M2) / L
    return [-N * c - shear * s, -N * s + shear * c, M1, N * c + shear * s, N * s - shear * c, M2], N, M1, M2


@dataclass(frozen=True)
class _Line:
    a: str
    b: str
    elements: int
    E: str
    A: str
    I: str
    #: the beam's name (its outputs' prefix), its outer-fibre distance, a stress concentration factor at
    #: one of its end points ({point: factor}); rigid: a rigid body between a and b, no beam at all
    name: str | None = None
    c: str | None = None
    kt: tuple = ()
    rigid: bool = False


class Frame:
    """A planar frame of beams, turned into a :class:`~mechtol.model.model.Model` by :meth:`~mechtol.model.frame.Frame.build`.

    Declare parameters and inputs on ``frame.model`` (they are ordinary
    mechtol parameters, with tolerances if wanted); every coordinate, section
    property, prescribed displacement and load is an expression in them.
    """

    def __init__(self, name: str, *, length_unit: str | None = None,
                 condition_limit: float = CONDITION_LIMIT, model: Model | None = None):
        #: the model the frame becomes: its own, or one given (a problem file's, whose parameters,
        #: inputs and other tables are declared on it)
        self.model = model if model is not None else Model(name, length_unit=length_unit,
                                                          condition_limit=condition_limit)
        self.model.frame = self         # what the analyses of frames look for (stability, the report's drawing)
        self.points: dict[str, tuple[str, str]] = {}
        self.lines: list[_Line] = []
        self.supports: dict[str, dict[int, str]] = {}
        self.loads: dict[str, dict[int, str]] = {}
        self._outputs: list[tuple[str, str, str, int, str | None]] = []
        self._stresses: list[tuple] = []
        #: outputs that are another output of the frame times +-1: (name, of, sign, unit)
        self._aliases: list[tuple[str, str, float, str | None]] = []
        self._built = False

    def point(self, name: str, x, y) -> None:
        """A keypoint at (x, y): expressions (strings) or numbers."""
        if name in self.points:
            raise ProblemError(f"point '{name}' is declared twice")
        self.points[name] = (str(x), str(y))

    def _point(self, name):
        if name not in self.points:
            raise ProblemError(f"unknown point '{name}'")
        return name

    def line(self, a: str, b: str, elements: int, *, E, A, I, name: str | None = None, c=None,
             kt: dict | None = None) -> None:
        """Beam elements from keypoint a to b (``elements`` of equal length) with section E, A, I.

        ``name`` names the beam (for :meth:`stress`); ``c`` is its outer fibre's distance from the
        neutral axis (half the in-plane width of a rectangle), ``kt`` a stress concentration factor at
        an end point, ``{point: factor}``."""
        if isinstance(elements, bool) or not isinstance(elements, int) or elements < 1:
            raise ProblemError(f"a line needs a whole number of elements >= 1, got {elements!r}")
        for point, factor in (kt or {}).items():
            if point not in (a, b):
                raise ProblemError(f"kt: '{point}' is not an end of the beam ({a}, {b})")
        self.lines.append(_Line(self._point(a), self._point(b), elements, str(E), str(A), str(I), name,
                                None if c is None else str(c), tuple((p, str(f)) for p, f in (kt or {}).items())))

    def rigid(self, a: str, b: str, *, name: str | None = None) -> None:
        """A rigid body between keypoints a and b: b moves with a's translation and rotation (three
        constraint equations, their forces three more unknowns: not a very stiff beam, which would
        spoil the conditioning)."""
        self.lines.append(_Line(self._point(a), self._point(b), 1, "0", "0", "0", name, rigid=True))

    def stress(self, beam: str, *, unit: str | None = None, strength=None, length_unit: str | None = None) -> None:
        """Outputs of the named beam: ``BEAM.stress``, the largest |N|/A + |M| c/I over its elements' end
        sections (its kt where given), ``BEAM.stress_at``, that section's distance from the beam's first
        point, and with ``strength`` (an expression) ``BEAM.margin`` = strength - stress."""
        line = next((ln for ln in self.lines if ln.name == beam), None)
        if line is None or line.rigid:
            raise ProblemError(f"'{beam}' is not a beam of the frame")
        if line.c is None:
            raise ProblemError(f"beam '{beam}' has no outer-fibre distance c: its stress is not defined")
        self._stresses.append((beam, unit, None if strength is None else str(strength), length_unit))

    def support(self, point: str, *, ux=None, uy=None, rz=None) -> None:
        """Prescribe displacements at a keypoint (expressions or numbers); None leaves a DOF free.

        ``support(p, ux=0, uy=0)`` is a pin, adding ``rz=0`` clamps it.
        """
        dofs = {k: str(v) for k, v in zip(range(3), (ux, uy, rz)) if v is not None}
        self.supports.setdefault(self._point(point), {}).update(dofs)

    def load(self, point: str, *, fx=None, fy=None, m=None) -> None:
        """A point load (force components and moment, expressions or numbers) at a keypoint."""
        dofs = {k: str(v) for k, v in zip(range(3), (fx, fy, m)) if v is not None}
        self.loads.setdefault(self._point(point), {}).update(dofs)

    def _output(self, kind, name, point, component, unit):
        if component not in _COMPONENTS:
            raise ProblemError(f"component must be 'x', 'y' or 'rz', got {component!r}")
        self._outputs.append((kind, name, self._point(point), _COMPONENTS[component], unit))

    def reaction(self, name: str, point: str, component: str, *, unit: str | None = None) -> None:
        """Output: the support force (or moment) at a prescribed DOF of a keypoint."""
        self._output("reaction", name, point, component, unit)

    def displacement(self, name: str, point: str, component: str, *, unit: str | None = None) -> None:
        """Output: the displacement (or rotation, radians) of a keypoint."""
        self._output("displacement", name, point, component, unit)

    def position(self, name: str, point: str, component: str, *, unit: str | None = None) -> None:
        """Output: the deformed x or y coordinate of a keypoint."""
        if component == "rz":
            raise ProblemError("a position is 'x' or 'y'")
        self._output("position", name, point, component, unit)

    def names(self) -> list[str]:
        """The names of the frame's outputs declared so far."""
        out = [name for _, name, _, _, _ in self._outputs]
        for beam, _, strength, _ in self._stresses:
            out += [f"{beam}.stress", f"{beam}.stress_at"] + ([f"{beam}.margin"] if strength is not None else [])
        return out + [name for name, *_ in self._aliases]

    def alias(self, name: str, of: str, sign: float = 1.0, *, unit: str | None = None) -> None:
        """Output ``name`` = ``sign`` x the frame's output ``of`` (a reaction reversed: the force an
        actuator applies, ``F = -S.Ry``)."""
        if of not in self.names():
            raise ProblemError(f"'{of}' is not an output of the frame")
        if name in self.names():
            raise ProblemError(f"output '{name}' is declared twice")
        self._aliases.append((name, of, float(sign), unit))

    # -- mesh and build ------------------------------------------------------------

    def _mesh(self):
        """Nodes: keypoints first, then each line's interior nodes; elements as node pairs.

        Interior nodes are (line index, k): at fraction k/n from a to b.
        """
        nodes = [("point", p) for p in self.points]
        elements = []
        for i, ln in enumerate(self.lines):
            chain = [nodes.index(("point", ln.a))]
            for k in range(1, ln.elements):
                nodes.append(("line", (i, k)))
                chain.append(len(nodes) - 1)
            chain.append(nodes.index(("point", ln.b)))
            elements += [(i, chain[k], chain[k + 1]) for k in range(ln.elements)]
        return nodes, elements

    @staticmethod
    def _dof_name(node, c):
        label = node[1] if node[0] == "point" else f"{node[1][0]}_{node[1][1]}"
        return f"{('u', 'v', 'r')[c]}_{label}"

    def build(self) -> Model:
        """The :class:`~mechtol.model.model.Model` of this frame (free DOFs as unknowns, guess 0)."""
        if self._built:
            return self.model
        nodes, elements = self._mesh()
        used = {n for _, a, b in elements for n in (a, b)}
        for k, node in enumerate(nodes):
            if k not in used:
                raise ProblemError(f"point '{node[1]}' belongs to no line")
        for _, node, c in self._free_dofs(nodes):
            # displacements in the frame's length unit; a rotation in "rad", never wrapped into a turn (only
            # "deg" unknowns are), whose radian is its yardstick where every rotation vanishes (a rigid
            # shuttle that does not turn: a yardstick of 0 made round-off its residual)
            self.model.unknown(self._dof_name(node, c), 0.0, unit=self.model.length_unit if c < 2 else "rad")
        for i, ln in enumerate(self.lines):
            if ln.rigid:                # the constraint's forces on b from a (x, y) and its moment
                for k in range(3):
                    self.model.unknown(self._multiplier(i, k), 0.0)
        units = {name: unit for _, name, _, _, unit in self._outputs}
        for beam, unit, strength, length_unit in self._stresses:
            units[f"{beam}.stress"] = unit
            units[f"{beam}.stress_at"] = length_unit
            if strength is not None:
                units[f"{beam}.margin"] = unit
        for name, of, _, unit in self._aliases:
            units[name] = unit if unit is not None else units[of]
        # a partial of the bound method, not a lambda: the model pickles (a Dask worker rebuilds its graph)
        self.model.extend(functools.partial(self._graph, nodes=nodes, elements=elements), outputs=units,
                          generated=True)
        self._built = True
        return self.model

    def _multiplier(self, i: int, k: int) -> str:
        ln = self.lines[i]
        return f"rigid_{ln.name or i}_{'xyz'[k]}"

    def _prescribed(self, node) -> dict:
        """The supported components of a node, {component: expression}."""
        return self.supports.get(node[1], {}) if node[0] == "point" else {}

    def _free_dofs(self, nodes):
        """(node index, node, component) of every free degree of freedom, in unknown order."""
        for k, node in enumerate(nodes):
            prescribed = self._prescribed(node)
            for c in range(3):
                if c not in prescribed:
                    yield k, node, c

    def _nodal(self, lookup, nodes):
        """Each node's undeformed (x, y) and its (u, v, r), as expressions of the graph ``lookup`` names
        (a compile's own symbols: the same frame compiled twice has two sets)."""
        def expr(text):
            return parse(text, lookup)

        coords = {p: (expr(x), expr(y)) for p, (x, y) in self.points.items()}
        xy = []
        for node in nodes:
            if node[0] == "point":
                xy.append(coords[node[1]])
            else:
                i, k = node[1]
                ln = self.lines[i]
                (xa, ya), (xb, yb) = coords[ln.a], coords[ln.b]
                t = k / ln.elements
                xy.append((xa + t * (xb - xa), ya + t * (yb - ya)))
        disp = []
        for node in nodes:
            prescribed = self._prescribed(node)
            disp.append([expr(prescribed[c]) if c in prescribed else lookup(self._dof_name(node, c))
                         for c in range(3)])
        return xy, disp

    def _graph(self, lookup, nodes, elements):
        def expr(text):
            return parse(text, lookup)

        xy, disp = self._nodal(lookup, nodes)
        f_int = [[casadi.SX(0)] * 3 for _ in nodes]
        sections = [None if ln.rigid else (expr(ln.E), expr(ln.A), expr(ln.I)) for ln in self.lines]
        constraints = {}
        section_loads = {}          # line -> [(element's N, M at its a end, M at its b end)]
        for i, a, b in elements:
            if self.lines[i].rigid:
                # b = a + R(r_a) (b0 - a0), r_b = r_a; the multipliers lam are the constraint's force on b
                # (x, y) and moment, -lam (and lam's moment about a) on a
                dx, dy = xy[b][0] - xy[a][0], xy[b][1] - xy[a][1]
                ua, va, ra = disp[a]
                ub, vb, rb = disp[b]
                ca, sa = casadi.cos(ra), casadi.sin(ra)
                lam = [lookup(self._multiplier(i, k)) for k in range(3)]
                constraints[i] = [ub - ua - (ca * dx - sa * dy - dx), vb - va - (sa * dx + ca * dy - dy), rb - ra]
                f_int[b][0] += lam[0]
                f_int[b][1] += lam[1]
                f_int[b][2] += lam[2]
                f_int[a][0] -= lam[0]
                f_int[a][1] -= lam[1]
                f_int[a][2] += lam[0] * (sa * dx + ca * dy) - lam[1] * (ca * dx - sa * dy) - lam[2]
                continue
            E, A, I = sections[i]
            f, N, M1, M2 = section_forces(xy[a][0], xy[a][1], xy[b][0], xy[b][1], disp[a] + disp[b], E, A, I)
            section_loads.setdefault(i, []).append((N, M1, M2))
            for c in range(3):
                f_int[a][c] = f_int[a][c] + f[c]
                f_int[b][c] = f_int[b][c] + f[3 + c]
        f_ext = [[casadi.SX(0)] * 3 for _ in nodes]
        for p, comps in self.loads.items():
            k = nodes.index(("point", p))
            for c, text in comps.items():
                f_ext[k][c] = expr(text)
        equations = {}
        for k, node, c in self._free_dofs(nodes):     # the same order as the unknowns
            equations[f"eq_{self._dof_name(node, c)}"] = f_int[k][c] - f_ext[k][c]
        for i, g in constraints.items():
            for k in range(3):
                equations[f"rigid_{self.lines[i].name or i}_{'xyz'[k]}"] = g[k]
        outputs = {}
        for kind, name, p, c, _ in self._outputs:
            k = nodes.index(("point", p))
            if kind == "reaction":
                if c not in self.supports.get(p, {}):
                    raise ProblemError(f"output '{name}': {('ux', 'uy', 'rz')[c]} of point '{p}' is free, "
                                       "so there is no reaction")
                outputs[name] = f_int[k][c] - f_ext[k][c]
            elif kind == "displacement":
                outputs[name] = disp[k][c]
            else:
                outputs[name] = xy[k][c] + disp[k][c]
        for beam, _, strength, _ in self._stresses:
            i = next(j for j, ln in enumerate(self.lines) if ln.name == beam)
            stress, at = self._stress(i, section_loads[i], expr)
            outputs[f"{beam}.stress"] = stress
            outputs[f"{beam}.stress_at"] = at
            if strength is not None:
                outputs[f"{beam}.margin"] = expr(strength) - stress
        for name, of, sign, _ in self._aliases:
            outputs[name] = sign * outputs[of]
        return equations, outputs

    def _stress(self, i, loads, expr):
        """The largest |N|/A + |M| c / I over the beam's element-end sections (times its kt at a
        named end), and that section's distance from the beam's first point (undeformed)."""
        ln = self.lines[i]
        _, A, I = (expr(ln.E), expr(ln.A), expr(ln.I))
        c = expr(ln.c)
        kt = {p: expr(f) for p, f in ln.kt}
        (xa, ya), (xb, yb) = (tuple(expr(v) for v in self.points[p]) for p in (ln.a, ln.b))
        length = casadi.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)
        best, at = None, None
        n = ln.elements
        for k, (N, M1, M2) in enumerate(loads):
            for end, M in ((k, M1), (k + 1, M2)):
                sigma = casadi.fabs(N) / A + casadi.fabs(M) * c / I
                if end == 0 and ln.a in kt:
                    sigma = sigma * kt[ln.a]
                if end == n and ln.b in kt:
                    sigma = sigma * kt[ln.b]
                where = length * end / n
                if best is None:
                    best, at = sigma, where
                else:
                    # a later section takes the place only where it is clearly above (1e-9): at a tie (a
                    # fixed-guided beam's root and tip) the first stays, whatever the round-off
                    at = casadi.if_else(sigma > best * (1 + 1e-9), where, at)
                    best = casadi.fmax(sigma, best)
        return best, at

    def nodes_xy(self, solution):
        """Initial and deformed nodal coordinates (two (n, 2) arrays) and the elements (node pairs).

        Evaluated from the same graph the model was compiled from (for drawing, thesis Figure 5.5).
        """
        c = solution.compiled
        nodes, elements = self._mesh()

        def build():
            # from the solution's own compile: the frame's last compile may be another model's
            xy, disp = self._nodal(c.scope, nodes)
            initial = casadi.vertcat(*[casadi.vertcat(x, y) for x, y in xy])
            moved = casadi.vertcat(*[casadi.vertcat(x + d[0], y + d[1]) for (x, y), d in zip(xy, disp)])
            return casadi.Function("geometry", [c.X, c.U, c.q], [initial, moved])

        initial, moved = (np.array(v, dtype=float).reshape(-1, 2)
                          for v in c.memo("geometry", build)(solution.X, solution.U, solution.q))
        return initial, moved, [(a, b) for _, a, b in elements]
