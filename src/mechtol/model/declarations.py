"""The declarations a problem is made of: frozen records, in declared units.

:class:`~mechtol.model.model.Model` checks and collects them; the compiled graph
(:mod:`mechtol.model.compiled`) reads them. ``unit = "deg"`` is the one unit that
converts (:func:`unit_scale`): inside the graph every angle is in radians; other
unit strings are labels for reports.

>>> unit_scale("deg") == math.pi / 180, unit_scale("mm")
(True, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import ProblemError, did_you_mean
from .spatial import is_spatial

__all__ = ["Parameter", "Input", "Unknown", "Output", "Loop", "Equation", "Cost", "Spec", "Clearance", "Feature",
           "DesignSpec",
           "COST_MODELS", "SPEC_KINDS", "CLEARANCE_MODELS", "FEATURE_KINDS", "unit_scale"]

_ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
_NOT_UNITS = {"degree", "degrees", "radian", "radians", "°"}


def unit_scale(unit: str | None) -> float:
    """Factor from a value in ``unit`` to mechtol's internal unit (1 except for "deg")."""
    if unit is None:
        return 1.0
    if not isinstance(unit, str) or not unit.strip():
        raise ProblemError(f"unit must be a non-empty string, got {unit!r}")
    if unit.lower() in _NOT_UNITS:
        raise ProblemError(f"unit '{unit}': write unit = \"deg\" (or \"rad\")")
    return _ANGLE_UNITS.get(unit, 1.0)


@dataclass(frozen=True)
class Parameter:
    """A design variable X_j. Values are in the declared ``unit``.

    ``tol`` is the symmetric tolerance (+-tol about the mean) and ``sigma`` the
    standard deviation of the distribution; both are 0 for an exact parameter.
    ``shift`` moves the mean from the nominal value (an asymmetric tolerance is a
    shifted mean); ``parent`` is the sigma of the normal a truncated normal is cut from; ``fit``
    the :class:`~mechtol.model.fits.Fit` of measurements the distribution comes from (its
    ``distribution`` is then the fitted family's name).
    """

    name: str
    nominal: float
    tol: float = 0.0
    sigma: float = 0.0
    distribution: str = "normal"
    unit: str | None = None
    shift: float = 0.0
    parent: float | None = None
    fit: object = None

    @property
    def toleranced(self) -> bool:
        return self.sigma > 0

    @property
    def mean(self) -> float:
        """The mean of the distribution: the nominal value plus its shift."""
        return self.nominal + self.shift


@dataclass(frozen=True)
class Input:
    """A driven input q: ``value`` for single analyses, ``sweep = (start, stop, count)``; its rates
    for the outputs that are time derivatives: ``speed`` and ``acceleration`` (a number or an
    expression of the parameters, a motor's toleranced speed, say) in ``speed_unit`` and
    ``acceleration_unit`` (rad/s, deg/s, rpm; rad/s^2 ...; for a travel mm/s ...)."""

    name: str
    value: float
    unit: str | None = None
    sweep: tuple[float, float, int] | None = None
    speed: str | float | None = None
    speed_unit: str | None = None
    acceleration: str | float | None = None
    acceleration_unit: str | None = None

    def sweep_values(self) -> np.ndarray:
        """The swept values (declared unit), ends included."""
        if self.sweep is None:
            raise ProblemError(f"input '{self.name}' has no sweep", table="inputs", key=self.name)
        start, stop, count = self.sweep
        return np.linspace(start, stop, count)


@dataclass(frozen=True)
class Unknown:
    """A dependent unknown U_k with the guess the nominal solve starts from."""

    name: str
    guess: float
    unit: str | None = None


@dataclass(frozen=True)
class Output:
    """A scalar output (``expr``), a planar vector output (``vector`` terms -> .x, .y), or one
    built as a CasADi expression by an extension (``extension``: its index, see :meth:`~mechtol.model.model.Model.extend`)."""

    name: str
    expr: str | float | None = None
    vector: tuple[str, ...] | None = None
    unit: str | None = None
    extension: int | None = None
    lsl: float | None = None
    usl: float | None = None
    #: a time derivative of another output: ``rate`` 1 or 2 of the output ``of`` (its magnitude with
    #: ``norm``); a vector output's rate is a vector (``vector`` then holds the components' axes)
    rate: int = 0
    of: str | None = None
    norm: bool = False
    axes: tuple[str, ...] | None = None
    #: a derivative along this input rather than in time (a frame's stiffness, mechtol.model.frames):
    #: the rate at the input's unit speed, in the output's unit per the input's
    along: str | None = None

    @property
    def spatial(self) -> bool:
        """A vector output with a spatial term (:mod:`mechtol.model.spatial`): three components."""
        if self.axes is not None:
            return len(self.axes) == 3
        return self.vector is not None and any(is_spatial(t) for t in self.vector)

    @property
    def is_vector(self) -> bool:
        """A point: vector terms, or the rate of one (not its norm)."""
        return self.vector is not None or self.axes is not None

    @property
    def components(self) -> tuple[str, ...]:
        if self.axes is not None:
            return tuple(f"{self.name}.{axis}" for axis in self.axes)
        if self.vector is None:
            return (self.name,)
        return tuple(f"{self.name}.{axis}" for axis in ("xyz" if self.spatial else "xy"))


#: cost-tolerance models: name -> the coefficients it needs (a always; b; and k or m)
COST_MODELS = {"reciprocal": ("a", "b"), "power": ("a", "b", "k"), "exponential": ("a", "b", "m")}
#: specification kinds
SPEC_KINDS = ("worst_case", "statistical", "normal", "cycle")


@dataclass(frozen=True)
class Cost:
    """The manufacturing cost of a parameter's tolerance t (declared units), for allocation.

    ``reciprocal``: a + b/t; ``power``: a + b/t^k; ``exponential``: a + b exp(-m t);
    t is kept within [t_min, t_max]. ``ratio`` is tol/sigma for that process (3: a 3-sigma
    process; default: the parameter's own, or its distribution's).
    """

    parameter: str
    model: str
    a: float
    b: float
    k: float | None
    m: float | None
    t_min: float
    t_max: float
    ratio: float | None = None

    def __call__(self, t):
        if self.model == "reciprocal":
            return self.a + self.b / t
        if self.model == "power":
            return self.a + self.b / t**self.k
        return self.a + self.b * casadi.exp(-self.m * t)   # numbers and SX alike


@dataclass(frozen=True)
class Spec:
    """A specification the allocated tolerances must meet.

    ``worst_case``: sum_j |S_ij| t_j <= limit for ``output``; ``statistical``:
    n sqrt(sum_j (S_ij t_j / k_j)^2) <= limit; ``normal``: the n-sigma maximum normal
    error of the path of ``point`` (a vector output) <= limit. ``over``: an input whose
    whole sweep must satisfy it (None: the input's declared value only). ``cycle``: no more than
    ``probability`` of the mechanisms leave |e| <= limit anywhere ``over`` the sweep, e the path-normal
    error of a planar ``point`` or the deviation of a scalar ``output``
    (:mod:`mechtol.analysis.cycle`).
    """

    name: str
    kind: str
    limit: float
    output: str | None = None
    point: str | None = None
    sigma_level: float = 3.0
    over: str | None = None
    probability: float | None = None

    def check(self, model) -> None:
        """This spec against the model's declarations: a ProblemError where it does not fit them."""
        if self.kind not in SPEC_KINDS:
            raise ProblemError(f"unknown spec kind {self.kind!r} (one of: {', '.join(SPEC_KINDS)})",
                               hint=did_you_mean(str(self.kind), SPEC_KINDS))
        for key, value in (("point", self.point), ("output", self.output), ("over", self.over)):
            if value is not None and not isinstance(value, str):
                raise ProblemError(f"{key} names an output or an input: a string, got {value!r}")
        if self.kind == "cycle":
            if (self.point is None) == (self.output is None):
                raise ProblemError("a 'cycle' spec names a point (point = \"P\") or a scalar output (output = ...)")
            if self.over is None:
                raise ProblemError("a 'cycle' spec holds over a sweep: over = \"INPUT\"")
            p = self.probability
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0 < p < 1:
                raise ProblemError(f"a 'cycle' spec needs the share of mechanisms allowed to leave the band, "
                                   f"0 < probability < 1, got {p!r}")
        elif self.probability is not None:
            raise ProblemError(f"probability belongs to a 'cycle' spec, not a '{self.kind}' one")
        if self.point is not None:
            if self.output is not None and self.kind != "cycle":
                raise ProblemError("a 'normal' spec names a point (a vector output): point = \"P\"")
            if self.point not in model.outputs or model.outputs[self.point].vector is None:
                raise ProblemError(f"'{self.point}' is not a vector output",
                                   hint=did_you_mean(str(self.point), model.outputs))
            if self.kind == "cycle" and len(model.outputs[self.point].components) != 2:
                raise ProblemError(f"'{self.point}' is a spatial point: a 'cycle' spec limits a planar point or a "
                                   "scalar output (one of its components, say)")
        elif self.kind == "normal":
            raise ProblemError("a 'normal' spec names a point (a vector output): point = \"P\"")
        if self.kind in ("worst_case", "statistical") and (self.output is None or self.point is not None):
            raise ProblemError(f"a '{self.kind}' spec names one output: output = \"...\"")
        if self.output is not None:
            components = [c for o in model.outputs.values() for c in o.components]
            if self.output not in components:
                raise ProblemError(f"'{self.output}' is not an output ({', '.join(components)})",
                                   hint=did_you_mean(str(self.output), components))
        if self.over is not None and (self.over not in model.inputs or model.inputs[self.over].sweep is None):
            raise ProblemError(f"over = '{self.over}' must name an input that declares a sweep")


@dataclass(frozen=True)
class Loop:
    """A closed vector loop: its terms sum to zero, two equations (x, y) or, with a spatial term,
    three (x, y, z); ``rotations`` (spatial): the rotations met going round it, whose product is
    the identity, three more (rx, ry, rz). See :mod:`mechtol.model.spatial`."""

    name: str
    vectors: tuple[str, ...]
    rotations: tuple[str, ...] = ()

    @property
    def spatial(self) -> bool:
        return any(is_spatial(t) for t in self.vectors)

    @property
    def equation_names(self) -> tuple[str, ...]:
        axes = "xyz" if self.spatial else ("xy" if self.vectors else "")
        return tuple(f"{self.name}.{a}" for a in axes) + tuple(f"{self.name}.r{a}" for a in "xyz" if self.rotations)


@dataclass(frozen=True)
class Equation:
    """A scalar equation, ``"expr"`` (= 0) or ``"lhs = rhs"``."""

    name: str
    expr: str | float


#: how the pin of a clearance joint sits in its hole (see :class:`Clearance`)
CLEARANCE_MODELS = ("random", "force", "free")
#: GD&T zones a feature may have (see :class:`Feature`)
FEATURE_KINDS = ("position", "flatness", "profile")


@dataclass(frozen=True)
class Clearance:
    """A revolute joint with play (thesis Section 2.3): the pin's centre lies a vector v from the
    hole's, of length r <= c, c = (hole - pin) / 2 (the diameters, parameters) or ``radial``.

    ``model``: ``random`` (the pin touches the hole, r = c, at a direction uniform on the circle;
    first order: E[v] = 0, Cov(v) = E[c^2]/2 I), ``free`` (r <= c, anywhere: the worst case takes the
    direction where it hurts; statistics as ``random``), or ``force`` (the pin bears on the hole in
    the direction of ``reaction``, the force the pin exerts on the hole, which the model's own
    equilibrium determines: the direction is then an unknown, ``NAME.phi``). A loop or a vector
    output through the joint names it as a vector term, ``"NAME"`` (v) or ``"-NAME"``.
    """

    name: str
    model: str
    pin: str | None = None
    hole: str | None = None
    radial: str | float | None = None
    reaction: tuple[str, str] | None = None

    @property
    def planar(self) -> bool:
        """Its vector is a random 2-D block of X (not an unknown of the system)."""
        return self.model != "force"


@dataclass(frozen=True)
class Feature:
    """A geometric tolerance zone of a feature (ASME Y14.5 names), after Chase, Gao, Magleby and
    Sorensen (1996): the feature's variation enters the vector loops as a small translation.

    ``position``: the feature (a pivot, a hole's axis) lies a 2-D vector from its true position,
    within the zone's diameter ``zone``: uniform in the disc, or normal with 3 sigma at its edge
    (``distribution``). ``flatness`` / ``profile``: a surface lies an offset along its normal (the
    angle ``normal``, an expression) within +-zone/2; the offset is the parameter NAME. A loop or a
    vector output through the feature names it as a vector term, ``"NAME"`` or ``"-NAME"``.
    """

    name: str
    kind: str
    zone: float
    distribution: str = "uniform"
    normal: str | float | None = None


@dataclass(frozen=True)
class PathSpec:
    """What a path through a snap reports (a ``[path]`` table; :mod:`mechtol.analysis.path`).

    Parameters
    ----------
    force : str
        The output followed along the path (a beam frame's force on its actuator, in the direction
        of the input: ``F = -S.Ry``).
    input : str or None
        The controlling input (default: the one with a sweep).
    snap_lsl, snap_usl : float or None
        The snap force's specification limits (the force's unit), for its yield.

    Examples
    --------
    >>> PathSpec("F", None, 50.0, 75.0).force
    'F'
    """

    force: str
    input: str | None = None
    snap_lsl: float | None = None
    snap_usl: float | None = None


#: what mechtol design can lower (see :class:`DesignSpec`)
DESIGN_OBJECTIVES = ("max_normal_error", "mean_normal_error", "allocation_cost")


@dataclass(frozen=True)
class DesignSpec:
    """What :func:`~mechtol.analysis.design.design` optimises (declared units): ``variables`` name -> (lo, hi); the
    ``objective`` (one of :data:`DESIGN_OBJECTIVES`) of the point ``point`` over the input ``over``
    (its declared sweep) at ``sigma_level``; the path constraint (``within`` of today's path at
    the input values ``at``); the toggle ``margin``."""

    variables: dict
    objective: str = "max_normal_error"
    point: str | None = None
    over: str | None = None
    sigma_level: float = 3.0
    within: float | None = None
    at: tuple = ()
    margin: float = 0.25

    def check(self, model) -> tuple[str, str]:
        """Check this spec against a model's declarations; returns the input it sweeps and the point
        it keeps (planar vector output).

        Raises
        ------
        ProblemError
            A variable that is not a length parameter or whose bounds do not hold its nominal,
            an unknown objective, point or input (the key named, in table [design]).
        """
        if self.objective not in DESIGN_OBJECTIVES:
            raise ProblemError(f"unknown design objective {self.objective!r} (one of {', '.join(DESIGN_OBJECTIVES)})",
                               table="design", key="objective", hint=did_you_mean(str(self.objective),
                                                                                   DESIGN_OBJECTIVES))
        for name, (lo, hi) in self.variables.items():
            where = {"table": "design", "key": f"variables.{name}"}
            if name not in model.parameters:
                raise ProblemError(f"'{name}' is not a declared parameter", **where,
                                   hint=did_you_mean(str(name), model.parameters))
            nominal = model.parameters[name].nominal
            if not lo < nominal < hi:
                raise ProblemError(f"the bounds [{lo:g}, {hi:g}] must hold its nominal {nominal:g}", **where)
            if model.parameters[name].unit == "deg":
                raise ProblemError("an angle (unit = \"deg\"): design moves lengths", **where)
        sweeps = [i.name for i in model.inputs.values() if i.sweep is not None]
        over = self.over
        if over is None:
            if len(sweeps) != 1:
                raise ProblemError("name the input to sweep: over = \"...\" (" + (
                    f"{len(sweeps)} inputs declare a sweep: {', '.join(sweeps)})" if sweeps
                    else "no input declares a sweep)"), table="design", key="over")
            over = sweeps[0]
        elif not isinstance(over, str) or over not in sweeps:
            raise ProblemError(f"over = {over!r} must name an input that declares a sweep"
                               + (f" ({', '.join(sweeps)})" if sweeps else ""), table="design", key="over",
                               hint=did_you_mean(str(over), sweeps))
        planar = [o for o, out in model.outputs.items() if out.vector is not None and not out.spatial]
        point = self.point if self.point is not None else (planar[0] if planar else None)
        if point is None:
            raise ProblemError("design needs a planar point (a vector output) whose path it keeps",
                               table="design", key="point")
        if not isinstance(point, str) or point not in planar:
            raise ProblemError(f"point = {point!r} must name a planar vector output"
                               + (f" ({', '.join(planar)})" if planar else " (the model declares none)"),
                               table="design", key="point", hint=did_you_mean(str(point), planar))
        return over, point
