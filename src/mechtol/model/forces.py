r"""Forces in mechanisms as drawn: loads and mass properties in, Newton-Euler equilibrium in the graph.

A mechanism described by its joints (:mod:`mechtol.model.joints`) may carry ``[mass]`` and
``[loads]`` tables. Units are SI except lengths: lengths (centres of mass, points, a spring's free
length, a bar's cross-section area) in the file's length unit, converted by mechtol; masses in kg,
moments of inertia in kg*m^2 about the centre of mass, forces in N, moments and torques in N*m,
spring rates in N/m, densities in kg/m^3, gravity in m/s^2. Every number may instead be an
expression of ``[parameters]`` (a spring rate +-10 %: ``k = "k_spring"``), so that it can be
toleranced; a number is a fixed parameter named after its entry (``m_crank``, ``press_Fx``), so
that the sensitivities to it are reported all the same.

- ``[mass]``: ``crank = { m = 0.5, G = [x, y], I = 1e-4 }`` (G in drawing coordinates: it moves
  with the link), or ``coupler = { density = 7800, area = 20 }`` for a uniform bar between the
  link's base joints (m = density * area * length, G at its middle, I = m length^2 / 12).
- ``[loads]``: ``press = { force = [fx, fy], at = "B", on = "block" }`` (a force fixed in the
  ground's axes at a joint, a point or drawing coordinates ``[x, y]`` of the link ``on``, needed
  where ``at`` joins several links); ``{ moment = M, on = "link" }`` (counter-clockwise);
  ``gravity = [gx, gy]``; ``{ spring = ["P1", "P2"], k = ..., free_length = ..., on = [...] }``
  (tension positive: it pulls P1 towards P2); ``{ along = "S", force = F }`` (on the sliding link of
  the P joint S, along its slot, positive along +travel).

The equations: for each moving link, sum F = m a_G and sum M_G = I_G alpha (Newton-Euler in the
plane), with a_G and alpha the second time derivatives of the position in the graph
(:class:`mechtol.model.rates.Rates`) at the driving input's declared speed; an input without a speed
is quasi-static (no inertia; gravity still weighs). The unknowns, linear in them: each revolute
joint's force ``F_J_x``, ``F_J_y`` on its second link from its first (``F_J_LINK_x`` for each link
after the first of a joint on three or more), a P joint's normal force ``N_J`` and moment ``M_J``
on the sliding link, an RP joint's ``N_J``, and each driver's effort ``T_INPUT`` on the driven
link, reacting on the ground (a slider driver's between the slot and the sliding link). They are
solved with the position, as unknowns of h after its rates, so every derivative stays exact.
Frictionless.

Outputs: ``effort_INPUT`` (N*m for an angle, N for a travel; positive towards increasing INPUT),
``J.Fx``, ``J.Fy``, ``J.F`` (N, global axes; ``J.LINK.Fx`` ... for k > 2), ``S.N`` (along the slot's
left normal, slide angle + 90 deg) and ``S.M`` (counter-clockwise, about S) for a P joint, ``S.N``
for an RP joint.

Examples
--------
The offset slider-crank of :mod:`mechtol.model.joints` pressing its block against 500 N, its crank
upright: there dx_B/dtheta = -r, so the torque is -500 N x 20 mm (clockwise), and the slot holds
the block down with 500 N times the coupler's slope, 10 / 68.557:

>>> import mechtol
>>> text = ('[joints]\nO2 = { at = [0, 0], links = ["ground", "crank"] }\n'
...         'A = { at = [0, 20], links = ["crank", "coupler"] }\n'
...         'B = { at = [68.557, 10], links = ["coupler", "block"] }\n'
...         'S = { type = "P", at = [68.557, 10], angle = 0, links = ["ground", "block"] }\n'
...         '[loads]\npress = { force = [-500, 0], at = "B", on = "block" }\n'
...         '[inputs]\ntheta = { drives = ["O2", "A"] }\n')
>>> sol = mechtol.solve(mechtol.loads(text))
>>> round(sol.outputs["effort_theta"], 4), round(sol.outputs["S.N"], 4)
(-10.0, 72.932)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import casadi

from ..errors import ProblemError, checked_number, did_you_mean, located
from .expression import parse

__all__ = ["Statics", "statics", "MASS_KEYS", "LOAD_KEYS", "LINK_FORCE_EQUATIONS"]

MASS_KEYS = ("m", "G", "I", "density", "area")
LOAD_KEYS = ("force", "at", "on", "moment", "spring", "k", "free_length", "along")
#: the three equations of each moving link
LINK_FORCE_EQUATIONS = ("Fx", "Fy", "Mz")
#: a length unit's size in metres (as mechtol.model.rates.LENGTHS)
_METRES = {"um": 1e-6, "mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
GROUND = "ground"


@dataclass(frozen=True)
class _Body:
    """A moving link: its base joint, mass, centre of mass (in its frame, length unit) and inertia
    (expressions; m and I None for a massless link, its moments then taken about the base joint)."""

    name: str
    base: str
    m: str | None
    G: tuple[str, str]
    I: str | None


@dataclass(frozen=True)
class _Pair:
    """One joint's pair of links and its reaction unknowns: kind "R" (Fx, Fy on ``to`` from
    ``frm``), "P" (N, M) or "RP" (N), ``slot`` the P or RP joint's slot angle in ``frm``'s frame."""

    kind: str
    joint: str
    frm: str
    to: str
    unknowns: tuple[str, ...]
    slot: str | None = None


@dataclass(frozen=True)
class _Load:
    kind: str                   # force, moment, spring, along
    name: str
    on: tuple[str, ...]         # the link(s) it acts on
    at: tuple                   # per end: ("joint", NAME) or ("local", x, y) in the link's frame
    values: tuple[str, ...]     # force: fx, fy; moment: M; spring: k, free length; along: F


@dataclass(frozen=True)
class Statics:
    """What ``[mass]`` and ``[loads]`` declare, for :class:`~mechtol.model.compiled.CompiledModel`
    to build the equilibrium from (:meth:`~mechtol.model.forces.Statics.equations`). ``unknowns``: (name, unit); ``outputs``:
    (name, expression, unit); ``metres``: the length unit in metres."""

    bodies: tuple[_Body, ...]
    pairs: tuple[_Pair, ...]
    drivers: tuple[tuple, ...]  # (input, link or None, joint, unknown, slot link, slot angle)
    loads: tuple[_Load, ...]
    gravity: tuple[str, str] | None
    metres: float
    unknowns: tuple[tuple[str, str], ...]
    outputs: tuple[tuple[str, str, str], ...]
    #: a typical force (N) of the declared loads: the yardstick of the equations where all vanish
    reference: float = 1.0
    #: the fixed parameters the entries' numbers became (m_crank, press_Fx ...)
    fixed: tuple[str, ...] = ()
    #: specification limits of force outputs, name -> (lsl, usl): a motor's rating, a bearing's load
    limits: tuple = ()

    @property
    def has_mass(self) -> bool:
        return any(b.m is not None for b in self.bodies)

    def equations(self, lookup, point, accelerate):
        """([(name, (table, key), SX)], work): three equations per moving link, and the forces that do
        work for :meth:`virtual_work`. ``point(joint)`` is a joint's position (2 SX, length unit),
        ``accelerate(e)`` the second time derivative of an expression, or None where the model is
        quasi-static."""
        L = self.metres

        def sx(text, where):
            with located(*where):
                return parse(text, lookup, candidates=lookup.names)

        def rotate(phi, x, y):
            c, s = casadi.cos(phi), casadi.sin(phi)
            return c * x - s * y, s * x + c * y

        phi = {b.name: lookup(f"phi_{b.name}") for b in self.bodies}
        phi[GROUND] = lookup("ground_angle")
        bases = {b.name: b.base for b in self.bodies}

        def local(link, x, y):
            base = point(bases[link]) if link in bases else (lookup("origin_x"), lookup("origin_y"))
            dx, dy = rotate(phi[link], x, y)
            return base[0] + dx, base[1] + dy

        totals = {b.name: [casadi.SX(0), casadi.SX(0), casadi.SX(0)] for b in self.bodies}
        refs = {}
        for b in self.bodies:
            if b.m is None:
                refs[b.name] = point(b.base)
            else:
                gx, gy = (sx(v, ("mass", b.name)) for v in b.G)
                refs[b.name] = local(b.name, gx, gy)

        #: the forces and moments that do work (loads, weights, d'Alembert's inertia): virtual_work
        self_work = []

        def apply(link, fx, fy, at=None, moment=None, works=False):
            if link == GROUND or link not in totals:
                return
            if works:
                self_work.append((link, fx, fy, at, moment))
            t = totals[link]
            t[0] += fx
            t[1] += fy
            if at is not None:
                rx, ry = (L * (at[i] - refs[link][i]) for i in range(2))
                t[2] += rx * fy - ry * fx
            if moment is not None:
                t[2] += moment

        for p in self.pairs:
            at = point(p.joint)
            if p.kind == "R":
                fx, fy = (lookup(u) for u in p.unknowns)
                apply(p.to, fx, fy, at)
                apply(p.frm, -fx, -fy, at)
                continue
            theta = phi[p.frm] + lookup(p.slot)
            nx, ny = -casadi.sin(theta), casadi.cos(theta)
            n = lookup(p.unknowns[0])
            m = lookup(p.unknowns[1]) if p.kind == "P" else None
            apply(p.to, n * nx, n * ny, at, m)
            apply(p.frm, -n * nx, -n * ny, at, None if m is None else -m)
        for name, link, joint, unknown, slot_link, slot in self.drivers:
            effort = lookup(unknown)
            if link is not None:                        # a torque on the driven link, reacting on the ground
                apply(link, 0, 0, None, effort)
                continue
            theta = phi[slot_link] + lookup(slot)       # a force along the slot, between slot and slider
            tx, ty = casadi.cos(theta), casadi.sin(theta)
            apply(joint[1], effort * tx, effort * ty, point(joint[0]))
            apply(slot_link, -effort * tx, -effort * ty, point(joint[0]))
        for load in self.loads:
            where = ("loads", load.name)
            values = [sx(v, where) for v in load.values]
            ends = []
            for link, spec in zip(load.on, load.at):
                if spec is None:
                    ends.append(None)
                elif spec[0] == "joint":
                    ends.append(point(spec[1]))
                else:
                    ends.append(local(link, casadi.SX(spec[1]), casadi.SX(spec[2])))
            if load.kind == "force":
                apply(load.on[0], values[0], values[1], ends[0], works=True)
            elif load.kind == "moment":
                apply(load.on[0], 0, 0, None, values[0], works=True)
            elif load.kind == "along":
                pair = next(p for p in self.pairs if p.joint == load.at[0][1] and p.kind in ("P", "RP"))
                theta = phi[pair.frm] + lookup(pair.slot)
                apply(pair.to, values[0] * casadi.cos(theta), values[0] * casadi.sin(theta), ends[0], works=True)
            else:                                       # a spring: tension k (length - free length)
                dx, dy = ends[1][0] - ends[0][0], ends[1][1] - ends[0][1]
                length = casadi.sqrt(dx * dx + dy * dy)
                tension = values[0] * L * (length - values[1])
                ux, uy = dx / length, dy / length
                apply(load.on[0], tension * ux, tension * uy, ends[0], works=True)
                apply(load.on[1], -tension * ux, -tension * uy, ends[1], works=True)
        if self.gravity is not None:
            gx, gy = (sx(v, ("loads", "gravity")) for v in self.gravity)
        out = []
        for b in self.bodies:
            if b.m is not None:
                m, inertia = sx(b.m, ("mass", b.name)), sx(b.I, ("mass", b.name))
                if self.gravity is not None:
                    apply(b.name, m * gx, m * gy, refs[b.name], works=True)
                if accelerate is not None:          # d'Alembert's inertia force and moment, at G
                    ax, ay = (L * accelerate(c) for c in refs[b.name])
                    apply(b.name, -m * ax, -m * ay, refs[b.name], -inertia * accelerate(phi[b.name]), works=True)
            for axis, value in zip(LINK_FORCE_EQUATIONS, totals[b.name]):
                out.append((f"{b.name}.{axis}", ("mass" if b.m is not None else "joints", b.name), casadi.SX(value)))
        return out, (self_work, phi)

    def virtual_work(self, work, inputs, velocity):
        """Each driver's effort by the principle of virtual work (d'Alembert's, where the model is
        dynamic): effort_k = -sum (F . dP/dq_k + M dphi/dq_k) over the loads, the weights and the
        inertia forces and moments, the joints' reactions doing none. A second way to the efforts,
        from the same graph's position derivatives, not from the equilibrium's solve. ``velocity(e)``
        is d e/d q (one entry per input) along the mechanism (dU/dq = -B^-1 dh/dq); ``work`` is
        what :meth:`~mechtol.model.forces.Statics.equations` returned with them, ``inputs`` the inputs' names in q's order."""
        work, phi = work
        L = self.metres
        efforts = []
        for name, link, *_ in self.drivers:
            k = list(inputs).index(name)
            total = casadi.SX(0)
            for on, fx, fy, at, moment in work:
                if at is not None:
                    vx, vy = (velocity(c)[k] for c in at)
                    total += L * (fx * vx + fy * vy)
                if moment is not None:
                    total += moment * velocity(phi[on])[k]
            # the work per radian of an angle (N*m), per length unit of a travel: per metre (N)
            efforts.append(-total if link is not None else -total / L)
        return efforts


def with_limits(statics: Statics, outputs: dict) -> Statics:
    """``statics`` with the limits that ``[outputs]`` sets on its outputs (``effort_theta2 = { usl = 35 }``),
    those entries taken out of ``outputs``: a force output is the loads', only its limits are the user's."""
    names = {n for n, _, _ in statics.outputs}
    limits = []
    for name in [n for n in outputs if n in names]:
        e = outputs.pop(name)
        with located("outputs", name):
            if not isinstance(e, Mapping) or not e or set(e) - {"lsl", "usl"}:
                raise ProblemError(f"'{name}' is a force the loads give: only its specification limits may be set "
                                   "here, { lsl = ..., usl = ... } (a motor's rating, a bearing's load)")
            lsl = None if e.get("lsl") is None else checked_number(e["lsl"], "lsl")
            usl = None if e.get("usl") is None else checked_number(e["usl"], "usl")
            if lsl is not None and usl is not None and not lsl < usl:
                raise ProblemError(f"lsl = {lsl:g} must be below usl = {usl:g}")
            limits.append((name, lsl, usl))
    return replace(statics, limits=tuple(limits)) if limits else statics


def _value(value, name: str, unit: str, parameters: dict, where: str, *, positive=False) -> str:
    """An entry's number or expression, as an expression: a number becomes the fixed parameter
    ``name`` (in ``unit``), a string is an expression of the parameters, parsed when the model is."""
    if isinstance(value, str):
        if not value.strip():
            raise ProblemError(f"{where} is an empty expression")
        return value
    v = checked_number(value, where, positive=positive)
    parameters[name] = {"nominal": v, **({"unit": unit} if unit else {})}
    return name


def _pair(value, what: str):
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise ProblemError(f"{what} = [x, y]: two numbers or expressions")
    return value


def statics(data: Mapping, joints: Mapping, frames: Mapping, edges: Sequence, drivers: Sequence,
            unit: str, taken: set) -> tuple[Statics | None, dict]:
    """The :class:`Statics` of a drawing's ``[mass]`` and ``[loads]`` (None where it has neither),
    and the fixed parameters its numbers become. ``frames``: the links (joints._Link), ``edges`` the
    joint graph's edges, ``drivers`` the derivation's, ``taken`` the names already declared."""
    mass = data.get("mass")
    loads = data.get("loads")
    if mass is None and loads is None:
        return None, {}
    for table, value in (("mass", mass), ("loads", loads)):
        if value is not None and not isinstance(value, Mapping):
            raise ProblemError(f"[{table}] is a table of entries NAME = {{ ... }}", table=table)
    mass, loads = dict(mass or {}), dict(loads or {})
    if unit not in _METRES:
        raise ProblemError(f"forces need a length unit in metres' terms (one of {', '.join(_METRES)}), "
                           f"got {unit!r}", table="problem", key="length_unit")
    metres = _METRES[unit]
    parameters: dict = {}
    moving = [name for name in frames if name != GROUND]
    bodies = []
    for name, e in mass.items():
        with located("mass", name):
            if name not in frames or name == GROUND:
                raise ProblemError(f"'{name}' is not a moving link" + (" (the ground does not move)" if name == GROUND
                                                                      else ""), hint=did_you_mean(str(name), moving))
            if not isinstance(e, Mapping):
                raise ProblemError("a link's mass is { m = kg, G = [x, y], I = kg*m^2 } or "
                                   "{ density = kg/m^3, area = its cross-section }")
            for key in e:
                if key not in MASS_KEYS:
                    raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(MASS_KEYS)})",
                                       hint=did_you_mean(str(key), MASS_KEYS))
    for name in moving:
        link = frames[name]
        a, b = link.base
        e = mass.get(name)
        if e is None:
            bodies.append(_Body(name, a, None, ("0", "0"), None))
            continue
        with located("mass", name):
            if "density" in e or "area" in e:
                if any(k in e for k in ("m", "G", "I")) or not ("density" in e and "area" in e):
                    raise ProblemError("a uniform bar is { density = kg/m^3, area = its cross-section }, "
                                       "without m, G or I")
                if b is None:
                    raise ProblemError("a uniform bar lies between its link's two base joints: this link has one")
                length = f"{name}_{a}_{b}"
                rho = _value(e["density"], f"density_{name}", "kg/m^3", parameters, "density", positive=True)
                area = _value(e["area"], f"area_{name}", f"{unit}^2", parameters, "area", positive=True)
                m = f"({rho}) * ({area}) * {metres ** 3!r} * {length}"
                bodies.append(_Body(name, a, m, (f"{length} / 2", "0"),
                                    f"({m}) * ({length} * {metres!r})^2 / 12"))
                continue
            missing = [k for k in ("m", "G", "I") if k not in e]
            if missing:
                raise ProblemError(f"missing {', '.join(missing)}: a link's mass is {{ m = kg, G = [x, y] "
                                   "(drawing coordinates), I = kg*m^2 about G }")
            m = _value(e["m"], f"m_{name}", "kg", parameters, "m", positive=True)
            inertia = _value(e["I"], f"I_{name}", "kg*m^2", parameters, "I")
            gx, gy = (checked_number(v, f"G[{k}]") for k, v in enumerate(_pair(e["G"], "G")))
            bodies.append(_Body(name, a, m, _local(link, gx, gy), inertia))
    pairs, unknowns, outputs = [], [], []
    by_joint: dict = {}
    for j, frm, to in edges:
        by_joint.setdefault(j, []).append((frm, to))
    for j, links_ in by_joint.items():
        joint = joints[j]
        for k, (frm, to) in enumerate(links_):
            label = j if len(links_) == 1 else f"{j}.{to}"
            key = j if len(links_) == 1 else f"{j}_{to}"
            if k == 0 and joint.kind in ("P", "RP"):
                slot = f"{frm}_{j}_angle"
                names = (f"N_{j}", f"M_{j}") if joint.kind == "P" else (f"N_{j}",)
                pairs.append(_Pair(joint.kind, j, frm, to, names, slot))
                unknowns += [(names[0], "N")] + ([(names[1], "N*m")] if joint.kind == "P" else [])
                outputs.append((f"{j}.N", names[0], "N"))
                if joint.kind == "P":
                    outputs.append((f"{j}.M", names[1], "N*m"))
                continue
            fx, fy = f"F_{key}_x", f"F_{key}_y"
            pairs.append(_Pair("R", j, frm, to, (fx, fy)))
            unknowns += [(fx, "N"), (fy, "N")]
            outputs += [(f"{label}.Fx", fx, "N"), (f"{label}.Fy", fy, "N"),
                        (f"{label}.F", f"sqrt({fx}^2 + {fy}^2)", "N")]
    driven = []
    for name, link, a, b in drivers:
        unknown = f"T_{name}"
        if link is None:
            joint = joints[a]
            driven.append((name, None, (a, joint.links[1]), unknown, joint.links[0], f"{joint.links[0]}_{a}_angle"))
            unknowns.append((unknown, "N"))
            outputs.append((f"effort_{name}", unknown, "N"))
        else:
            driven.append((name, link, None, unknown, None, None))
            unknowns.append((unknown, "N*m"))
            outputs.append((f"effort_{name}", unknown, "N*m"))
    clash = sorted({u for u, _ in unknowns} & taken)
    if clash:
        raise ProblemError(f"'{clash[0]}' is the name of a force unknown of the joints: rename it", table="parameters",
                           key=clash[0])
    out_loads, gravity, magnitudes = [], None, []
    for name, e in loads.items():
        with located("loads", name):
            if name == "gravity":
                gravity = tuple(_value(v, f"gravity_{axis}", "m/s^2", parameters, f"gravity[{k}]")
                                for k, (axis, v) in enumerate(zip("xy", _pair(e, "gravity"))))
                continue
            if not isinstance(e, Mapping):
                raise ProblemError("a load is a table: { force = [fx, fy], at = \"B\", on = \"block\" }, { moment = M, "
                                   "on = \"link\" }, { spring = [\"P1\", \"P2\"], k = N/m, free_length = L }, "
                                   "{ along = \"S\", force = F }; or gravity = [gx, gy]")
            for key in e:
                if key not in LOAD_KEYS:
                    raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(LOAD_KEYS)})",
                                       hint=did_you_mean(str(key), LOAD_KEYS))
            out_loads.append(_load(name, e, joints, frames, parameters, magnitudes))
    for b in bodies:
        if b.m is not None and gravity is not None:
            magnitudes.append(9.81)
    statics_ = Statics(tuple(bodies), tuple(pairs), tuple(driven), tuple(out_loads), gravity, metres,
                       tuple(unknowns), tuple(outputs), max([1.0, *magnitudes]), tuple(parameters))
    return statics_, parameters


def _local(link, x: float, y: float) -> tuple[str, str]:
    """Drawing coordinates as coordinates in the link's frame (numbers, as text)."""
    ca, sa = math.cos(link.angle), math.sin(link.angle)
    dx, dy = x - link.origin[0], y - link.origin[1]
    return repr(ca * dx + sa * dy), repr(-sa * dx + ca * dy)


def _on_link(spec_on, at, joints, frames, what) -> str:
    """The link a load acts on: ``on``, or the only link of its point."""
    if spec_on is None:
        if isinstance(at, str) and at in joints and len(joints[at].links) == 1:
            return joints[at].links[0]
        raise ProblemError(f"on = the link the {what} acts on" + (f" ({at} joins {', '.join(joints[at].links)})"
                                                                  if isinstance(at, str) and at in joints else ""))
    if not isinstance(spec_on, str) or spec_on not in frames:
        raise ProblemError(f"on = {spec_on!r} is not a link", hint=did_you_mean(str(spec_on), frames))
    if isinstance(at, str) and at in joints and spec_on not in joints[at].links:
        raise ProblemError(f"{at} is not on link {spec_on} (it joins {', '.join(joints[at].links)})")
    return spec_on


def _at(at, link, joints, frames, what):
    if isinstance(at, str):
        if at not in joints:
            raise ProblemError(f"at = {at!r} is no joint or point", hint=did_you_mean(at, joints))
        return ("joint", at)
    x, y = (checked_number(v, f"at[{k}]") for k, v in enumerate(_pair(at, f"at (the point the {what} acts at)")))
    return ("local", *(float(v) for v in _local(frames[link], x, y)))


def _load(name, e, joints, frames, parameters, magnitudes) -> _Load:
    kinds = [k for k in ("spring", "along", "moment") if k in e] or (["force"] if "force" in e else [])
    if len(kinds) != 1:
        raise ProblemError("a load is one of: a force (force, at, on), a moment (moment, on), a spring "
                           "(spring, k, free_length) or a force along a slot (along, force)")
    kind = kinds[0]
    allowed = {"force": ("force", "at", "on"), "moment": ("moment", "on"), "spring": ("spring", "k", "free_length", "on"),
               "along": ("along", "force")}[kind]
    extra = [k for k in e if k not in allowed]
    if extra:
        raise ProblemError(f"a {kind} load takes {', '.join(allowed)}, not {', '.join(extra)}")
    if kind == "force":
        if "at" not in e:
            raise ProblemError("at = the joint, point or drawing coordinates [x, y] the force acts at")
        on = _on_link(e.get("on"), e["at"], joints, frames, "force")
        fx, fy = _pair(e["force"], "force")
        values = (_value(fx, f"{name}_Fx", "N", parameters, "force[0]"),
                  _value(fy, f"{name}_Fy", "N", parameters, "force[1]"))
        magnitudes += [abs(v) for v in (fx, fy) if not isinstance(v, str)]
        return _Load(kind, name, (on,), (_at(e["at"], on, joints, frames, "force"),), values)
    if kind == "moment":
        if "on" not in e:
            raise ProblemError("on = the link the moment acts on")
        on = _on_link(e["on"], None, joints, frames, "moment")
        return _Load(kind, name, (on,), (None,), (_value(e["moment"], f"{name}_M", "N*m", parameters, "moment"),))
    if kind == "along":
        s = e["along"]
        if not isinstance(s, str) or s not in joints or joints[s].kind not in ("P", "RP"):
            raise ProblemError(f"along = {s!r}: the name of a P or RP joint, the slot the force acts along",
                               hint=did_you_mean(str(s), [j for j in joints if joints[j].kind in ("P", "RP")]))
        if "force" not in e:
            raise ProblemError("force = F: the force along the slot (N, positive along +travel)")
        if not isinstance(e["force"], str):
            magnitudes.append(abs(checked_number(e["force"], "force")))
        return _Load(kind, name, (joints[s].links[1],), (("joint", s),),
                     (_value(e["force"], f"{name}_F", "N", parameters, "force"),))
    ends = e["spring"]
    if isinstance(ends, str) or not isinstance(ends, Sequence) or len(ends) != 2 or not all(isinstance(p, str) for p in ends):
        raise ProblemError("spring = [\"P1\", \"P2\"]: the joints or points it joins")
    missing = [k for k in ("k", "free_length") if k not in e]
    if missing:
        raise ProblemError(f"missing {', '.join(missing)}: a spring is {{ spring = [P1, P2], k = N/m, free_length = L }}")
    on = e.get("on")
    if on is not None and (isinstance(on, str) or not isinstance(on, Sequence) or len(on) != 2):
        raise ProblemError("on = [link of P1, link of P2]")
    links_ = tuple(_on_link(None if on is None else on[k], ends[k], joints, frames, "spring") for k in range(2))
    values = (_value(e["k"], f"{name}_k", "N/m", parameters, "k"),
              _value(e["free_length"], f"{name}_L0", None, parameters, "free_length"))
    return _Load(kind, name, links_, tuple(_at(p, ln, joints, frames, "spring") for p, ln in zip(ends, links_)), values)
