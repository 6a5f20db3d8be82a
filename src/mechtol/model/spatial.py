"""Spatial vector terms and orientation closures: 3-D loops in the problem-file language.

The thesis' first recommendation is the DLM for three-dimensional linkages. A planar term
``MAG @ ANGLE`` is the vector MAG (cos ANGLE, sin ANGLE, 0); a spatial term gives its
direction by rotations, or its components:

``"MAG @ rz(a) ry(b)"``        MAG along Rz(a) Ry(b) e_x (the rightmost rotation acts first);
``"[x, y, z]"``                 the components;
``"[x, y, z] @ rz(g) rx(a)"``   the components rotated (a body-fixed vector of a moving body).

Rotations are the elementary ones about the fixed axes, ``rx``, ``ry``, ``rz``, written one
after another (or joined by ``*``); their arguments are expressions (radians, or ``90deg``).
A leading ``-`` negates the term. A loop with at least one spatial term closes in three
equations (``NAME.x``, ``NAME.y``, ``NAME.z``); a vector output with one has three components.

A loop that closes in orientation too lists the rotations met going round it
(``rotations = ["rz(a)", "rx(b) ry(c)", ...]``): their product R must be the identity. Of the
nine entries of R - I only three are independent; mechtol writes the closure as the axial
vector of R's skew part, (R32 - R23, R13 - R31, R21 - R12) / 2 = sin(angle) axis, which is
zero at the closed loop and whose Jacobian there is the identity in the small rotation angles:
three well-conditioned equations (``NAME.rx``, ``.ry``, ``.rz``).

Examples
--------
>>> import casadi
>>> a = casadi.SX.sym("a")
>>> v = term_components("2 @ rz(a) ry(-90deg)", {"a": a})
>>> casadi.Function("v", [a], [casadi.vertcat(*v)])(0.3).full().ravel().round(12).tolist()
[0.0, 0.0, 2.0]
>>> is_spatial("r2 @ theta2"), is_spatial("[1, 0, 0]"), is_spatial("L @ rx(phi)")
(False, True, True)
"""

from __future__ import annotations

import re

import casadi

from ..errors import ProblemError
from .expression import parse

__all__ = ["is_spatial", "term_components", "rotation_factors", "rotation", "orientation_closure"]

_ROTATION = re.compile(r"\s*\*?\s*r([xyz])\s*\(")


def _split_at(text: str) -> tuple[str, str | None]:
    """(vector part, rotation part or None): split at the one top-level '@'."""
    depth, at = 0, []
    for k, ch in enumerate(text):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch == "@" and depth == 0:
            at.append(k)
    if len(at) > 1:
        raise ProblemError(f"'{text}' has {len(at)} '@': a vector term has one")
    return (text, None) if not at else (text[:at[0]], text[at[0] + 1:])


def _is_rotations(text: str | None) -> bool:
    return text is not None and _ROTATION.match(text) is not None


def is_spatial(term: object) -> bool:
    """A spatial term: components ``[x, y, z]`` or a direction given by rotations."""
    if not isinstance(term, str):
        return False
    body = term.strip()
    body = body[1:].strip() if body.startswith("-") else body
    try:
        vec, rot = _split_at(body)
    except ProblemError:
        return False
    return vec.strip().startswith("[") or _is_rotations(rot)


def _top_level_split(text: str) -> list[str]:
    parts, depth, start = [], 0, 0
    for k, ch in enumerate(text):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    return parts + [text[start:]]


def rotation_factors(text: str) -> list[tuple[str, str]]:
    """``"rz(a) ry(b + 1)"`` -> [("z", "a"), ("y", "b + 1")]: the factors, left to right."""
    factors, k = [], 0
    text = text.rstrip()
    while k < len(text):
        m = _ROTATION.match(text, k)
        if m is None:
            raise ProblemError(f"'{text.strip()}': expected rotations rx(..), ry(..), rz(..) one after another, "
                               f"found '{text[k:].strip()}'")
        depth, j = 1, m.end()
        while j < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[j], 0)
            j += 1
        if depth:
            raise ProblemError(f"'{text.strip()}': unbalanced parentheses")
        factors.append((m.group(1), text[m.end():j - 1]))
        k = j
    if not factors:
        raise ProblemError("empty rotation: write rx(..), ry(..) or rz(..)")
    return factors


def rotation(axis: str, angle):
    """The 3x3 SX matrix of the elementary rotation by ``angle`` about the fixed ``axis``."""
    c, s = casadi.cos(angle), casadi.sin(angle)
    one, zero = casadi.SX(1), casadi.SX(0)
    rows = {"x": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
            "y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
            "z": [[c, -s, zero], [s, c, zero], [zero, zero, one]]}[axis]
    return casadi.vertcat(*[casadi.horzcat(*r) for r in rows])


def _compose(text: str, symbols, kwargs):
    R = casadi.SX.eye(3)
    for axis, arg in rotation_factors(text):
        angle = parse(arg, symbols, **kwargs)
        if kwargs.get("on_angle") is not None:
            kwargs["on_angle"](angle)
        R = casadi.mtimes(R, rotation(axis, angle))
    return R


def term_components(text: object, symbols, **kwargs) -> list:
    """[x, y, z] (SX) of a vector term, planar (z = 0) or spatial; ``kwargs`` go to
    :func:`mechtol.model.expression.parse` (``candidates``, ``on_angle``)."""
    if not isinstance(text, str):
        raise ProblemError(f"expected a vector term, got {text!r}")
    body = text.strip()
    sign = 1.0
    if body.startswith("-") and (body[1:].lstrip().startswith("[")):
        sign, body = -1.0, body[1:].strip()
    vec, rot = _split_at(body)
    vec = vec.strip()
    if vec.startswith("["):
        if not vec.endswith("]"):
            raise ProblemError(f"'{text.strip()}': components are written [x, y, z]")
        parts = _top_level_split(vec[1:-1])
        if len(parts) != 3 or not all(p.strip() for p in parts):
            raise ProblemError(f"'{text.strip()}': components are three expressions, [x, y, z]")
        v = casadi.vertcat(*[parse(p, symbols, **kwargs) for p in parts])
    else:
        if rot is None or not vec:
            raise ProblemError(f"'{text.strip()}' is not a vector term: write 'MAG @ ANGLE', "
                               "'MAG @ rz(..) ry(..)' or '[x, y, z]'")
        if not _is_rotations(rot):           # planar: MAG (cos ANGLE, sin ANGLE, 0)
            if not rot.strip():
                raise ProblemError(f"'{text.strip()}': both MAG and ANGLE are needed in 'MAG @ ANGLE'")
            mag, angle = parse(vec, symbols, **kwargs), parse(rot, symbols, **kwargs)
            if kwargs.get("on_angle") is not None:
                kwargs["on_angle"](angle)
            return [mag * casadi.cos(angle), mag * casadi.sin(angle), casadi.SX(0)]
        v = casadi.vertcat(parse(vec, symbols, **kwargs), 0, 0)
    if rot is not None:
        if not _is_rotations(rot):
            raise ProblemError(f"'{text.strip()}': rotate components by rx(..), ry(..), rz(..), not by an angle")
        v = casadi.mtimes(_compose(rot, symbols, kwargs), v)
    return [sign * v[k] for k in range(3)]


def orientation_closure(rotations, symbols, **kwargs) -> list:
    """The three closure equations of the product of ``rotations`` (strings of factors):
    the axial vector of its skew part (see the module docstring)."""
    R = casadi.SX.eye(3)
    for text in rotations:
        if not isinstance(text, str):
            raise ProblemError(f"a rotation is a string of rx(..), ry(..), rz(..), got {text!r}")
        R = casadi.mtimes(R, _compose(text, symbols, kwargs))
    return [(R[2, 1] - R[1, 2]) / 2, (R[0, 2] - R[2, 0]) / 2, (R[1, 0] - R[0, 1]) / 2]
