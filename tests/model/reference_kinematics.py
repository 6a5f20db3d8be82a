"""An independent planar rigid-body position solver, for checking mechtol's importers.

Nothing here uses mechtol: the sources are read by this module's own small readers
(:func:`read_pyslvs`, :func:`read_pmks`), written from the sources' own code (Pyslvs 22.07,
``pyslvs/expression_parser.py``; PMKS, ``Simulator.ConvertTextToData`` and
``RearrangeLinkAndJointLists`` in ``PlanarMechanismSimulator.Main.cs``), and the mechanism is
solved in link poses, not vector loops.

Model. Every moving link has a pose (x, y, phi): a point drawn at p (in the drawing's coordinates)
and fixed in the link is at ``R(phi) p + (x, y)``; the drawing is the pose (0, 0, 0) of every link,
so that the drawn configuration is the exact starting point and each link is a rigid body by
construction (no reflection possible, whatever number of joints it carries). The ground is fixed.
Constraints, per joint as the sources mean it:

- R on links a, b, c, ...: the point drawn at the joint, fixed in each of the links, coincides
  (2 equations per extra link);
- RP on links s, b, c, ...: the slot is the line through the drawn point with direction ``angle``
  (deg, in the drawing), fixed in the first link s; the pin, the drawn point fixed in b, lies on it
  (1 equation); b, c, ... share the pin as a revolute (2 equations per extra link);
- P: as RP, and each later link's angle is locked to s's (1 equation each);
- a point on one link: no constraint (it is where the link takes it).

Drivers: a pair (base, driven) of joints sets the absolute angle (deg, counter-clockwise from +x) of
the vector from the base joint's position to the driven joint's; a pair (k, k) on a P or RP joint sets
the pin's displacement along the slot, relative to the slot's link, from its drawn place. A joint's
position is the point fixed in its first link (R, one-link points) or the pin, fixed in its second
link (P, RP).

Solving: Gauss-Newton (a least-squares step, so a redundant but consistent constraint does no harm;
the Jacobian must have full column rank, checked at the drawing) on residuals in lengths (angles
times a length), continued from the drawing along the straight path to each target in steps of at
most 1 deg (or 0.5 % of the mechanism's size for a travel), each step predicted by secant
extrapolation: the branch is the drawn one, as both Pyslvs and PMKS keep it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from references import circle_nearest

GROUND = "ground"
# PMKS's spellings of the ground (CreateLinkAndPositionDetails), and Pyslvs' "ground"
PMKS_GROUND = ("0", "gnd", "grnd", "grond", "gound", "groud")


@dataclass(frozen=True)
class Joint:
    kind: str                       # "R", "P", "RP"
    at: tuple[float, float]
    links: tuple[str, ...]
    angle: float | None = None      # slide direction (deg) of P and RP


# ----------------------------------------------------------------------------------------- readers

_PYSLVS_JOINT = re.compile(r"J\[\s*(RP|R|P)\s*,(.*?)L\[([^\]]*)\]\s*\]")


def read_pyslvs(expression: str) -> list[Joint]:
    """Pyslvs' ``M[J[TYPE, A[angle], color[..], P[x, y], L[links]], ...]``, the field order of
    Pyslvs' example.py (this reader is for those examples, not a general parser)."""
    joints = []
    for m in _PYSLVS_JOINT.finditer(expression):
        kind, middle, links = m.group(1), m.group(2), m.group(3)
        p = re.search(r"(?<![A-Za-z])P\[\s*([^,\]]+),\s*([^\]]+)\]", middle)
        a = re.search(r"(?<![A-Za-z])A\[\s*([^\]]+)\]", middle)
        names = tuple(w.strip() for w in links.split(",") if w.strip())
        joints.append(Joint(kind, (float(p.group(1)), float(p.group(2))), names,
                            float(a.group(1)) if (a and kind != "R") else None))
    assert expression.count("J[") == len(joints), "read_pyslvs missed a joint"
    return joints


def read_pmks(text: str) -> tuple[list[Joint], int]:
    """PMKS' text (Simulator.ConvertTextToData): lines (or ``|``-separated sentences) of
    ``link,link,...,TYPE,x,y[,angle][,flags]``, words split at commas and spaces; TYPE the last word
    that is R, P, RP (any case); the angle read if it is a number (default 0); the driver the joint
    whose flags' 4th character is ``t`` or ``+``, else the first R or P joint on two links or more.
    A ``mech=`` prefix (the TextImportJsonExport example's) is dropped, other ``key=value`` lines skipped.
    (PMKS' own reader reads the flags character by character only in a word holding ``t`` or ``f``, so
    its older ``---+`` falls back to the first R or P on two links: the same joint, J0, in
    ``slider_crank1.txt``, the one file that uses it.) Returns the joints and the driver's index."""
    joints, driver = [], None
    for sentence in re.split(r"[\n|]", text):
        if not sentence.strip():
            continue
        if "=" in sentence:
            key, _, value = sentence.partition("=")
            if key.strip().lower() != "mech" or not value.strip():
                continue
            sentence = value
        words = [w for w in re.split(r"[, ]", sentence.strip()) if w]
        t = max(i for i, w in enumerate(words) if w.upper() in ("R", "P", "RP"))
        kind = words[t].upper()
        x, y = float(words[t + 1]), float(words[t + 2])
        rest = words[t + 3:]
        angle = 0.0
        if rest:
            try:
                angle = float(rest[0])
                rest = rest[1:]
            except ValueError:
                pass
        if rest and len(rest[0]) >= 4 and rest[0][3] in "t+" and driver is None:
            driver = len(joints)
        links = tuple(GROUND if (w.lower() in PMKS_GROUND or w.lower().startswith(GROUND)) else w
                      for w in words[:t])
        joints.append(Joint(kind, (x, y), links, angle if kind != "R" else None))
    if driver is None:
        driver = next(i for i, j in enumerate(joints) if len(j.links) >= 2 and j.kind in ("R", "P"))
    return joints, driver


def pmks_driver(joints: list[Joint], driver: int) -> tuple[list[Joint], tuple[int, int]]:
    """PMKS' input (RearrangeLinkAndJointLists): of the driver's two links the ground is the base and
    the other the input link, whatever their order (a P driver's links swapped so that its slide line
    is in the ground); an R driver turns the input link, whose angle is read from the driver to the
    other joint fixed in that link. The files here give each input link exactly one such joint (PMKS
    would otherwise pick one by its own ordering): asserted. Returns the joints and the pair."""
    j = joints[driver]
    assert len(j.links) == 2 and GROUND in j.links and j.kind in ("R", "P"), j
    moving = j.links[0] if j.links[1] == GROUND else j.links[1]
    joints = list(joints)
    joints[driver] = Joint(j.kind, j.at, (GROUND, moving), j.angle)
    if j.kind == "P":
        return joints, (driver, driver)
    fixed = [k for k, o in enumerate(joints) if k != driver and moving in o.links
             and (o.kind == "R" or o.links.index(moving) >= 1)]
    assert len(fixed) == 1, f"the input link {moving} has {len(fixed)} other joints: ambiguous here"
    return joints, (driver, fixed[0])


def mirrored(joints: list[Joint]) -> list[Joint]:
    """The mechanism reflected in the x axis (y -> -y, slide angles negated)."""
    return [Joint(j.kind, (j.at[0], -j.at[1]), j.links, None if j.angle is None else -j.angle) for j in joints]


# ----------------------------------------------------------------------------------------- solver


# ------------------------------------------------------------------- closed forms for single dyads

#: the intersection of two circles nearest a point: tests/references.py's, the one copy
circle_intersection = circle_nearest


def rigid_point(p, q, drawn_p, drawn_q, drawn_r):
    """Where a third point of a rigid link goes when two of its points go from drawn_p, drawn_q to p, q."""
    u0, u = drawn_q - drawn_p, q - p
    angle = math.atan2(u[1], u[0]) - math.atan2(u0[1], u0[0])
    c, s = math.cos(angle), math.sin(angle)
    return p + np.array([[c, -s], [s, c]]) @ (drawn_r - drawn_p)


def _rot(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def _drot(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[-s, -c], [c, -s]])


class Linkage:
    """The rigid-body model of ``joints`` driven by ``inputs`` (pairs of joint indices)."""

    def __init__(self, joints: list[Joint], inputs: list[tuple[int, int]]):
        self.joints = list(joints)
        self.inputs = list(inputs)
        names = []
        for j in self.joints:
            names += [n for n in j.links if n != GROUND and n not in names]
        self.links = {n: i for i, n in enumerate(names)}
        self.n = 3 * len(names)
        pts = np.array([j.at for j in self.joints], dtype=float)
        self.size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        self.carrier = []                     # (link, drawn point) giving each joint's position
        self.coincide, self.online, self.lock = [], [], []
        for j in self.joints:
            p = np.array(j.at, dtype=float)
            if len(j.links) == 1 or j.kind == "R":
                self.carrier.append((j.links[0], p))
                for other in j.links[1:]:
                    self.coincide.append((j.links[0], other, p))
                continue
            slot, pin = j.links[0], j.links[1]
            a = math.radians(j.angle)
            d = np.array([math.cos(a), math.sin(a)])
            self.carrier.append((pin, p))
            self.online.append((slot, pin, p, np.array([-d[1], d[0]])))
            for other in j.links[2:]:
                self.coincide.append((pin, other, p))
            if j.kind == "P":
                self.lock.extend((slot, other) for other in j.links[1:])
        self.drawn = []                       # each input's drawn value (deg; 0 for a travel)
        for base, driven in self.inputs:
            if base == driven:
                j = self.joints[base]
                assert j.kind in ("P", "RP")
                self.drawn.append(0.0)
            else:
                v = self.carrier[driven][1] - self.carrier[base][1]
                self.drawn.append(math.degrees(math.atan2(v[1], v[0])))

    # a point fixed in a link: its world position and d(position)/d(q), (2,) and (2, n)
    def _point(self, q, link, p):
        jac = np.zeros((2, self.n))
        if link == GROUND:
            return p.copy(), jac, 0.0
        i = 3 * self.links[link]
        phi = q[i + 2]
        jac[:, i:i + 2] = np.eye(2)
        jac[:, i + 2] = _drot(phi) @ p
        return _rot(phi) @ p + q[i:i + 2], jac, phi

    def _vec(self, q, link, v):
        """A direction fixed in a link, its derivative (2, n)."""
        jac = np.zeros((2, self.n))
        if link == GROUND:
            return v.copy(), jac
        i = 3 * self.links[link]
        jac[:, i + 2] = _drot(q[i + 2]) @ v
        return _rot(q[i + 2]) @ v, jac

    def _angle_of(self, q, link):
        row = np.zeros(self.n)
        if link == GROUND:
            return 0.0, row
        i = 3 * self.links[link]
        row[i + 2] = 1.0
        return q[i + 2], row

    def residual(self, q, values):
        """The residuals (lengths) and their Jacobian at poses q, the inputs at ``values``."""
        rows, jacs = [], []
        for a, b, p in self.coincide:
            wa, ja, _ = self._point(q, a, p)
            wb, jb, _ = self._point(q, b, p)
            rows.extend(wa - wb)
            jacs.extend(ja - jb)
        for slot, pin, p, nrm in self.online:
            ws, js, _ = self._point(q, slot, p)
            wp, jp, _ = self._point(q, pin, p)
            n, jn = self._vec(q, slot, nrm)
            rows.append(n @ (wp - ws))
            jacs.append(n @ (jp - js) + (wp - ws) @ jn)
        for s, b in self.lock:
            ps, rs = self._angle_of(q, s)
            pb, rb = self._angle_of(q, b)
            rows.append(self.size * (pb - ps))
            jacs.append(self.size * (rb - rs))
        for (base, driven), drawn, value in zip(self.inputs, self.drawn, values):
            if base == driven:
                j = self.joints[base]
                slot, pin = j.links[0], j.links[1]
                p = np.array(j.at, dtype=float)
                a = math.radians(j.angle)
                ws, js, _ = self._point(q, slot, p)
                wp, jp, _ = self._point(q, pin, p)
                d, jd = self._vec(q, slot, np.array([math.cos(a), math.sin(a)]))
                rows.append(d @ (wp - ws) - value)
                jacs.append(d @ (jp - js) + (wp - ws) @ jd)
                continue
            wb, jb, _ = self._point(q, *self.carrier[base])
            wd, jd, _ = self._point(q, *self.carrier[driven])
            v = wd - wb
            r0 = float(np.linalg.norm(self.carrier[driven][1] - self.carrier[base][1]))
            err = math.atan2(v[1], v[0]) - math.radians(value)
            err = (err + math.pi) % (2 * math.pi) - math.pi
            rows.append(r0 * err)
            jacs.append(r0 * (np.array([-v[1], v[0]]) / (v @ v)) @ (jd - jb))
        return np.array(rows), np.array(jacs).reshape(len(rows), self.n)

    def newton(self, q, values, tol=1e-12, iterations=30):
        """Gauss-Newton to a residual below ``tol`` times the mechanism's size."""
        for _ in range(iterations):
            r, J = self.residual(q, values)
            if np.max(np.abs(r), initial=0.0) < tol * self.size:
                return q
            q = q - np.linalg.lstsq(J, r, rcond=None)[0]
        r, _ = self.residual(q, values)
        raise RuntimeError(f"reference Newton did not converge at {values}: residual {np.max(np.abs(r)):.3g}")

    def check_determinate(self):
        """At the drawing: consistent (zero residual) and of full column rank (one position per input)."""
        q = np.zeros(self.n)
        r, J = self.residual(q, [0.0 if b == d else v for (b, d), v in zip(self.inputs, self.drawn)])
        assert np.max(np.abs(r), initial=0.0) < 1e-9 * self.size, "the drawing does not close"
        assert np.linalg.matrix_rank(J) == self.n, "reference model under-determined"

    def positions(self, q):
        """Every joint's position, (number of joints, 2)."""
        return np.array([self._point(q, link, p)[0] for link, p in self.carrier])

    def path(self, k, targets, held=None, max_step=None):
        """Joint positions at each value in ``targets`` of input k (deg, or for a travel the pin's
        displacement from its drawn place), the other inputs held at ``held`` (default: drawn), each
        reached by continuation from the drawing along the straight path. Returns
        {target: (joints, 2) array}."""
        base = list(self.drawn) if held is None else list(held)
        travel = self.inputs[k][0] == self.inputs[k][1]
        step = max_step or (0.005 * self.size if travel else 1.0)
        start = base[k]
        out = {}
        for side in (1, -1):
            ahead = sorted((t for t in targets if (t - start) * side >= 0), key=lambda t: abs(t - start))
            q, v = np.zeros(self.n), start
            q_prev, v_prev = None, None
            for t in ahead:
                count = max(1, math.ceil(abs(t - v) / step - 1e-9))
                for v_next in np.linspace(v, t, count + 1)[1:]:
                    guess = q
                    if q_prev is not None and v != v_prev:        # secant prediction
                        guess = q + (q - q_prev) * ((v_next - v) / (v - v_prev))
                    values = list(base)
                    values[k] = v_next
                    q_prev, v_prev = q, v
                    q, v = self.newton(guess, values), v_next
                out[t] = self.positions(q)
        return out
