"""Compliant frames in problem files: a ``[frame]`` table read into a :class:`~mechtol.model.frame.Frame`.

The frame is the project's geometrically nonlinear corotational beam model, one more h(X, U; q) = 0,
so every analysis takes it. Units as declared and consistent: a length unit (``[problem]
length_unit``, um say) and a force unit (``[frame] force_unit``, uN), E in force per length squared
(MPa = uN/um^2); stresses come out in that unit (``[frame] stress_unit``, default "MPa" for uN and
um or N and mm).

.. code-block:: toml

    [frame]
    force_unit = "uN"

    [frame.nodes]                         # coordinates: numbers or expressions of the parameters
    root = [0, 0]
    tip  = ["L", 0]

    [frame.beams]                         # E, w (in-plane width), t (thickness): A = w t, I = t w^3/12,
    flexure = { from = "root", to = "tip", E = "E", w = "w", t = "t", elements = 40,
                strength = "S", kt = { root = 1.2 } }    # c = w/2; or A, I, c directly
    arm = { from = "tip", to = "end", rigid = true }     # a rigid body: a constraint, not a stiff beam

    [frame.supports]
    root = "fixed"                        # "fixed", "pinned", "guided_x" / "guided_y" (rotation held,
    tip  = { uy = "-d", rz = 0 }          #  free along that axis), or the held components' values

    [frame.loads]
    tip = { fx = "F", fy = 0, mz = 0 }

Outputs, named predictably: every node's ``N.ux``, ``N.uy`` (displacements, length unit), ``N.rz``
(rotation, rad); every supported component's reaction of the support on the frame, ``N.Rx``,
``N.Ry`` (force unit), ``N.Mz`` (force x length); every beam's ``B.stress``, the largest
|N|/A + |M| c/I over its element-end sections (its ``kt`` at a named end), ``B.stress_at`` (that
section's distance from the beam's first node) and, with a ``strength``, ``B.margin`` = strength -
stress. In ``[outputs]``, ``k = { stiffness = "tip.Ry", of = "d" }`` is the total derivative of an
output along an input, from the graph (the solution's rate at a unit speed of that input).

Examples
--------
A fixed-guided beam (the guided end held from turning and pushed down by d) against 12 E I d / L^3:

>>> import mechtol
>>> text = '''
... [problem]
... length_unit = "um"
... [parameters]
... L = 500.0
... [inputs]
... d = { value = 0.5, unit = "um" }
... [frame]
... force_unit = "uN"
... [frame.nodes]
... root = [0, 0]
... tip = ["L", 0]
... [frame.beams]
... flexure = { from = "root", to = "tip", E = 169000, w = 5, t = 25, elements = 20 }
... [frame.supports]
... root = "fixed"
... tip = { uy = "-d", rz = 0 }
... '''
>>> F = mechtol.solve(mechtol.loads(text)).outputs["tip.Ry"]
>>> round(F / (-12 * 169000 * (25 * 5**3 / 12) * 0.5 / 500**3), 4)
1.0
"""

from __future__ import annotations

import re

from collections.abc import Mapping, Sequence
from dataclasses import replace

from ..errors import ProblemError, checked_number, did_you_mean, located
from .declarations import Output
from .expression import check_name
from .frame import CONDITION_LIMIT, Frame

__all__ = ["attach", "FRAME_KEYS", "BEAM_KEYS", "SUPPORTS"]

FRAME_KEYS = ("force_unit", "stress_unit", "nodes", "beams", "supports", "loads")
BEAM_KEYS = ("from", "to", "E", "w", "t", "A", "I", "c", "elements", "rigid", "strength", "kt")
#: the named supports: the components each holds at 0
SUPPORTS = {"fixed": ("ux", "uy", "rz"), "pinned": ("ux", "uy"), "guided_x": ("uy", "rz"), "guided_y": ("ux", "rz")}
_COMPONENTS = ("ux", "uy", "rz")
_STRESS_UNITS = {("uN", "um"): "MPa", ("N", "mm"): "MPa", ("N", "m"): "Pa", ("mN", "mm"): "kPa"}


def _expression(value, where: str) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ProblemError(f"{where} is a number or an expression of the parameters, got {value!r}")
    if isinstance(value, str):
        if not value.strip():
            raise ProblemError(f"{where} is an empty expression")
        return value
    return repr(float(checked_number(value, where)))


def _table(frame: Mapping, key: str) -> Mapping:
    value = frame.get(key, {})
    if not isinstance(value, Mapping):
        raise ProblemError(f"[frame.{key}] is a table of entries NAME = ...", table=f"frame.{key}")
    return value


def attach(model, frame: Mapping, outputs: Mapping | None = None) -> Frame:
    """Read a problem file's ``[frame]`` table onto ``model`` (its parameters and inputs declared
    already) and build it: the nodes, beams, rigid bodies, supports and loads become the model's
    unknowns and equations, the outputs of the module docstring its outputs. ``outputs``: the file's
    ``[outputs]`` entries that are a stiffness (``{ stiffness = ..., of = ... }``), declared here once
    the frame's outputs exist.

    Raises
    ------
    ProblemError
        A key that is not known, a beam without its section, a node, support or load that names
        nothing, a support that holds nothing; the message names the table and the entry.
    """
    if not isinstance(frame, Mapping):
        raise ProblemError("[frame] is a table: [frame.nodes], [frame.beams], [frame.supports], [frame.loads]",
                           table="frame")
    for key in frame:
        if key not in FRAME_KEYS:
            raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(FRAME_KEYS)})", table="frame", key=key,
                               hint=did_you_mean(str(key), FRAME_KEYS))
    length = model.length_unit
    force = frame.get("force_unit")
    if force is not None and (not isinstance(force, str) or not force.strip()):
        raise ProblemError("force_unit is a unit's name, e.g. \"uN\"", table="frame", key="force_unit")
    stress_unit = frame.get("stress_unit") or _STRESS_UNITS.get((force, length)) or (
        f"{force}/{length}^2" if force and length else None)
    moment_unit = f"{force}*{length}" if force and length else None
    if model.condition_limit is None:
        model.condition_limit = CONDITION_LIMIT
    f = Frame(model.name, model=model)
    nodes = _table(frame, "nodes")
    if not nodes:
        raise ProblemError("[frame.nodes] is empty: a frame needs its nodes, NAME = [x, y]", table="frame.nodes")
    for name, at in nodes.items():
        with located("frame.nodes", name):
            check_name(name)
            if isinstance(at, Mapping):
                at = at.get("at")
            if isinstance(at, str) or not isinstance(at, Sequence) or len(at) != 2:
                raise ProblemError("a node is [x, y] (numbers or expressions of the parameters)")
            f.point(name, _expression(at[0], "x"), _expression(at[1], "y"))
    beams = _table(frame, "beams")
    if not beams:
        raise ProblemError("[frame.beams] is empty: a frame needs its beams, NAME = { from = ..., to = ..., ... }",
                           table="frame.beams")
    stresses = []
    for name, e in beams.items():
        with located("frame.beams", name):
            check_name(name)
            if not isinstance(e, Mapping):
                raise ProblemError("a beam is { from = NODE, to = NODE, E = ..., w = ..., t = ..., elements = n }")
            for key in e:
                if key not in BEAM_KEYS:
                    raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(BEAM_KEYS)})",
                                       hint=did_you_mean(str(key), BEAM_KEYS))
            a, b = e.get("from"), e.get("to")
            for end, node in (("from", a), ("to", b)):
                if not isinstance(node, str) or node not in nodes:
                    raise ProblemError(f"{end} = {node!r} is not a node", hint=did_you_mean(str(node), nodes))
            if a == b:
                raise ProblemError(f"from and to are the same node, {a}")
            if e.get("rigid", False) is True:
                extra = [k for k in e if k not in ("from", "to", "rigid")]
                if extra:
                    raise ProblemError(f"a rigid body takes from and to only, not {', '.join(extra)}")
                f.rigid(a, b, name=name)
                continue
            if "rigid" in e and e["rigid"] is not False:
                raise ProblemError(f"rigid = {e['rigid']!r}: true or false")
            if "E" not in e:
                raise ProblemError("E = the Young's modulus (force per length squared: MPa = uN/um^2)")
            if "w" in e or "t" in e:
                if not ("w" in e and "t" in e) or any(k in e for k in ("A", "I")):
                    raise ProblemError("a rectangular section is w and t (A = w t, I = t w^3 / 12, c = w / 2); "
                                       "or give A, I (and c) instead")
                w, t = _expression(e["w"], "w"), _expression(e["t"], "t")
                A, I, c = f"({w})*({t})", f"({t})*({w})^3/12", e.get("c", f"({w})/2")
            else:
                if not ("A" in e and "I" in e):
                    raise ProblemError("a section is w and t, or A and I (and c, the outer fibre's distance, for "
                                       "its stress)")
                A, I, c = _expression(e["A"], "A"), _expression(e["I"], "I"), e.get("c")
            elements = e.get("elements", 1)
            kt = e.get("kt")
            if kt is not None and not isinstance(kt, Mapping):
                raise ProblemError("kt = { NODE = factor }: a stress concentration factor at an end node")
            f.line(a, b, elements, E=_expression(e["E"], "E"), A=A, I=I, name=name,
                   c=None if c is None else _expression(c, "c"),
                   kt={p: _expression(v, f"kt.{p}") for p, v in (kt or {}).items()})
            if c is not None:
                stresses.append((name, None if "strength" not in e else _expression(e["strength"], "strength")))
            elif "strength" in e:
                raise ProblemError("strength needs the outer fibre's distance c, for the stress it is set against")
    held = {}
    for name, e in _table(frame, "supports").items():
        with located("frame.supports", name):
            if name not in nodes:
                raise ProblemError(f"'{name}' is not a node", hint=did_you_mean(str(name), nodes))
            if isinstance(e, str):
                if e not in SUPPORTS:
                    raise ProblemError(f"unknown support {e!r} (one of: {', '.join(SUPPORTS)}; or a table of the "
                                       "held components' values, { ux = ..., uy = ..., rz = ... })",
                                       hint=did_you_mean(e, SUPPORTS))
                e = {k: 0 for k in SUPPORTS[e]}
            if not isinstance(e, Mapping) or not e:
                raise ProblemError("a support is \"fixed\", \"pinned\", \"guided_x\", \"guided_y\", or { ux = ..., "
                                   "uy = ..., rz = ... } (the held components' prescribed values)")
            for key in e:
                if key not in _COMPONENTS:
                    raise ProblemError(f"unknown component '{key}' (ux, uy, rz)", hint=did_you_mean(str(key), _COMPONENTS))
            values = {k: _expression(v, k) for k, v in e.items()}
            f.support(name, **values)
            held[name] = tuple(values)
    if not held:
        raise ProblemError("[frame.supports] holds nothing: a frame with no support floats free", table="frame.supports")
    for name, e in _table(frame, "loads").items():
        with located("frame.loads", name):
            if name not in nodes:
                raise ProblemError(f"'{name}' is not a node", hint=did_you_mean(str(name), nodes))
            if not isinstance(e, Mapping) or not e:
                raise ProblemError("a load is { fx = ..., fy = ..., mz = ... } (force unit; mz force x length)")
            for key in e:
                if key not in ("fx", "fy", "mz"):
                    raise ProblemError(f"unknown component '{key}' (fx, fy, mz)", hint=did_you_mean(str(key), ("fx", "fy", "mz")))
            f.load(name, fx=None if "fx" not in e else _expression(e["fx"], "fx"),
                   fy=None if "fy" not in e else _expression(e["fy"], "fy"),
                   m=None if "mz" not in e else _expression(e["mz"], "mz"))
    for name in nodes:
        f.displacement(f"{name}.ux", name, "x", unit=length)
        f.displacement(f"{name}.uy", name, "y", unit=length)
        f.displacement(f"{name}.rz", name, "rz")
    for name, comps in held.items():
        for comp in comps:
            label = {"ux": "Rx", "uy": "Ry", "rz": "Mz"}[comp]
            f.reaction(f"{name}.{label}", name, {"ux": "x", "uy": "y", "rz": "rz"}[comp],
                       unit=moment_unit if comp == "rz" else force)
    for name, strength in stresses:
        f.stress(name, unit=stress_unit, strength=strength, length_unit=length)
    for name, e in (outputs or {}).items():
        if "expr" in e:
            _alias(f, name, e)
    f.build()
    for name, e in (outputs or {}).items():
        if "expr" not in e:
            _stiffness(model, name, e)
    return f


_ALIAS = re.compile(r"^\s*([+-]?)\s*([A-Za-z_]\w*\.\w+)\s*$")


def _alias(f: Frame, name: str, e: Mapping) -> None:
    """``NAME = { expr = "-S.Ry", unit = ... }``: one of the frame's outputs, or its negative (an output's
    expression cannot name a frame's dotted outputs otherwise)."""
    with located("outputs", name):
        check_name(name)
        extra = [k for k in e if k not in ("expr", "unit")]
        if extra:
            raise ProblemError(f"an output of a frame's output is {{ expr = \"-S.Ry\", unit }}, not {', '.join(extra)}")
        m = _ALIAS.match(str(e["expr"]))
        if m is None:
            raise ProblemError(f"expr = {e['expr']!r}: an output naming the frame's outputs is one of them or its "
                               "negative (\"S.Ry\", \"-S.Ry\"); arithmetic on them is not supported")
        if m.group(2) not in f.names():
            raise ProblemError(f"'{m.group(2)}' is not an output of the frame", hint=did_you_mean(m.group(2), f.names()))
        f.alias(name, m.group(2), -1.0 if m.group(1) == "-" else 1.0, unit=e.get("unit"))


def _stiffness(model, name: str, e: Mapping) -> None:
    """``NAME = { stiffness = OUTPUT, of = INPUT }``: d OUTPUT / d INPUT along the solution, from the
    graph: the rate of OUTPUT at a unit speed of INPUT (every other input held)."""
    with located("outputs", name):
        check_name(name)
        extra = [k for k in e if k not in ("stiffness", "of", "unit")]
        if extra:
            raise ProblemError(f"a stiffness is {{ stiffness = OUTPUT, of = INPUT }}, not {', '.join(extra)}")
        of, along = e.get("stiffness"), e.get("of")
        if not isinstance(of, str) or of not in model.outputs:
            raise ProblemError(f"stiffness = {of!r} is not an output of the frame",
                               hint=did_you_mean(str(of), model.outputs))
        if not isinstance(along, str) or along not in model.inputs:
            raise ProblemError(f"of = {along!r} is not an input", hint=did_you_mean(str(along), model.inputs))
        if name in model.outputs:
            raise ProblemError(f"output '{name}' is declared twice")
        moving = [i.name for i in model.inputs.values() if i.speed not in (None, 0, 0.0)]
        if moving and moving != [along]:
            raise ProblemError(f"a stiffness is along one input; {', '.join(moving)} already moves")
        for inp in list(model.inputs.values()):       # along moves at 1 (its unit per second), the rest held
            model.inputs[inp.name] = replace(inp, speed=1.0 if inp.name == along else 0.0, speed_unit=None)
        base = model.outputs[of].unit
        unit = e.get("unit") or (f"{base}/{model.inputs[along].unit}" if base and model.inputs[along].unit else None)
        model.outputs[name] = Output(name, unit=unit, rate=1, of=of, along=along)
        model._compiled = None
