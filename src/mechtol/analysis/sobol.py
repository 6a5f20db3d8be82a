"""Global sensitivity: Sobol indices through the nonlinear model.

The DLM's percent contributions (:attr:`mechtol.analysis.dlm.Sensitivity.contribution`) are first
order: exact for a linear model, misleading where an output curves across the tolerance range
(at a toggle, at a dwell, where a slope is zero at the nominal). Sobol indices split the variance
of the nonlinear output itself: the first-order index S_i is the share of Var(y) that the
source i explains alone, the total index S_Ti its share with every interaction it takes part in
(S_i <= S_Ti; sum S_i = 1 for an additive model, and S_i = S_Ti = the DLM contribution for a
linear one).

They are estimated as Saltelli et al. (2010) recommend: two matrices A, B of N draws each (a
scrambled Sobol sequence in the standard normal space of every draw, mapped through the
parameters' copula, :func:`mechtol.model.distributions.to_parameters`) and, for each source i, A with
source i's draws taken from B; the N (k + 2) parameter sets are solved in one batched call
(:func:`mechtol.solver.batch.solve_many`), and scipy.stats.sobol_indices turns the outputs into the
indices (Saltelli's first-order, Jansen's total estimator), their confidence intervals
bootstrapped (percentile, seeded) over the N rows. A source is a toleranced parameter, or a
joint clearance or position zone with its two draws together (a group index). Rows where any
solve failed are dropped (counted in ``failed``), keeping the first power of two of the rest:
the indices are then those of the assembled population.

The indices assume independent sources: a model with correlated parameters is refused (their
Sobol indices would not add up to anything; Shapley effects would, and are not implemented).

scipy.stats (half a second of import) is imported when indices are asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special

from ..errors import ArgumentError, MechtolError
from ..model.distributions import to_parameters
from ..model.model import Model
from ..solver.assembly import Solution, solution_of
from ..solver.batch import solve_many
from ..solver.sampling import seed_sequence
from .dlm import sensitivity

__all__ = ["SobolIndices", "sobol", "DISAGREEMENT"]

#: an output's first-order DLM contributions and its Sobol indices disagree when a source's
#: first-order or total index lies further than this from its DLM share (10 percentage points)
DISAGREEMENT = 0.10


@dataclass(frozen=True)
class SobolIndices:
    """Sobol indices of outputs to sources (toleranced parameters, joints), declared units.

    Attributes
    ----------
    output_names, sources : tuple of str
    first, total : ndarray, shape (n_outputs, n_sources)
    first_ci, total_ci : ndarray, shape (n_outputs, n_sources, 2)
        The bootstrap intervals at ``confidence``.
    dlm : ndarray, shape (n_outputs, n_sources)
        The first-order DLM contribution of each source (a joint's: its block's); NaN for an output
        the first-order model gives no variance (``dlm_missing``), where a share is not defined.
    samples : int
        N, the rows the indices were estimated from (a power of two).
    evaluations : int
        Parameter sets solved, N_drawn (k + 2).
    failed : dict
        The failed solves, by kind; ``dropped`` the rows they cost.
    dropped : int
    seed : int
    confidence : float
    """

    output_names: tuple
    sources: tuple
    first: np.ndarray
    total: np.ndarray
    first_ci: np.ndarray
    total_ci: np.ndarray
    dlm: np.ndarray
    samples: int
    evaluations: int
    failed: dict
    dropped: int
    seed: int
    confidence: float

    @property
    def disagreement(self) -> np.ndarray:
        """Per output, the largest distance of a source's first-order or total index from its DLM share
        (a missing share counts as none: the first-order model gives the output no variance at all)."""
        dlm = np.nan_to_num(self.dlm)
        return np.maximum(np.abs(self.first - dlm), np.abs(self.total - dlm)).max(axis=1)

    @property
    def dlm_missing(self) -> tuple[str, ...]:
        """The outputs without DLM shares: the first-order model gives them no variance."""
        return tuple(o for o, row in zip(self.output_names, self.dlm) if np.all(np.isnan(row)))

    @property
    def flagged(self) -> tuple[str, ...]:
        """The outputs whose DLM contributions are not to be trusted (:data:`DISAGREEMENT`)."""
        return tuple(o for o, d in zip(self.output_names, self.disagreement) if d > DISAGREEMENT)


def _groups(c) -> list[tuple[str, list[int]]]:
    """(source name, its rows in the standard normal draws): the toleranced parameters, then each
    block's two draws together."""
    groups = [(c.parameter_names[k], [row]) for row, k in enumerate(c.varied)]
    first = c.varied.size
    groups += [(b.name, [first + 2 * j, first + 2 * j + 1]) for j, b in enumerate(c.blocks)]
    return groups


def _dlm_shares(sens, c, groups, idx) -> np.ndarray:
    share = sens.contribution[idx]
    cols = {c.parameter_names[k]: [k] for k in c.varied} | {b.name: list(b.columns) for b in c.blocks}
    return np.stack([share[:, cols[name]].sum(axis=1) for name, _ in groups], axis=1)


def sobol(solution: Solution | Model, *, samples: int = 4096, seed: int = 0, outputs: Sequence[str] | None = None,
          confidence: float = 0.95, resamples: int = 500) -> SobolIndices:
    """First-order and total Sobol indices of ``outputs`` (default: every output) about ``solution``.

    Parameters
    ----------
    samples : int
        N, a power of two: N (k + 2) solves for k sources.
    seed : int
        Seeds the Sobol sequence's scrambling and the bootstrap.
    confidence : float
        Of the bootstrap intervals.
    resamples : int
        Bootstrap resamples.

    Raises
    ------
    ArgumentError
        ``samples`` is not a power of two, or an unknown output.
    MechtolError
        Correlated parameters, nothing toleranced, or too few rows assembled.
    """
    from scipy import stats          # half a second of import, only when indices are asked for

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 8 \
            or samples & (samples - 1):
        raise ArgumentError(f"Sobol samples must be a power of two (8 or more), got {samples!r}")
    ref = solution_of(solution)
    model, c = ref.model, ref.compiled
    if model.correlations:
        pairs = ", ".join(f"({a}, {b})" for a, b in model.correlations)
        raise MechtolError(f"Sobol indices assume independent parameters; {pairs} are correlated, so the indices "
                           "would not split the variance (Shapley effects would; mechtol does not compute them)")
    groups = _groups(c)
    if not groups:
        raise MechtolError("no parameter is toleranced: there is nothing to split the variance among")
    outputs = tuple(outputs) if outputs is not None else c.output_names
    idx = [c.index("outputs", o) for o in outputs]
    d, k, n = c.draws, len(groups), int(samples)
    engine = stats.qmc.Sobol(2 * d, scramble=True, rng=np.random.default_rng(seed_sequence(seed)))
    AB = special.ndtri(np.clip(engine.random(n).T, 2.0**-53, 1 - 2.0**-53))
    A, B = AB[:d], AB[d:]
    pages = [A, B]
    for _, rows in groups:
        page = A.copy()
        page[rows] = B[rows]
        pages.append(page)
    result = solve_many(ref, to_parameters(model, np.concatenate(pages, axis=1)))
    y = (result.y[idx] / c.y_scale[idx, None]).reshape(len(idx), k + 2, n)
    ok = result.ok.reshape(k + 2, n).all(axis=0)
    keep = np.flatnonzero(ok)
    m = 2 ** int(math.floor(math.log2(len(keep)))) if len(keep) else 0
    if m < 8:
        raise MechtolError(f"only {len(keep)} of {n} Sobol rows assembled: too few for indices")
    keep = keep[:m]
    f_A, f_B = y[:, 0, keep], y[:, 1, keep]
    f_AB = np.moveaxis(y[:, 2:, :][:, :, keep], 1, 0)           # (k, outputs, m)

    def indices(rows):
        res = stats.sobol_indices(func={"f_A": f_A[:, rows], "f_B": f_B[:, rows], "f_AB": f_AB[..., rows]}, n=m)
        return (np.reshape(res.first_order, (len(idx), k)), np.reshape(res.total_order, (len(idx), k)))

    first, total = indices(slice(None))
    boot = stats.bootstrap((np.arange(m),), lambda r: np.concatenate([a.ravel() for a in indices(r)]),
                           n_resamples=resamples, confidence_level=confidence, method="percentile",
                           vectorized=False, rng=np.random.default_rng(seed_sequence((seed, 1))))
    lo, hi = (v.reshape(2, len(idx), k) for v in (boot.confidence_interval.low, boot.confidence_interval.high))
    dlm = _dlm_shares(sensitivity(ref), c, groups, idx)
    failed = {kind: int(v) for kind, v in result.failed().items()}
    return SobolIndices(outputs, tuple(name for name, _ in groups), first, total, np.stack([lo[0], hi[0]], axis=-1),
                        np.stack([lo[1], hi[1]], axis=-1), dlm, m, n * (k + 2), failed, n - m, seed, confidence)
