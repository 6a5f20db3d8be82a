"""Model: a mechanism as an implicit system h(X, U; q) = 0 with outputs y = g(X, U; q).

- X, the **parameters**: dimensions and material properties, each with a nominal
  value and, if toleranced, a tolerance and a distribution;
- U, the **unknowns**: joint angles, reaction forces ... solved for, each with a guess;
- q, the **inputs**: driven quantities held fixed in one analysis (a crank angle),
  which a sweep varies.

A :class:`Model` is declared with the builder methods below (or loaded from a
problem file by :func:`mechtol.load`); each declaration is checked as it is made
and kept as a frozen record (:mod:`mechtol.model.declarations`). The model compiles
once, on first use, into a :class:`~mechtol.model.compiled.CompiledModel` that holds
the CasADi graph and every ``casadi.Function`` the analyses need (CasADi publishes no Sphinx inventory: its names are plain).
Declaring anything more discards the compiled form.

Units: every value is given and reported in its declared unit. ``unit = "deg"``
is the one unit that converts: inside the graph every angle is in radians.
Other unit strings are labels for reports.

Examples
--------
A slider-crank: crank r2 at angle theta2 (input), coupler r3, slider at x.

>>> m = Model("slider-crank")
>>> _ = m.parameter("r2", 1.0, tol=0.01)
>>> _ = m.parameter("r3", 3.0, tol=0.01)
>>> _ = m.input("theta2", 60, unit="deg")
>>> _ = m.unknown("theta3", -15, unit="deg")
>>> _ = m.unknown("x", 3.5)
>>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"], name="main")
>>> _ = m.output("x", "x")
>>> m.compiled.unknown_names
('theta3', 'x')
>>> m.driving_input(), m.default_outputs()
('theta2', ('x',))
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import re
from collections.abc import Mapping, Sequence


from ..errors import MechtolError, ProblemError, checked_number, did_you_mean, located
from .compiled import CompiledModel
from .declarations import (CLEARANCE_MODELS, COST_MODELS, FEATURE_KINDS, SPEC_KINDS, Clearance,
                           Cost, Equation, Feature, Input, Loop, Output, Parameter, Spec, Unknown, _ANGLE_UNITS,
                           unit_scale)
from .distributions import checked_correlation, process_ratio, resolve
from .expression import check_name
from .fits import fitted_parameter
from .processes import declare as declare_process
from .rates import LENGTHS, rate_output, rate_scale
from .spatial import rotation_factors

__all__ = ["Model", "CompiledModel", "Parameter", "Input", "Unknown", "Output", "Cost", "Spec", "Clearance",
           "Feature", "COST_MODELS", "SPEC_KINDS", "unit_scale"]

logger = logging.getLogger(__name__)


class Model:
    """A mechanism (or an explicit formula) described once.

    The implicit system h(X, U; q) = 0 with outputs y = g(X, U; q), declared with the builder
    methods: the parameters X (:meth:`parameter`, with their tolerances and distributions), the
    driven inputs q (:meth:`input`), the unknowns U with the guesses the nominal solve starts
    from (:meth:`unknown`), the equations h as closed vector loops (:meth:`loop`) or scalar
    equations (:meth:`equation`), and the outputs y (:meth:`output`); or loaded from a problem
    file by :func:`mechtol.load`. Each declaration is checked as it is made; the model compiles
    once, on first use (:attr:`compiled`, or :meth:`check` to compile now), and declaring
    anything more discards the compiled form. Every value is given and reported in its declared
    unit: ``unit="deg"`` is the one unit that converts (inside, every angle is in radians).

    Parameters
    ----------
    name : str, optional
        Shown in reports (default ``"unnamed"``).
    length_unit : str, optional
        Informational: the unit of lengths, printed in reports; a rate in another length unit
        (``speed_unit="m/s"``, say) is converted to it. Default None: not stated.
    source : str, optional
        Where the description came from (a file path); prefixes error messages. Default None.
    description : str, optional
        A description of the problem, printed in reports. Default None.
    condition_limit : float, optional
        The condition number of dh/dU (made dimensionless) above which a position counts as
        singular (a :class:`~mechtol.SingularError`); default None:
        :data:`mechtol.solver.newton.COND_LIMIT` (1e6). A beam FE model, which couples very
        stiff and very soft members, may need a larger one.

    Raises
    ------
    ProblemError
        From the builder methods, for a declaration that is wrong (a name declared twice, a
        value that is not a finite number, ...), and on compiling (an undeclared name in an
        expression, more or fewer equations than unknowns, ...), with the table and key; and
        here, for a ``condition_limit`` that is not a finite number >= 1.

    Notes
    -----
    The formulation of thesis Sections 4.2 and 4.3.1 (Wittwer 2001): each closed vector loop
    (eqs. (4.1)-(4.2)) gives its x and y components as equations h_i (eqs. (4.3)-(4.6)), an
    open loop gives an output (eqs. (4.7)-(4.8)), and the parameters X and unknowns U are the
    independent and dependent variables of the linearization A dX + B dU = 0 (eq. (4.9)).
    Chapter 5 adds static equilibrium and pseudo-rigid-body-model equations to the same system.

    Examples
    --------
    A stack-up, gap = a - b, with two tolerances of 0.3 (3 sigma, so sigma = 0.1):

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> m
    Model('stack': 2 parameters, 0 inputs, 1 unknowns, 1 outputs)
    >>> sol = mechtol.solve(m)
    >>> sol.outputs
    {'gap': 6.0}
    >>> round(float(mechtol.sensitivity(sol).rss[0]), 12) == round(2 ** 0.5 * 0.1, 12)
    True

    A slider-crank as one vector loop, crank r2 at the input angle theta2:

    >>> m = mechtol.Model("slider-crank", length_unit="cm")
    >>> _ = m.parameter("r2", 1.0, tol=0.01, unit="cm"); _ = m.parameter("r3", 3.0, tol=0.01, unit="cm")
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3, unit="cm")
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x", unit="cm")
    >>> m.check().compiled.names.equations
    ('loop1.x', 'loop1.y')
    >>> round(mechtol.solve(m).outputs["x"] ** 2, 9)          # x^2 = r3^2 - r2^2 at 90 deg
    8.0
    """

    def __init__(self, name: str = "unnamed", *, length_unit: str | None = None,
                 source: str | None = None, description: str | None = None,
                 condition_limit: float | None = None):
        self.name = name
        self.length_unit = length_unit
        self.source = source
        self.description = description
        #: condition number of dh/dU (made dimensionless) above which a position counts as
        #: singular; None: mechtol.solver.newton.COND_LIMIT. A beam FE model, which couples very
        #: stiff and very soft members, may need a larger one.
        if condition_limit is not None and not (isinstance(condition_limit, (int, float))
                                                and not isinstance(condition_limit, bool)
                                                and 1.0 <= condition_limit < float("inf")):
            raise ProblemError(f"condition_limit must be a finite number >= 1 (a condition number), got "
                               f"{condition_limit!r}")
        self.condition_limit = condition_limit
        self.extensions: list = []
        #: tolerance allocation: parameter -> Cost, and the specifications to meet
        self.costs: dict[str, Cost] = {}
        self.specs: dict[str, Spec] = {}
        #: (a, b) -> correlation coefficient of two toleranced parameters
        self.correlations: dict[tuple[str, str], float] = {}
        #: shared process offsets (:mod:`mechtol.model.processes`), and each offset parameter's
        #: (offset, level, dimension or None)
        self.processes: dict = {}
        self.offset_of: dict[str, tuple] = {}
        self.parameters: dict[str, Parameter] = {}
        self.inputs: dict[str, Input] = {}
        self.unknowns: dict[str, Unknown] = {}
        self.derived_exprs: dict[str, str | float] = {}
        self.loops: list[Loop] = []
        self.equations: list[Equation] = []
        self.outputs: dict[str, Output] = {}
        #: what mechtol design optimises (a [design] table), or None
        self.design_spec = None
        #: what a path through a snap reports (a [path] table, :class:`~mechtol.model.declarations.PathSpec`), or None
        self.path_spec = None
        #: model constants whose value is in doubt: name -> (lo, hi) (mechtol.analysis.model_form)
        self.model_forms: dict[str, tuple[float, float]] = {}
        #: joints with play and geometric tolerance zones: named vector terms of loops and outputs
        self.clearances: dict[str, Clearance] = {}
        self.features: dict[str, Feature] = {}
        #: the loads and masses of a mechanism as drawn (:class:`mechtol.model.forces.Statics`): its
        #: equilibrium is solved with the position (None: no forces)
        self.statics = None
        #: the beam frame a problem file's [frame] built on this model (mechtol.model.frames), or None
        self.frame = None
        self._compiled: CompiledModel | None = None

    # -- declaring -----------------------------------------------------------------

    def _declare(self, table: str, name) -> str:
        with located(table, str(name)):
            check_name(name)
            for other, entries in (("parameters", self.parameters), ("inputs", self.inputs),
                                   ("unknowns", self.unknowns), ("derived", self.derived_exprs),
                                   ("clearances", self.clearances), ("features", self.features)):
                if name in entries:
                    raise ProblemError(f"'{name}' is declared twice (also in [{other}])")
        self._compiled = None
        return name

    def parameter(self, name: str, nominal: float, *, tol: float | None = None,
                  sigma: float | None = None, distribution: str = "normal",
                  unit: str | None = None, shift: float | None = None,
                  tol_minus: float | None = None, tol_plus: float | None = None,
                  cp: float | None = None, cpk: float | None = None, fit=None) -> Parameter:
        """Declare a parameter X_j; without ``tol`` and ``sigma`` it is exact.

        For a normal distribution ``sigma`` defaults to tol/3 and ``tol`` to
        3 sigma; ``sigma > tol`` is refused. For "uniform" and "triangular"
        ``tol`` is the half-width of the support, which fixes sigma
        (tol/sqrt(3), tol/sqrt(6)); if both are given they must agree. For
        "truncated_normal", ``sigma`` is the normal's and ``tol`` where it is cut.

        ``shift`` moves the mean; ``tol_minus``/``tol_plus`` (instead of ``tol``) state an
        asymmetric tolerance, read as a mean shifted by (plus - minus)/2 with a symmetric
        tolerance (plus + minus)/2. ``cp`` gives sigma = tol/(3 Cp); ``cpk`` gives
        sigma = ``(tol - |shift|)/(3 Cpk)``, or with ``cp`` the shift tol (1 - Cpk/Cp) (towards
        the upper limit; give ``shift`` for the other direction).

        ``fit``, a :class:`~mechtol.model.fits.Fit` of measurements, gives the distribution instead:
        its mean (a shift from ``nominal``), sigma and shape; ``tol`` defaults to 3 sigma of it.
        """
        self._declare("parameters", name)
        if fit is not None:
            others = (any(v is not None for v in (sigma, shift, tol_minus, tol_plus, cp, cpk))
                      or distribution != "normal")
            self.parameters[name] = fitted_parameter(name, nominal, fit, tol=tol, unit=unit, others=others)
            return self.parameters[name]
        p = _parameter(name, nominal, distribution, unit, tol=tol, sigma=sigma, shift=shift, tol_minus=tol_minus,
                       tol_plus=tol_plus, cp=cp, cpk=cpk)
        self.parameters[name] = p
        return p

    def process(self, name: str, *, sigma: float | None = None, levels: Mapping[str, float] | None = None,
                unit: str | None = None, applies: Mapping[str, float] | None = None):
        """Declare a shared process offset (:mod:`mechtol.model.processes`): its sigma, or its sigma
        ``levels`` (lot, wafer, die, within), and the dimensions it ``applies`` to with their coefficients."""
        self.processes[name] = declare_process(self, name, sigma=sigma, levels=levels, unit=unit, applies=applies)
        self._compiled = None
        return self.processes[name]

    def correlate(self, a: str, b: str, rho: float) -> None:
        """Correlate two toleranced parameters (coefficient rho, -1 < rho < 1).

        The correlation matrix must stay positive definite: the pair that breaks it is named.
        """
        rho = checked_correlation(self.parameters, self.correlations, a, b, rho)
        self.correlations[(a, b)] = rho
        self._compiled = None

    def input(self, name: str, value: float | None = None, *, unit: str | None = None,
              sweep: Sequence | None = None, speed: str | float | None = None, speed_unit: str | None = None,
              acceleration: str | float | None = None, acceleration_unit: str | None = None) -> Input:
        """Declare a driven input q; ``sweep = (start, stop, count)`` (ends included).

        ``speed`` and ``acceleration`` are its first and second time derivatives where outputs are
        rates (``dt(...)``, ``dt2(...)``): numbers or expressions of the parameters, in ``speed_unit``
        and ``acceleration_unit`` (default rad/s and rad/s^2 for an angle, the length unit per second
        for a travel). They are held while one analysis runs, as the input itself is."""
        self._declare("inputs", name)
        with located("inputs", name):
            unit_scale(unit)
            for rate, what, order in ((speed, "speed", 1), (acceleration, "acceleration", 2)):
                if rate is not None and not isinstance(rate, str):
                    checked_number(rate, what)
            # an angle's rates in an angle per time; a travel's in a length per time
            quantity = "angle" if unit in _ANGLE_UNITS else ("length" if unit in LENGTHS else None)
            for key, rate_unit, order in (("speed_unit", speed_unit, 1), ("acceleration_unit", acceleration_unit, 2)):
                if rate_unit is not None:
                    try:
                        rate_scale(rate_unit, order, self.length_unit, quantity)
                    except ProblemError as err:
                        raise ProblemError(f"{key}: {err.message}") from None
            if acceleration is not None and speed is None:
                raise ProblemError("an acceleration needs its speed: declare speed = ... too")
            if sweep is not None:
                if isinstance(sweep, (str, bytes)) or not isinstance(sweep, Sequence) or len(sweep) != 3:
                    raise ProblemError(f"sweep must be [start, stop, count], got {sweep!r}")
                start = checked_number(sweep[0], "sweep start")
                stop = checked_number(sweep[1], "sweep stop")
                count = sweep[2]
                if isinstance(count, bool) or not isinstance(count, int) or count < 2:
                    raise ProblemError(f"sweep count must be an integer >= 2, got {count!r}")
                if start == stop:
                    raise ProblemError(f"sweep start and stop are both {start:g}")
                sweep = (start, stop, count)
            if value is None:
                if sweep is None:
                    raise ProblemError("an input needs a value (or a sweep to start from)")
                value = sweep[0]
            value = checked_number(value, "value")
            i = Input(name, value, unit, sweep, speed, speed_unit, acceleration, acceleration_unit)
        self.inputs[name] = i
        return i

    def unknown(self, name: str, guess: float, *, unit: str | None = None) -> Unknown:
        """Declare an unknown U_k with the guess the nominal solve starts from."""
        self._declare("unknowns", name)
        with located("unknowns", name):
            unit_scale(unit)
            u = Unknown(name, checked_number(guess, "guess"), unit)
        self.unknowns[name] = u
        return u

    def derived(self, name: str, expr: str | float) -> str:
        """Declare a named intermediate expression, usable in every later expression."""
        self._declare("derived", name)
        self.derived_exprs[name] = expr
        return name

    def loop(self, vectors: Sequence[str] = (), name: str | None = None, *,
             rotations: Sequence[str] | None = None) -> str:
        """Declare a closed vector loop: the vectors sum to zero (2 equations; 3 with a spatial
        term, see :mod:`mechtol.model.spatial`). ``rotations``: the rotations met going round a loop
        that closes in orientation too; their product is the identity (3 more equations)."""
        name = name if name is not None else f"loop{len(self.loops) + 1}"
        with located("loop", name):
            if not isinstance(name, str) or not name:
                raise ProblemError(f"loop name must be a non-empty string, got {name!r}")
            if any(lp.name == name for lp in self.loops):
                raise ProblemError(f"loop '{name}' is declared twice")
            if isinstance(vectors, (str, bytes)) or not isinstance(vectors, Sequence):
                raise ProblemError("vectors must be a list of 'MAG @ ANGLE' terms")
            if rotations is not None:
                if isinstance(rotations, (str, bytes)) or not isinstance(rotations, Sequence) or not rotations:
                    raise ProblemError('rotations must be a list of rotations, e.g. ["rz(a)", "rx(b) ry(c)"]')
                for r in rotations:
                    if not isinstance(r, str):
                        raise ProblemError(f"a rotation is a string of rx(..), ry(..), rz(..), got {r!r}")
                    rotation_factors(r)
            if len(vectors) < 2 and not (rotations and not vectors):
                raise ProblemError(f"a closed loop needs at least two vectors, got {len(vectors)}")
        self.loops.append(Loop(name, tuple(vectors), tuple(rotations or ())))
        self._compiled = None
        return name

    def equation(self, expr: str | float, name: str | None = None) -> str:
        """Declare a scalar equation, ``"expr"`` (= 0) or ``"lhs = rhs"``."""
        name = name if name is not None else f"eq{len(self.equations) + 1}"
        with located("equations", name):
            if any(eq.name == name for eq in self.equations) or any(
                    name in lp.equation_names for lp in self.loops):
                raise ProblemError(f"equation '{name}' is declared twice")
        self.equations.append(Equation(name, expr))
        self._compiled = None
        return name

    def output(self, name: str, expr: str | float | None = None, *,
               vector: Sequence[str] | None = None, unit: str | None = None,
               lsl: float | None = None, usl: float | None = None, rate: int = 0, of: str | None = None,
               norm: bool = False) -> Output:
        """Declare a scalar output (``expr``), a vector output (``vector`` terms), or the time
        derivative of another (``rate`` 1 or 2 ``of`` it; with ``norm`` its magnitude).

        A vector output ``P`` gives the two outputs ``P.x`` and ``P.y``; its rate ``VP`` gives
        ``VP.x`` and ``VP.y``. An expression may take rates itself, ``dt(x)`` and ``dt2(x)``. ``lsl``
        and ``usl`` are specification limits of a scalar output (declared units), for the
        predicted rejects of :func:`mechtol.analysis.reliability.rejects`. A rate's unit is one of
        rad/s, deg/s, rpm, mm/s ... (/s^2 for the second), converted like every other.
        """
        with located("outputs", str(name)):
            check_name(name)
            if name in self.outputs:
                raise ProblemError(f"output '{name}' is declared twice")
            if of is not None or rate:
                out = rate_output(name, unit, lsl, usl, rate, of, norm, self.outputs, self.length_unit)
                self.outputs[name] = out
                self._compiled = None
                return out
            if (expr is None) == (vector is None):
                raise ProblemError("an output is either an expression or a vector, exactly one of them")
            if unit is not None and isinstance(expr, str) and re.search(r"\bdt2?\s*\(", expr):
                rate_scale(unit, 2 if re.search(r"\bdt2\s*\(", expr) else 1, self.length_unit)
            else:
                unit_scale(unit)
            if vector is not None:
                if isinstance(vector, (str, bytes)) or not isinstance(vector, Sequence) or not vector:
                    raise ProblemError("vector must be a non-empty list of 'MAG @ ANGLE' terms")
                if unit is not None and unit_scale(unit) != 1.0:
                    raise ProblemError("a vector output is a position; it cannot have an angle unit")
                if lsl is not None or usl is not None:
                    raise ProblemError("specification limits belong to scalar outputs")
                vector = tuple(vector)
            if lsl is not None:
                lsl = checked_number(lsl, "lsl")
            if usl is not None:
                usl = checked_number(usl, "usl")
            if lsl is not None and usl is not None and not lsl < usl:
                raise ProblemError(f"lsl = {lsl:g} must be below usl = {usl:g}")
            out = Output(name, expr, vector, unit, lsl=lsl, usl=usl)
        self.outputs[name] = out
        self._compiled = None
        return out

    def clearance(self, name: str, *, pin: str | None = None, hole: str | None = None,
                  radial: str | float | None = None, model: str = "random",
                  reaction: Sequence[str | float] | None = None) -> Clearance:
        """Declare a revolute joint with play (see :class:`~mechtol.model.declarations.Clearance`).

        Its clearance is c = (hole - pin) / 2, the two diameters naming declared parameters
        (toleranced, as they are made), or ``radial`` (a number or a parameter) directly.
        ``model = "force"`` needs ``reaction``: the force the pin exerts on the hole, two
        expressions (x, y) of the model's own equilibrium.
        """
        self._declare("clearances", name)
        with located("clearances", name):
            if model not in CLEARANCE_MODELS:
                raise ProblemError(f"unknown clearance model {model!r} (one of: {', '.join(CLEARANCE_MODELS)})",
                                   hint=did_you_mean(str(model), CLEARANCE_MODELS))
            if (pin is None) != (hole is None):
                raise ProblemError("give both the pin and the hole diameter (or radial)")
            if (pin is None) == (radial is None):
                raise ProblemError("give the pin and hole diameters, or the radial clearance, one of the two")
            for key, value in (("pin", pin), ("hole", hole)):
                if value is not None and not isinstance(value, str):
                    raise ProblemError(f"{key} names a parameter (its diameter), got {value!r}")
            if radial is not None:
                if isinstance(radial, str):
                    check_name(radial)
                else:
                    radial = checked_number(radial, "radial")
                    if radial < 0:
                        raise ProblemError(f"a radial clearance is not negative, got {radial:g}")
            if model == "force":
                if reaction is None or isinstance(reaction, (str, bytes)) or len(reaction) != 2:
                    raise ProblemError('a force-closed joint needs reaction = ["Fx", "Fy"]: the force the pin '
                                       "exerts on the hole, from the model's equilibrium")
                reaction = tuple(reaction)
            elif reaction is not None:
                raise ProblemError(f"reaction belongs to a force-closed joint, not a {model!r} one")
            cl = Clearance(name, model, pin, hole, radial, reaction)
        self.clearances[name] = cl
        return cl

    def feature(self, name: str, kind: str, zone: float, *, distribution: str = "uniform",
                normal: str | float | None = None) -> Feature:
        """Declare a geometric tolerance zone of a feature (see :class:`~mechtol.model.declarations.Feature`).

        ``position``: a 2-D vector in the disc of diameter ``zone``; ``flatness``/``profile``: the
        offset NAME along the surface normal (the angle ``normal``) within +-zone/2, uniform in the
        zone or normal with 3 sigma at its edge (``distribution``).
        """
        self._declare("features", name)
        with located("features", name):
            if kind not in FEATURE_KINDS:
                raise ProblemError(f"unknown feature zone {kind!r} (one of: {', '.join(FEATURE_KINDS)})",
                                   hint=did_you_mean(str(kind), FEATURE_KINDS))
            zone = checked_number(zone, kind, positive=True)
            if distribution not in ("uniform", "normal"):
                raise ProblemError(f"a zone's distribution is 'uniform' or 'normal', got {distribution!r}")
            if kind == "position" and normal is not None:
                raise ProblemError("a position zone is a disc: it has no normal")
            if kind != "position" and normal is None:
                raise ProblemError(f"a {kind} zone needs the angle of the surface normal: normal = \"90deg\"")
            feat = Feature(name, kind, zone, distribution, normal)
        self.features[name] = feat
        if kind != "position":     # the offset along the normal: an ordinary parameter of the zone
            half = zone / 2.0
            self.parameters[name] = _parameter(name, 0.0, distribution, None, tol=half,
                                               sigma=half / 3.0 if distribution == "normal" else None)
        self._compiled = None
        return feat

    def model_form(self, parameter: str, lo: float, hi: float) -> tuple[float, float]:
        """Declare the bounds of an exact parameter that is a model constant (a PRBM's gamma or
        K_Theta): its effect is reported apart from the manufacturing variation
        (:mod:`mechtol.analysis.model_form`); every analysis keeps it at its nominal value."""
        with located("model_form", str(parameter)):
            if parameter not in self.parameters:
                raise ProblemError(f"'{parameter}' is not a declared parameter",
                                   hint=did_you_mean(str(parameter), self.parameters))
            p = self.parameters[parameter]
            if p.toleranced:
                raise ProblemError(f"'{parameter}' is toleranced: a model-form constant is exact in the "
                                   "manufacturing analyses")
            lo, hi = checked_number(lo, "lo"), checked_number(hi, "hi")
            if not lo <= p.nominal <= hi or not lo < hi:
                raise ProblemError(f"the bounds [{lo:g}, {hi:g}] must hold the nominal value {p.nominal:g}, lo < hi")
        self.model_forms[parameter] = (lo, hi)
        return lo, hi

    def cost(self, parameter: str, model: str = "reciprocal", *, a: float = 0.0, b: float = 1.0,
             k: float | None = None, m: float | None = None, t_min: float, t_max: float,
             ratio: float | None = None) -> Cost:
        """Declare the cost model of a parameter's tolerance, for :func:`mechtol.analysis.allocation.allocate`."""
        with located("allocation", str(parameter)):
            if parameter not in self.parameters:
                raise ProblemError(f"'{parameter}' is not a declared parameter",
                                   hint=did_you_mean(str(parameter), self.parameters))
            if not isinstance(model, str) or model not in COST_MODELS:
                raise ProblemError(f"unknown cost model {model!r} (one of: {', '.join(COST_MODELS)})",
                                   hint=did_you_mean(str(model), COST_MODELS))
            a = checked_number(a, "a")
            b = checked_number(b, "b", positive=True)
            if model == "power":
                k = checked_number(k, "k (the exponent of the power model)", positive=True)
            if model == "exponential":
                m = checked_number(m, "m (the rate of the exponential model)", positive=True)
            t_min = checked_number(t_min, "t_min", positive=True)
            t_max = checked_number(t_max, "t_max", positive=True)
            if t_min >= t_max:
                raise ProblemError(f"t_min = {t_min:g} must be below t_max = {t_max:g}")
            if ratio is not None:
                ratio = checked_number(ratio, "ratio (tol/sigma)", positive=True)
            c = Cost(parameter, model, a, b, k, m, t_min, t_max, ratio)
        self.costs[parameter] = c
        return c

    def spec(self, name: str, kind: str, *, limit: float, output: str | None = None,
             point: str | None = None, sigma_level: float = 3.0, over: str | None = None,
             probability: float | None = None) -> Spec:
        """Declare a specification for tolerance allocation (see :class:`~mechtol.model.declarations.Spec`)."""
        with located("specs", str(name)):
            check_name(name)
            if name in self.specs:
                raise ProblemError(f"spec '{name}' is declared twice")
            sp = Spec(name, kind, checked_number(limit, "limit", positive=True), output, point,
                      checked_number(sigma_level, "sigma_level", positive=True), over, probability)
            sp.check(self)
        self.specs[name] = sp
        return sp

    def check_design(self, spec) -> tuple[str, str]:
        """Check a :class:`~mechtol.model.declarations.DesignSpec` against the declarations; returns the
        input it sweeps and the point it keeps (planar vector output): :meth:`~mechtol.model.declarations.DesignSpec.check`."""
        return spec.check(self)

    def with_tolerances(self, tolerances: Mapping[str, float], *, name: str | None = None,
                        keep_ratio: bool = False) -> Model:
        """A copy of this model with other tolerances (declared units; sigma = tol / the process
        ratio of each parameter: its cost's, else its own tol/sigma, else its distribution's;
        with ``keep_ratio`` its own declared one even where a cost model states another: what
        ``--tol`` does).

        Everything else is this model's: the copy is made whole, then the tolerances replaced.

        Raises
        ------
        ProblemError
            A name that is not a declared parameter, or a tolerance that is not a positive number.
        """
        for key in tolerances:
            if key not in self.parameters:
                raise ProblemError(f"'{key}' is not a declared parameter: it has no tolerance to replace",
                                   hint=did_you_mean(str(key), self.parameters))
        new = self.copy(name=name)
        for p in self.parameters.values():
            if p.name not in tolerances:
                continue
            cost = self.costs.get(p.name)
            ratio = process_ratio(p, cost.ratio if cost is not None and not keep_ratio else None)
            t = checked_number(tolerances[p.name], f"the tolerance of '{p.name}'", positive=True)
            if p.fit is not None:      # measured: the same shape, its spread scaled to the new tolerance
                factor = t / ratio / p.sigma
                new.parameters[p.name] = dataclasses.replace(p, tol=t, sigma=p.sigma * factor,
                                                             fit=p.fit.scaled(factor))
                continue
            sigma = t / ratio if p.distribution in ("normal", "truncated_normal") else None
            new.parameters[p.name] = _parameter(p.name, p.nominal, p.distribution, p.unit, tol=t, sigma=sigma,
                                                shift=p.shift or None)
        return new

    def copy(self, *, name: str | None = None) -> Model:
        """A copy whose declarations are its own (declaring on it leaves this model as it is)."""
        new = copy.copy(self)
        for key, value in vars(new).items():
            if isinstance(value, (dict, list)):
                setattr(new, key, copy.copy(value))
        new.name = name or self.name
        new._compiled = None
        return new

    def extend(self, builder, outputs: dict[str, str | None] | None = None, *, generated: bool = False) -> None:
        """Add equations and outputs built directly as CasADi expressions.

        ``builder(lookup)`` is called once, when the model compiles; ``lookup(name)``
        gives the SX of any declared parameter, input, unknown or derived expression
        (None for an undeclared name) and can be passed to
        :func:`mechtol.model.expression.parse`. It returns ``(equations, outputs)``: dicts
        of name -> SX. ``outputs`` here declares those outputs' names and units
        (name -> unit or None), so that they are known before compiling. This is how a
        nonlinear beam finite-element model (:mod:`mechtol.model.frame`) becomes one more h.
        ``generated``: the outputs' names are mechtol's own (``tip.uy``, with a dot, as a joint's
        ``A.x``), not checked as a user's names are.
        """
        index = len(self.extensions)
        for name, unit in (outputs or {}).items():
            with located("outputs", str(name)):
                if not generated:
                    check_name(name)
                if name in self.outputs:
                    raise ProblemError(f"output '{name}' is declared twice")
                unit_scale(unit)
            self.outputs[name] = Output(name, unit=unit, extension=index)
        self.extensions.append(builder)
        self._compiled = None

    def attach_statics(self, statics) -> None:
        """Solve the equilibrium of ``statics`` (:func:`mechtol.model.forces.statics`) with the
        position: its unknowns join U after the rates, its outputs (efforts, joint forces) join y."""
        limits = {name: (lsl, usl) for name, lsl, usl in statics.limits}
        for name, expr, unit in statics.outputs:
            if name in self.outputs:
                raise ProblemError(f"output '{name}' is declared twice", table="outputs", key=name)
            lsl, usl = limits.get(name, (None, None))
            self.outputs[name] = Output(name, expr, unit=unit, lsl=lsl, usl=usl)
        self.statics = statics
        self._compiled = None

    def without_statics(self) -> Model:
        """The same mechanism without its loads and masses (its motion only): what design for
        precision optimises, where the forces' unknowns would only burden the NLP."""
        if self.statics is None:
            return self
        new = self.copy()
        for name, _, _ in self.statics.outputs:
            del new.outputs[name]
        new.statics = None
        return new

    @property
    def point(self) -> tuple[str, ...] | None:
        """The components of the first vector output (the point the analyses draw), or None."""
        return next((out.components for out in self.outputs.values() if out.vector is not None), None)

    def default_outputs(self, outputs: Sequence[str] | None = None) -> tuple[str, ...]:
        """The outputs an analysis looks at: ``outputs`` if given, else the first vector output
        (the point, its .x and .y), else every output."""
        if outputs is not None:
            return tuple(outputs)
        return self.point or self.compiled.output_names

    def driving_input(self, name: str | None = None, *, swept: bool = False) -> str:
        """The input that drives the mechanism: ``name`` if given, else the one that declares a
        sweep, else the first input.

        ``swept``: the input is to be swept, so it must declare a sweep, and one input only
        may (else name it); without it, the first of several swept inputs is taken.

        Raises
        ------
        ProblemError
            An unknown name, or (``swept``) no single input that declares a sweep.
        MechtolError
            The model has no input.
        """
        if name is not None:
            self.compiled.index("inputs", name)
            return name
        sweeps = [i.name for i in self.inputs.values() if i.sweep is not None]
        if swept and len(sweeps) != 1:
            raise ProblemError("name the input to sweep: " + (
                f"{len(sweeps)} inputs declare a sweep ({', '.join(sweeps)})" if sweeps
                else "no input declares a sweep"), table="inputs")
        if sweeps:
            return sweeps[0]
        if not self.inputs:
            raise MechtolError("the model has no input: there is no path")
        return next(iter(self.inputs))

    # -- compiling -----------------------------------------------------------------

    @property
    def compiled(self) -> CompiledModel:
        """The compiled model (built on first use, then reused)."""
        if self._compiled is None:
            try:
                self._compiled = CompiledModel(self)
            except ProblemError as err:
                raise err.locate(source=self.source)
        return self._compiled

    def __getstate__(self):
        """Pickled without its compiled form: the graph is rebuilt where it is unpickled."""
        state = dict(self.__dict__)
        state["_compiled"] = None
        return state

    def check(self) -> Model:
        """Compile now, so that every error in the description surfaces here; return self."""
        _ = self.compiled
        return self

    def __repr__(self):
        return (f"Model({self.name!r}: {len(self.parameters)} parameters, {len(self.inputs)} inputs, "
                f"{len(self.unknowns)} unknowns, {len(self.outputs)} outputs)")


def _parameter(name, nominal, distribution, unit, **spread) -> Parameter:
    """A checked Parameter: its nominal value, unit and spread (:func:`~mechtol.model.distributions.resolve`)."""
    with located("parameters", name):
        nominal = checked_number(nominal, "nominal")
        unit_scale(unit)
        tol, sigma, shift, parent = resolve(distribution, **spread)
    return Parameter(name, nominal, tol, sigma, distribution, unit, shift, parent)
