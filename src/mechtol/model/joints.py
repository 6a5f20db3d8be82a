"""Mechanisms as drawn: joints and links in, dimensions, vector loops, unknowns and outputs derived.

A ``[joints]`` table gives each joint its type (``R`` revolute, ``P`` prismatic, ``RP`` a pin in a
slot), its coordinates in the drawn (assembled) configuration and the links it joins (``ground``
among them); an entry on one link only is a point of that link, not a joint. From that,
:func:`derive` writes the ordinary problem-file tables of format v1, so that everything downstream
reads a mechanism described by its joints as it reads one written as vector loops:

- **link frames and dimensions.** A link's frame has its origin at its base joint and its x axis
  towards its second base joint (``[links] NAME = { base = ["A", "B"] }``; by default its first two
  joints in the order of ``[joints]``). It is dimensioned as a drawing would: the base side by its
  length ``LINK_A_B``; every other joint ``J`` by its coordinates in the link's frame,
  ``LINK_J_x`` and ``LINK_J_y`` (``scheme = "cartesian"``, the default), or by its distance
  ``LINK_A_J`` and angle ``LINK_J_angle`` (deg) from the base side (``scheme = "polar"``). The slot
  of a P or RP joint lies in its first listed link, a line of direction ``angle`` (deg, in the
  drawing) through the drawn joint: it is dimensioned by its angle ``LINK_J_angle`` from the link's
  x axis and its offset ``LINK_J_offset`` from the link's origin.
- **unknowns**: each moving link's angle ``phi_LINK`` (deg: its x axis from the drawing's) and each
  slot's travel ``s_J`` (along the slot from the foot of the perpendicular from its link's origin),
  guessed from the drawing, so that the solve stays on the drawn branch.
- **loops**: a cycle basis of the graph whose nodes are the links and whose edges the joints (a
  joint on k links is k - 1 edges): L = J - P + 1 independent loops, each the sum over its links of
  the vector from the joint it enters by to the joint it leaves by. A P joint also locks its two
  links' relative angle (one equation). Each driver is one equation: a revolute driver is the
  absolute angle of the vector from one joint of a link to another (``drives = ["O2", "A"]``), a
  slider driver a slot's travel (``drives = "S"``).
- **checks**: mobility by Gruebler-Kutzbach, M = 3 (n - 1) - 2 j1 - j2 (R and P one-degree joints,
  RP two-degree), against the number of drivers: a structure, an under-driven or an over-driven
  mechanism, a link held by one joint or joined to nothing is one clear error; so is a dh/dU that
  is singular at the drawn configuration (over-constrained geometry, or a structure hidden beside
  an under-driven chain), checked by :func:`check` once the model is built.
- **outputs**: every joint's position as a vector output named after it (the point of interest,
  ``[problem] point``, first: the analyses draw the first vector output), each point's, each link's
  angle and each slot's travel.
- **tolerances**: per dimension (``[links] NAME = { tols = { DIM = t } }``), per link (``tol`` for
  its lengths, ``angle_tol`` in degrees for its angles) or one general tolerance
  (``[problem] tolerance``: a number, or an ISO 2768-1 class ``"f"``, ``"m"``, ``"c"``, ``"v"``,
  which gives lengths their tolerance by nominal size and angles theirs by the shorter leg).
  Clearances and zones attach to joints by name: a ``[clearances]`` or ``[features]`` entry named
  after a revolute joint puts its vector into every loop through that joint (from the hole, in the
  joint's second link, to the pin, in its first).

Examples
--------
An offset slider-crank as drawn: crank O2-A, coupler A-B, the block at B sliding along y = 10.

>>> data = {"joints": {"O2": {"type": "R", "at": [0, 0], "links": ["ground", "crank"]},
...                    "A": {"type": "R", "at": [0, 20], "links": ["crank", "coupler"]},
...                    "B": {"type": "R", "at": [68.557, 10], "links": ["coupler", "block"]},
...                    "S": {"type": "P", "at": [68.557, 10], "angle": 0, "links": ["ground", "block"]}},
...         "inputs": {"theta": {"drives": ["O2", "A"]}}}
>>> d = derivation(data)
>>> d.mobility, len(d.loops), sorted(d.tables["unknowns"])
(1, 1, ['phi_block', 'phi_coupler', 'phi_crank', 's_S'])
>>> d.dimensions
('ground_S_angle', 'ground_S_offset', 'crank_O2_A', 'coupler_A_B')
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ProblemError, checked_number, did_you_mean, located
from . import forces
from .iso2768 import iso2768

__all__ = ["JOINT_TYPES", "Derivation", "derivation", "derive", "check"]

JOINT_TYPES = ("R", "P", "RP")
JOINT_KEYS = ("type", "at", "links", "angle")
#: the largest slide direction taken (deg): 1e6 deg keeps 1e-10 deg of a double's digits within a turn
MAX_ANGLE = 1e6
#: a drawing must reproduce itself: each joint within this fraction of the mechanism's size of where it
#: is drawn, from the dimensions as the file holds them (12 digits) at the drawn inputs
SELF_CONSISTENT = 1e-8
LINK_KEYS = ("base", "scheme", "tol", "angle_tol", "tols")
GROUND = "ground"

@dataclass(frozen=True)
class Joint:
    name: str
    kind: str                       # R, P, RP; "point" for an entry on one link
    at: tuple[float, float]
    links: tuple[str, ...]
    angle: float | None             # the slide direction of P and RP (deg, in the drawing)


@dataclass
class _Link:
    name: str
    joints: list                    # the joint (and point) names on it, in [joints] order
    base: tuple[str, str] | None = None
    scheme: str = "cartesian"
    origin: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0              # the frame's drawn angle (rad)
    terms: dict = field(default_factory=dict)    # joint -> its position's vector terms in this frame
    local: dict = field(default_factory=dict)    # joint -> (x, y) expressions in this frame


@dataclass(frozen=True)
class Derivation:
    """What :func:`derive` found: the tables it wrote, the loops as link sequences, the mobility."""

    tables: dict
    loops: list
    mobility: int
    drivers: tuple
    dimensions: tuple
    joints: dict
    point: str | None
    notes: list
    #: the loads and masses (:class:`mechtol.model.forces.Statics`), None where the file has none
    statics: object = None


def _joints(table: Mapping) -> dict[str, Joint]:
    out = {}
    if not isinstance(table, Mapping) or not table:
        raise ProblemError("[joints] is a table of joints: NAME = { type = \"R\", at = [x, y], links = [...] }",
                           table="joints")
    for name, e in table.items():
        with located("joints", name):
            if not isinstance(e, Mapping):
                raise ProblemError('a joint is a table { type = "R", at = [x, y], links = ["ground", "crank"] }')
            for key in e:
                if key not in JOINT_KEYS:
                    raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(JOINT_KEYS)})",
                                       hint=did_you_mean(str(key), JOINT_KEYS))
            links = e.get("links")
            if isinstance(links, str) or not isinstance(links, Sequence) or not links \
                    or not all(isinstance(n, str) and n for n in links):
                raise ProblemError("links = [the names of the links it joins], e.g. [\"ground\", \"crank\"]")
            if len(set(links)) != len(links):
                raise ProblemError(f"joins a link twice: {', '.join(links)}")
            at = e.get("at")
            if isinstance(at, str) or not isinstance(at, Sequence) or len(at) != 2:
                raise ProblemError("at = [x, y]: the joint's coordinates in the drawing")
            at = (checked_number(at[0], "x"), checked_number(at[1], "y"))
            kind = e.get("type", "R")
            if kind not in JOINT_TYPES:
                raise ProblemError(f"unknown joint type {kind!r} (R, P or RP)",
                                   hint=did_you_mean(str(kind), JOINT_TYPES))
            angle = None
            if kind in ("P", "RP"):
                if "angle" not in e:
                    raise ProblemError(f"a {kind} joint needs angle = its slide direction (deg, in the drawing)")
                angle = checked_number(e["angle"], "angle")
                if abs(angle) > MAX_ANGLE:      # a slide direction of 1e17 deg has no digits left within a turn
                    raise ProblemError(f"angle = {angle:g}: give the slide direction within a turn (|angle| <= "
                                       f"{MAX_ANGLE:g} deg): beyond it a double has no digits left for the direction")
            elif "angle" in e:
                raise ProblemError("only a P or RP joint has an angle (its slide direction)")
            if len(links) == 1:
                kind = "point"
            elif kind == "P" and len(links) != 2:
                raise ProblemError("a P joint joins two links (the slot's, then the one that slides)")
            out[name] = Joint(name, kind, at, tuple(links), angle)
    return out


def derivation(data: Mapping, *, unit: str | None = None) -> Derivation:
    """Derive the vector-loop tables of a problem's ``[joints]`` (and ``[links]``, its drivers in
    ``[inputs]``): see the module docstring. ``data`` is the parsed problem file."""
    joints = _joints(data.get("joints"))
    problem = data.get("problem", {}) or {}
    unit = unit or problem.get("length_unit") or "mm"
    links_table = data.get("links", {}) or {}
    if not isinstance(links_table, Mapping):
        raise ProblemError("[links] is a table of links: NAME = { base = [...], scheme = ..., tol = ... }",
                           table="links")
    links: dict[str, _Link] = {}
    for j in joints.values():
        for name in j.links:
            links.setdefault(name, _Link(name, []))
            links[name].joints.append(j.name)
    if GROUND not in links:
        raise ProblemError("no joint is on the ground: name the fixed link 'ground'", table="joints")
    for name, e in links_table.items():
        with located("links", name):
            if name not in links:
                raise ProblemError(f"'{name}' is joined to nothing: no joint names it",
                                   hint=did_you_mean(str(name), links))
            if not isinstance(e, Mapping):
                raise ProblemError("a link is a table { base = [\"A\", \"B\"], scheme = \"cartesian\", tol = t }")
            for key in e:
                if key not in LINK_KEYS:
                    raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(LINK_KEYS)})",
                                       hint=did_you_mean(str(key), LINK_KEYS))
            if "tols" in e and not isinstance(e["tols"], Mapping):
                raise ProblemError(f"tols = {e['tols']!r}: tols is a table of the link's own dimensions, "
                                   f"e.g. tols = {{ {name}_A_B = 0.05 }}", key=f"{name}.tols")
    # the joints proper (not points) on each link, and the graph
    edges = _edges(joints)
    for link in links.values():
        held = [n for n in link.joints if joints[n].kind != "point"]
        if link.name != GROUND and len(held) < 2:
            where = {"table": "joints", "key": held[0] if held else link.joints[0]}
            raise ProblemError(f"link {link.name} is held by {'one joint' if held else 'no joint'} only: "
                               "nothing fixes where it lies (join it at two places, or make the entry a point "
                               "of another link)", **where)
    _frames(links, joints, links_table)
    loops = _cycles(links, edges)
    reached = _reached(links, edges)            # once: a search per link made 10^4 joints take hours
    for link in links.values():
        if link.name != GROUND and link.name not in reached:
            raise ProblemError(f"link {link.name} is not connected to the ground", table="joints",
                               key=link.joints[0])
    n = len(links)
    j2 = sum(1 for j in joints.values() if j.kind == "RP")
    j1 = len(edges) - j2
    mobility = 3 * (n - 1) - 2 * j1 - j2
    drivers = _drivers(data.get("inputs", {}) or {}, joints, links)
    if mobility <= 0:
        raise ProblemError(f"a structure: mobility 3 (n - 1) - 2 j1 - j2 = 3 ({n} - 1) - 2 x {j1} - {j2} = {mobility} "
                           "(Gruebler-Kutzbach): nothing can move", table="joints")
    if len(drivers) != mobility:
        word = "under-driven" if len(drivers) < mobility else "over-driven"
        raise ProblemError(f"{word}: mobility {mobility} (3 ({n} - 1) - 2 x {j1} - {j2}, Gruebler-Kutzbach) "
                           f"with {len(drivers)} driver{'s' * (len(drivers) != 1)} in [inputs] (drives = ...): "
                           f"declare {mobility} input{'s' * (mobility != 1)} that drive{'s' * (mobility == 1)} it",
                           table="inputs")
    tables, dims, notes = _tables(data, joints, links, loops, drivers, unit)
    point = _point(problem.get("point"), joints)
    taken = {n for t in ("parameters", "inputs", "unknowns", "derived") for n in (tables.get(t) or {})}
    statics, fixed = forces.statics(data, joints, links, edges, drivers, unit, taken)
    for name in fixed:
        if name in tables["parameters"]:
            raise ProblemError(f"'{name}' names the value of a load or a mass: rename the parameter", table="parameters",
                               key=name)
    tables["parameters"].update(fixed)
    if statics is not None:
        tables["outputs"] = dict(tables["outputs"])
        statics = forces.with_limits(statics, tables["outputs"])
    return Derivation(tables, loops, mobility, tuple(drivers), tuple(dims), joints, point, notes, statics)


def _edges(joints) -> list:
    """The joint graph's edges (joint, link, link): a joint on k links is k - 1 of them, each from its
    first link; an RP joint's slot is in its first link and its pin in its second, which the others
    share as revolutes (Pyslvs' and PMKS' reading)."""
    out = []
    for j in joints.values():
        if j.kind == "point":
            continue
        hub = j.links[1] if j.kind == "RP" else j.links[0]
        out += [(j.name, j.links[0], j.links[1])] + [(j.name, hub, other) for other in j.links[2:]]
    return out


def _adjacency(edges) -> dict:
    """link -> [(edge index, joint, the other link)], in the edges' order."""
    out: dict = {}
    for e, (j, a, b) in enumerate(edges):
        out.setdefault(a, []).append((e, j, b))
        out.setdefault(b, []).append((e, j, a))
    return out


def _reached(links, edges) -> set:
    """The links connected to the ground (one pass over the adjacency: linear in the joints)."""
    adjacent = _adjacency(edges)
    seen, todo = {GROUND}, [GROUND]
    while todo:
        for _, _, v in adjacent.get(todo.pop(), ()):
            if v not in seen:
                seen.add(v)
                todo.append(v)
    return seen


def _frames(links, joints, links_table):
    """Each link's base, origin, drawn angle and the vector terms of each of its joints."""
    for link in links.values():
        spec = links_table.get(link.name, {}) or {}
        with located("links", link.name):
            base = spec.get("base")
            # the base: two joints fixed in the link; never a slot's point (a P or RP joint whose first
            # link this is), which moves along it: outputs measured from it would move too
            proper = [n for n in link.joints if joints[n].kind == "R" or (
                joints[n].kind in ("P", "RP") and joints[n].links[0] != link.name)]
            if base is not None:
                if isinstance(base, str) or not isinstance(base, Sequence) or len(base) != 2 \
                        or any(b not in link.joints for b in base) or base[0] == base[1]:
                    raise ProblemError(f"base = [two of its joints: {', '.join(link.joints)}]")
                slot = [b for b in base if joints[b].kind in ("P", "RP") and joints[b].links[0] == link.name]
                if slot:
                    raise ProblemError(f"base = [{', '.join(base)}]: {slot[0]} is a slot of {link.name}, whose point "
                                       "moves along it; the base is two joints fixed in the link")
                link.base = (base[0], base[1])
            else:
                candidates = proper or link.joints
                link.base = (candidates[0], candidates[1]) if len(candidates) >= 2 else (candidates[0], None)
            scheme = spec.get("scheme", "cartesian")
            if scheme not in ("cartesian", "polar"):
                raise ProblemError(f"scheme is 'cartesian' or 'polar', got {scheme!r}")
            link.scheme = scheme
        a, b = link.base
        link.origin = joints[a].at
        if b is not None and math.dist(joints[a].at, joints[b].at) == 0:
            if "base" in spec:
                raise ProblemError(f"link {link.name}: its base joints {a} and {b} are drawn at the same place",
                                   table="links", key=link.name)
            link.base = (a, None)           # a slider block's pin on its slot: one place, no side
        a, b = link.base
        if b is None:
            # no base side: a block takes its slot's direction, any other link the drawing's x axis
            slot = next((joints[n] for n in link.joints if joints[n].kind == "P" and joints[n].links[1] == link.name),
                        None)
            link.angle = math.radians(slot.angle) if slot is not None else 0.0
        else:
            dx, dy = np.subtract(joints[b].at, joints[a].at)
            link.angle = math.atan2(dy, dx)


def _cycles(links, edges) -> list:
    """A cycle basis of the link graph: for each edge off a breadth-first spanning tree from the ground,
    its fundamental cycle as [(link, joint entered by, joint left by), ...]."""
    # the same tree and cycles as a search that scans every edge for each link, in linear time: the
    # adjacency lists keep the edges' order, so each link's parent is the one that search finds
    parent, depth = {GROUND: None}, {GROUND: 0}
    order, tree = [GROUND], set()
    adjacent = _adjacency(edges)
    k = 0
    while k < len(order):
        x = order[k]
        k += 1
        for e, j, v in adjacent.get(x, ()):
            if v not in parent:
                parent[v] = (x, j)
                depth[v] = depth[x] + 1
                tree.add(e)
                order.append(v)
    cycles = []
    for e, (j, a, b) in enumerate(edges):
        if e in tree or a not in parent or b not in parent:
            continue
        pa, pb = [a], [b]                            # up the tree from each end to where they meet
        while depth[pa[-1]] > depth[pb[-1]]:
            pa.append(parent[pa[-1]][0])
        while depth[pb[-1]] > depth[pa[-1]]:
            pb.append(parent[pb[-1]][0])
        while pa[-1] != pb[-1]:
            pa.append(parent[pa[-1]][0])
            pb.append(parent[pb[-1]][0])
        down = pb[:-1]                              # b ... (below the link where they meet, pa[-1])
        rise = pa                                   # a ... that link
        # walk a -> common -> b through the tree, then back to a across j
        route = rise + list(reversed(down))          # a, ..., common, ..., b
        joints_between = []
        for u, v in zip(route, route[1:]):
            joint = parent[u][1] if parent[u] is not None and parent[u][0] == v else parent[v][1]
            joints_between.append(joint)
        cycle = []
        for i, link in enumerate(route):
            entry = j if i == 0 else joints_between[i - 1]
            leave = j if i == len(route) - 1 else joints_between[i]
            cycle.append((link, entry, leave))
        cycles.append((j, cycle))
    return cycles


def _drivers(inputs, joints, links) -> list:
    """The inputs that drive the mechanism: (input name, link, joint a, joint b) of a revolute driver,
    (input name, None, slot joint, None) of a slider's travel."""
    out = []
    for name, e in inputs.items():
        if not isinstance(e, Mapping) or "drives" not in e:
            continue
        with located("inputs", name):
            d = e["drives"]
            if isinstance(d, str):
                if d not in joints or joints[d].kind not in ("P", "RP"):
                    raise ProblemError(f"drives = {d!r}: a slider's travel names a P or RP joint",
                                       hint=did_you_mean(str(d), joints))
                out.append((name, None, d, None))
                continue
            if isinstance(d, str) or not isinstance(d, Sequence) or len(d) != 2 or not all(x in joints for x in d):
                raise ProblemError("drives = [joint, joint]: the angle of the link from the first joint to the "
                                   "second (or a P joint's name: its travel)")
            common = [ln for ln in joints[d[0]].links if ln in joints[d[1]].links and ln != GROUND]
            if not common:
                raise ProblemError(f"{d[0]} and {d[1]} are not on one moving link: there is no link angle to drive")
            out.append((name, common[0], d[0], d[1]))
    return out


def _point(point, joints):
    if point is None:
        moving = [j for j in joints.values() if GROUND not in j.links or j.kind in ("P", "RP")]
        return moving[-1].name if moving else None
    with located("problem", "point"):
        if point not in joints:
            raise ProblemError(f"point = {point!r} is no joint or point", hint=did_you_mean(str(point), joints))
        if joints[point].kind == "R" and GROUND in joints[point].links:
            raise ProblemError(f"point = {point!r} is a fixed pivot: its path does not move")
    return point


def _tolerance(value, dim: str, nominal: float, *, angle: bool, leg: float, general, unit) -> float | None:
    """The tolerance of one dimension: its own, else its link's, else the general one (None: exact)."""
    if value is not None:
        return value
    if general is None:
        return None
    if isinstance(general, str):
        return iso2768(general, leg if angle else nominal, angle=angle, unit=unit)
    return None if angle else general


def _tables(data, joints, links, loops, drivers, unit):
    """The format v1 tables: parameters, unknowns, loops, equations, outputs, inputs."""
    problem = dict(data.get("problem", {}) or {})
    general = problem.pop("tolerance", None)
    problem.pop("point", None)
    if general is not None:
        with located("problem", "tolerance"):
            if isinstance(general, str):
                iso2768(general, 10.0, unit=unit)
            else:
                general = checked_number(general, "tolerance", positive=True)
    links_table = data.get("links", {}) or {}
    parameters, dims, notes = {}, [], []

    def dimension(link, name, nominal, *, angle=False, leg=0.0):
        spec = links_table.get(link.name, {}) or {}
        own = (spec.get("tols") or {}).get(name)
        per_link = spec.get("angle_tol") if angle else spec.get("tol")
        with located("links", link.name):
            if own is not None:
                own = checked_number(own, f"tols.{name}", positive=True)
            if per_link is not None:
                per_link = checked_number(per_link, "angle_tol" if angle else "tol", positive=True)
            t = _tolerance(own if own is not None else per_link, name, nominal, angle=angle, leg=leg,
                           general=general, unit=unit)
        entry = {"nominal": _round(nominal), **({"tol": t} if t is not None else {})}
        if angle:
            entry["unit"] = "deg"
        parameters[name] = entry
        dims.append(name)
        return name

    for link in links.values():
        a, b = link.base
        phi = _phi(link.name)
        ca, sa = math.cos(link.angle), math.sin(link.angle)
        base_len = 0.0 if b is None else math.dist(joints[a].at, joints[b].at)
        for jn in link.joints:
            j = joints[jn]
            dx, dy = np.subtract(j.at, link.origin)
            x, y = ca * dx + sa * dy, -sa * dx + ca * dy          # drawn coordinates in the link's frame
            slot = j.kind in ("P", "RP") and j.links[0] == link.name
            if slot:
                beta = math.radians(j.angle) - link.angle        # the slot's direction in the frame
                off = -math.sin(beta) * x + math.cos(beta) * y   # the line's offset from the origin
                travel = math.cos(beta) * x + math.sin(beta) * y
                ang = dimension(link, f"{link.name}_{jn}_angle", math.degrees(beta), angle=True,
                                leg=max(base_len, abs(off)))
                o = dimension(link, f"{link.name}_{jn}_offset", off)
                link.terms[jn] = [f"{o} @ {phi} + {ang} + 90deg", f"s_{jn} @ {phi} + {ang}"]
                link.local[jn] = (f"({o})*cos({ang} + 90deg) + s_{jn}*cos({ang})",
                                  f"({o})*sin({ang} + 90deg) + s_{jn}*sin({ang})")
                link.__dict__.setdefault("travel", {})[jn] = travel
                continue
            if jn == a or (b is None and math.hypot(x, y) == 0):      # the origin, or drawn on it
                link.terms[jn], link.local[jn] = [], ("0", "0")
            elif jn == b:
                d = dimension(link, f"{link.name}_{a}_{b}", base_len)
                link.terms[jn], link.local[jn] = [f"{d} @ {phi}"], (d, "0")
            elif link.scheme == "polar":
                r = math.hypot(x, y)
                d = dimension(link, f"{link.name}_{a}_{jn}", r)
                g = dimension(link, f"{link.name}_{jn}_angle", math.degrees(math.atan2(y, x)), angle=True,
                              leg=min(r, base_len) if base_len else r)
                link.terms[jn], link.local[jn] = [f"{d} @ {phi} + {g}"], (f"{d}*cos({g})", f"{d}*sin({g})")
            else:
                px = dimension(link, f"{link.name}_{jn}_x", x)
                py = dimension(link, f"{link.name}_{jn}_y", y)
                link.terms[jn], link.local[jn] = ([f"{px} @ {phi}", f"{py} @ {phi} + 90deg"], (px, py))
    for name, e in links_table.items():
        own = [d for d in dims if d.startswith(name + "_")]
        for dim in ((e or {}).get("tols") or {}):
            if dim not in parameters or dim not in own:
                other = next((link for link in links if dim in parameters and dim.startswith(link + "_")
                              and link != name), None)
                where = f"it is a dimension of link {other}: give it under [links] {other}" if other else \
                    f"its dimensions: {', '.join(own) or 'none'}"
                raise ProblemError(f"tols.{dim}: no dimension of {name} has that name ({where})",
                                   table="links", key=name, hint=None if other else did_you_mean(str(dim), own))
    ground = links[GROUND]
    parameters = {"origin_x": _round(ground.origin[0]), "origin_y": _round(ground.origin[1]),
                  "ground_angle": {"nominal": _round(math.degrees(ground.angle)), "unit": "deg"}, **parameters}
    unknowns = {}
    for link in links.values():
        if link.name != GROUND:
            unknowns[f"phi_{link.name}"] = {"guess": _round(math.degrees(link.angle)), "unit": "deg"}
    travels = {}
    for link in links.values():
        travels.update(getattr(link, "travel", {}))
    for jn, s in travels.items():
        unknowns[f"s_{jn}"] = {"guess": _round(s), "unit": unit}
    clearances = set((data.get("clearances") or {})) | set((data.get("features") or {}))
    loop_tables = []
    for k, (closing, cycle) in enumerate(loops):
        terms = []
        for link_name, entry, leave in cycle:
            link = links[link_name]
            terms += link.terms[leave] + [_negate(t) for t in link.terms[entry]]
            if leave in clearances and joints[leave].kind == "R":
                # crossing from this link into the next: from the pin (first link) to the hole (second)
                terms.append(("-" if joints[leave].links[0] == link_name else "") + leave)
        if len(terms) < 2:
            terms += ["0 @ 0"] * (2 - len(terms))
        loop_tables.append({"name": f"loop{k + 1}_{closing}", "vectors": terms})
    equations = {}
    for j in joints.values():
        if j.kind == "P":
            guide, block = j.links
            lock = _round(math.degrees(links[block].angle - links[guide].angle))
            equations[f"lock_{j.name}"] = f"{_phi(block)} - {_phi(guide)} = {lock}deg"
    inputs = {}
    for name, e in (data.get("inputs") or {}).items():
        entry = {k: v for k, v in e.items() if k != "drives"} if isinstance(e, Mapping) else e
        inputs[name] = entry
    for name, link_name, a, b in drivers:
        e = inputs[name]
        if link_name is None:                    # a slider's travel
            equations[f"drive_{name}"] = f"s_{a} = {name}"
            e.setdefault("value", _round(travels[a]))
            continue
        link = links[link_name]
        drawn = math.degrees(math.atan2(*np.subtract(joints[b].at, joints[a].at)[::-1]))
        if (a, b) == link.base:             # the link's own x axis: its angle is the input
            equations[f"drive_{name}"] = f"phi_{link_name} = {name}"
        else:
            (xa, ya), (xb, yb) = link.local[a], link.local[b]
            equations[f"drive_{name}"] = f"phi_{link_name} + atan2(({yb}) - ({ya}), ({xb}) - ({xa})) = {name}"
        e.setdefault("unit", "deg")
        e.setdefault("value", _round(drawn))
    outputs = {}
    point = _point(data.get("problem", {}).get("point") if isinstance(data.get("problem"), Mapping) else None, joints)
    order = sorted(joints, key=lambda n: n != point)
    paths = _paths(links, joints)
    for jn in order:
        outputs[jn] = {"vector": ["origin_x @ 0", "origin_y @ 90deg"] + _position(jn, links, joints, paths, clearances)}
    for link in links.values():
        if link.name != GROUND:
            outputs[f"angle_{link.name}"] = {"expr": f"phi_{link.name}", "unit": "deg"}
    for jn in travels:
        outputs[f"travel_{jn}"] = {"expr": f"s_{jn}", "unit": unit}
    user_outputs = data.get("outputs") or {}
    for name in user_outputs:
        if name in outputs:
            raise ProblemError(f"'{name}' is an output the joints already give", table="outputs", key=name)
    for name in (data.get("parameters") or {}):
        if name in parameters:          # it would silently replace what the drawing gives
            raise ProblemError(f"'{name}' is a dimension the drawing gives ({_value(parameters[name])}): change "
                               "the drawing, or set its tolerance under [links] (tols)", table="parameters", key=name)
    tables = {k: v for k, v in data.items() if k not in ("joints", "links", "mass", "loads")}
    tables["problem"] = problem
    tables["parameters"] = {**parameters, **(data.get("parameters") or {})}
    tables["inputs"] = inputs
    tables["unknowns"] = {**unknowns, **(data.get("unknowns") or {})}
    tables["loop"] = loop_tables + list(data.get("loop") or [])
    tables["equations"] = {**equations, **(data.get("equations") or {})}
    tables["outputs"] = {**outputs, **user_outputs}
    return tables, dims, notes


def _value(entry) -> str:
    """A derived parameter's drawn value, for a message."""
    value = entry.get("nominal") if isinstance(entry, Mapping) else entry
    return f"drawn {value:g}" if isinstance(value, (int, float)) else "drawn"


def _phi(link: str) -> str:
    """The name of a link's angle: the ground's is a fixed parameter, every other link's an unknown."""
    return "ground_angle" if link == GROUND else f"phi_{link}"


def _negate(term: str) -> str:
    return term[1:] if term.startswith("-") else "-" + term


def _paths(links, joints) -> dict:
    """Each link's route from the ground through the breadth-first tree: [(link, entry joint, exit joint)]."""
    adjacent = _adjacency(_edges(joints))       # the edges' order kept: the same tree as scanning them all
    route = {GROUND: []}
    todo, k = [GROUND], 0
    while k < len(todo):
        x = todo[k]
        k += 1
        for _, j, v in adjacent.get(x, ()):
            if v not in route:
                route[v] = route[x] + [(x, j)]
                todo.append(v)
    return route


def _position(jn, links, joints, paths, clearances) -> list:
    """The vector terms from the ground's origin to joint (or point) jn, as a point of its first link."""
    target = joints[jn].links[0]
    terms, entry = [], links[GROUND].base[0]
    for link_name, joint in paths[target]:
        link = links[link_name]
        terms += link.terms[joint] + [_negate(t) for t in link.terms[entry]]
        if joint in clearances and joints[joint].kind == "R":
            terms.append(("-" if joints[joint].links[0] == link_name else "") + joint)
        entry = joint
    link = links[target]
    return terms + link.terms[jn] + [_negate(t) for t in link.terms[entry]]


def _round(x: float) -> float:
    """A drawn number as the file will hold it: 12 significant digits, -0.0 as 0.0."""
    v = float(f"{x:.12g}")
    return v + 0.0


def derive(data: Mapping, *, unit: str | None = None) -> dict:
    """The format v1 tables of a problem described by its joints (the other tables kept)."""
    return derivation(data, unit=unit).tables


def _reproduces_itself(model, lin) -> None:
    """Each joint, placed by the derived dimensions (as the file holds them) at the drawn inputs (a
    Newton step from the drawn angles), where the drawing puts it, within :data:`SELF_CONSISTENT` of
    the mechanism's size; else the
    drawing's coordinates are too large for its size (far from the origin: their last digits are
    the mechanism) and the file is refused rather than solved into another mechanism. ``lin``: the
    linearization's outputs at the drawing, as :func:`check` evaluated them."""
    drawn = getattr(model, "derivation", None)
    if drawn is None:
        return
    c = model.compiled
    h, y, B, D = lin[0].ravel(), lin[1].ravel(), lin[3], lin[5]
    try:        # where the solve takes it: a Newton step from the drawing (the loops' gap closed)
        with np.errstate(all="ignore"):         # a drawing of 1e308: an overflow is a failure to reproduce
            y = (y - D @ np.linalg.solve(B, h)) / c.y_scale
    except np.linalg.LinAlgError:
        return          # singular at the drawing: check() says so next
    at = {n: np.array(j.at) for n, j in drawn.joints.items()}
    coords = np.array(list(at.values()))
    size = float(np.max(np.ptp(coords, axis=0))) if len(coords) > 1 else 0.0
    worst, where = 0.0, None
    for name, p in at.items():
        if f"{name}.x" in c.output_names:
            q = np.array([y[c.output_names.index(f"{name}.x")], y[c.output_names.index(f"{name}.y")]])
            with np.errstate(all="ignore"):
                off = float(np.hypot(*(q - p)))
            if not off <= worst:            # a NaN or an infinity is as far as can be
                worst, where = (off if np.isfinite(off) else float("inf")), name
    if size > 0 and worst > SELF_CONSISTENT * size:
        far = float(np.abs(coords).max())
        raise ProblemError(f"the drawing does not reproduce itself: {where} comes out {worst:.3g} from where it is "
                           f"drawn, in a mechanism {size:g} across whose coordinates reach {far:g}: too far from "
                           "the origin for its size (the last digits of the coordinates are the mechanism); move "
                           "the origin near the mechanism", table="joints", key=where)


def check(model) -> None:
    """The check that needs the built model: dh/dU at the drawn configuration (the guesses the drawing
    gives, the inputs at their drawn values) has full rank. A rank below it is over-constrained
    geometry, or a structure hidden beside an under-driven chain, which the mobility count cannot see.
    """
    c = model.compiled
    if not c.guess.size:
        return
    # one evaluation at the drawing for both checks
    lin = [np.array(m, dtype=float) for m in c.linearization(c.nominal, c.guess, c.input_values)]
    _reproduces_itself(model, lin)
    B = lin[3]
    scale = np.abs(B).max(axis=1, keepdims=True)
    B = B / np.where(scale > 0, scale, 1.0)
    s, vt = np.linalg.svd(B)[1:]
    rank = int(np.sum(s > 1e-9 * max(s.max(), 1e-300)))
    if rank < B.shape[1]:
        null = np.abs(vt[-1])
        involved = [n for n, v in zip(c.unknown_names, null) if v >= 0.3 * null.max()]
        raise ProblemError(f"singular at the drawn configuration: dh/dU has rank {rank} of {B.shape[1]}, so the "
                           "geometry is over-constrained, or a structure sits beside a chain that moves freely "
                           f"(the unknowns that move without resistance: {', '.join(involved)})", table="joints")
