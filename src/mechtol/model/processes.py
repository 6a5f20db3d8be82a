"""Shared process offsets: one random offset that moves several dimensions at once.

In MEMS the largest variation is often shared: one over-etch narrows every beam on a die and
undercuts every anchor by the same amount, so the widths and lengths are not independent, and the
variance splits by level (lot, wafer, die, within a die). A ``[process]`` entry declares such an
offset, its sigma (or its sigma at each level) and how it enters each dimension it applies to::

    [process]
    overetch = { levels = { wafer = 0.015, die = 0.01, within = 0.01 }, unit = "um",
                 applies = { h = -2, L = 2 } }

Each dimension it applies to is then, in every equation and output, its own value plus the
coefficient times the offset, ``h + (-2) overetch`` (declared units). The offsets are parameters of
the graph like any other, normal with mean 0, so every method takes them: ``overetch_wafer`` and
``overetch_die`` are shared by all the dimensions (one mechanism is one die of one wafer); the
``within`` level varies feature by feature, so it is one independent offset per dimension,
``overetch_within_h``, ``overetch_within_L``. :func:`groups` names each offset parameter's offset,
level and dimension, for the contributions by offset and by level.

Examples
--------
>>> from mechtol import Model
>>> m = Model("etched beam")
>>> _ = m.parameter("h", 3.0, sigma=0.03); _ = m.parameter("L", 150.0, sigma=0.09)
>>> p = m.process("overetch", levels={"wafer": 0.02, "within": 0.01}, unit="um", applies={"h": -2, "L": 2})
>>> [n for n, _ in p.parameters()]
['overetch_wafer', 'overetch_within_h', 'overetch_within_L']
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ProblemError, checked_number, did_you_mean, located
from .declarations import unit_scale

__all__ = ["ProcessOffset", "LEVELS", "declare", "effective", "groups"]

#: the levels a process offset may be split into, from the widest to the narrowest; "within" varies
#: feature by feature (one offset per dimension), the others are shared by every dimension
LEVELS = ("lot", "wafer", "die", "within")


@dataclass(frozen=True)
class ProcessOffset:
    """A shared process offset: ``levels`` ((level, sigma), ...; a single ``sigma`` is the level
    ``"shared"``) and the dimensions it ``applies`` to ((dimension, coefficient), ...), declared units."""

    name: str
    levels: tuple
    applies: tuple
    unit: str | None = None

    def parameters(self) -> list[tuple[str, tuple]]:
        """(the parameter's name, (offset, level, dimension or None)) of each offset parameter."""
        out = []
        for level, _ in self.levels:
            if level == "within":
                out += [(f"{self.name}_within_{dim}", (self.name, level, dim)) for dim, _ in self.applies]
            else:
                out.append((self.name if level == "shared" else f"{self.name}_{level}", (self.name, level, None)))
        return out


def declare(model, name: str, *, sigma=None, levels=None, unit=None, applies=None) -> ProcessOffset:
    """Check a process offset against ``model``'s parameters and declare its offset parameters."""
    with located("process", str(name)):
        if (sigma is None) == (levels is None):
            raise ProblemError("a process offset gives its sigma, or its sigma at each level: "
                               "levels = { wafer = ..., die = ..., within = ... }")
        if levels is None:
            pairs = (("shared", checked_number(sigma, "sigma", positive=True)),)
        else:
            if not isinstance(levels, dict) or not levels:
                raise ProblemError("levels is a table of sigmas by level, e.g. { wafer = 0.02, die = 0.01 }")
            for level in levels:
                if level not in LEVELS:
                    raise ProblemError(f"unknown level '{level}' (one of: {', '.join(LEVELS)})",
                                       hint=did_you_mean(str(level), LEVELS))
            pairs = tuple((lv, checked_number(levels[lv], f"the sigma of level {lv}", positive=True))
                          for lv in LEVELS if lv in levels)
        if not isinstance(applies, dict) or not applies:
            raise ProblemError("applies names the dimensions the offset moves and by how much: "
                               "applies = { h = -2, L = 2 }")
        terms = []
        for dim, coefficient in applies.items():
            if dim not in model.parameters:
                raise ProblemError(f"applies: '{dim}' is not a declared parameter",
                                   hint=did_you_mean(str(dim), model.parameters))
            if dim in model.offset_of:
                raise ProblemError(f"applies: '{dim}' is a process offset itself")
            coefficient = checked_number(coefficient, f"the coefficient of {dim}")
            if coefficient == 0:
                raise ProblemError(f"applies: the coefficient of {dim} is 0: leave it out")
            terms.append((dim, coefficient))
        process = ProcessOffset(str(name), pairs, tuple(terms), unit)
        for pname, _ in process.parameters():
            if pname in model.parameters:
                raise ProblemError(f"the offset parameter '{pname}' is already a parameter: rename the offset")
    for (pname, where), (_, sig) in zip(process.parameters(), _sigmas(process)):
        model.parameter(pname, 0.0, sigma=sig, unit=unit)
        model.offset_of[pname] = where
    return process


def _sigmas(process):
    out = []
    for level, sig in process.levels:
        out += [(level, sig)] * (len(process.applies) if level == "within" else 1)
    return out


def effective(model, base: dict) -> None:
    """Each dimension a process offset applies to, in ``base`` (name -> symbol, internal units), becomes
    its own symbol plus coefficient x the offsets (declared units: scaled by the two units' factors)."""
    for process in model.processes.values():
        for dim, coefficient in process.applies:
            for n, (_, _, d) in process.parameters():
                if d is None or d == dim:
                    ratio = unit_scale(model.parameters[dim].unit) / unit_scale(model.parameters[n].unit)
                    base[dim] = base[dim] + coefficient * ratio * base[n]


def groups(model) -> dict[str, tuple]:
    """{offset parameter: (offset, level, dimension or None)} of the model's process offsets."""
    return dict(model.offset_of)
