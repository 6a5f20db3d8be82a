"""The mechanism drawn at a solved position: its links, joints and points, named.

What is drawn depends on what the problem says of its geometry:

- a mechanism described by its joints (``[joints]``, :mod:`mechtol.model.joints`): the mechanism
  itself, each joint where the solve put it (the derived outputs ``J.x``, ``J.y``), each link
  through its joints (a bar, or a body as a polygon), the ground's pivots as triangles, sliders as
  squares, the points (a coupler point) in red; every joint and link named;
- a beam frame (``[frame]``): its nodes undeformed (dashed) and deformed at the position;
- vector loops (``[[loop]]``): one panel per loop, its vectors end to end from the origin, each
  named by its length; a file of loops does not say where one loop sits against another, so they are
  not overlaid (a ``[joints]`` description draws the mechanism as one);
- an explicit formula, or spatial loops: nothing to draw, said by an :class:`~mechtol.errors.ArgumentError`.

>>> import mechtol
>>> from mechtol.present.drawing import mechanism
>>> fig = mechanism(mechtol.solve(mechtol.load("problems/fourbar_fig41_joints.toml")))  # doctest: +SKIP
"""

from __future__ import annotations

import textwrap

import numpy as np

from ..errors import ArgumentError
from . import plots

__all__ = ["mechanism", "joint_positions"]

#: the ground's name in a ``[joints]`` description
GROUND = "ground"


def joint_positions(solution) -> dict[str, tuple[float, float]]:
    """Each joint and point of a mechanism described by its joints, where ``solution`` puts it (declared
    length unit): the derived outputs ``J.x`` and ``J.y``. Empty for a problem without ``[joints]``.

    Parameters
    ----------
    solution : mechtol.Solution
        A solved position.

    Returns
    -------
    dict
        Joint name -> (x, y).
    """
    drawn = getattr(solution.model, "derivation", None)
    if drawn is None:
        return {}
    out = solution.outputs
    return {name: (out[f"{name}.x"], out[f"{name}.y"]) for name in drawn.joints if f"{name}.x" in out}


def mechanism(solution, *, title: str | None = None):
    """The mechanism of ``solution`` drawn at its position (see the module's text for what is drawn).

    Parameters
    ----------
    solution : mechtol.Solution
        A solved position (:func:`mechtol.solve`).
    title : str, optional
        The figure's title; by default the problem's name and the position's inputs.

    Returns
    -------
    matplotlib.figure.Figure
        The drawing, to be saved with :func:`mechtol.present.files.save_figure`.

    Raises
    ------
    ArgumentError
        The problem has no geometry to draw (an explicit formula, spatial loops).
    """
    model = solution.model
    at = solution.compiled.format_at(solution.q)
    title = title if title is not None else (f"{model.name} at {at}" if at else model.name)
    unit = model.length_unit or ""
    if getattr(model, "derivation", None) is not None:
        return _joints(model.derivation, joint_positions(solution), "\n".join(textwrap.wrap(title, 64)), unit)
    if model.frame is not None:
        initial, moved, elements = model.frame.nodes_xy(solution)
        span = np.ptp(np.vstack([initial, moved]), axis=0)
        slender = bool(span.min() < 0.1 * span.max())      # a flexure: its deflection drawn on its own scale
        return plots.frame(initial, moved, elements, equal=not slender, unit=unit,
                           title=title + (" (y exaggerated)" if slender else ""))
    planar = [lp for lp in model.loops if lp.vectors and not lp.spatial]
    if not planar:
        kind = "spatial loops" if model.loops else "an explicit formula, with no loops, joints or frame"
        raise ArgumentError(f"{model.name}: nothing to draw: the problem is {kind}")
    polylines = solution.compiled.loop_points(solution.X, solution.U, solution.q)
    points = _points(model, solution)
    return plots.loop_panels(polylines, [lp.name for lp in planar], [[_length(t) for t in lp.vectors] for lp in planar],
                             points=[[p for first, p in points if first == lp.vectors[0]] for lp in planar],
                             title="\n".join(textwrap.wrap(title, 100)), unit=unit)


def _joints(drawn, at, title, unit):
    links = {}
    for name, joint in drawn.joints.items():
        for link in joint.links:
            links.setdefault(link, []).append(name)
    bars, bodies = [], []
    for link, names in links.items():
        names = [n for n in names if n in at]
        if link == GROUND or len(names) < 2:
            continue
        if len(names) == 2:
            bars.append((link, at[names[0]], at[names[1]]))
        else:                        # a body: its joints in order round their centre
            xy = np.array([at[n] for n in names])
            centre = xy.mean(axis=0)
            order = np.argsort(np.arctan2(*(xy - centre).T[::-1]))
            bodies.append((link, [tuple(xy[k]) for k in order]))
    kinds = {n: j.kind for n, j in drawn.joints.items() if n in at}
    xy = np.array(list(at.values()))
    size = float(np.max(np.ptp(xy, axis=0))) if len(xy) > 1 else 1.0
    guides = []                      # a slider on the ground: its guide, a line along its slide direction
    for n, j in drawn.joints.items():
        if n in at and j.kind in ("P", "RP") and GROUND in j.links and j.angle is not None:
            u = 0.35 * size * np.array([np.cos(np.radians(j.angle)), np.sin(np.radians(j.angle))])
            guides.append((tuple(np.array(at[n]) - u), tuple(np.array(at[n]) + u)))
    return plots.linkage(bars, bodies=bodies, guides=guides,
                         pivots=[at[n] for n, j in drawn.joints.items() if GROUND in j.links and j.kind == "R" and n in at],
                         sliders=[at[n] for n, k in kinds.items() if k in ("P", "RP")],
                         points=[(n, at[n]) for n, k in kinds.items() if k == "point"],
                         joints=[(n, at[n]) for n, k in kinds.items() if k != "point"],
                         title=title, unit=unit)


def _length(term) -> str:
    """The name a loop's vector is drawn with: its length's expression ('-r8 @ theta2' -> 'r8')."""
    text = str(term).strip().lstrip("-").strip()
    return text.partition("@")[0].strip()


def _points(model, solution) -> list:
    """[(the first term of its vector, (name, (x, y)))] for each point output ``NAME = { vector = [...] }``."""
    out = []
    for name, o in model.outputs.items():
        if getattr(o, "vector", None) and f"{name}.x" in solution.outputs:
            out.append((o.vector[0], (name, (solution.outputs[f"{name}.x"], solution.outputs[f"{name}.y"]))))
    return out
