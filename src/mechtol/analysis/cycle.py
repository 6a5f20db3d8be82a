"""Reliability over a whole motion: the share of mechanisms that leave the band anywhere in the cycle.

Figure 4.4's band answers, position by position, how large the n-sigma error is. A quality
engineer asks what share of the mechanisms built will, somewhere in their cycle, move the point
further than a limit: a first-passage (time-dependent) probability. It is never smaller than the
worst single position's, and can be many times larger where different positions fail in
different samples. :func:`cycle_reliability` gives it side by side by:

``monte_carlo``
    common samples through the nonlinear equations: each sample's parameters held fixed and
    solved at every position of the sweep (all positions stacked in the same batched calls), its
    largest error compared with the limit. Exact on the grid; between grid positions, a sample
    whose local curvature says its peak may pass the limit there is solved halfway to each
    neighbour, and again about the best of the three, halving the bracket up to ten times
    (``refinement``). A sample that fails to assemble anywhere in the cycle is a reject,
    counted by kind. The Wilson interval is its statistical error.
``normal``
    first order: the error at every position is linear in the same k varying parameters,
    e(t) = s(t)^T dX, so the cycle probability is a k-dimensional integral over their normal model.
    It is taken by directional simulation (Bjerager 1988): along a direction a of the standard
    normal space the safe set, an intersection of slabs, is left at radius R(a), and
    P = E[P(chi_k > R(a))], with its sampling error; exact for the linear model on the fine grid.
``upcrossing``
    the Poisson approximation of Rice's crossing rates of the first-order Gaussian process,
    from the exact derivative of the error along the cycle (the path normal's own rate included):
    on a closed cycle P = 1 - exp(-integral of (nu+(upper) + nu-(lower)) dt), no initial term;
    on an open sweep P = 1 - (1 - P(t0)) exp(-...). An approximation: where the crossings of the
    upper and the lower limit come in pairs (a sample crossing both) it approaches twice the truth,
    and where samples stay outside over long stretches it falls short.
``upcrossing_bound``
    an upper bound of the first-order cycle probability: the smallest single-position probability
    plus the expected number of entries into the failure region (every failing sample is outside
    at that position or enters once at least). The smooth expression the ``cycle`` spec of
    :func:`~mechtol.analysis.allocation.allocate` holds.
``pointwise_max``
    the worst single position's first-order probability (the Figure 4.4 view): a lower bound.

The quantity is a planar point's deviation along the unit normal of its path (the band's own
direction, :func:`~mechtol.analysis.ellipse.path_normal`) against ``|e| <= limit``, a scalar output's
deviation from its nominal against ``|e| <= limit``, or a scalar output itself against its
specification limits ``lsl``/``usl``. Derivatives along the cycle are per declared unit of the
swept input (per degree of a crank), taken in the graph (:mod:`mechtol.model.rates`).

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("crank pin with a loose pivot")
>>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3); _ = m.parameter("r", 10.0)
>>> _ = m.input("theta", 0, unit="deg", sweep=(0, 360, 73))
>>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
>>> r = cycle_reliability(mechtol.sweep(m), "P", limit=0.25, directions=20_000, seed=1)
>>> round(r.normal, 2), round(math.exp(-0.25**2 / (2 * 0.1**2)), 2)   # max |e| is Rayleigh
(0.04, 0.04)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from ..errors import ArgumentError, MechtolError, checkpoint
from ..model.declarations import _ANGLE_UNITS
from ..model.distributions import wilson
from ..model.model import Model
from ..solver.assembly import Sweep, model_of, sweep, sweep_of
from ..solver.batch import OK, STATUS, Reference, solve_stacked
from ..solver.sampling import seed_sequence
from ..tables import html_table, summarized
from .dlm import sensitivity_along
from .ellipse import path_normal
from .montecarlo import BLOCK, STACK, sample, solve_grid

__all__ = ["CycleReliability", "cycle_reliability", "Process", "process", "outside", "crossing_rate", "levels_of",
           "along", "FLOOR",
           "DIRECTIONS", "DISAGREE"]

#: directions the first-order answer draws by default (its standard error is in the result)
DIRECTIONS = 100_000
#: a sample is solved between grid positions where its grid margin is within this multiple of the
#: excursion its local curvature allows between them, h^2 |e''| / 8 (a factor 2 over the estimate)
REFINE_SAFETY = 2.0
#: at most this many halvings of a sample's bracket between grid positions (a 30 degree step: to 0.03 deg)
REFINE_LEVELS = 10
#: two methods disagree beyond their statistical error at this many combined standard errors
DISAGREE = 3.0
#: a first-order probability below this is reported as below it, not as digits: there the
#: directional simulation's sampling error and the normal tails' round-off are all its digits say
FLOOR = 1e-12
#: a variance below this is zero (the floor keeps the crossing rates finite where nothing varies)
_TINY = 1e-300


@summarized
@dataclass(frozen=True)
class Process:
    """The first-order error process along a sweep, on the fine grid (the sweep's positions and
    the midpoints between them): the quantity x(t) = mean(t) + s(t)^T dX, its derivative along the
    cycle x'(t) = dmean(t) + ds(t)^T dX, the band [lower, upper] it must stay in, and the
    parameters' covariance (declared units; t in the swept input's declared unit)."""

    name: str
    input: str
    values: np.ndarray             # (T,) the fine grid; values[0::2] are the sweep's positions
    s: np.ndarray                  # (T, p) d x / d X
    ds: np.ndarray                 # (T, p) d/dt of s
    mean: np.ndarray               # (T,) the nominal quantity (0 for a deviation)
    dmean: np.ndarray              # (T,)
    lower: float
    upper: float
    covariance: np.ndarray         # (p, p)
    closed: bool                   # a full turn of an angle: the first and last positions coincide
    parameter_names: tuple
    deviation: bool                # x is a deviation from the nominal (else the output itself)
    components: tuple              # the outputs x is made of (a point's two, or one)
    normal: np.ndarray | None      # (T, 2) a point's unit path normal
    #: how ds and dmean were had: in the graph (exact), or by central differences along the fine grid
    #: (a rate output: its own rate would be a third time derivative)
    rates_by: str = "exact (in the graph)"

    @property
    def moments(self):
        """(var, dvar, cov) of x and x' at each position."""
        C = self.covariance
        return (np.einsum("ti,ij,tj->t", self.s, C, self.s), np.einsum("ti,ij,tj->t", self.ds, C, self.ds),
                np.einsum("ti,ij,tj->t", self.s, C, self.ds))


@summarized
@dataclass(frozen=True)
class CycleReliability:
    """The share of mechanisms that leave the band somewhere along a sweep, several ways (fractions).

    What :func:`cycle_reliability` returns. ``values`` is the fine grid (the sweep's positions,
    ``values[0::2]``, and the midpoints);
    ``pointwise``, ``mean`` (the nominal quantity: 0 for a deviation), ``sigma`` and ``crossing_rate``
    (per declared unit of the input) are the first-order process there. ``monte_carlo`` is None
    unless samples were asked for; then ``rejects`` counts the
    failing samples by kind (``limit``: outside the band; else the first kind of failed solve met
    along the cycle), ``refinement`` how many samples were solved between grid positions and how
    many of them that added, and ``monte_carlo_pointwise``/``monte_carlo_first_passage`` give, at
    each sweep position, the share outside there and the share that has left the band by then.
    ``notes`` says where two methods disagree beyond their stated approximation. :attr:`METHODS`
    says what each number is. Probabilities are fractions (0 to 1); the quantity and its band
    are in the output's declared unit, input values in the input's.

    Parameters
    ----------
    name : str
        The quantity: a planar point (its path-normal error) or a scalar output.
    input : str
        The swept input.
    values : ndarray, shape (2N - 1,)
        The fine grid: the sweep's N positions (``values[0::2]``) and the midpoints between
        them, in the input's declared unit (e.g. deg).
    lower, upper : float
        The band the quantity must stay in: (-limit, limit) for a deviation, else the scalar
        output's (lsl, usl), an undeclared one infinite.
    deviation : bool
        The quantity is a deviation from the nominal (a ``limit`` was given), else the output itself.
    closed : bool
        The sweep is a full turn of an angle (its first and last positions coincide): no
        initial term in ``upcrossing``.
    pointwise : ndarray, shape (2N - 1,)
        The first-order probability of being outside the band at each fine-grid position.
    mean : ndarray, shape (2N - 1,)
        The nominal quantity there (0 for a deviation).
    sigma : ndarray, shape (2N - 1,)
        Its first-order standard deviation there.
    crossing_rate : ndarray, shape (2N - 1,)
        Rice's rate of entries into the failure region, nu+(upper) + nu-(lower), per declared
        unit of the input (per degree of a crank).
    normal : float
        The first-order cycle probability, by directional simulation over the varying
        parameters' normal model (exact for the linear model on the fine grid).
    normal_standard_error : float
        Its sampling error. Where the simulation falls outside [pointwise_max, upcrossing_bound] by
        it, ``normal`` is clipped into them, and the simulation's own value is ``normal_unclipped``.
    directions : int
        The directions that simulation drew.
    upcrossing : float
        Rice's Poisson approximation: 1 - (1 - P(t0)) exp(-integral of the rate), on a closed
        cycle without P(t0). Near twice the truth where a sample crossing one limit crosses the
        other, short of it where failing samples stay outside over long stretches.
    upcrossing_bound : float
        The smallest single-position probability (on an open sweep, the first position's) plus
        the expected entries into the failure region, at most 1: the smooth expression a
        ``cycle`` spec allocates against. The rate is integrated by the trapezoid rule on the
        fine grid, so it bounds the first-order answer as the grid gets fine; where the error
        peaks at a grid position with zero rate (a dead centre), a coarse grid can miss the
        entries.
    pointwise_max : float
        The worst single position's first-order probability (Figure 4.4's view): a lower bound.
    worst_position : float
        The fine-grid input value (declared unit) where that is.
    monte_carlo : float, optional
        The share of ``samples`` common samples (each solved at every position through the
        nonlinear equations) that leave the band, or fail to assemble, somewhere on the grid
        (refined between grid positions); None unless samples were asked for.
    monte_carlo_ci : (float, float), optional
        Its 95 % Wilson interval.
    samples : int, default 0
        Monte Carlo samples (0: none).
    seed : int or tuple of int, optional
        The seed they were drawn from (None without Monte Carlo).
    rejects : dict of str to int, optional
        The failing samples by kind: ``limit`` (outside the band), else the first kind of
        failed solve met along the cycle (``not_converged``, ``branch_jump``, ``no_assembly``).
    refinement : dict of str to int, optional
        ``candidates``: samples solved between grid positions (where their local curvature says
        the peak may pass the limit there, at any level of the bracket halving); ``added``: how many
        of them that made rejects.
    monte_carlo_pointwise : ndarray, shape (N,), optional
        At each sweep position, the Monte Carlo share outside there (a failed solve counts).
    monte_carlo_first_passage : ndarray, shape (N,), optional
        At each sweep position, the share that has left the band by then (on the grid).
    notes : tuple of str, default ()
        Where two methods disagree beyond their stated approximation.
    normal_unclipped : float, optional
        The first-order simulation's own value where ``normal`` is it clipped (None: not clipped).
    locked_between : dict, optional
        The samples the refinement found unable to assemble between grid positions, ``{sample
        index: (status, position)}``, for :meth:`mechtol.analysis.lockup.Lockup.including`.

    Attributes
    ----------
    limit : float or None
        The half-width of a deviation's band (None where the band is the output's own lsl/usl).
    positions : ndarray, shape (N,)
        The sweep's own positions: ``values[0::2]``.
    METHODS : dict of str to str
        What each of ``monte_carlo``, ``normal``, ``upcrossing``, ``upcrossing_bound`` and
        ``pointwise_max`` is.

    Examples
    --------
    A slider-crank's slider x against its upper specification limit (no ``limit``: the band is
    the output's own ``usl``). At theta2 = 0 the slider is farthest out, x = r2 + r3, of sigma
    sqrt(2) x 0.01; that is the worst position:

    >>> import mechtol
    >>> from scipy.special import ndtr
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.03); _ = m.parameter("r3", 3.0, tol=0.03)
    >>> _ = m.input("theta2", 90, unit="deg", sweep=(0, 360, 13))
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"])
    >>> _ = m.output("x", "x", usl=4.03)
    >>> r = mechtol.cycle_reliability(mechtol.sweep(m), "x", directions=20_000, seed=1)
    >>> r.deviation, r.limit, (r.lower, r.upper), r.closed, len(r.positions), len(r.values)
    (False, None, (-inf, 4.03), True, 13, 25)
    >>> r.worst_position, round(r.pointwise_max, 4) == round(float(ndtr(-0.03 / (2**0.5 * 0.01))), 4)
    (0.0, True)
    >>> r.monte_carlo is None, sorted(r.METHODS)[:2]
    (True, ['monte_carlo', 'normal'])
    """

    name: str
    input: str
    values: np.ndarray
    lower: float
    upper: float
    deviation: bool
    closed: bool
    pointwise: np.ndarray
    mean: np.ndarray
    sigma: np.ndarray
    crossing_rate: np.ndarray
    normal: float
    normal_standard_error: float
    directions: int
    upcrossing: float
    upcrossing_bound: float
    pointwise_max: float
    worst_position: float
    monte_carlo: float | None = None
    monte_carlo_ci: tuple | None = None
    samples: int = 0
    seed: object = None
    rejects: dict | None = None
    refinement: dict | None = None
    monte_carlo_pointwise: np.ndarray | None = field(default=None, repr=False)
    monte_carlo_first_passage: np.ndarray | None = field(default=None, repr=False)
    notes: tuple = ()
    #: the directional simulation's own value where it fell outside [pointwise_max, upcrossing_bound]
    #: by its sampling error and ``normal`` is it clipped into them (None: not clipped)
    normal_unclipped: float | None = None
    #: samples the refinement found unable to assemble between grid positions: {sample: (status, position)}
    #: (what :meth:`mechtol.analysis.lockup.Lockup.including` takes)
    locked_between: dict | None = field(default=None, repr=False)

    METHODS: ClassVar[dict] = {
        "monte_carlo": "exact on the grid, through the nonlinear equations, refined between grid positions; "
                       "statistical error: the 95 % Wilson interval",
        "normal": "first order (linear in the parameters, their normal model), exact on the fine grid; "
                  "sampling error: normal_standard_error",
        "upcrossing": "approximation: Poisson crossings (Rice) of the first-order process"
                      "; on a closed cycle no initial term",
        "upcrossing_bound": "upper bound of the first-order answer: the smallest single-position probability "
                            "plus the expected entries into the failure region",
        "pointwise_max": "lower bound: the worst single position's first-order probability (Figure 4.4's view)",
    }

    @property
    def limit(self) -> float | None:
        """The half-width of a deviation's band (None where the band is the output's own lsl/usl)."""
        return self.upper if self.deviation else None

    @property
    def positions(self) -> np.ndarray:
        """The sweep's own positions (the fine grid without its midpoints)."""
        return self.values[0::2]

    def _repr_html_(self) -> str:
        rows = [[k, getattr(self, k), self.METHODS[k]] for k in ("monte_carlo", "normal", "upcrossing",
                                                                 "upcrossing_bound", "pointwise_max")]
        return html_table(["method", "probability", "what it is"], rows,
                          caption=f"{self.name}: the share that leaves the band over {self.input}", digits=4)


def _limits(model, name, limit):
    """(lower, upper, deviation) of the quantity: |e| <= limit, or a scalar output's lsl/usl."""
    if limit is not None:
        if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0 or not math.isfinite(limit):
            raise ArgumentError(f"the limit of {name} must be a positive number (its unit), got {limit!r}")
        return -float(limit), float(limit), True
    out = model.outputs.get(name)
    if out is None or out.is_vector or (out.lsl is None and out.usl is None):
        raise ArgumentError(f"{name}: give a limit (the largest deviation, its unit), or declare lsl/usl "
                            "on a scalar output")
    return (-math.inf if out.lsl is None else out.lsl), (math.inf if out.usl is None else out.usl), False


def _owner(model, name) -> tuple[str, tuple, int | None]:
    """(the declared output ``name`` belongs to, the components the quantity is made of, the
    component's index in its owner (None: the whole output))."""
    out = model.outputs.get(name)
    if out is not None:
        if out.is_vector and len(out.components) != 2:
            raise MechtolError(f"{name} is a spatial point: its cycle probability is not given (its normal "
                               "direction turns in its normal plane); limit one of its components instead")
        return name, tuple(out.components), None
    for owner in model.outputs.values():
        if name in owner.components:
            return owner.name, (name,), owner.components.index(name)
    points = [n for n, o in model.outputs.items() if o.is_vector]
    raise ArgumentError(f"'{name}' is neither a point nor an output of the problem "
                        f"(points: {', '.join(points) or 'none'}; outputs: {', '.join(model.compiled.output_names)})")


def _closed(model, sw) -> bool:
    """A full turn of an angle: the sweep ends where it began."""
    scale = _ANGLE_UNITS.get(model.inputs[sw.input].unit or "rad")
    if scale is None or len(sw.values) < 3:
        return False
    return bool(abs(abs(sw.values[-1] - sw.values[0]) * scale - 2 * math.pi) < 1e-9)


def along(values, a, closed: bool) -> np.ndarray:
    """d a / d values down axis 0 by central differences: second order inside and, on an open sweep,
    one-sided second order at its ends; a closed cycle's ends wrap round (its last row is its first)."""
    if not closed:
        return np.gradient(a, values, axis=0, edge_order=2)
    period = values[-1] - values[0]
    t = np.concatenate([[values[-2] - period], values[:-1], [values[-1]]])     # values[-1]: values[0] + period
    body = a[:-1]
    padded = np.concatenate([body[-1:], body, body[:1]], axis=0)
    d = np.gradient(padded, t, axis=0)[1:-1]
    return np.concatenate([d, d[:1]], axis=0)


def _fine(values) -> np.ndarray:
    fine = np.empty(2 * len(values) - 1)
    fine[0::2], fine[1::2] = values, 0.5 * (values[:-1] + values[1:])
    return fine


def _rate_unit(unit, order):
    # the rate of an angle in deg/s (per degree of the input: its own unit per second); of anything
    # else mechtol's internal unit per second, which is the declared one
    return (f"deg/s{'^2' * (order == 2)}") if unit == "deg" else None


def _with_rates(model, input, owner, order) -> tuple[Model, list[str]]:
    """A copy of ``model`` whose swept input moves at 1 of its declared unit per second (the others
    held) with the rates of ``owner`` up to ``order`` as outputs: d/dt is then d/d(input)."""
    m = model.copy(name=model.name)
    for k, inp in model.inputs.items():
        m.inputs[k] = replace(inp, speed=1.0 if k == input else 0.0, speed_unit=None, acceleration=None,
                              acceleration_unit=None)
    names = []
    for r in range(1, order + 1):
        stem = owner.replace(".", "_")         # a generated output's name (a frame's tip.Ry) has a dot
        name, i = f"{stem}_d{r}", 0
        while name in m.outputs or any(name in o.components for o in m.outputs.values()):
            i += 1
            name = f"{stem}_d{r}_{i}"
        m.output(name, rate=r, of=owner, unit=_rate_unit(model.outputs[owner].unit, r))
        names.append(name)
    return m, names


def process(positions: Sweep | Model, name: str | None = None, *, limit: float | None = None,
            input: str | None = None, values: Sequence[float] | None = None, at=None) -> Process:
    """The first-order error process of ``name`` (a planar point, else a scalar output) along the sweep.

    Raises
    ------
    MechtolError
        The point stops somewhere on the sweep (its path has no normal there), or it is spatial.
    """
    model = model_of(positions)
    name = model.point if name is None else name
    if name is None:
        raise ArgumentError("the problem has no point (a vector output): name an output to limit")
    owner, components, component = _owner(model, name)
    lower, upper, deviation = _limits(model, name, limit)
    sw = sweep_of(positions, input, values, at=at)
    point = len(components) == 2
    held, params = sw.held()
    fine = _fine(sw.values)
    closed = _closed(model, sw)
    c0 = model.compiled
    along_grid = any(c0.output_rate_orders[c0.index("outputs", n)] > 0 or c0.output_forces[c0.index("outputs", n)]
                     for n in components)
    if along_grid:
        # a rate (a velocity, an acceleration) at the inputs' own speeds: its rate along the cycle
        # would be a third time derivative, or the input's speed would have to change (what the graph
        # route does); a force has no rate in the graph (mechtol.model.forces); so d/d(input) by
        # central differences along the fine grid, second order
        swr = sweep(model, sw.input, fine, at=held, parameters=params)
        rates, rate_names = model, ()
    else:
        rates, rate_names = _with_rates(model, sw.input, owner, 2 if point else 1)
        swr = sweep(rates, sw.input, fine, at=held, parameters=params)
    sens = sensitivity_along(swr)
    c = rates.compiled

    def rows(out_name):
        base = rates.outputs[out_name]
        names = base.components if component is None else (base.components[component],)
        idx = [c.index("outputs", n) for n in names]
        return (np.stack([swr.output(n) for n in names], axis=1), np.array([s.S[idx] for s in sens]))

    y, S = rows(owner)
    if along_grid:
        dy, dS = along(fine, y, closed), along(fine, S, closed)
    else:
        dy, dS = rows(rate_names[0])
    if point:
        ddy = along(fine, dy, closed) if along_grid else rows(rate_names[1])[0]
        speed = np.linalg.norm(dy, axis=1)
        if not np.all(speed > 1e-8 * speed.max()):
            stops = fine[~(speed > 1e-8 * speed.max())]
            raise MechtolError(f"{name} stops at {sw.input} = {', '.join(f'{v:g}' for v in stops[:5])}: its path has "
                               "no normal there, so its path-normal error is undefined; limit a scalar output instead")
        n = path_normal(dy)
        # n = J dy / |dy| (J a quarter turn), so dn/dt = J (ddy - t (t . ddy)) / |dy| with t the unit tangent
        t = dy / speed[:, None]
        w = (ddy - t * np.einsum("ti,ti->t", t, ddy)[:, None]) / speed[:, None]
        dn = path_normal(w) * np.linalg.norm(w, axis=1)[:, None]
        dn = np.where(np.isfinite(dn), dn, 0.0)                 # w = 0: the normal does not turn
        s = np.einsum("ti,tij->tj", n, S)
        ds = np.einsum("ti,tij->tj", dn, S) + np.einsum("ti,tij->tj", n, dS)
        mean, dmean = np.zeros(len(fine)), np.zeros(len(fine))
    else:
        n = None
        s, ds = S[:, 0], dS[:, 0]
        mean, dmean = (np.zeros(len(fine)), np.zeros(len(fine))) if deviation else (y[:, 0], dy[:, 0])
    return Process(name, sw.input, fine, s, ds, mean, dmean, lower, upper, sens[0].parameter_covariance,
                   closed, tuple(c.parameter_names), deviation, components, n,
                   "central differences along the fine grid" if along_grid else "exact (in the graph)")


def outside(mean, sigma, lower, upper, ndtr=None):
    """First-order P(x outside [lower, upper]) for x normal(mean, sigma); ``ndtr`` Phi (scipy.special's)."""
    if ndtr is None:
        from scipy import special
        ndtr = special.ndtr
    with np.errstate(divide="ignore", invalid="ignore"):
        p = ndtr((lower - mean) / sigma) + ndtr((mean - upper) / sigma)
    return np.where(sigma > 0, p, ((mean < lower) | (mean > upper)).astype(float))


def _phi(x, exp=np.exp):
    return exp(-0.5 * x * x) / math.sqrt(2 * math.pi)


def _excess(mu, sc, exp, ndtr):
    """E[max(Y, 0)] for Y normal(mu, sc): sc phi(mu/sc) + mu Phi(mu/sc), sc > 0."""
    return sc * _phi(mu / sc, exp) + mu * ndtr(mu / sc)


def levels_of(lower: float, upper: float) -> tuple:
    """The finite limits of a band as (level, +1 for the upper, -1 for the lower)."""
    return tuple((v, sign) for v, sign in ((upper, 1.0), (lower, -1.0)) if math.isfinite(v))


def crossing_rate(process_: Process | None, var=None, dvar=None, cov=None, *, mean=None, dmean=None, levels=None,
                  sqrt=np.sqrt, exp=np.exp, ndtr=None, fmax=np.maximum):
    """Rice's rate of entries into the failure region, nu+(upper) + nu-(lower), at each position
    (per declared unit of the input), for the first-order Gaussian process: x normal(mean, var), x'
    given x = u normal(dmean + cov/var (u - mean), dvar - cov^2/var). What is not given is the
    process'. The operations may be CasADi's (the allocation's NLP), and the arguments its expressions;
    ``ndtr`` Phi (default scipy.special's)."""
    if ndtr is None:
        from scipy import special
        ndtr = special.ndtr
    if var is None:
        var, dvar, cov = process_.moments
    mean = process_.mean if mean is None else mean
    dmean = process_.dmean if dmean is None else dmean
    levels = levels_of(process_.lower, process_.upper) if levels is None else levels
    var = var + _TINY
    sigma = sqrt(var)
    sc = sqrt(fmax(dvar - cov * cov / var, 0.0) + _TINY)
    rate = 0.0
    for level, sign in levels:
        z = (level - mean) / sigma
        mu = dmean + cov / var * (level - mean)
        rate = rate + _phi(z, exp) / sigma * _excess(sign * mu, sc, exp, ndtr)
    return rate


def _integral(rate, values):
    return float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.abs(np.diff(values))))


def _first_order(proc: Process, directions: int, seed) -> tuple[float, float]:
    """P(x leaves [lower, upper] somewhere on the fine grid) of the linear model, by directional
    simulation in the standard normal space of the varying parameters; (p, its standard error)."""
    from scipy import special
    if np.any((proc.mean < proc.lower) | (proc.mean > proc.upper)):
        return 1.0, 0.0                        # the nominal itself is outside: every sample is a reject
    w, V = np.linalg.eigh(proc.covariance)
    keep = w > 1e-14 * max(w.max(), _TINY)
    if not keep.any():
        return 0.0, 0.0
    a = proc.s @ (V[:, keep] * np.sqrt(w[keep]))          # (T, k): x(t) - mean(t) = a(t) . u, u standard
    k = a.shape[1]
    rng = np.random.default_rng(seed_sequence(seed))
    total, total2 = 0.0, 0.0
    up, down = proc.upper - proc.mean, proc.lower - proc.mean
    for start in range(0, directions, BLOCK):
        checkpoint()
        u = rng.standard_normal((min(BLOCK, directions - start), k))
        u /= np.linalg.norm(u, axis=1)[:, None]
        proj = u @ a.T                                     # (n, T): x - mean per unit radius
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = np.where(proj > 0, up / proj, np.where(proj < 0, down / proj, np.inf)).min(axis=1)
        p = special.chdtrc(k, radius * radius)
        total, total2 = total + p.sum(), total2 + (p * p).sum()
    mean = total / directions
    return float(mean), float(math.sqrt(max(total2 / directions - mean * mean, 0.0) / directions))


def cycle_reliability(positions: Sweep | Model, name: str | None = None, *, limit: float | None = None,
                      samples: int = 0, seed: int | tuple = 0, directions: int = DIRECTIONS,
                      input: str | None = None, values: Sequence[float] | None = None, at=None,
                      progress: Callable[[int, int, int], None] | None = None, lockup=None) -> CycleReliability:
    """The share of mechanisms whose ``name`` leaves its band somewhere along the sweep (module docstring).

    A first-passage probability: the fraction of the mechanisms built whose quantity, somewhere
    in the sweep, leaves ``|e| <= limit`` (a planar point's deviation along its path normal, or
    a scalar output's deviation from its nominal), or a scalar output's own [lsl, usl]. It is
    given side by side by first-order directional simulation (``normal``), Rice's upcrossing
    approximation (``upcrossing``) and its upper bound (``upcrossing_bound``), the worst single
    position (``pointwise_max``, a lower bound) and, with ``samples``, Monte Carlo with common
    samples solved at every position through the nonlinear equations (``monte_carlo``). The
    first-order process is taken on the fine grid of the sweep's positions and their midpoints,
    its derivative along the cycle exactly, in the graph (:mod:`mechtol.model.rates`).

    Parameters
    ----------
    positions : Sweep or Model
        The positions (:func:`mechtol.sweep`); a Model is swept here (``input``, ``values``, ``at``).
    name : str, optional
        A planar point (its path-normal error) or a scalar output (a component of a point
        too); default: the problem's point.
    limit : float, optional
        The band ``|e| <= limit`` of the deviation (the output's declared unit); None: the scalar
        output's own ``lsl``/``usl``.
    samples : int, default 0
        Monte Carlo samples through the nonlinear equations (0: none), seeded ``seed``.
    seed : int or tuple of int, default 0
        The same seed gives the same numbers (the first-order simulation's seed is derived
        from it).
    directions : int, default :data:`DIRECTIONS` (100_000)
        Directions of the first-order answer's directional simulation (seeded from ``seed``).
    input : str, optional
        With a Model only: the input to sweep; default the one that declares a sweep.
    values : sequence of float, optional
        With a Model only: the input values to visit (its declared unit); default its sweep.
    at : mapping of str to float, optional
        With a Model only: the other inputs' values (declared units).
    progress : callable, optional
        ``progress(done, total, failed)`` over the Monte Carlo's sample-positions.
    lockup : Lockup, optional
        The lock-up pass over the same samples (:func:`mechtol.lockup` with ``samples`` and ``seed``):
        every sample it found locking is a reject of its kind here too, so that the two count the
        same builds (the ones this refinement finds between positions are in ``locked_between``).

    Returns
    -------
    result : CycleReliability
        The probabilities (fractions): ``normal`` with ``normal_standard_error``,
        ``upcrossing``, ``upcrossing_bound``, ``pointwise_max`` at ``worst_position``, and
        ``monte_carlo`` with its Wilson interval ``monte_carlo_ci`` and ``rejects`` (None
        without samples); the first-order process on the fine grid ``values``; ``notes``
        where methods disagree.

    Raises
    ------
    ArgumentError
        ``samples`` not an integer >= 0, ``directions`` not one >= 1; ``limit`` not a positive
        finite number, or None for an output without lsl/usl (or a point); ``name`` neither a
        point nor an output, or no ``name`` and no point; ``input``, ``values`` or ``at`` with
        a Sweep.
    MechtolError
        The point is spatial, or it stops somewhere on the sweep (its path has no normal
        there: limit a scalar output instead).
    ProblemError
        With a Model: no single input to sweep, or sweep values that are not a strictly
        monotone list of finite numbers.
    AssemblyError
        The mechanism cannot reach a swept value (or a midpoint).
    SingularError
        A position is a toggle: it has no sensitivities.

    Notes
    -----
    First order, the quantity is x(t) = mean(t) + s(t)^T dX, Gaussian along the cycle. Its
    cycle probability is taken by directional simulation in the standard normal space of the
    varying parameters (Bjerager 1988): along a direction a the safe set (an intersection of
    slabs) is left at radius R(a), and P = E[P(chi_k > R(a))]. ``upcrossing`` uses Rice's
    crossing rates (Rice 1944) in the Poisson approximation. Figure 4.4 of Wittwer 2001
    (Section 4.4.2) is the position-by-position view, ``pointwise_max``: a first-passage
    probability is never smaller, and can be many times larger.

    Examples
    --------
    A crank pin on a pivot toleranced +-0.3 in x and y (sigma 0.1): its path-normal error over
    a full turn, cos theta dx0 + sin theta dy0, is largest where it equals ``|(dx0, dy0)|``, which is
    Rayleigh: ``P(max |e| > 0.25) = exp(-0.25^2 / (2 x 0.1^2))``, against 2 Phi(-2.5) = 0.0124 at
    any single position:

    >>> import math
    >>> import mechtol
    >>> m = mechtol.Model("crank pin on a loose pivot")
    >>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3)
    >>> _ = m.parameter("r", 10.0)
    >>> _ = m.input("theta", 0, unit="deg", sweep=(0, 360, 25))
    >>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    >>> r = mechtol.cycle_reliability(mechtol.sweep(m), "P", limit=0.25, samples=5000,
    ...                               directions=20_000, seed=1)
    >>> exact = math.exp(-0.25**2 / (2 * 0.1**2))
    >>> round(r.normal, 3), round(exact, 3), round(r.pointwise_max, 4)
    (0.044, 0.044, 0.0124)
    >>> lo, hi = r.monte_carlo_ci
    >>> bool(lo < exact < hi), r.rejects["no_assembly"], r.closed
    (True, 0, True)
    """
    for what, v, least in (("samples", samples, 0), ("directions", directions, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
            raise ArgumentError(f"{what} must be an integer >= {least}, got {v!r}")
    sw = sweep_of(positions, input, values, at=at)
    proc = process(sw, name, limit=limit)
    sigma, pointwise, rate, upcrossing, bound = _rice(proc)
    worst = int(np.argmax(pointwise))
    normal, normal_se = _first_order(proc, directions, (*_entropy(seed), 1))
    unclipped = None
    # the first-order answer lies between the worst single position's probability (always) and the
    # upper bound (where the grid resolves the crossing rate); the simulation can fall outside by its
    # sampling error, and then is shown clipped, with its own value kept and noted
    top = bound if _resolved(proc.values, rate, float(pointwise[worst]), bound) else 1.0
    clipped = min(max(normal, float(pointwise[worst])), max(top, float(pointwise[worst])))
    if clipped != normal:
        unclipped, normal = normal, clipped
    result = CycleReliability(proc.name, proc.input, proc.values, proc.lower, proc.upper, proc.deviation,
                              proc.closed, pointwise, proc.mean, sigma, rate, normal, normal_se, directions, upcrossing,
                              bound,
                              float(pointwise[worst]), float(proc.values[worst]), normal_unclipped=unclipped)
    if lockup is not None and (lockup.samples != samples or lockup.seed != seed or lockup.input != sw.input):
        raise ArgumentError(f"lockup= is a pass over {lockup.samples} samples (seed {lockup.seed}) of {lockup.input}: "
                            f"this takes {samples} samples (seed {seed}) of {sw.input}")
    if samples:
        result = replace(result, samples=samples, seed=seed,
                         **_monte_carlo(sw, proc, samples, seed, progress, None if lockup is None else lockup.kind))
    return replace(result, notes=_notes(result))


def _entropy(seed) -> tuple:
    return tuple(seed) if isinstance(seed, (tuple, list)) else (int(seed),)


#: the Rice integral counts as converged on the grid where taking every other fine-grid position
#: changes it by at most this share (of itself, or of the worst position's probability if larger)
RICE_GRID = 0.1


def _rice(proc: Process) -> tuple:
    """The first-order process's sigma, share outside and crossing rate at each fine-grid position,
    the upcrossing approximation and its bound."""
    var, dvar, cov = proc.moments
    sigma = np.sqrt(np.maximum(var, 0.0))
    pointwise = outside(proc.mean, sigma, proc.lower, proc.upper)
    rate = crossing_rate(proc, var, dvar, cov)
    crossings = _integral(rate, proc.values)
    start = 0.0 if proc.closed else float(pointwise[0])
    upcrossing = float(1.0 - (1.0 - start) * math.exp(-crossings))
    bound = min(1.0, (float(pointwise.min()) if proc.closed else float(pointwise[0])) + crossings)
    return sigma, pointwise, rate, upcrossing, bound


def _resolved(values, rate, pointwise_max: float, bound: float) -> bool:
    fine = _integral(rate, values)
    coarse = _integral(rate[0::2], values[0::2])
    return abs(fine - coarse) <= RICE_GRID * max(fine, pointwise_max) and bound >= (1 - RICE_GRID) * pointwise_max


def rice_converged(r: CycleReliability | Process) -> bool:
    """Whether the integral of the crossing rate is resolved by the grid: the fine grid's trapezoid
    against that of every other position (the sweep's own). A rate peaked between positions (a dead
    centre, where the error's rate vanishes at the position itself) is not, and then the
    upcrossing approximation and its bound say nothing. Of a result, or of a :class:`Process`
    (what a cycle spec allocates against)."""
    if isinstance(r, Process):
        _, pointwise, rate, _, bound = _rice(r)
        return _resolved(r.values, rate, float(pointwise.max()), bound)
    return _resolved(r.values, r.crossing_rate, r.pointwise_max, r.upcrossing_bound)


def _notes(r: CycleReliability) -> tuple:
    """Where two methods disagree beyond their stated approximations."""
    notes = []
    rice = rice_converged(r)
    if not rice:
        notes.append(f"the crossing rate is not resolved by the grid of {len(r.positions)} positions (the integral "
                     "changes with every other position left out, or the bound falls below the worst position's "
                     "probability): "
                     "the upcrossing approximation and its bound are not to be trusted here; sweep more positions")
    if r.normal_unclipped is not None and r.pointwise_max >= FLOOR:
        notes.append(f"the first-order simulation gave {r.normal_unclipped:.4g} +- {r.normal_standard_error:.2g}, outside "
                     f"its own bounds [{r.pointwise_max:.4g}, {r.upcrossing_bound:.4g}] by its sampling error: "
                     f"shown clipped to {r.normal:.4g}")
    if r.monte_carlo is not None:
        se_mc = math.sqrt(max(r.monte_carlo * (1 - r.monte_carlo), 1.0 / r.samples) / r.samples)
        se = math.hypot(se_mc, r.normal_standard_error)
        z = abs(r.monte_carlo - r.normal) / se
        if z > DISAGREE:
            notes.append(f"Monte Carlo through the nonlinear equations ({r.monte_carlo:.4g}) and the first-order "
                         f"answer ({r.normal:.4g}) differ by {z:.1f} standard errors: at this limit the error is "
                         "not linear in the tolerances")
        if rice and (r.monte_carlo - r.upcrossing_bound) / se_mc > DISAGREE:
            notes.append(f"Monte Carlo ({r.monte_carlo:.4g}) lies {(r.monte_carlo - r.upcrossing_bound) / se_mc:.1f} "
                         f"standard errors above the first-order upper bound {r.upcrossing_bound:.4g}: the nonlinear "
                         "tails are heavier than the linear model's")
        failed = sum(v for k, v in r.rejects.items() if k != "limit")
        if failed:
            notes.append(f"{failed} of {r.samples} samples did not assemble somewhere in the cycle "
                         f"({', '.join(f'{k} {v}' for k, v in r.rejects.items() if k != 'limit' and v)}): "
                         "counted as rejects")
    if rice and r.upcrossing < r.pointwise_max and r.pointwise_max >= FLOOR:
        notes.append(f"the upcrossing approximation ({r.upcrossing:.4g}) is below the worst single position's "
                     f"probability ({r.pointwise_max:.4g}), which the cycle probability can never be: the failing "
                     "samples stay outside over long stretches and cross seldom"
                     + (" (a closed cycle has no initial term)" if r.closed else ""))
    elif rice and r.normal >= FLOOR and abs(r.upcrossing / r.normal - 1) > 0.2:
        notes.append(f"the upcrossing approximation is {r.upcrossing / r.normal:.2f} times the first-order answer"
                     + (": the crossings of the two limits come in pairs (a sample that crosses one crosses the "
                        "other)" if r.upcrossing > r.normal else ""))
    return tuple(notes)


def _margin(proc: Process, y, nominal_y, normal):
    """The distance inside the band of solved outputs y (declared units, one column each) at a position
    whose nominal outputs are ``nominal_y`` and (a point's) unit path normal ``normal``."""
    x = y - nominal_y[:, None] if proc.deviation else y
    x = normal @ x if normal is not None else x[0]
    return np.minimum(proc.upper - x, x - proc.lower)


def _monte_carlo(sw: Sweep, proc: Process, samples: int, seed, progress, locked=None) -> dict:
    """Common samples solved at every position of the sweep, then between positions where needed;
    ``locked``: the lock-up pass's first failure of each sample (0: none), rejects from the start."""
    model = sw.model
    c = model.compiled
    n = len(sw)
    distinct = n - 1 if proc.closed else n       # a closed cycle's last position is its first
    comps = [c.index("outputs", o) for o in proc.components]
    refs = [Reference.of(sw.solution(k)) for k in range(n)]
    nominal = sw.y[:, comps] / c.y_scale[comps]

    X = sample(model, samples, seed)
    kind = np.zeros(samples, dtype=np.int8) if locked is None else np.array(locked, dtype=np.int8)
    # kind: the first failed solve's status (0: none)
    grid = np.empty((samples, n))
    for cols, k, res in solve_grid(c, refs, X, progress):
        y = res.y[comps] / c.y_scale[comps][:, None]
        inside = _margin(proc, y, nominal[k], None if proc.normal is None else proc.normal[2 * k])
        grid[cols, k] = np.where(res.status == OK, inside, -np.inf)
        first = (kind[cols] == 0) & (res.status != OK)
        kind[cols] = np.where(first, res.status, kind[cols])
    lowest = grid[:, :distinct].min(axis=1)
    lowest = np.minimum(lowest, grid.min(axis=1))
    out = (lowest < 0) | (kind != 0)
    # between grid positions: where a sample's local parabola lets its margin fall below 0
    between: dict = {}
    candidates, added = _refine(sw, proc, X, grid, out, kind, distinct, between)
    rejects = {"limit": int(np.count_nonzero(out & (kind == 0)))}
    rejects.update({STATUS[s]: int(np.count_nonzero(kind == s)) for s in range(1, len(STATUS))})
    p, lo, hi = wilson(int(np.count_nonzero(out)), samples)
    below = np.minimum.accumulate(grid, axis=1) < 0
    return {"monte_carlo": p, "monte_carlo_ci": (lo, hi), "rejects": rejects,
            "refinement": {"candidates": candidates, "added": added}, "locked_between": between,
            "monte_carlo_pointwise": np.mean(grid < 0, axis=0),
            "monte_carlo_first_passage": np.mean(below, axis=0)}


def _dip(h_left, m_left, m, h_right, m_right):
    """How far below m a curve as curved as the parabola through (-h_left, m_left), (0, m),
    (h_right, m_right) can reach between the neighbours: a h^2 / 8 with a its second derivative and
    h the wider side (for even steps, the second difference over 8). 0 where a side is missing."""
    with np.errstate(invalid="ignore", divide="ignore"):
        a = 2 * (h_left * (m_right - m) + h_right * (m_left - m)) / (h_left * h_right * (h_left + h_right))
        dip = np.abs(a) * np.maximum(h_left, h_right) ** 2 / 8
    return np.where(np.isfinite(dip), dip, 0.0)


def _refine(sw, proc, X, grid, out, kind, distinct, between) -> tuple[int, int]:
    """Solve the samples still inside between grid positions, where their margin may dip below 0.

    Each sample's smallest margin on the grid and its two neighbours define a parabola; where
    :data:`REFINE_SAFETY` times the depth it reaches below the smallest margin is more than that
    margin, the sample is solved halfway to each neighbour (the sweep's midpoints first), the best of
    the three points taken with its new neighbours, and so on, halving the bracket up to
    :data:`REFINE_LEVELS` times: a peak between positions is found wherever a sample's error is
    smooth, even exactly between two midpoints. ``out`` and ``kind`` are updated in place, and
    ``between`` gains {sample: (status, position)} of each sample first found unable to assemble
    here; returns (samples refined, samples found outside by the refinement).
    """
    model, c = sw.model, sw.model.compiled
    values = np.asarray(sw.values, dtype=float)
    comps = [c.index("outputs", o) for o in proc.components]
    k_in = c.input_names.index(sw.input)
    period = values[-1] - values[0]
    n = len(values)
    samples = grid.shape[0]
    k = np.argmin(grid[:, :distinct], axis=1)
    rows = np.arange(samples)
    if proc.closed:
        left, right = (k - 1) % distinct, (k + 1) % distinct
        h_left = np.where(k == 0, values[-1] - values[distinct - 1], values[k] - values[left])
        h_right = np.where(k == distinct - 1, values[-1] - values[k], values[right] - values[k])
    else:
        left, right = np.maximum(k - 1, 0), np.minimum(k + 1, n - 1)
        h_left, h_right = values[k] - values[left], values[right] - values[k]
    with np.errstate(invalid="ignore"):
        m_left = np.where(h_left > 0, grid[rows, left], np.inf)
        m_right = np.where(h_right > 0, grid[rows, right], np.inf)
    m = grid[rows, k]
    where = values[k].astype(float)
    dip = _dip(h_left, m_left, m, h_right, m_right)
    if not proc.closed and n >= 3:
        # an open end has one neighbour: the second difference of the first (last) three positions
        first, last = grid[:, 0] - 2 * grid[:, 1] + grid[:, 2], grid[:, -1] - 2 * grid[:, -2] + grid[:, -3]
        with np.errstate(invalid="ignore"):
            dip = np.where(k == 0, np.abs(first) / 8, np.where(k == n - 1, np.abs(last) / 8, dip))
        dip = np.where(np.isfinite(dip), dip, 0.0)
    active = np.flatnonzero(~out & (m <= REFINE_SAFETY * dip))
    refined, found = set(active.tolist()), 0
    held, params = sw.held()
    for _ in range(REFINE_LEVELS):
        if not active.size:
            break
        checkpoint()
        targets = np.concatenate([where[active] - h_left[active] / 2, where[active] + h_right[active] / 2])
        owner = np.concatenate([active, active])
        side = np.repeat([0, 1], active.size)
        keep = np.concatenate([h_left[active] > 0, h_right[active] > 0])
        targets, owner, side = targets[keep], owner[keep], side[keep]
        if proc.closed:                                   # a full turn: the positions wrap around
            targets = values[0] + np.mod(targets - values[0], period)
        targets = np.clip(targets, min(values[0], values[-1]), max(values[0], values[-1]))
        points, slot = np.unique(targets, return_inverse=True)
        at = sweep(model, sw.input, points, at=held, parameters=params)
        nominal = at.y[:, comps] / c.y_scale[comps]
        normal = None
        if proc.normal is not None:      # the path's unit normal there, from its exact tangent dP/dq
            normal = path_normal(np.array([s.dy_dq[comps, k_in] for s in sensitivity_along(at)]))
        new = np.full(targets.size, -np.inf)
        for g in range(0, len(points), STACK):
            part = range(g, min(g + STACK, len(points)))
            need = [np.flatnonzero(slot == j) for j in part]
            results = solve_stacked(c, [(Reference.of(at.solution(j)), X[:, owner[idx]]) for j, idx in zip(part, need)])
            for j, idx, res in zip(part, need, results):
                y = res.y[comps] / c.y_scale[comps][:, None]
                inside = _margin(proc, y, nominal[j], None if normal is None else normal[j])
                new[idx] = np.where(res.status == OK, inside, -np.inf)
                first = (kind[owner[idx]] == 0) & (res.status != OK)
                kind[owner[idx][first]] = res.status[first]
                between.update({int(i): (int(st), float(points[j])) for i, st in
                                zip(owner[idx][first], res.status[first])})
        m_new_left = np.full(samples, np.inf)
        m_new_right = np.full(samples, np.inf)
        m_new_left[owner[side == 0]] = new[side == 0]
        m_new_right[owner[side == 1]] = new[side == 1]
        a = active
        lo, hi, mid = m_new_left[a], m_new_right[a], m[a]
        gone = (np.minimum(lo, hi) < 0) | (kind[a] != 0)
        found += int(np.count_nonzero(gone & ~out[a]))
        out[a[gone]] = True
        # the best of the three with its neighbours at half the distance
        go_left, go_right = (lo < mid) & (lo <= hi), (hi < mid) & (hi < lo)
        hl, hr = h_left[a] / 2, h_right[a] / 2
        new_m = np.where(go_left, lo, np.where(go_right, hi, mid))
        new_ml = np.where(go_left, m_left[a], np.where(go_right, mid, lo))
        new_mr = np.where(go_left, mid, np.where(go_right, m_right[a], hi))
        new_hl = np.where(go_left, hl, np.where(go_right, hr, hl))
        new_hr = np.where(go_left, hl, np.where(go_right, hr, hr))
        where[a] = np.where(go_left, where[a] - hl, np.where(go_right, where[a] + hr, where[a]))
        m[a], m_left[a], m_right[a], h_left[a], h_right[a] = new_m, new_ml, new_mr, new_hl, new_hr
        dip_a = _dip(h_left[a], m_left[a], m[a], h_right[a], m_right[a])
        active = a[~out[a] & (m[a] <= REFINE_SAFETY * dip_a)]
        refined.update(active.tolist())
    return len(refined), found

