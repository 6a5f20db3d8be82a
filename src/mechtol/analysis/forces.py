"""What it takes to drive a mechanism and what its joints carry: efforts checked two ways, and
their peaks over a cycle.

The efforts and joint forces are outputs of the model (:mod:`mechtol.model.forces`): every
analysis (sensitivities, worst cases, Monte Carlo, bands) takes them as it takes a position. This
module adds what is particular to forces:

- :func:`effort_check`: each driver's effort from the equilibrium's solve beside the same effort
  by virtual work (d'Alembert's principle where the mechanism is dynamic), from the graph's
  position derivatives alone: two ways that share no equation but the position;
- :func:`cycle_forces`: over a sweep, each effort's peak (with where it is) and RMS, each joint
  force's peak, and the shaking force and moment on the ground (what the mechanism's joints and
  its actuator exert on the frame; moment about the ground's origin, counter-clockwise).

Units: N and N*m (efforts in N*m per radian of an angle, N of a travel); input values declared.

Examples
--------
>>> import mechtol
>>> model = mechtol.load("problems/slider_crank_forces.toml")      # doctest: +SKIP
>>> check = effort_check(mechtol.solve(model))[0]                   # doctest: +SKIP
>>> round(check.equilibrium, 6), round(check.virtual_work, 6)       # doctest: +SKIP
(-19.418637, -19.418637)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from ..solver.assembly import Solution, Sweep
from ..tables import summarized

__all__ = ["EffortCheck", "effort_check", "CycleForces", "cycle_forces", "AGREEMENT"]

#: the equilibrium's and virtual work's efforts agree to this, relative to the larger of the two and of
#: 1 N (N*m): both are exact, so only round-off parts them
AGREEMENT = 1e-9


@summarized
@dataclass(frozen=True)
class EffortCheck:
    """One driver's effort two ways (declared units: N*m for an angle input, N for a travel).

    What :func:`effort_check` returns, one per driver.

    Parameters
    ----------
    name : str
        The effort output, ``effort_INPUT``.
    input : str
        The driving input.
    unit : str
        ``"N*m"`` (an angle's torque) or ``"N"`` (a travel's force).
    equilibrium : float
        The effort output: the force system's solve.
    virtual_work : float
        Minus the virtual power of the loads, weights and inertia forces per unit of the input's rate.

    Examples
    --------
    >>> EffortCheck("effort_theta2", "theta2", "N*m", -19.4186, -19.4186).agrees
    True
    """

    name: str
    input: str
    unit: str
    equilibrium: float
    virtual_work: float

    @property
    def difference(self) -> float:
        return self.equilibrium - self.virtual_work

    @property
    def agrees(self) -> bool:
        return abs(self.difference) <= AGREEMENT * max(abs(self.equilibrium), abs(self.virtual_work), 1.0)


def _statics(model):
    statics = model.statics
    if statics is None:
        raise ArgumentError(f"{model.name} has no [loads] or [mass]: there are no forces to check")
    return statics


def effort_check(solution: Solution) -> tuple[EffortCheck, ...]:
    """Each driver's effort from the equilibrium and by virtual work, at ``solution``.

    Parameters
    ----------
    solution : Solution
        A position of a model with ``[loads]`` or ``[mass]`` (:func:`mechtol.solve`).

    Returns
    -------
    checks : tuple of EffortCheck
        One per driver, in the order of ``[inputs]``.

    Raises
    ------
    ArgumentError
        The model has no forces (no ``[loads]`` or ``[mass]``).

    Examples
    --------
    >>> import mechtol
    >>> sol = mechtol.solve(mechtol.load("problems/fourbar_load.toml"), at={"theta2": 60})  # doctest: +SKIP
    >>> [(c.name, round(c.equilibrium, 6), c.agrees) for c in effort_check(sol)]           # doctest: +SKIP
    [('effort_theta2', 0.96965, True)]
    """
    statics = _statics(solution.model)
    c = solution.compiled
    work = np.atleast_1d(np.array(c.virtual_work(solution.X, solution.U, solution.q), dtype=float).ravel())
    out = []
    for k, (name, link, *_) in enumerate(statics.drivers):
        output = f"effort_{name}"
        out.append(EffortCheck(output, name, "N*m" if link is not None else "N",
                               float(solution.outputs[output]), float(work[k])))
    return tuple(out)


@summarized
@dataclass(frozen=True)
class CycleForces:
    """Forces over a sweep (N, N*m; ``at`` values in the input's declared unit): what
    :func:`cycle_forces` returns.

    Parameters
    ----------
    input : str
        The swept input.
    values : ndarray
        Its values at the sweep's positions (declared unit).
    efforts : dict
        Effort name -> {"peak": the largest |effort|, "signed": its value there, "at", "rms",
        "virtual_work_difference": the largest |equilibrium - virtual work| over the sweep}.
    joints : dict
        Joint force name (``O2.F``) -> {"peak", "at"}.
    shaking : dict or None
        {"force_peak", "force_at", "force_rms", "moment_peak", "moment_at", "moment_rms"} of the force
        and moment the mechanism exerts on the ground (about its origin); None where no joint is on it.

    Examples
    --------
    >>> import numpy as np
    >>> f = CycleForces("theta2", np.array([0.0, 180.0]), {}, {}, None)
    >>> f.input, f.shaking is None
    ('theta2', True)
    """

    input: str
    values: np.ndarray
    efforts: dict
    joints: dict
    shaking: dict | None


def _rms(values, x) -> float:
    """The root mean square over the sweep's span (trapezoid rule)."""
    span = float(x[-1] - x[0])
    if span == 0 or len(x) < 2:
        return float(np.sqrt(np.mean(values**2)))
    return float(math.sqrt(np.trapezoid(values**2, x) / span))


def _slot_angle(positions, c, link, slot) -> np.ndarray:
    """A slot's direction along the sweep (rad): its link's angle plus its angle in the link."""
    own = positions.X[c.index("parameters", slot)]
    if link == "ground":
        return np.full(len(positions.values), positions.X[c.index("parameters", "ground_angle")] + own)
    return positions.U[:, c.index("unknowns", f"phi_{link}")] + own


def cycle_forces(positions: Sweep) -> CycleForces:
    """The efforts' peaks and RMS, the joint forces' peaks and the shaking force and moment over a sweep.

    Parameters
    ----------
    positions : Sweep
        A sweep of a model with ``[loads]`` or ``[mass]`` (:func:`mechtol.sweep`), at its parameters.

    Returns
    -------
    forces : CycleForces
        Peaks (with the input value where each is), RMS over the sweep's span (trapezoid rule on its
        positions), and the shaking force and moment.

    Raises
    ------
    ArgumentError
        The model has no forces.

    Examples
    --------
    >>> import mechtol
    >>> sw = mechtol.sweep(mechtol.load("problems/slider_crank_forces.toml"), "theta2")  # doctest: +SKIP
    >>> f = cycle_forces(sw)                                                            # doctest: +SKIP
    >>> round(f.efforts["effort_theta2"]["peak"], 3), f.shaking["force_peak"]          # doctest: +SKIP
    (21.749, 500.0)
    """
    model = positions.model
    statics = _statics(model)
    c = model.compiled
    x = np.asarray(positions.values, dtype=float)
    n = len(x)                   # every position in one mapped call
    work = np.array(c.virtual_work.map(n)(np.tile(positions.X[:, None], (1, n)), positions.U.T, positions.q.T),
                    dtype=float).reshape(-1, n).T
    efforts = {}
    for k, (name, *_) in enumerate(statics.drivers):
        v = positions.output(f"effort_{name}")
        i = int(np.argmax(np.abs(v)))
        efforts[f"effort_{name}"] = {"peak": float(abs(v[i])), "signed": float(v[i]), "at": float(x[i]),
                                     "rms": _rms(v, x), "virtual_work_difference": float(np.max(np.abs(v - work[:, k])))}
    joints = {}
    for out_name, _, _ in statics.outputs:
        if out_name.endswith(".F"):
            v = positions.output(out_name)
            i = int(np.argmax(v))
            joints[out_name] = {"peak": float(v[i]), "at": float(x[i])}
    # the force and moment on the ground: minus each reaction the ground exerts on a link, and minus
    # the effort of a driver that reacts on it
    fx, fy, mz = np.zeros(len(x)), np.zeros(len(x)), np.zeros(len(x))
    touches = False
    for pair in statics.pairs:
        if "ground" not in (pair.frm, pair.to):
            continue
        touches = True
        sign = -1.0 if pair.frm == "ground" else 1.0          # the force on `to` from `frm`
        px, py = positions.output(f"{pair.joint}.x"), positions.output(f"{pair.joint}.y")
        if pair.kind == "R":
            label = pair.joint if f"{pair.joint}.Fx" in model.outputs else f"{pair.joint}.{pair.to}"
            gx, gy = sign * positions.output(f"{label}.Fx"), sign * positions.output(f"{label}.Fy")
            moment = np.zeros(len(x))
        else:
            theta = _slot_angle(positions, c, pair.frm, pair.slot)
            n = positions.output(f"{pair.joint}.N")
            gx, gy = sign * n * -np.sin(theta), sign * n * np.cos(theta)
            moment = sign * positions.output(f"{pair.joint}.M") if pair.kind == "P" else np.zeros(len(x))
        fx += gx
        fy += gy
        mz += statics.metres * (px * gy - py * gx) + moment
    for name, link, joint, _, slot_link, slot in statics.drivers:
        effort = positions.output(f"effort_{name}")
        if link is not None:                                    # the actuator's reaction on the frame
            mz -= effort
        elif slot_link == "ground":                             # a slider's actuator, on the slot's side
            theta = _slot_angle(positions, c, slot_link, slot)
            gx, gy = -effort * np.cos(theta), -effort * np.sin(theta)
            px, py = positions.output(f"{joint[0]}.x"), positions.output(f"{joint[0]}.y")
            fx += gx
            fy += gy
            mz += statics.metres * (px * gy - py * gx)
    shaking = None
    if touches:
        f = np.hypot(fx, fy)
        i, j = int(np.argmax(f)), int(np.argmax(np.abs(mz)))
        shaking = {"force_peak": float(f[i]), "force_at": float(x[i]), "force_rms": _rms(f, x),
                   "moment_peak": float(abs(mz[j])), "moment_at": float(x[j]), "moment_rms": _rms(mz, x)}
    return CycleForces(positions.input, x, efforts, joints, shaking)
