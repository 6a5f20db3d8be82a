"""Error bands over a motion cycle (thesis Figure 4.4).

Along a sweep of the driving input, the n-sigma maximum normal (perpendicular)
error of a point's path is, at each position, the largest distance of the
n-sigma ellipse of the bivariate normal model from the path's tangent line,
n sqrt(u^T V u) for the unit normal u of the path (equations 4.26-4.27). The
DLM gives it at every position from one batched linearization; a Monte Carlo
check at chosen positions measures the same quantity from the spread of the
nonlinear solutions along u.

Both take what they analyse: :func:`error_band` a :class:`~mechtol.solver.assembly.Sweep`,
:func:`check_band` the band it checks.

Examples
--------
>>> import mechtol
>>> model = mechtol.load("problems/fourbar_fig41.toml")        # doctest: +SKIP
>>> band = error_band(mechtol.sweep(model, "theta6"))          # doctest: +SKIP
>>> band.normal_error.max()                                    # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MechtolError
from ..model.model import Model
from ..solver.assembly import Sweep, model_of, rebind, sweep_of
from ..tables import summarized
from .dlm import sensitivity_along
from .ellipse import Ellipse, path_normal
from .ellipsoid import normal_plane, normal_spread
from .montecarlo import monte_carlo_along

__all__ = ["Band", "error_band", "BandCheck", "check_band"]


@summarized
@dataclass(frozen=True)
class Band:
    """The DLM error band of a point along a sweep (thesis Figure 4.4), in declared units.

    What :func:`error_band` returns: at each of the N positions of the sweep, the nominal point,
    the unit tangent and normal of its path, the DLM covariance of the point and the n-sigma
    maximum normal error n sqrt(u^T V u), with the DLM worst case along the same normal beside
    it. A band of one scalar output (a speed, an acceleration) is that output's own n-sigma
    band: ``tangent`` is then the sign of its rate along the sweep, ``normal`` is 1 and
    ``normal_error`` is n sigma. Below, k is the number of outputs (2 for a planar point, 3
    for a spatial one, 1 for a scalar output).

    Parameters
    ----------
    input : str
        The swept input.
    values : ndarray, shape (N,)
        The input at each position, in its declared unit (e.g. deg).
    outputs : tuple of str
        The point's two (planar) or three (spatial) outputs, e.g. ``("P.x", "P.y")``, or one
        scalar output.
    n : float
        The sigma level.
    path : ndarray, shape (N, k)
        The nominal point at each position, in the outputs' declared unit.
    tangent : ndarray, shape (N, k)
        Unit tangent of the path (the direction of dP/dq); NaN where the point stops.
    normal : ndarray, shape (N, k)
        Unit normal u of the path (:func:`~mechtol.analysis.ellipse.path_normal`: the tangent
        turned a quarter turn anticlockwise); of a spatial path, the direction of the normal
        plane the error is largest along (:func:`~mechtol.analysis.ellipsoid.normal_spread`).
        NaN where the point stops.
    covariance : ndarray, shape (N, k, k)
        The DLM covariance V = S Sigma_X S^T of the outputs at each position (thesis eqs.
        (4.19)-(4.20)), in their unit squared.
    normal_error : ndarray, shape (N,)
        n-sigma maximum normal error at each position, n sqrt(u^T V u), in the outputs' unit;
        NaN where the point stops.
    sweep : Sweep
        The positions the band was computed at (:func:`mechtol.sweep`).
    worst_case_normal : ndarray, shape (N,), optional
        The DLM worst case of the deviation along the normal at each position,
        ``sum_j |u^T S_j| tol_j`` plus ``c_max ||u^T S_k||`` for each joint clearance or zone: with
        clearances, the "mobility band" of Garrett and Hall (1969). Of a spatial path, the
        largest over directions of the normal plane (1 degree apart). Outputs' unit; NaN where
        the point stops. Default None.
    stopped : tuple of float, default ()
        The input values (declared unit) where the point stops: its speed along the sweep is
        below :data:`STOPPED` times its largest, its path has no normal there, and the band
        is NaN (not drawn) at them.

    Notes
    -----
    Wittwer 2001, Section 4.4.1: the largest distance of the n-sigma ellipse from the path's
    tangent line, found there on the ellipse in its principal frame (eqs. (4.26)-(4.27)), equals
    n sqrt(u^T V u) for the unit normal u of the path; Figure 4.4 (Section 4.4.2) draws it over
    a crank cycle. :meth:`ellipse` gives the position's :class:`~mechtol.analysis.ellipse.Ellipse`,
    whose ``max_normal_error`` computes it the thesis' way.

    Examples
    --------
    A crank pin P = (x0, y0) + r (cos theta, sin theta) whose pivot and radius are toleranced
    (+-0.3, sigma 0.1 each): its error along the path normal (the radius) is
    -(cos theta dx0 + sin theta dy0 + dr), of variance (cos^2 + sin^2) 0.01 + 0.01 = 0.02 at
    every position, so the 3-sigma normal error is 3 sqrt(0.02) all round:

    >>> import mechtol
    >>> m = mechtol.Model("crank pin on a loose pivot")
    >>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3)
    >>> _ = m.parameter("r", 10.0, tol=0.3)
    >>> _ = m.input("theta", 0, unit="deg", sweep=(0, 330, 12))
    >>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    >>> band = mechtol.error_band(mechtol.sweep(m))
    >>> band.input, band.values[:3].tolist(), band.outputs, band.path.shape, band.covariance.shape
    ('theta', [0.0, 30.0, 60.0], ('P.x', 'P.y'), (12, 2), (12, 2, 2))
    >>> band.tangent[0].round(12).tolist(), band.normal[0].round(12).tolist()   # at theta = 0
    ([0.0, 1.0], [-1.0, 0.0])
    >>> round(float(band.normal_error[2]), 6) == round(3 * 0.02 ** 0.5, 6)
    True

    The thesis' construction on the position's ellipse gives the same distance:

    >>> d, _ = band.ellipse(2).max_normal_error(band.tangent[2], band.n)
    >>> round(d, 6) == round(float(band.normal_error[2]), 6)
    True
    """

    input: str
    values: np.ndarray
    outputs: tuple
    n: float
    path: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    covariance: np.ndarray
    normal_error: np.ndarray
    sweep: Sweep
    worst_case_normal: np.ndarray | None = None
    #: the input values where the point stops (its speed along the sweep passes through zero): its
    #: path has no normal there, and the band is NaN (not drawn) at them
    stopped: tuple = ()

    def ellipse(self, k: int) -> Ellipse:
        """The bivariate normal model of a planar point at position ``k`` (an index into
        ``values``): its nominal position and DLM covariance
        (:class:`~mechtol.analysis.ellipse.Ellipse`)."""
        return Ellipse(self.path[k], self.covariance[k], self.outputs)


def error_band(positions: Sweep | Model, input: str | None = None, *, outputs: Sequence[str] | None = None,
               n: float = 3.0, values: Sequence[float] | None = None, at: Mapping[str, float] | None = None,
               sweep: Sweep | None = None) -> Band:
    """The n-sigma maximum normal error of a point at every position of a sweep.

    At each position the DLM gives the covariance V of the point (one batched linearization
    of the whole sweep, :func:`~mechtol.analysis.dlm.sensitivity_along`) and the unit normal u
    of its path (from the tangent dP/dq along the swept input); the band is the largest
    distance of the n-sigma ellipse from the path's tangent line, n sqrt(u^T V u). Beside it
    comes the DLM worst case of the deviation along u. A spatial point's band is taken along
    the direction of its path's normal plane in which its spread is largest; a scalar output's
    is its own n-sigma band. Where the point stops (its speed along the sweep falls below
    :data:`STOPPED` times its largest) its path has no normal: the band is NaN there and the
    result's ``stopped`` names those input values.

    Parameters
    ----------
    positions : Sweep or Model
        The positions (:func:`mechtol.sweep`). The first API's ``error_band(model, input,
        values=..., at=...)`` sweeps the model here, and ``error_band(model, sweep=...)``
        takes that sweep (:func:`mechtol.solver.assembly.sweep_of`).
    input : str, optional
        With a Model only: the input to sweep; default the one input that declares a sweep.
    outputs : sequence of str, optional
        The point: its two outputs (planar, e.g. ``("P.x", "P.y")``) or three (spatial), or one
        scalar output; default the first vector output.
    n : float, default 3.0
        Sigma level (3 in the thesis).
    values : sequence of float, optional
        With a Model only: the input values to visit, in the input's declared unit (e.g. deg);
        default its declared sweep.
    at : mapping of str to float, optional
        With a Model only: the other inputs' values, in their declared units.
    sweep : Sweep, optional
        The first API's ``error_band(model, sweep=...)``: the positions, solved already.

    Returns
    -------
    band : Band
        ``values`` the input at each position, ``path`` the nominal point, ``tangent`` and
        ``normal`` its path's unit vectors, ``covariance`` the DLM covariance V,
        ``normal_error`` n sqrt(u^T V u) and ``worst_case_normal`` the DLM worst case along u
        (the outputs' declared unit), ``stopped`` where the point stops.

    Raises
    ------
    MechtolError
        ``outputs`` is not given and the problem has no vector output (a point); or the point
        does not move anywhere on the sweep.
    ArgumentError
        ``outputs`` names other than one, two or three outputs; ``input``, ``values`` or ``at``
        with a Sweep; ``sweep`` with a Sweep, or with ``input``, ``values`` or ``at``;
        ``positions`` neither a Sweep nor a Model.
    ProblemError
        A name in ``outputs`` that is not an output; with a Model, no input to sweep or sweep
        values that are not a strictly monotone list of finite numbers.
    AssemblyError
        With a Model: the mechanism cannot reach a swept value (:func:`mechtol.sweep`).
    SingularError
        A position is a toggle (dh/dU singular): it has no sensitivities.

    Notes
    -----
    Wittwer 2001, Section 4.4.1, eqs. (4.26)-(4.27): the point of the n-sigma ellipse whose
    tangent is parallel to the path is the farthest from the path line, at the distance
    n sqrt(u^T V u); Figure 4.4 (Section 4.4.2) draws the 3-sigma band over a crank cycle,
    from the DLM alone. :func:`check_band` measures the same quantity by Monte Carlo.

    Examples
    --------
    A crank pin P = (x0, y0) + r (cos theta, sin theta) on a pivot toleranced +-0.3 in x and y
    (sigma 0.1): its deviation along the path normal (the radius) has sigma 0.1 in every
    direction, so the 3-sigma band is 0.3 all round, and its worst case is
    ``0.3 (|cos theta| + |sin theta|)``:

    >>> import math
    >>> import mechtol
    >>> m = mechtol.Model("crank pin on a loose pivot")
    >>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3)
    >>> _ = m.parameter("r", 10.0)
    >>> _ = m.input("theta", 0, unit="deg", sweep=(0, 330, 12))
    >>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    >>> band = mechtol.error_band(mechtol.sweep(m), n=3)
    >>> band.values[:4].tolist(), set(band.normal_error.round(9).tolist())
    ([0.0, 30.0, 60.0, 90.0], {0.3})
    >>> c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    >>> round(float(band.worst_case_normal[1]), 9) == round(0.3 * (c + s), 9)
    True
    """
    model = model_of(positions)
    if outputs is None and model.point is None:      # before anything is swept
        raise MechtolError("the problem has no vector output (a point) to draw an error band for")
    outputs = model.default_outputs(outputs)
    if len(outputs) not in (1, 2, 3):
        raise ArgumentError("an error band needs a point, two outputs (planar) or three (spatial), or one "
                            "scalar output")
    if sweep is not None:                            # the first API: error_band(model, sweep=...)
        if isinstance(positions, Sweep) or input is not None or values is not None or at is not None:
            raise ArgumentError("sweep= gives the positions already: give it with a Model alone, or pass the "
                                "Sweep as the first argument")
        sw = sweep_of(sweep)
    else:
        sw = sweep_of(positions, input, values, at=at)
    sens = sensitivity_along(sw)
    c = sw.model.compiled
    idx = [c.index("outputs", o) for o in outputs]
    k_in = c.input_names.index(sw.input)
    path = np.stack([sw.output(o) for o in outputs], axis=1)
    tangent = np.array([s.dy_dq[idx, k_in] for s in sens])
    V = np.array([s.covariance[np.ix_(idx, idx)] for s in sens])
    if len(outputs) == 1:        # a scalar output (a speed, an acceleration): its own n-sigma band
        worst = np.array([s.worst_case[idx[0]] for s in sens])
        return Band(sw.input, sw.values, outputs, float(n), path, np.sign(tangent) + (tangent == 0),
                    np.ones((len(sw.values), 1)), V, n * np.sqrt(V[:, 0, 0]), sw, worst)
    # where the point stops (its speed along the sweep passes through zero) its path has no normal:
    # the band is not drawn there, and says so (``stopped``), rather than spike
    speed = np.linalg.norm(tangent, axis=1)
    fine = np.isfinite(speed).all() and speed.max() > 0
    stopped = ~(speed > STOPPED * speed.max()) if fine else np.ones(len(speed), bool)
    if stopped.all():
        raise MechtolError(f"the point does not move at {sw.input} = {sw.values[0]:g}: no path direction")
    moving = np.where(stopped[:, None], np.nanmax(np.abs(tangent), axis=0) + 1.0, tangent)   # any direction: discarded
    if len(outputs) == 2:
        u = path_normal(moving)
    else:          # a spatial path: the direction of largest spread in the plane normal to it
        u = np.array([normal_spread(t, Vk)[1] for t, Vk in zip(moving, V)])
    tangent = moving / np.linalg.norm(moving, axis=1)[:, None]
    normal_error = n * np.sqrt(np.maximum(np.einsum("ki,kij,kj->k", u, V, u), 0.0))   # round-off below 0
    if len(outputs) == 2:
        worst = np.array([s.worst_case_of(uk @ s.S[idx]) for s, uk in zip(sens, u)])
    else:
        worst = np.array([_worst_in_plane(s, s.S[idx], t) for s, t in zip(sens, tangent)])
    normal_error[stopped], worst[stopped], u[stopped], tangent[stopped] = np.nan, np.nan, np.nan, np.nan
    return Band(sw.input, sw.values, outputs, float(n), path, tangent, u, V, normal_error, sw, worst,
                tuple(float(v) for v in sw.values[stopped]))


#: a point whose speed along the sweep is below this fraction of its largest has stopped there
STOPPED = 1e-8


#: directions of the normal plane a spatial band's worst case is taken over (1 degree apart
#: over a half turn: the largest falls short of the true maximum by at most 1 - cos 0.5 deg, 4e-5)
PLANE_DIRECTIONS = 180


def _worst_in_plane(sens, S_point, tangent) -> float:
    """The largest DLM worst case of the deviation along any direction of the plane normal to
    the tangent (on a grid of :data:`PLANE_DIRECTIONS`)."""
    N = normal_plane(tangent)
    angles = np.pi * np.arange(PLANE_DIRECTIONS) / PLANE_DIRECTIONS
    return max(sens.worst_case_of((N @ [np.cos(a), np.sin(a)]) @ S_point) for a in angles)


@summarized
@dataclass(frozen=True)
class BandCheck:
    """Monte Carlo check of a band at some positions (what :func:`check_band` returns).

    ``normal_error`` is n times the standard deviation of the nonlinear
    solutions' deviation along the path normal; ``standard_error`` its
    standard error (sigma / sqrt(2 (N - 1)) for a standard deviation).

    Parameters
    ----------
    positions : ndarray of int, shape (m,)
        The positions checked: indices into the band's ``values``.
    values : ndarray, shape (m,)
        The input at those positions, in its declared unit (e.g. deg).
    normal_error : ndarray, shape (m,)
        n times the standard deviation of the solved samples' deviation along the band's path
        normal at each position (of a spatial point, the largest in its normal plane; of a
        scalar output, n times its standard deviation), in the outputs' declared unit: the
        Monte Carlo counterpart of the band's ``normal_error`` there.
    standard_error : ndarray, shape (m,)
        The standard error of each ``normal_error``, normal_error / sqrt(2 (N - 1)) with N
        the samples solved there (outputs' unit).
    samples : int
        Samples drawn at each position.
    failed : list of dict
        For each position, the samples that failed by kind (``not_converged``,
        ``branch_jump``, ``no_assembly``).

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("crank pin on a loose pivot")
    >>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3)
    >>> _ = m.parameter("r", 10.0)
    >>> _ = m.input("theta", 0, unit="deg", sweep=(0, 330, 12))
    >>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    >>> band = mechtol.error_band(mechtol.sweep(m))
    >>> chk = mechtol.check_band(band, [0, 3], samples=5000, seed=1)
    >>> chk.positions.tolist(), chk.values.tolist(), chk.samples, chk.failed[0]["no_assembly"]
    ([0, 3], [0.0, 90.0], 5000, 0)
    >>> chk.standard_error.round(4).tolist()        # 0.3 / sqrt(2 x 4999)
    [0.003, 0.003]
    """

    positions: np.ndarray
    values: np.ndarray
    normal_error: np.ndarray
    standard_error: np.ndarray
    samples: int
    failed: list


def check_band(band: Band, *args, positions: Sequence[int] | None = None, samples: int = 20_000,
               seed: int = 0, model: Model | None = None, runs: Sequence | None = None,
               **mc_options) -> BandCheck:
    """Monte Carlo check of a band at chosen positions, through the nonlinear equations.

    ``check_band(band, positions)``: at each chosen position (indices into the band) ``samples``
    parameter sets are solved with the full nonlinear equations, and the standard deviation of
    their deviation along the band's own path normal, times the band's sigma level, is set
    beside the DLM's ``normal_error`` there. Every position solves the same parameter sets (the
    same builds through the cycle), seeded ``seed``. All positions are solved in the same batched calls
    (:func:`mechtol.analysis.montecarlo.monte_carlo_along`; ``mc_options``: backend, progress ...).
    The first API's ``check_band(model, band, positions)`` is accepted too: then the model's tolerances
    are checked at the band's positions.

    Parameters
    ----------
    band : Band
        The band to check (:func:`error_band`).
    *args
        ``positions``, given by position: ``check_band(band, positions)`` (or the first API's
        ``check_band(model, band, positions)``).
    positions : sequence of int
        The positions to check: indices into ``band.values`` (not input values).
    samples : int, default 20_000
        Parameter sets drawn at each position.
    seed : int, default 0
        The same seed gives the same numbers.
    model : Model, optional
        A model with the band's parameters, inputs and unknowns (a copy with other tolerances,
        say) whose tolerances are checked at the band's positions; default the band's own.
    runs : sequence of MonteCarlo, optional
        The Monte Carlo already run at ``positions`` with these ``samples`` and ``seed`` (the
        ``runs`` of :func:`mechtol.lockup` with ``monte_carlo_at=positions``): used, not solved again.
    **mc_options
        Passed on to :func:`~mechtol.analysis.montecarlo.monte_carlo_along`: ``levels``,
        ``retry``, ``progress``, ``backend``, ``scheduler``, ``sampling`` ...

    Returns
    -------
    check : BandCheck
        ``normal_error`` the Monte Carlo n-sigma normal error at each position (outputs' declared
        unit) with its ``standard_error``, ``values`` the input there, ``failed`` the samples
        that did not assemble, by kind.

    Raises
    ------
    ArgumentError
        The arguments are not a band and its positions; ``samples`` is not a positive integer;
        an unknown ``sampling`` design; ``model`` names other parameters, inputs or unknowns
        than the band's; ``runs`` that are not of ``positions``, ``samples`` and ``seed``, or given
        with ``model``.

    Notes
    -----
    The comparison of Wittwer 2001, Section 4.4.2 (DLM against Monte Carlo through the
    nonlinear equations), made at the positions of the Figure 4.4 band.

    Examples
    --------
    The crank pin of :func:`error_band` (pivot toleranced +-0.3 in x and y): the DLM band is
    0.3 everywhere, and, the pin being linear in the pivot, Monte Carlo agrees within its
    standard error:

    >>> import numpy as np
    >>> import mechtol
    >>> m = mechtol.Model("crank pin on a loose pivot")
    >>> _ = m.parameter("x0", 0.0, tol=0.3); _ = m.parameter("y0", 0.0, tol=0.3)
    >>> _ = m.parameter("r", 10.0)
    >>> _ = m.input("theta", 0, unit="deg", sweep=(0, 330, 12))
    >>> _ = m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    >>> band = mechtol.error_band(mechtol.sweep(m))
    >>> chk = mechtol.check_band(band, [0, 3], samples=5000, seed=1)
    >>> chk.values.tolist(), bool(np.all(np.abs(chk.normal_error - 0.3) < 3 * chk.standard_error))
    ([0.0, 90.0], True)
    """
    if isinstance(band, Model):             # check_band(model, band, positions): the first API's order
        if model is not None or not args:
            raise ArgumentError("check_band(band, positions): the band to check, then its positions")
        model, band, args = band, args[0], args[1:]
    if len(args) > 1 or (args and positions is not None):
        raise ArgumentError("check_band(band, positions): the band to check, then its positions")
    positions = args[0] if args else positions
    if not isinstance(band, Band) or positions is None:
        raise ArgumentError("check_band(band, positions): the band to check, then its positions")
    positions = np.asarray(positions, dtype=int)
    cycle = band.sweep if model is None else rebind(band.sweep, model)
    idx = [cycle.model.compiled.index("outputs", o) for o in band.outputs]
    if runs is not None:
        runs = list(runs)
        if model is not None or len(runs) != len(positions) \
                or any(mc.samples != samples or mc.seed != seed for mc in runs):
            raise ArgumentError(f"check_band: runs must be the Monte Carlo at the {len(positions)} positions "
                                f"with samples={samples} and seed={seed!r} (lockup's monte_carlo_at), of the "
                                "band's own model")
    else:       # every position's samples in the same batched calls (and, on Dask, spread over the workers)
        runs = monte_carlo_along(cycle, positions, samples=samples, seed=seed, ellipse_outputs=band.outputs,
                                 **mc_options)
    errors, stderr = [], []
    for k, mc in zip(positions, runs):
        C = mc.covariance[np.ix_(idx, idx)]
        if len(idx) == 1:
            sd = float(np.sqrt(C[0, 0]))
        elif len(idx) == 2:
            u = band.normal[k]
            sd = float(np.sqrt(u @ C @ u))    # the spread along the normal
        else:                                 # the largest spread in the normal plane
            sd = normal_spread(band.tangent[k], C)[0]
        errors.append(band.n * sd)
        stderr.append(band.n * sd / np.sqrt(2.0 * (mc.solved - 1)))
    return BandCheck(positions, band.values[positions], np.array(errors), np.array(stderr), samples,
                     [mc.failed for mc in runs])
