"""Scripted reproductions of the thesis' tables and figures.

Each target (:class:`~mechtol.reproduce.target.Target`) is a function that
computes and returns numbers (importable, no files touched), with the figures
and README it writes into ``DIR/TARGET/``: ``summary.json``, the figures as PNG,
and a ``README.md`` setting the numbers beside the thesis' own. ``DIR/environment.json``
records the platform of the last run (:mod:`mechtol.reproduce.environment`): the files are
the same byte for byte on the same platform, and agree to the last digits elsewhere.

>>> from mechtol.reproduce import TARGETS
>>> "appendix-a" in TARGETS
True
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from pathlib import Path

from ..errors import ArgumentError, checkpoint
from ..present.files import write_json
from . import (chapter3, chapter4, chapter5, clearance, compliance, cycle, forces, frames, handout, measured,
               motion, sensitivity, snap, spatial, studies, synthesis)
from .environment import environment
from .target import Target, load_problem, problem_file

__all__ = ["TARGETS", "Target", "run", "problem_file", "load_problem"]

logger = logging.getLogger(__name__)

TARGETS: dict[str, Target] = {t.name: t for t in (*chapter3.TARGETS, *chapter4.TARGETS, *chapter5.TARGETS,
                                                    *studies.TARGETS, *clearance.TARGETS,
                                                    *spatial.TARGETS, *sensitivity.TARGETS,
                                                    *compliance.TARGETS, *synthesis.TARGETS, *motion.TARGETS, *forces.TARGETS, *frames.TARGETS, *snap.TARGETS, *cycle.TARGETS,
                                                    *measured.TARGETS,
                                                    *handout.TARGETS)}


def run(names: Iterable[str], out: str | Path = "results") -> list[Path]:
    """Compute and write the named targets (``"all"`` for every one) and ``environment.json``
    (the platform that computed them); return the files written."""
    names = list(names)
    if "all" in names:
        names = list(TARGETS)
    unknown = [n for n in names if n not in TARGETS]
    if unknown:
        raise ArgumentError(f"unknown reproduce target{'s' * (len(unknown) > 1)} {', '.join(unknown)} "
                           f"(available: {', '.join(TARGETS)}, all)")
    written = []
    for name in dict.fromkeys(names):
        checkpoint()
        target = TARGETS[name]
        logger.info("reproducing %s", name)
        written += target.write(target.compute(), Path(out) / name)
    written.append(write_json(Path(out) / "environment.json", environment()))
    return written
