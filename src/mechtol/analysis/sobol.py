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
indices (Saltelli's first-order, Jansen's total estimator). A source is a toleranced parameter, or
a joint clearance or position zone with its two draws together (a group index).

The N rows are R independently scrambled Sobol sequences of N / R rows (randomised quasi-Monte
Carlo, L'Ecuyer 2018): the indices are the mean of the R replicates' and their intervals Student's
t over them, mean +- t_(R-1) sd / sqrt(R). A bootstrap over the rows, which treats them as
independent draws, would not do: the rows of one scrambled sequence are balanced, not independent,
and for a smooth output its intervals came out five to eight times wider than the spread of the
indices over seeds (tests/analysis/test_sobol.py checks width and coverage by repetition).
Rows where any solve failed are dropped (counted in ``failed``), keeping in every replicate the
same number of assembled rows, the largest power of two all of them have: the indices are then
those of the assembled population.

The indices assume independent sources: a model with correlated parameters is refused (their
Sobol indices would not add up to anything; Shapley effects would, and are not implemented).

scipy.stats (half a second of import) is imported when indices are asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MechtolError
from ..model.distributions import to_parameters
from ..model.model import Model
from ..solver.assembly import Solution, solution_of
from ..solver.batch import solve_many
from ..solver.sampling import seed_sequence
from ..tables import summarized
from .dlm import sensitivity

__all__ = ["SobolIndices", "sobol", "DISAGREEMENT"]

#: an output's first-order DLM contributions and its Sobol indices disagree when a source's
#: first-order or total index lies further than this from its DLM share (10 percentage points)
DISAGREEMENT = 0.10


@summarized
@dataclass(frozen=True)
class SobolIndices:
    """Sobol indices of outputs to sources (toleranced parameters, joints), declared units.

    Attributes
    ----------
    output_names, sources : tuple of str
    first, total : ndarray, shape (n_outputs, n_sources)
    first_ci, total_ci : ndarray, shape (n_outputs, n_sources, 2)
        The intervals at ``confidence``: Student's t over the ``replicates`` independently scrambled
        replicates.
    dlm : ndarray, shape (n_outputs, n_sources)
        The first-order DLM contribution of each source (a joint's: its block's); NaN for an output
        the first-order model gives no variance (``dlm_missing``), where a share is not defined.
    samples : int
        N, the rows the indices were estimated from (R replicates of a power of two each).
    evaluations : int
        Parameter sets solved, N_drawn (k + 2).
    failed : dict
        The failed solves, by kind; ``dropped`` the rows they cost.
    dropped : int
    seed : int
    confidence : float
    replicates : int
        R, the independently scrambled replicates the intervals are taken over.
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
    replicates: int = 8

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
          confidence: float = 0.95, replicates: int = 8) -> SobolIndices:
    """First-order and total Sobol indices of ``outputs`` (default: every output) about ``solution``.

    Parameters
    ----------
    samples : int
        N, a power of two: N (k + 2) solves for k sources.
    seed : int
        Seeds the Sobol sequences' scrambling.
    confidence : float
        Of the intervals.
    replicates : int
        R, a power of two: the N rows are R independently scrambled sequences of N / R rows (8 or
        more each), the intervals Student's t over them.

    Raises
    ------
    ArgumentError
        ``samples`` is not a power of two, or an unknown output.
    MechtolError
        Correlated parameters, nothing toleranced, or too few rows assembled.
    """
    from scipy import special
    from scipy import stats          # half a second of import, only when indices are asked for

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 8 \
            or samples & (samples - 1):
        raise ArgumentError(f"Sobol samples must be a power of two (8 or more), got {samples!r}")
    if isinstance(replicates, bool) or not isinstance(replicates, (int, np.integer)) or replicates < 2 \
            or replicates & (replicates - 1):
        raise ArgumentError(f"Sobol replicates must be a power of two (2 or more), got {replicates!r}")
    if samples // replicates < 8:
        raise ArgumentError(f"{samples} Sobol samples in {replicates} replicates leave {samples // replicates} "
                            "rows to each: at least 8 are needed (ask for more samples or fewer replicates)")
    if not 0 < confidence < 1:
        raise ArgumentError(f"confidence must lie between 0 and 1, got {confidence!r}")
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
    d, k, n, R = c.draws, len(groups), int(samples), int(replicates)
    per = n // R
    # R independent scramblings, their rows side by side: replicate r holds columns r per .. (r + 1) per
    units = [stats.qmc.Sobol(2 * d, scramble=True, rng=np.random.default_rng(s)).random(per).T
             for s in seed_sequence(seed).spawn(R)]
    AB = special.ndtri(np.clip(np.concatenate(units, axis=1), 2.0**-53, 1 - 2.0**-53))
    A, B = AB[:d], AB[d:]
    pages = [A, B]
    for _, rows in groups:
        page = A.copy()
        page[rows] = B[rows]
        pages.append(page)
    result = solve_many(ref, to_parameters(model, np.concatenate(pages, axis=1)))
    y = (result.y[idx] / c.y_scale[idx, None]).reshape(len(idx), k + 2, n)
    ok = result.ok.reshape(k + 2, n).all(axis=0)
    kept = [r * per + np.flatnonzero(ok[r * per:(r + 1) * per]) for r in range(R)]
    fewest = min(len(rows) for rows in kept)
    m = 2 ** int(math.floor(math.log2(fewest))) if fewest else 0
    if m < 8:
        raise MechtolError(f"only {fewest} of the {per} Sobol rows of a replicate assembled: too few for indices")

    def indices(rows):
        f_A, f_B, f_AB = y[:, 0, rows], y[:, 1, rows], np.moveaxis(y[:, 2:, rows], 1, 0)   # f_AB: (k, outputs, m)
        res = stats.sobol_indices(func={"f_A": f_A, "f_B": f_B, "f_AB": f_AB}, n=m)
        return np.reshape(res.first_order, (len(idx), k)), np.reshape(res.total_order, (len(idx), k))

    each = [indices(rows[:m]) for rows in kept]
    t = stats.t.ppf(0.5 + 0.5 * confidence, R - 1) / math.sqrt(R)

    def interval(values):
        mean, sd = values.mean(axis=0), values.std(axis=0, ddof=1)
        return mean, np.stack([mean - t * sd, mean + t * sd], axis=-1)

    first, first_ci = interval(np.array([f for f, _ in each]))
    total, total_ci = interval(np.array([tt for _, tt in each]))
    dlm = _dlm_shares(sensitivity(ref), c, groups, idx)
    failed = {kind: int(v) for kind, v in result.failed().items()}
    return SobolIndices(outputs, tuple(name for name, _ in groups), first, total, first_ci, total_ci, dlm, m * R,
                        n * (k + 2), failed, n - m * R, seed, confidence, R)
