"""Monte Carlo through the nonlinear equations (thesis Section 4.4.2).

Sets of parameters are drawn from their distributions, and every set is
assembled with the full nonlinear equations (:func:`mechtol.solver.batch.solve_many`:
batched Newton, every column checked, failures retried by continuation). A
sample that cannot be assembled, does not converge or lands on another branch
is counted by kind in ``failed``; it is never dropped silently and never
returned as a number.

Sampling is reproducible and independent of how the work is split: the
samples are drawn in fixed blocks of :data:`BLOCK`, block b from its own
generator ``SeedSequence(seed).spawn(...)[b]``.

Distributions and correlation: see :mod:`mechtol.model.distributions` (a Gaussian
copula: correlated standard normals mapped through each marginal).

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("stack")
>>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
>>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
>>> mc = monte_carlo(mechtol.solve(m), samples=20000, seed=1)
>>> mc.failed["no_assembly"], bool(abs(mc.std[0] - (2 * 0.1**2) ** 0.5) < 0.003)
(0, True)
"""

from __future__ import annotations

import concurrent.futures
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ArgumentError, checkpoint
from ..model.distributions import Estimate, to_parameters, wilson
from ..model.model import Model
from ..solver import dask_backend
from ..solver.assembly import Solution, Sweep, solution_of
from ..solver.batch import OK, Reference, solve_stacked
from ..solver.kernels import compiler, histogram
from ..solver.sampling import check_design, seed_sequence, standard_normals
from ..tables import html_table, summarized
from .dlm import sensitivity
from .ellipse import contour_yield

__all__ = ["MonteCarlo", "monte_carlo", "monte_carlo_along", "sample", "BLOCK", "FAILURE_WARNING", "STACK", "solve_grid"]

logger = logging.getLogger(__name__)

#: samples are drawn in blocks of this size, each from its own spawned generator
BLOCK = 8192
#: a run in which more than this fraction of samples fails says so in a warning
FAILURE_WARNING = 0.01


def _check_samples(samples):
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ArgumentError(f"samples must be a positive integer, got {samples!r}")


def _blocks(samples: int, seed) -> list:
    """The spawned seed of each block of :data:`BLOCK` samples."""
    return seed_sequence(seed).spawn(-(-samples // BLOCK))


def _normals_block(model, seq, n: int, design: str = "random") -> np.ndarray | None:
    """One block's standard normals (draws x n), n <= BLOCK; None for a model with nothing to draw.

    A block always draws BLOCK standard normals per parameter, in the sampling ``design``
    (:mod:`mechtol.solver.sampling`): sample k never depends on how many samples were asked for, nor
    on how the work is split.
    """
    c = model.compiled
    if not c.draws:
        return None
    # one parameter's BLOCK normals after another (a joint's two after the parameters'): row by row
    return standard_normals(design, seq, c.draws, BLOCK)[:, :n]


def _parameters(model, u, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """The parameter sets (n_parameters x n, internal units) of a block's normals u (into ``out``)."""
    if u is None:
        X = np.empty((model.compiled.nominal.size, n), order="F") if out is None else out
        X[:] = model.compiled.nominal[:, None]
        return X
    return to_parameters(model, u, out)


def _sample_block(model, seq, n: int, design: str = "random") -> np.ndarray:
    """One block's parameter sets (n_parameters x n, internal units), n <= BLOCK."""
    return _parameters(model, _normals_block(model, seq, n, design), n)


def sample(model: Model, samples: int, seed: int | tuple[int, ...], sampling: str = "random") -> np.ndarray:
    """Parameter sets (n_parameters x samples, internal units); exact parameters at their means.

    ``seed`` is an integer or a tuple of integers (a run's seed and a position's index,
    say): anything :class:`numpy.random.SeedSequence` takes as entropy. Standard
    normals are drawn parameter by parameter in blocks of :data:`BLOCK`, correlated by
    the Cholesky factor of the correlation matrix and mapped through each marginal
    (:func:`mechtol.model.distributions.to_parameter`); ``sampling`` is the design they are drawn in
    (:mod:`mechtol.solver.sampling`: random, lhs, qmc).
    """
    _check_samples(samples)
    seqs = _blocks(samples, seed)
    return np.concatenate([_sample_block(model, q, min(BLOCK, samples - b * BLOCK), check_design(sampling)) for b, q in enumerate(seqs)],
                          axis=1)


@summarized
@dataclass(frozen=True)
class MonteCarlo:
    """A Monte Carlo run at one position: statistics of the outputs, in declared units.

    What :func:`monte_carlo` returns: the parameter sets drawn, how many assembled and how
    the others failed, and the running statistics of the solved samples (mean, covariance,
    moment ratios, histograms, contour counts), merged block by block. Every statistic is
    of the solved samples only; a failed sample is counted in ``failed``, never used as a
    number.

    Parameters
    ----------
    samples : int
        Parameter sets drawn.
    solved : int
        Sets assembled (on the nominal branch).
    failed : dict of str to int
        Sets that failed, by kind (``not_converged``, ``branch_jump``, ``no_assembly``).
    recovered : dict of str to int
        Sets that batched Newton missed but continuation from the nominal design
        reached, by their first-pass kind (``not_converged``, ``branch_jump``).
    output_names : tuple of str
        Every output of the model: the order of ``nominal``, ``mean`` and the other arrays.
    nominal : ndarray
        Outputs of the nominal design (n_outputs,), in each output's declared unit.
    mean : ndarray
        Mean of the solved samples (n_outputs,), declared units; NaN when none solved.
    std : ndarray
        Standard deviation of the solved samples (n_outputs,), declared units, with n - 1 in
        the denominator; NaN when fewer than two solved.
    covariance : ndarray
        Sample covariance of the outputs (n_outputs x n_outputs), declared units squared.
    inside : dict of float to Estimate
        n -> (estimate, low, high), a :class:`~mechtol.model.distributions.Estimate`: the fraction
        of the solved samples inside the n-sigma contour of the DLM model of ``ellipse_outputs``,
        with its 95 % Wilson interval (``.interval``; NaN where the DLM covariance of those outputs
        is singular).
    expected : dict of float to float
        n -> the probability the linear model predicts for that contour
        (chi-square with as many degrees of freedom as ``ellipse_outputs``).
    ellipse_outputs : tuple of str
        The outputs whose joint DLM model defines the contours.
    seed : int or tuple of int
        The seed the samples were drawn from.
    values : ndarray or None
        The solved samples' outputs (solved x n_outputs, declared units), when asked for
        (``keep_samples``); default None.
    histograms : dict
        output -> (edges, counts) over nominal -+ 6 first-order sigmas (121 edges, kept in
        constant memory); an output whose first-order sigma is 0 has none. Default empty.
    no_assembly : dict or None
        Where the samples that cannot be assembled lie (None when every one assembled):
        ``samples``; ``reached``, the fraction of the way from the nominal design to the
        sample's own where continuation could go no further (mean, min, max); and per
        toleranced parameter the failed samples' standardised deviation z = (X - mean)/sigma
        (``mean_z``, ``sd_z``) and its value where they stopped (``mean_z_reached``): which
        parameters push the mechanism out of assembly, and where its boundary lies.
    skewness : ndarray or None
        Of each output's solved samples: the moment ratio m3/m2^1.5 (a normal output has 0),
        merged block by block.
    kurtosis : ndarray or None
        Of each output's solved samples: the moment ratio m4/m2^2 (a normal output has 3).
    sampling : str
        The design the samples were drawn in (:mod:`mechtol.solver.sampling`); default
        ``"random"``.
    normals : ndarray or None
        The solved samples' standard normals (solved x draws, rows as ``values``: one column
        per toleranced parameter, then two per joint clearance or position zone), when asked
        for: where a failed one lies in standard normal space (FORM starts from the nearest).

    Attributes
    ----------
    failure_rate : float
        The fraction of the samples that did not assemble, 1 - solved / samples.

    Notes
    -----
    ``inside`` and ``expected`` are the comparison of Wittwer 2001, Section 4.4.2 (the contours
    of Section 4.4.1): of 100,000 nonlinear Monte Carlo solutions of the Fig. 4.1 mechanism
    98.876 % fell inside the 3-sigma bivariate ellipse of the DLM, where the chi-square
    distribution (2 degrees of freedom) expects 98.889 %.

    Examples
    --------
    >>> import numpy as np, mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> mc = mechtol.monte_carlo(mechtol.solve(m), samples=5000, seed=1, keep_samples=True)
    >>> mc.output_names, mc.values.shape, mc.normals.shape, mc.failure_rate
    (('gap',), (5000, 1), (5000, 2), 0.0)

    Each sample is a = 10 + 0.1 u_a, b = 4 + 0.1 u_b (sigma = tol / 3), so gap = 6 + 0.1 (u_a - u_b):

    >>> bool(np.allclose(mc.values[:, 0], 6.0 + 0.1 * (mc.normals[:, 0] - mc.normals[:, 1])))
    True
    >>> edges, counts = mc.histograms["gap"]
    >>> len(edges), int(counts.sum())
    (121, 5000)
    """

    samples: int
    solved: int
    failed: dict
    recovered: dict
    output_names: tuple
    nominal: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    inside: dict
    expected: dict
    ellipse_outputs: tuple
    seed: int
    values: np.ndarray | None = field(default=None, repr=False)
    histograms: dict = field(default_factory=dict, repr=False)
    no_assembly: dict | None = None
    skewness: np.ndarray | None = None
    kurtosis: np.ndarray | None = None
    sampling: str = "random"
    normals: np.ndarray | None = field(default=None, repr=False)

    @property
    def failure_rate(self) -> float:
        return 1.0 - self.solved / self.samples

    def _repr_html_(self) -> str:
        rows = [[o, self.mean[k], self.std[k], None if self.skewness is None else self.skewness[k],
                 None if self.kurtosis is None else self.kurtosis[k]] for k, o in enumerate(self.output_names)]
        fails = ", ".join(f"{k} {v}" for k, v in self.failed.items() if v) or "none failed"
        return html_table(["output", "mean", "std", "skewness", "kurtosis"], rows,
                          caption=f"Monte Carlo: {self.solved:,} of {self.samples:,} assembled ({fails})")


def monte_carlo(solution: Solution | Model, at: Mapping[str, float] | None = None, *, samples: int = 100_000,
                seed: int | tuple[int, ...] = 0, levels: Sequence[float] = (3.0,),
                ellipse_outputs: Sequence[str] | None = None, keep_samples: bool = False,
                retry: bool = True, reference: Solution | None = None,
                progress: Callable[[int, int, int], None] | None = None,
                backend: str = "local", scheduler: str | None = None, sampling: str = "random") -> MonteCarlo:
    """Monte Carlo of the outputs about ``solution``, through the nonlinear equations.

    Parameter sets are drawn from the parameters' distributions (a Gaussian copula, see
    :mod:`mechtol.model.distributions`), and every set is assembled with the full nonlinear
    equations at the inputs of ``solution``, starting from it (batched Newton, every column
    checked, failures retried by continuation). A set that does not assemble, does not
    converge or lands on another branch is counted by kind in ``failed``, never returned as
    a number.

    The samples are drawn, solved and summarised in blocks of :data:`BLOCK`; the
    blocks' running statistics (mean, co-moments, contour counts, histograms,
    failures) are merged in block order, so memory stays constant as ``samples``
    grows (unless ``keep_samples``) and the numbers are the same however the blocks
    are run: locally, or on a Dask cluster (``backend="dask"``, ``scheduler`` an
    address, else a local cluster; the ``distributed`` extra).

    Parameters
    ----------
    solution : Solution or Model
        The nominal position: the samples are solved at its inputs, starting from it.
        (``monte_carlo(model, at)`` and ``reference=`` are the first API's way of saying
        where; see :func:`mechtol.solver.assembly.solution_of`.)
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit (e.g. deg).
    samples : int, default 100_000
        Number of parameter sets.
    seed : int or tuple of int, default 0
        The same seed gives the same numbers (whatever the backend and however the blocks
        are split): block b is drawn from ``SeedSequence(seed).spawn(...)[b]``.
    levels : sequence of float, optional
        Sigma levels n whose contours are counted (``inside``); default ``(3.0,)``.
    ellipse_outputs : sequence of str, optional
        Outputs whose joint DLM model defines the contours; default: the first
        vector output (a point), else all outputs.
    keep_samples : bool, default False
        Keep the outputs of every solved sample (for plots), and their standard normals
        (``values`` and ``normals`` of the result).
    retry : bool, default True
        Retry failed samples by continuation from the nominal design.
    reference : Solution, optional
        With a Model only: a position already solved (of this model or of one with the same
        names), at which the model's tolerances are sampled.
    progress : callable, optional
        Called as ``progress(done, total, failed)`` (sample counts) after each batch of
        blocks.
    backend : {"local", "dask"}, default "local"
        Where the blocks are solved: in this process, or on a Dask cluster.
    scheduler : str, optional
        With ``backend="dask"``: the address of the Dask scheduler; default a local cluster.
    sampling : {"random", "lhs", "qmc"}, default "random"
        The design of each block's draws (:mod:`mechtol.solver.sampling`): independent, a Latin
        hypercube, or a scrambled Sobol sequence.

    Returns
    -------
    MonteCarlo
        The run: ``solved`` and ``failed`` counts, the solved samples' ``mean``, ``std``,
        ``covariance``, ``skewness`` and ``kurtosis`` (each output's declared unit), the
        fractions ``inside`` each contour beside the linear model's ``expected`` ones, and
        (``keep_samples``) the samples themselves.

    Raises
    ------
    ArgumentError
        ``samples`` is not a positive integer, ``seed``, ``sampling`` or ``backend`` is not one
        mechtol knows, or ``at``/``reference`` come with a Solution.
    ProblemError
        A name of ``ellipse_outputs`` is not an output.
    SingularError
        The nominal position is a toggle: the DLM (contours, histogram ranges) does not exist.
    MechtolError
        ``backend="dask"`` without the ``distributed`` extra, or the scheduler cannot be reached.
    SolveError
        With a Model: the nominal position does not assemble (:func:`mechtol.solve`).

    Notes
    -----
    Monte Carlo through the nonlinear solution, the check of the DLM in Wittwer 2001,
    Section 4.4.2. Block statistics are merged in a fixed order (Chan et al. for the mean and
    co-moments, Pebay 2008 for the third and fourth central sums). A run in which more than
    :data:`FAILURE_WARNING` of the samples fail logs a warning naming the kinds.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> sol = mechtol.solve(m)
    >>> mc = mechtol.monte_carlo(sol, samples=20000, seed=1)
    >>> mc.solved, mc.failed
    (20000, {'not_converged': 0, 'branch_jump': 0, 'no_assembly': 0})

    The RSS of two parameters of sigma 0.1 is sqrt(2) * 0.1; one output's 3-sigma contour
    holds 99.73 %:

    >>> bool(abs(mc.std[0] - 2 ** 0.5 * 0.1) < 0.003), round(mc.expected[3.0], 4)
    (True, 0.9973)
    >>> fraction, low, high = mc.inside[3.0]
    >>> bool(low <= mc.expected[3.0] <= high)
    True
    >>> bool((mechtol.monte_carlo(sol, samples=20000, seed=1).mean == mc.mean).all())   # reproducible
    True
    """
    _check_samples(samples)
    check_design(sampling)
    ref = solution_of(solution, at, reference=reference)
    return _run([ref], [seed], samples, levels, ellipse_outputs, keep_samples, retry, progress, backend,
                scheduler, sampling)[0]


def monte_carlo_along(sweep: Sweep, positions: Sequence[int] | None = None, *, samples: int = 20_000,
                      seed: int = 0, levels: Sequence[float] = (3.0,), ellipse_outputs: Sequence[str] | None = None,
                      keep_samples: bool = False, retry: bool = True,
                      progress: Callable[[int, int, int], None] | None = None, backend: str = "local",
                      scheduler: str | None = None, sampling: str = "random") -> list[MonteCarlo]:
    """Monte Carlo at several positions of a sweep (all of them by default), in the same batched calls.

    The samples of every position are stacked into the same compiled calls, each column solved
    about its own position. Every position solves the same samples (common random numbers: the
    same builds through the cycle, as they are made), so position k's numbers are those of
    ``monte_carlo(sweep.solution(k), seed=seed)``, and those a grid solve of
    ``sample(model, samples, seed)`` gives there (:class:`GridRuns`). On Dask
    (``backend="dask"``) the positions are distributed as well as the blocks. ``progress`` is
    called as ``progress(done, total, failed)`` over all positions' samples.
    """
    _check_samples(samples)
    check_design(sampling)
    positions = range(len(sweep)) if positions is None else [int(k) for k in positions]
    refs = [sweep.solution(k) for k in positions]
    return _run(refs, [seed] * len(refs), samples, levels, ellipse_outputs, keep_samples, retry,
                progress, backend, scheduler, sampling)


#: Monte Carlo solves at most this many blocks (of positions, or of one position) in one batch
STACK = 8


def drawn_rows(c) -> np.ndarray:
    """The rows of a parameter set that Monte Carlo draws (the varied parameters, the blocks' columns):
    the only ones that differ from a reference's nominal design."""
    return np.concatenate([c.varied, *[list(b.columns) for b in c.blocks]]).astype(int)


def solve_grid(c, refs, X, progress=None):
    """Every column of ``X`` at every one of ``refs`` (References of one compiled model ``c``), in blocks
    of BLOCK samples by STACK positions: yields (cols, k, BatchResult) with cols the slice of X's columns
    and k the position; ``progress(done, total, failed)`` after each stack (solves so far, all, failed).
    ``X`` is drawn about the references' design (:func:`sample`): each column is solved as
    :func:`monte_carlo` solves it, to the same bits."""
    samples, n = X.shape[1], len(refs)
    done, total, failed = 0, samples * n, 0
    drawn = drawn_rows(c)
    for b in range(0, samples, BLOCK):
        cols = slice(b, min(b + BLOCK, samples))
        for g in range(0, n, STACK):
            checkpoint()
            ks = range(g, min(g + STACK, n))
            for k, res in zip(ks, solve_stacked(c, [(refs[k], X[:, cols]) for k in ks], drawn=drawn)):
                yield cols, k, res
                done += res.status.size
                failed += int(np.count_nonzero(res.status != OK))
            if progress is not None:
                progress(done, total, failed)


def _run(refs, seeds, samples, levels, ellipse_outputs, keep_samples, retry, progress, backend, scheduler,
         sampling="random"):
    """Monte Carlo at each of ``refs`` (solutions of one model), position j seeded seeds[j]."""
    model = refs[0].model
    c = model.compiled
    names = model.default_outputs(ellipse_outputs)
    idx = [c.index("outputs", n) for n in names]
    plans = [_plan(ref, idx, levels, retry, keep_samples, sampling) for ref in refs]
    context = _Context(refs, [Reference.of(ref) for ref in refs], plans)
    seqs = [_blocks(samples, s) for s in seeds]
    sizes = [min(BLOCK, samples - b * BLOCK) for b in range(len(seqs[0]))]
    # work items (position, block), block by block; a batch stacks STACK of them
    items = [(j, b, seqs[j][b], sizes[b]) for b in range(len(sizes)) for j in range(len(refs))]
    batches = [items[k:k + STACK] for k in range(0, len(items), STACK)]
    total = samples * len(refs)
    if backend == "local":
        parts, done, failed = [], 0, 0
        # the next batch is drawn on a thread of its own while this one is solved and summarised (numpy's
        # generator and ufuncs release the GIL): each block's draw is its own seed's, whenever it is made
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            ahead = pool.submit(_draw_items, context, batches[0]) if batches else None
            for k, batch in enumerate(batches):
                checkpoint()              # a Ctrl-C swallowed on its way stops the run between batches
                drawn = ahead.result()
                ahead = pool.submit(_draw_items, context, batches[k + 1]) if k + 1 < len(batches) else None
                part = _solve_items(context, batch, drawn)
                parts.append(part)
                done += sum(n for *_, n in batch)
                failed += sum(n for *_, n in batch) - sum(st.n for st in part)
                if progress is not None:
                    progress(done, total, failed)
    elif backend == "dask":
        parts = dask_backend.map_tasks(_solve_items, context, batches, scheduler=scheduler, progress=progress,
                                       total=total, size=lambda batch: sum(n for *_, n in batch),
                                       solved=lambda part: sum(st.n for st in part))
    else:
        raise ArgumentError(f"unknown backend {backend!r} (local or dask)")
    stats = [[] for _ in refs]
    for batch, part in zip(batches, parts):
        for (j, *_), st in zip(batch, part):
            stats[j].append(st)          # block order within each position
    return [_summary(ref, plan, st, samples, seed, names, idx, len(refs) > 1)
            for ref, plan, st, seed in zip(refs, plans, stats, seeds)]


class GridRuns:
    """Monte Carlo at some positions of a grid solve, from the grid's own solved samples.

    A pass of :func:`solve_grid` over ``sample(model, samples, seed)`` (a lock-up or a cycle's
    reliability) solves every sample at every position; handing it the results at the positions of
    ``solutions`` (:meth:`add`, block by block in order) gives there the numbers of
    ``monte_carlo_along(sweep, positions, samples=samples, seed=seed)`` without solving again.
    """

    def __init__(self, solutions: Sequence[Solution], samples: int, seed, *, levels: Sequence[float] = (3.0,),
                 ellipse_outputs: Sequence[str] | None = None):
        _check_samples(samples)
        self.solutions = list(solutions)
        self.samples, self.seed = samples, seed
        model = self.solutions[0].model if self.solutions else None
        self.names = model.default_outputs(ellipse_outputs) if model is not None else []
        self.idx = [model.compiled.index("outputs", n) for n in self.names] if model is not None else []
        self.plans = [_plan(ref, self.idx, levels, True, False) for ref in self.solutions]
        self.stats = [[] for _ in self.solutions]

    def add(self, j: int, X: np.ndarray, result) -> None:
        """The next block's ``result`` (a BatchResult) of its columns ``X`` at the j-th position."""
        self.stats[j].append(_block(self.solutions[j], self.plans[j], result, X))

    def runs(self) -> list[MonteCarlo]:
        """The Monte Carlo at each position, once every block has been added."""
        if any(sum(st.n + sum(st.failed.values()) for st in stats) != self.samples for stats in self.stats):
            raise ArgumentError("GridRuns: not every block of every position was added")
        return [_summary(ref, plan, st, self.samples, self.seed, self.names, self.idx, len(self.solutions) > 1)
                for ref, plan, st in zip(self.solutions, self.plans, self.stats)]


@dataclass(frozen=True)
class _Context:
    """What every batch of a run needs, sent once to each worker: the positions' solutions,
    their batch references and what to summarise."""

    refs: list
    references: list
    plans: list


def _draw_items(context: _Context, items) -> tuple:
    """The normals u of work items (position, block, seed, n), their parameter sets X and the batch's array
    that holds those side by side (each block drawn straight into its columns: no copy to stack them)."""
    model = context.refs[0].model
    u = [_normals_block(model, seq, n, context.plans[0].design) for _, _, seq, n in items]
    bounds = np.cumsum([0, *(n for *_, n in items)])
    stacked = np.empty((model.compiled.nominal.size, bounds[-1]), order="F")
    X = [_parameters(model, uj, n, stacked[:, a:b]) for uj, (*_, n), a, b in zip(u, items, bounds[:-1], bounds[1:])]
    return u, X, stacked


def _solve_items(context: _Context, items, drawn=None) -> list:
    """Sample (``drawn``: :func:`_draw_items` made already), solve (stacked in one batch) and summarise work
    items (position, block, seed, n)."""
    c = context.refs[0].model.compiled
    u, X, stacked = _draw_items(context, items) if drawn is None else drawn
    results = solve_stacked(c, [(context.references[j], Xj) for (j, *_), Xj in zip(items, X)], drawn=drawn_rows(c),
                            retry=context.plans[0].retry, stacked=stacked)
    return [_block(context.refs[j], context.plans[j], r, Xj, uj)
            for (j, *_), r, Xj, uj in zip(items, results, X, u)]


def _plan(ref, idx, levels, retry, keep, design="random") -> _Plan:
    c = ref.compiled
    sens = sensitivity(ref)
    nominal = ref.y / c.y_scale
    return _Plan(tuple(float(n) for n in levels), idx, nominal, sens.covariance[np.ix_(idx, idx)],
                 _bins(nominal, sens.rss), retry, keep, design)


def _summary(ref, plan, stats, samples, seed, names, idx, say_where) -> MonteCarlo:
    c = ref.compiled
    total = stats[0]
    for st in stats[1:]:        # in block order: the same numbers however the blocks were run
        total = total.merge(st)
    solved = total.n
    if samples - solved > FAILURE_WARNING * samples:
        logger.warning("Monte Carlo: %d of %d samples (%.1f %%) failed%s: %s", samples - solved, samples,
                       100 * (samples - solved) / samples,
                       f" at {c.format_at(ref.q)}" if say_where else "",
                       ", ".join(f"{k} {v}" for k, v in total.failed.items() if v))
    inside, expected = {}, {}
    for k, n in enumerate(plan.levels):
        expected[n] = contour_yield(n, len(idx))
        inside[n] = (wilson(int(total.inside[k]), solved) if plan.inverse is not None
                     else Estimate(float("nan"), float("nan"), float("nan")))
    nominal = plan.nominal
    if solved > 1:
        cov = total.M2 / (solved - 1)
        mean = total.mean
    else:
        cov = np.full((len(nominal), len(nominal)), np.nan)
        mean = total.mean if solved else np.full(len(nominal), np.nan)
    hist = {o: (plan.edges[k], total.hist[k]) for k, o in enumerate(c.output_names) if plan.edges[k] is not None}
    with np.errstate(invalid="ignore", divide="ignore"):
        m2 = np.diag(total.M2) / solved if solved else np.full(len(nominal), np.nan)
        skewness = np.where(m2 > 0, (total.M3 / max(solved, 1)) / m2**1.5, np.nan)
        kurtosis = np.where(m2 > 0, (total.M4 / max(solved, 1)) / m2**2, np.nan)
    return MonteCarlo(samples, solved, total.failed, total.recovered, c.output_names, nominal, mean,
                      np.sqrt(np.diag(cov)), cov, inside, expected, names, seed,
                      np.concatenate(total.values) if plan.keep else None, hist, total.boundary.summary(c),
                      skewness, kurtosis, plan.design,
                      np.concatenate(total.normals) if plan.keep and total.normals else None)


@dataclass(frozen=True)
class _Plan:
    """What every block computes (the same for every block of a run)."""

    levels: tuple
    idx: list
    nominal: np.ndarray
    V: np.ndarray
    edges: list
    retry: bool
    keep: bool
    design: str = "random"

    @property
    def inverse(self):
        try:
            return np.linalg.inv(self.V)
        except np.linalg.LinAlgError:
            return None


def _histogram(values, edges) -> np.ndarray:
    """Counts of ``values`` in the bins of the uniform ``edges``: numpy's linear binning (the same
    counts as searching the edges, faster), unless the range is too narrow for finite bins (an
    output whose first-order sigma is round-off), where the edges are searched."""
    if np.all(np.diff(edges) > 0):
        counts = histogram(values, edges) if compiler() is not None else None
        if counts is not None:
            return counts
        return np.histogram(values, bins=len(edges) - 1, range=(edges[0], edges[-1]))[0]
    return np.histogram(values, bins=edges)[0]


def _bins(nominal, rss, count: int = 121):
    """Histogram edges of each output: nominal -+ 6 first-order sigmas (None where sigma is 0)."""
    return [np.linspace(y - 6 * s, y + 6 * s, count) if s > 0 else None for y, s in zip(nominal, rss)]


@dataclass(frozen=True)
class _Boundary:
    """Running sums over the samples that cannot be assembled: their standardised deviations
    z, z^2, z where they stopped, and the fraction s of the way they got."""

    n: int
    z: np.ndarray
    z2: np.ndarray
    z_reached: np.ndarray
    s: float
    s_min: float
    s_max: float

    @classmethod
    def none(cls, c) -> _Boundary:
        """No sample stuck."""
        k = c.varied.size
        return cls(0, np.zeros(k), np.zeros(k), np.zeros(k), 0.0, math.inf, -math.inf)

    @classmethod
    def of(cls, c, ref_X, X, reached) -> _Boundary:
        """Of the columns X whose continuation stopped at the fractions ``reached`` (not NaN)."""
        stuck = ~np.isnan(reached)
        k = c.varied
        if not stuck.any():
            return cls(0, np.zeros(k.size), np.zeros(k.size), np.zeros(k.size), 0.0, math.inf, -math.inf)
        mean, sd = c.nominal[k, None], c.sigma[k, None]
        z = (X[k][:, stuck] - mean) / sd
        s = reached[stuck]
        z_reached = (ref_X[k, None] + s * (X[k][:, stuck] - ref_X[k, None]) - mean) / sd
        return cls(int(stuck.sum()), z.sum(axis=1), (z * z).sum(axis=1), z_reached.sum(axis=1), float(s.sum()),
                   float(s.min()) if s.size else math.inf, float(s.max()) if s.size else -math.inf)

    def merge(self, other: _Boundary) -> _Boundary:
        return _Boundary(self.n + other.n, self.z + other.z, self.z2 + other.z2, self.z_reached + other.z_reached,
                         self.s + other.s, min(self.s_min, other.s_min), max(self.s_max, other.s_max))

    def summary(self, c) -> dict | None:
        if not self.n:
            return None
        mean = self.z / self.n
        sd = np.sqrt(np.maximum(self.z2 / self.n - mean**2, 0.0) * self.n / max(self.n - 1, 1))
        names = [c.parameter_names[k] for k in c.varied]
        return {"samples": self.n, "reached": {"mean": self.s / self.n, "min": self.s_min, "max": self.s_max},
                "parameters": {name: {"mean_z": float(m), "sd_z": float(d), "mean_z_reached": float(r / self.n)}
                               for name, m, d, r in zip(names, mean, sd, self.z_reached)}}


@dataclass(frozen=True)
class _Stats:
    """Running statistics of some samples: mergeable (Chan et al.) in a fixed order."""

    n: int
    mean: np.ndarray
    M2: np.ndarray
    M3: np.ndarray              # each output's third and fourth central sums (Pebay, 2008)
    M4: np.ndarray
    inside: np.ndarray
    hist: list
    failed: dict
    recovered: dict
    values: list
    boundary: _Boundary
    normals: list = field(default_factory=list)

    def merge(self, other: _Stats) -> _Stats:
        n = self.n + other.n
        if n == 0:
            mean, M2, M3, M4 = self.mean, self.M2, self.M3, self.M4
        else:
            a, b = self.n, other.n
            delta = other.mean - self.mean
            mean = self.mean + delta * (b / n)
            M2 = self.M2 + other.M2 + np.outer(delta, delta) * (a * b / n)
            m2a, m2b = np.diag(self.M2), np.diag(other.M2)
            M3 = (self.M3 + other.M3 + delta**3 * a * b * (a - b) / n**2
                  + 3 * delta * (a * m2b - b * m2a) / n)
            M4 = (self.M4 + other.M4 + delta**4 * a * b * (a * a - a * b + b * b) / n**3
                  + 6 * delta**2 * (a * a * m2b + b * b * m2a) / n**2 + 4 * delta * (a * other.M3 - b * self.M3) / n)
        return _Stats(n, mean, M2, M3, M4, self.inside + other.inside,
                      [None if a is None else a + b for a, b in zip(self.hist, other.hist)],
                      {k: self.failed[k] + other.failed[k] for k in self.failed},
                      {k: self.recovered[k] + other.recovered[k] for k in self.recovered},
                      self.values + other.values, self.boundary.merge(other.boundary), self.normals + other.normals)


def _block(ref, plan: _Plan, result, X, u=None) -> _Stats:
    """The running statistics of one block's solved columns (``result`` of the columns ``X``)."""
    c = ref.compiled
    ok = result.ok
    every = bool(ok.all())
    # one contiguous row per output: every pass below runs along memory (the solver's arrays are
    # column-major, one sample's outputs together)
    y = np.ascontiguousarray(result.y if every else result.y[:, ok]) / c.y_scale[:, None]   # (n_outputs, solved)
    k = y.shape[1]
    mean = y.mean(axis=1) if k else np.zeros(len(plan.nominal))
    d = y - mean[:, None]
    M2 = d @ d.T
    d2 = d * d                       # products, not d**3 and d**4: numpy's pow is 2x slower
    M3, M4 = (d2 * d).sum(axis=1), (d2 * d2).sum(axis=1)
    inverse = plan.inverse
    inside = np.zeros(len(plan.levels), dtype=np.int64)
    if inverse is not None and k:
        e = y[plan.idx] - plan.nominal[plan.idx][:, None]
        m2 = np.sum(e * (inverse @ e), axis=0)
        inside = np.array([np.count_nonzero(m2 <= lv * lv) for lv in plan.levels], dtype=np.int64)
    hist = [None if edges is None else _histogram(y[j], edges) for j, edges in enumerate(plan.edges)]
    kept = [(u if every else u[:, ok]).T] if plan.keep and u is not None else []
    failed = result.failed()
    boundary = _Boundary.of(c, ref.X, X, result.reached) if failed.get("no_assembly") else _Boundary.none(c)
    return _Stats(k, mean, M2, M3, M4, inside, hist, failed, dict(result.retried), [y.T] if plan.keep else [],
                  boundary, kept)
