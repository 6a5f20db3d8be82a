"""The corotational planar beam frame, under the name code written against it uses.

The frame and its elements live in :mod:`mechtol.model.frame`, in the model layer, because a problem
file's ``[frame]`` (:mod:`mechtol.model.frames`) is read into one: this module hands the same
objects on.

Examples
--------
>>> from mechtol.compliant.fea import Frame
>>> from mechtol.model.frame import Frame as Same
>>> Frame is Same
True
"""

from __future__ import annotations

from ..model.frame import CONDITION_LIMIT, Frame, element_forces, section_forces

__all__ = ["Frame", "element_forces", "section_forces", "CONDITION_LIMIT"]
