"""Mechanisms from the field's open formats: Pyslvs' mechanism expressions and PMKS' text format.

Both become a problem described by its joints (:mod:`mechtol.model.joints`), which the loader turns
into vector loops. The names are predictable: the joints ``J0, J1, ...`` in their order in the
source (each joint's position is the vector output ``Jk``), the links their source names (PMKS'
ground spellings, ``0``, ``gnd`` ..., become ``ground``), the inputs ``input1, input2, ...``, each the
absolute angle (deg, counter-clockwise from x) of the link from its base joint to its driven joint,
or a slider's travel; the point of interest is the last entry that is not on the ground.

Pyslvs (https://github.com/KmolYuan/pyslvs, ``pyslvs/expression_parser.py``, ``example.py``)::

    M[J[R, color[Green], P[0.0, 0.0], L[ground, L1]], J[RP, A[30.0], P[x, y], L[L2, L3]], ...]

``R``, ``P``, ``RP``; ``A[angle]`` the slide direction (deg, in the drawing) of P and RP, whose slot
is in the first listed link; ``color[...]`` ignored; an entry on one link (``L[L7]``) a point of that
link; ``#`` comments. Inputs are Pyslvs' pairs of 0-based joint indices (base, driven); ``(k, k)`` on
a slider is its travel.

PMKS (https://github.com/DesignEngrLab/PMKS, ``Examples/*.txt``): one joint a line (or separated by
``|``), ``link1,link2,...,TYPE,x,y[,angle][,flags]``; the type the last token of R, P, RP (G, a gear,
is refused); the angle the slide direction in degrees (as PMKS' editor takes it); the slide line of
a P or RP joint in its first listed link, the pin in the second; the driver the first joint whose
fourth flag is ``t`` or ``+`` (PMKS' ``tfft`` and its older ``---+``), else the first R or P joint
on two links; of the driver's links the ground is the base and the other link is driven, in
whichever order the line lists them (:func:`pmks_input`); a ``key=value`` line (``mech=``,
``name=`` ...) is read for ``mech`` and ``name``.

Examples
--------
>>> entries = parse_pyslvs("M[J[R, P[0, 0], L[ground, L1]], J[R, color[Green], P[0, 20], L[L1, L2]],"
...                        " J[RP, A[0.0], P[65, 0], L[L2, ground]]]")
>>> [(e.kind, e.at, e.links) for e in entries]
[('R', (0.0, 0.0), ('ground', 'L1')), ('R', (0.0, 20.0), ('L1', 'L2')), ('RP', (65.0, 0.0), ('L2', 'ground'))]
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import ProblemError

__all__ = ["Entry", "parse_pyslvs", "parse_pmks", "pmks_input", "problem_tables"]

_GROUND_NAMES = ("0", "gnd", "grnd", "grond", "gound", "groud", "ground")


@dataclass(frozen=True)
class Entry:
    """One joint (or point) of an imported mechanism."""

    kind: str                   # R, P, RP
    at: tuple[float, float]
    links: tuple[str, ...]
    angle: float | None = None  # the slide direction of P and RP (deg)


_TOKEN = re.compile(r"\s*(?:(?P<open>[A-Za-z_][A-Za-z0-9_]*\[)|(?P<close>\])|(?P<comma>,)|(?P<lparen>\()"
                    r"|(?P<rparen>\))|(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_-]*))")


def _strip_comments(text: str) -> str:
    text = re.sub(r"#\[.*?#\]", " ", text, flags=re.S)
    return re.sub(r"#[^\n]*", " ", text)


def parse_pyslvs(expression: str) -> list[Entry]:
    """The entries of a Pyslvs mechanism expression, in their order (ProblemError if it is not one)."""
    text = _strip_comments(expression).strip()
    pos, tokens = 0, []
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise ProblemError(f"not a Pyslvs expression: cannot read {text[pos:pos + 20]!r} at character {pos}")
        kind = m.lastgroup
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    k = 0
    end = ("end", "the end")

    def peek():
        return tokens[k] if k < len(tokens) else end

    def expect(kind, value=None):
        nonlocal k
        got = peek()
        if got[0] != kind or (value is not None and got[1] != value):
            raise ProblemError(f"not a Pyslvs expression: expected {value or kind}, got "
                               f"{got[1] if got is end else repr(got[1])} (after {len(entries)} whole joints)")
        k += 1
        return got[1]

    def number():
        return float(expect("number"))

    entries = []
    expect("open", "M[")
    while peek() != ("close", "]"):
        expect("open", "J[")
        kind = expect("name")
        if kind not in ("R", "P", "RP"):
            raise ProblemError(f"joint {len(entries)}: type {kind!r} is not R, P or RP")
        angle, at, links = None, None, None
        while peek() == ("comma", ","):
            k += 1
            head = expect("open")
            if head == "A[":
                angle = number()
                expect("close")
            elif head == "color[":
                depth = 1
                while depth:
                    t = peek()
                    if t is end:
                        expect("close")           # the end inside color[...]: says so
                    depth += t[0] == "open"
                    depth -= t[0] == "close"
                    k += 1
            elif head == "P[":
                x = number()
                expect("comma")
                at = (x, number())
                expect("close")
            elif head == "L[":
                links = []
                while peek()[0] in ("name", "number"):
                    links.append(peek()[1])
                    k += 1
                    if peek() == ("comma", ","):
                        k += 1
                expect("close")
            else:
                raise ProblemError(f"joint {len(entries)}: unknown part {head}...]")
        expect("close")
        if at is None or not links:
            raise ProblemError(f"joint {len(entries)} has no P[x, y] or no L[...]")
        if kind != "R" and angle is None:
            raise ProblemError(f"joint {len(entries)}: a {kind} joint needs A[angle], its slide direction")
        entries.append(Entry(kind, at, tuple(links), angle))
        if peek() == ("comma", ","):
            k += 1
    expect("close")
    if k != len(tokens):
        raise ProblemError("not a Pyslvs expression: text after the closing ]")
    return entries


def parse_pmks(text: str) -> tuple[list[Entry], int | None, str | None]:
    """The entries of a PMKS text file, the driving joint's index (None: the first R or P on two links)
    and the mechanism's name, if the file gives one."""
    entries, driver, name = [], None, None
    for line in re.split(r"[\n|]", text):
        line = line.strip()
        if not line:
            continue
        if "=" in line:
            key, _, value = line.partition("=")
            key = key.strip().lower()
            if key == "mech":
                line = value.strip()
                if not line:
                    continue
            else:
                if key == "name":
                    name = value.strip()
                continue
        words = [w for w in re.split(r"[,\s]+", line) if w]
        types = [i for i, w in enumerate(words) if w.upper() in ("R", "P", "RP", "G")]
        if not types:
            raise ProblemError(f"PMKS line {line!r}: no joint type (R, P or RP)")
        t = types[-1]
        kind = words[t].upper()
        if kind == "G":
            raise ProblemError(f"PMKS line {line!r}: a gear joint (G) cannot be expressed as vector loops here")
        try:
            x, y = float(words[t + 1]), float(words[t + 2])
        except (IndexError, ValueError):
            raise ProblemError(f"PMKS line {line!r}: x and y must follow the joint type") from None
        rest = words[t + 3:]
        angle = None
        if rest:
            try:
                angle = float(rest[0])
                rest = rest[1:]
            except ValueError:
                pass
        flags = rest[0] if rest else ""
        if len(flags) >= 4 and flags[3] in "t+" and driver is None:
            driver = len(entries)
        links = tuple("ground" if w.lower() in _GROUND_NAMES or w.lower().startswith("ground") else w
                      for w in words[:t])
        if not links:
            raise ProblemError(f"PMKS line {line!r}: no link names before the type")
        if kind == "P" and len(links) > 2:
            raise ProblemError(f"PMKS line {line!r}: a P joint on more than two links")
        entries.append(Entry(kind, (x, y), links, (angle or 0.0) if kind != "R" else None))
    if driver is None:
        driver = next((i for i, e in enumerate(entries) if e.kind in ("R", "P") and len(e.links) >= 2), None)
    if not entries:
        raise ProblemError("PMKS text with no joint")
    return entries, driver, name


def pmks_input(entries: Sequence[Entry], driver: int) -> tuple[list[Entry], tuple[int, int]]:
    """PMKS' driver as its own reader takes it (``RearrangeLinkAndJointLists`` in
    PlanarMechanismSimulator.Main.cs): of the driver joint's two links the ground is the base and the
    other the driven link, in whichever order the line lists them (a P driver's slide line is then in
    the ground, as PMKS swaps its links so); an R driver turns the driven link, its angle that of the
    vector from the driver to the next joint fixed in the driven link; a P driver pushes the driven
    link along its slide line. Returns the entries (the driver's links in that order) and the input
    pair (base, driven joint; a slider's travel: (driver, driver)). An RP driver (two degrees of
    freedom), a driver on one link, and one between two moving links are refused."""
    e = entries[driver]
    where = f"PMKS's driver, joint {driver} ({', '.join(e.links)}, {e.kind})"
    if e.kind == "RP":
        raise ProblemError(f"{where}: an RP joint has two degrees of freedom and cannot be an input")
    if len(e.links) != 2:
        raise ProblemError(f"{where}: a driver joins two links, the ground and the link it drives")
    if "ground" not in e.links:
        raise ProblemError(f"{where}: a driver between two moving links; mechtol drives a link against the "
                           "ground (give the input pair with --input)")
    driven = e.links[1] if e.links[0] == "ground" else e.links[0]
    entries = list(entries)
    entries[driver] = Entry(e.kind, e.at, ("ground", driven), e.angle)
    if e.kind == "P":
        return entries, (driver, driver)

    def fixed(k, o):       # a joint fixed in the driven link: R, or the pin of a slider (its second link)
        return k != driver and driven in o.links and (o.kind == "R" or o.links[1:2] == (driven,))
    joints = [k for k, o in enumerate(entries) if fixed(k, o) and len(o.links) >= 2]
    points = [k for k, o in enumerate(entries) if fixed(k, o) and len(o.links) == 1]
    if not joints + points:
        raise ProblemError(f"{where}: it drives {driven}, which has no other joint to give its angle")
    return entries, (driver, (joints + points)[0])


def problem_tables(entries: Sequence[Entry], inputs: Sequence[tuple[int, int]], *, name: str,
                   unit: str = "mm", tolerance: float | str | None = None, source: str = "") -> dict:
    """The problem (a joints description, format v1 extended) of imported entries and input pairs
    (base, driven), 0-based joint indices: ``input1, input2, ...`` in their order."""
    if not inputs:
        raise ProblemError("no input: give the driven pair (--input BASE,DRIVEN)")
    joints = {}
    for k, e in enumerate(entries):
        entry = {"type": e.kind, "at": [e.at[0], e.at[1]], "links": list(e.links)}
        if e.kind != "R":
            entry["angle"] = e.angle
        joints[f"J{k}"] = entry
    tables = {"problem": {"name": name, "length_unit": unit}, "joints": joints, "inputs": {}}
    if source:
        tables["problem"]["description"] = source
    if tolerance is not None:
        tables["problem"]["tolerance"] = tolerance
    for n, (base, driven) in enumerate(inputs, start=1):
        pair = f"the input pair {base},{driven}"
        for i in (base, driven):
            if not 0 <= i < len(entries):
                raise ProblemError(f"{pair}: joint {i} does not exist (0 to {len(entries) - 1})")
        if base == driven:
            if entries[base].kind not in ("P", "RP"):
                raise ProblemError(f"{pair}: joint {base} is not a slider (P or RP), so it has no travel to drive")
            tables["inputs"][f"input{n}"] = {"drives": f"J{base}"}
            continue
        a, b = entries[base], entries[driven]
        if not set(a.links) & set(b.links) - {"ground"}:
            raise ProblemError(f"{pair}: J{base} and J{driven} are not on one moving link")
        drawn = math.degrees(math.atan2(b.at[1] - a.at[1], b.at[0] - a.at[0]))
        tables["inputs"][f"input{n}"] = {"drives": [f"J{base}", f"J{driven}"], "value": round(drawn, 10),
                                         "unit": "deg", "sweep": [round(drawn, 10), round(drawn, 10) + 360.0, 73]}
    moving = [k for k, e in enumerate(entries) if "ground" not in e.links]
    if moving:
        tables["problem"]["point"] = f"J{moving[-1]}"
    return tables
