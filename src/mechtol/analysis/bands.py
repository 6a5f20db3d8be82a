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
from .dlm import sensitivity_along
from .ellipse import Ellipse, path_normal
from .ellipsoid import normal_plane, normal_spread
from .montecarlo import monte_carlo_along

__all__ = ["Band", "error_band", "BandCheck", "check_band"]


@dataclass(frozen=True)
class Band:
    """The DLM error band of a point along a sweep, declared units.

    Attributes
    ----------
    input : str
    values : ndarray (n,)
        The input at each position.
    outputs : (str, str)
        The point's two outputs.
    n : float
        The sigma level.
    path : ndarray (n, 2)
        The nominal point.
    tangent : ndarray (n, 2) or (n, 3)
        Unit tangent of the path (direction of dP/dq).
    normal : ndarray (n, 2) or (n, 3)
        Unit normal of the path (:func:`~mechtol.analysis.ellipse.path_normal`); of a spatial path, the
        direction of the normal plane the error is largest along
        (:func:`~mechtol.analysis.ellipsoid.normal_spread`).
    covariance : ndarray (n, 2, 2) or (n, 3, 3)
    normal_error : ndarray (n,)
        n-sigma maximum normal error at each position.
    sweep : Sweep
    worst_case_normal : ndarray (n,)
        The DLM worst case of the deviation along the normal at each position,
        sum_j |u^T S_j| tol_j plus c_max ||u^T S_k|| for each joint clearance or zone: with
        clearances, the "mobility band" of Garrett and Hall (1969).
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
        return Ellipse(self.path[k], self.covariance[k], self.outputs)


def error_band(positions: Sweep | Model, input: str | None = None, *, outputs: Sequence[str] | None = None,
               n: float = 3.0, values: Sequence[float] | None = None, at: Mapping[str, float] | None = None,
               sweep: Sweep | None = None) -> Band:
    """The n-sigma maximum normal error of a point at every position of a sweep.

    Parameters
    ----------
    positions : Sweep
        The positions (:func:`mechtol.sweep`). The first API's ``error_band(model, input,
        values=..., at=...)`` sweeps the model here, and ``error_band(model, sweep=...)``
        takes that sweep (:func:`mechtol.solver.assembly.sweep_of`).
    outputs : (str, str), optional
        The point; default: the first vector output.
    n : float
        Sigma level (3 in the thesis).
    """
    model = model_of(positions)
    if outputs is None and model.point is None:      # before anything is swept
        raise MechtolError("the problem has no vector output (a point) to draw an error band for")
    outputs = model.default_outputs(outputs)
    if len(outputs) not in (1, 2, 3):
        raise ArgumentError("an error band needs a point, two outputs (planar) or three (spatial), or one "
                            "scalar output")
    if sweep is not None:                            # the first API: error_band(model, sweep=...)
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


@dataclass(frozen=True)
class BandCheck:
    """Monte Carlo check of a band at some positions.

    ``normal_error`` is n times the standard deviation of the nonlinear
    solutions' deviation along the path normal; ``standard_error`` its
    standard error (sigma / sqrt(2 (N - 1)) for a standard deviation).
    """

    positions: np.ndarray
    values: np.ndarray
    normal_error: np.ndarray
    standard_error: np.ndarray
    samples: int
    failed: list


def check_band(band: Band, *args, positions: Sequence[int] | None = None, samples: int = 20_000,
               seed: int = 0, model: Model | None = None, **mc_options) -> BandCheck:
    """Monte Carlo at the chosen positions (indices into the band); position j is seeded (seed, j).

    ``check_band(band, positions)``. All positions are solved in the same batched calls
    (:func:`mechtol.analysis.montecarlo.monte_carlo_along`; ``mc_options``: backend, progress ...).
    The first API's ``check_band(model, band, positions)`` is accepted too: then the model's tolerances
    are checked at the band's positions.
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
    # every position's samples in the same batched calls (and, on Dask, spread over the workers)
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
