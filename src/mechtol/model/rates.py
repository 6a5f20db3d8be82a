"""Time derivatives of the solution: rate units, rate outputs, and the rates in the graph.

An input may declare its ``speed`` and ``acceleration``; an output may be a time derivative,
``dt(expr)``, ``dt2(expr)`` in its expression or ``rate = 1 | 2, of = NAME`` (a vector output's rate a
vector, ``norm = true`` its magnitude). :class:`Rates` differentiates in the CasADi graph: with the
unknowns' rates dU, ddU and the inputs' dq, ddq as symbols, dt(e) = de/dU dU + de/dq dq (and the
rates' own derivatives), and the model's equations differentiated the same way, dt(h) = 0 and
dt2(h) = 0, make the unknowns' rates unknowns of an ordinary system (:meth:`Rates.augment`): exact,
and every analysis takes them as they are. What a rate means where the model is not a rigid
linkage: a random or free clearance is a fixed vector while the mechanism moves (frozen in the
motion), a force-closed one follows its reaction as the unknowns do, and a compliant model is
quasi-static (its equilibrium holds at every instant; no inertia).

>>> round(rate_scale("rpm", 1, None), 6), rate_scale("m/s", 1, "mm"), rate_scale("deg/s^2", 2, None) == math.pi / 180
(0.10472, 1000.0, True)
"""

from __future__ import annotations

import math
import re

import casadi

from ..errors import ProblemError, checked_number, did_you_mean, located
from .declarations import _ANGLE_UNITS, Output, unit_scale
from .expression import parse

__all__ = ["Rates", "rate_scale", "rate_output", "input_rates", "LENGTHS"]

#: a length unit's size in metres, for the rates' units
LENGTHS = {"um": 1e-6, "mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
_RATE = re.compile(r"(?P<of>rad|deg|um|mm|cm|m|in)/s(?P<square>\^2|2)?")


def rate_scale(unit: str | None, order: int, length_unit: str | None, quantity: str | None = None) -> float:
    """Factor from a rate in ``unit`` (rad/s, deg/s, rpm, mm/s, m/s^2 ...) to mechtol's internal
    one (rad/s, or the problem's length unit per second; order 2: per second squared). A length rate
    converts to the problem's length unit where both are known, and is taken in it where the
    problem states none. ``quantity`` (``"angle"`` or ``"length"``, where it is known) is what the
    rate is of: an angle's rate must be in an angle per time, a length's in a length per time. An
    unknown unit, one of the wrong order, or of the wrong quantity, is a ProblemError."""
    if unit is None:
        return 1.0
    if unit == "rpm":
        if order != 1:
            raise ProblemError(f"unit 'rpm' is a speed: this is a rate of order {order} (rad/s^2, deg/s^2 ...)")
        if quantity == "length":
            raise ProblemError("unit 'rpm' is an angle's speed: this is the rate of a length (mm/s, m/s ...)")
        return 2 * math.pi / 60
    m = _RATE.fullmatch(unit.strip()) if isinstance(unit, str) else None
    if m is None:
        raise ProblemError(f"unknown rate unit {unit!r} (rad/s, deg/s, rpm, mm/s, m/s, ...; /s^2 for accelerations)")
    if (2 if m.group("square") else 1) != order:
        raise ProblemError(f"unit {unit!r} is of order {2 if m.group('square') else 1}, this rate of order {order}")
    of = m.group("of")
    per = "/s^2" if order == 2 else "/s"
    if quantity == "angle" and of not in _ANGLE_UNITS:
        raise ProblemError(f"unit {unit!r} is a length's rate: this is the rate of an angle (rad{per}, deg{per}"
                           + (", rpm)" if order == 1 else ")"))
    if quantity == "length" and of in _ANGLE_UNITS:
        raise ProblemError(f"unit {unit!r} is an angle's rate: this is the rate of a length (mm{per}, m{per} ...)")
    if of in _ANGLE_UNITS:
        return _ANGLE_UNITS[of]
    if length_unit in LENGTHS:
        return LENGTHS[of] / LENGTHS[length_unit]
    return 1.0




def rate_output(name, unit, lsl, usl, rate, of, norm, outputs, length_unit) -> Output:
    """The declaration of an output that is the ``rate`` (1 or 2) of the output ``of``."""
    if isinstance(rate, bool) or rate not in (1, 2):
        raise ProblemError(f"rate is 1 (a velocity) or 2 (an acceleration), got {rate!r}")
    if not isinstance(of, str) or of not in outputs:
        raise ProblemError(f"of = {of!r} must name an output declared before it", hint=did_you_mean(str(of), outputs))
    rate_scale(unit, rate, length_unit)
    base = outputs[of]
    if norm and not base.is_vector:
        raise ProblemError(f"norm = true takes the magnitude of a vector; {of} is a scalar")
    axes = tuple(c.rsplit(".", 1)[1] for c in base.components) if base.is_vector and not norm else None
    if (lsl is not None or usl is not None) and axes is not None:
        raise ProblemError("specification limits belong to scalar outputs")
    return Output(name, None, None, unit, None if lsl is None else checked_number(lsl, "lsl"),
                  None if usl is None else checked_number(usl, "usl"), rate=rate, of=of, norm=bool(norm), axes=axes)


class Rates:
    """Time derivatives in the graph. The unknowns' rates dU, ddU and the inputs' dq, ddq are
    symbols; dt(e) = de/dU dU + de/dq dq (and, where e holds rates, their own derivatives);
    dt2(e) = dt(dt(e)). The model's equations, differentiated the same way, make the rates unknowns
    of an ordinary system (:meth:`augment`): exact, and every analysis takes them as they are."""

    def __init__(self, U, q, static=None):
        self.U, self.q = U, q
        #: unknowns without rates (the forces of mechtol.model.forces): an expression of them has none
        self.static = static if static is not None else casadi.SX(0, 1)
        self.dU, self.ddU = casadi.SX.sym("dU", U.shape[0]), casadi.SX.sym("ddU", U.shape[0])
        self.qd, self.qdd = casadi.SX.sym("dq", q.shape[0]), casadi.SX.sym("ddq", q.shape[0])
        self.functions = {"dt": (1, self.d1), "dt2": (1, self.d2)}

    def _jtimes(self, e, x, v):
        return casadi.jtimes(e, x, v) if x.shape[0] else casadi.SX.zeros(e.shape)

    def d1(self, e):
        e = casadi.SX(e)
        if _depends(e, self.ddU) or _depends(e, self.qdd):
            raise ProblemError("a third time derivative: mechtol gives rates up to the second (dt2)")
        if _depends(e, self.static):
            raise ProblemError("the time derivative of a force or an effort is not given (only positions have "
                               "rates): band the force itself over the sweep")
        return (self._jtimes(e, self.U, self.dU) + self._jtimes(e, self.q, self.qd)
                + self._jtimes(e, self.dU, self.ddU) + self._jtimes(e, self.qd, self.qdd))

    def d2(self, e):
        return self.d1(self.d1(e))

    def order(self, e) -> int:
        e = casadi.SX(e)
        if _depends(e, self.ddU) or _depends(e, self.qdd):
            return 2
        return 1 if _depends(e, self.dU) or _depends(e, self.qd) else 0

    def augment(self, h, order):
        """The equations with their rates, dt(h) (and dt2(h)), and the unknowns with theirs."""
        if order == 1:
            return casadi.vertcat(h, self.d1(h)), casadi.vertcat(self.U, self.dU)
        return casadi.vertcat(h, self.d1(h), self.d2(h)), casadi.vertcat(self.U, self.dU, self.ddU)


def _depends(e, x) -> bool:
    return bool(x.shape[0]) and bool(e.numel()) and casadi.depends_on(e, x)


def input_rates(model, lookup, rates, y):
    """[dq; ddq] in internal units: each input's declared speed and acceleration (an input that is
    not moving has none; one the rates depend on, ``y`` the outputs and the rate equations, must
    declare its speed)."""
    speeds, accelerations = [], []
    for k, inp in enumerate(model.inputs.values()):
        with located("inputs", inp.name):
            needs = _depends(y, rates.qd[k]) or _depends(y, rates.qdd[k])
            if inp.speed is None:
                if needs:
                    raise ProblemError("an output is a rate, and this input moves it: declare its speed "
                                       "(speed = ..., speed_unit = \"rad/s\"), 0 if it is held")
                speeds.append(casadi.SX(0))
                accelerations.append(casadi.SX(0))
                continue
            base = unit_scale(inp.unit)          # a rate without its unit: the input's unit per second
            s = parse(inp.speed, lookup, candidates=lookup.names)
            speeds.append(s * (rate_scale(inp.speed_unit, 1, model.length_unit) if inp.speed_unit else base))
            if inp.acceleration is None:          # a steady speed
                accelerations.append(casadi.SX(0))
            else:
                a = parse(inp.acceleration, lookup, candidates=lookup.names)
                accelerations.append(a * (rate_scale(inp.acceleration_unit, 2, model.length_unit)
                                          if inp.acceleration_unit else base))
    for v in speeds + accelerations:
        if _depends(v, rates.U):
            raise ProblemError("an input's speed depends on an unknown: it must be given by the parameters")
    return casadi.vertcat(*speeds, *accelerations)
