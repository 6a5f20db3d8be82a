"""The Direct Linearization Method (thesis Section 4.3): sensitivities and stack-ups.

Linearising h(X, U) = 0 and y = g(X, U) at an assembled position,

    A dX + B dU = 0,    dy = C dX + D dU,

gives dU = -B^-1 A dX and dy = S dX with the sensitivity matrix

    S = C - D B^-1 A                      (4.16)

From S and the tolerances tol_j and standard deviations sigma_j::

    worst case     dy_i = sum_j |S_ij| tol_j               (4.17)
    RSS            sigma_i^2 = sum_j S_ij^2 sigma_j^2       (4.18)
    covariance     V = S diag(sigma^2) S^T                 (4.19)-(4.20)
    contribution   S_ij^2 sigma_j^2 / sigma_i^2             (Section 3.3.4)

With correlated parameters (covariance Sigma_X) V = S Sigma_X S^T, and the
variance is the parameters' own terms plus 2 S_ij S_ik Cov(X_j, X_k) for each
correlated pair: the contributions are reported as both parts, which together
(not the first alone) make up the variance.

An explicit formula (no unknowns) is the case B empty, S = C: the same code.

Sensitivities are reported for every parameter, exact ones included;
only toleranced parameters contribute to the stack-ups. Everything is in
declared units: dy_i/dX_j in (unit of y_i) per (unit of X_j).

Examples
--------
>>> from mechtol.model.model import Model
>>> from mechtol.solver.assembly import solve
>>> m = Model("stack")
>>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.4)
>>> _ = m.unknown("gap", 1.0)
>>> _ = m.equation("a = b + gap", name="closure")
>>> _ = m.output("gap", "gap")
>>> s = sensitivity(solve(m))
>>> s.S.tolist(), round(float(s.worst_case[0]), 12)
([[1.0, -1.0]], 0.7)
>>> round(float(s.rss[0]), 12) == round((0.1**2 + (0.4/3)**2) ** 0.5, 12)
True
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, non_finite
from ..solver.assembly import Solution, Sweep
from ..solver.newton import COND_LIMIT, COND_WARN, Linearization, condition, condition_limit, linearize, singular_error
from ..tables import html_table, summarized

__all__ = ["Sensitivity", "sensitivity", "sensitivity_along"]

logger = logging.getLogger(__name__)


@summarized
@dataclass(frozen=True)
class Sensitivity:
    """DLM sensitivities at one position, in declared units.

    The record :func:`sensitivity` returns: the sensitivity matrix S = C - D B^-1 A of the
    outputs to the parameters at an assembled position, with the parameters' tolerances and
    covariance, from which its properties give the stack-ups (worst case, RSS, covariance) and
    each parameter's share of each output's variance. Every number is in declared units:
    dy_i/dX_j in (unit of y_i) per (unit of X_j), an angle in degrees if it is declared so.

    Parameters
    ----------
    output_names : tuple of str
        The outputs y_i (the rows of ``S``).
    parameter_names : tuple of str
        The parameters X_j (the columns of ``S``), exact ones included, then the two
        components ``NAME.x``, ``NAME.y`` of each block.
    unknown_names : tuple of str
        The unknowns U (the rows of ``dU_dX``).
    S : ndarray, shape (n_outputs, n_parameters)
        dy/dX, thesis eq. (4.16), in (unit of y_i) per (unit of X_j).
    dU_dX : ndarray, shape (n_unknowns, n_parameters)
        -B^-1 A, eq. (4.12): how the unknowns move with the parameters, in (unit of U_k)
        per (unit of X_j).
    tol : ndarray, shape (n_parameters,)
        Tolerances, in each parameter's declared unit (0 for exact parameters and for a
        block's columns, whose reach is the block's radius).
    sigma : ndarray, shape (n_parameters,)
        Standard deviations, in each parameter's declared unit (0 for exact parameters; a
        block's columns carry the block's per-component sigma).
    condition : float
        Condition number of dh/dU made dimensionless, at this position (dimensionless).
    dy_dq : ndarray, shape (n_outputs, n_inputs)
        How the outputs move with the inputs, in (unit of y_i) per (declared unit of the
        input, e.g. per deg): the direction of a coupler point's path is dP/dq.
    dU_dq : ndarray, shape (n_unknowns, n_inputs)
        How the unknowns move with the inputs, in (unit of U_k) per (unit of the input).
    input_names : tuple of str
        The inputs q (the columns of ``dy_dq`` and ``dU_dq``).
    parameter_covariance : ndarray, shape (n_parameters, n_parameters)
        Covariance of the parameters (their sigmas and correlations), in the products of
        the parameters' declared units.
    blocks : tuple of mechtol.model.clearances.Block, default ()
        The random 2-D vectors among the parameters (joint clearances, position zones): two
        columns of S each, one source of variation each (see :attr:`sources`).

    Attributes
    ----------
    worst_case : ndarray, shape (n_outputs,)
        Half-width of each output's worst-case band, eq. (4.17), in its declared unit.
    rss : ndarray, shape (n_outputs,)
        Standard deviation of each output, eq. (4.18) (with correlations), in its declared unit.
    covariance : ndarray, shape (n_outputs, n_outputs)
        Output covariance S Sigma_X S^T, eqs. (4.19)-(4.20).
    variance_components : ndarray, shape (n_outputs, n_parameters)
        The terms S_ij^2 sigma_j^2 of eq. (4.18).
    contribution : ndarray, shape (n_outputs, n_parameters)
        Each parameter's own share of each output's variance (a fraction, not percent).
    source_contribution : ndarray, shape (n_outputs, n_sources)
        Each source's share (a toleranced parameter, or a block as a whole; see
        :attr:`sources`).
    correlation_contribution : ndarray, shape (n_outputs, n_pairs)
        The share of each correlated pair (:attr:`correlated_pairs`), which may be negative.
    toleranced : ndarray of bool, shape (n_parameters,)
        The declared parameters that vary (a block's columns are not among them).

    See Also
    --------
    sensitivity, sensitivity_along

    Notes
    -----
    Wittwer 2001, Section 4.3: S is eq. (4.16), the worst case eq. (4.17), the RSS
    variance eq. (4.18) and the covariance of a point eqs. (4.19)-(4.20). The percent
    contribution S_ij^2 sigma_j^2 / sigma_i^2 is the thesis's Section 3.3.4. With
    correlated parameters the variance is the parameters' own terms plus
    2 S_ij S_ik Cov(X_j, X_k) for each correlated pair; only the two together make up
    the variance, so the rows of :attr:`contribution` then do not sum to 1.

    Examples
    --------
    A linear stack gap = a - b, tolerances 0.3 (sigma = tol/3 = 0.1 each):

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> s = mechtol.sensitivity(mechtol.solve(m))
    >>> s.of("gap"), round(float(s.worst_case[0]), 12)
    ({'a': 1.0, 'b': -1.0}, 0.6)
    >>> bool(abs(s.rss[0] - 2 ** 0.5 * 0.1) < 1e-12), s.contribution.round(6).tolist()
    (True, [[0.5, 0.5]])
    """

    output_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    unknown_names: tuple[str, ...]
    S: np.ndarray
    dU_dX: np.ndarray
    tol: np.ndarray
    sigma: np.ndarray
    condition: float
    dy_dq: np.ndarray
    dU_dq: np.ndarray
    input_names: tuple[str, ...]
    parameter_covariance: np.ndarray
    blocks: tuple = ()

    @property
    def toleranced(self) -> np.ndarray:
        """Mask of the declared parameters that vary (a block's columns are not among them)."""
        mask = self.sigma > 0
        for b in self.blocks:
            mask[list(b.columns)] = False
        return mask

    @property
    def toleranced_names(self) -> tuple[str, ...]:
        return tuple(n for n, t in zip(self.parameter_names, self.toleranced) if t)

    @property
    def varies(self) -> bool:
        """Something varies: a toleranced parameter or a block with a spread."""
        return bool(self.toleranced.any() or any(b.sigma > 0 or b.radius > 0 for b in self.blocks))

    @property
    def _own(self) -> np.ndarray:
        """Mask of the toleranced parameters that are sources of their own: all but a joint's
        diameters (or radial clearance) that act only through the joint's block (S = 0)."""
        mask = self.toleranced.copy()
        for b in self.blocks:
            for j in b.size[1:] if b.size[0] != "constant" else ():
                if not np.any(self.S[:, j]):
                    mask[j] = False
        return mask

    @property
    def sources(self) -> tuple[str, ...]:
        """What varies, one name each: the toleranced parameters, then each block (a joint, a zone),
        whose diameters are counted in it."""
        return tuple(n for n, t in zip(self.parameter_names, self._own) if t) + tuple(b.name for b in self.blocks)

    def block_norms(self, rows: np.ndarray | None = None) -> np.ndarray:
        """``||(S_i,x, S_i,y)||`` of each block, shape (n_outputs or rows, n_blocks): how far an output
        moves per unit length of the block's vector, in the direction that moves it most."""
        S = self.S if rows is None else np.atleast_2d(rows)
        return np.array([np.hypot(S[:, b.columns[0]], S[:, b.columns[1]]) for b in self.blocks]).T.reshape(
            S.shape[0], len(self.blocks))

    def _summary_items(self) -> dict:
        """The summary's first lines (mechtol.tables.summarized): each output's worst case and RSS, by name."""
        return {"worst_case": dict(zip(self.output_names, self.worst_case.tolist())),
                "rss": dict(zip(self.output_names, self.rss.tolist()))}

    @property
    def worst_case(self) -> np.ndarray:
        """Half-width of the worst-case band of each output, sum_j ``|S_ij|`` tol_j (4.17), plus the
        support function of each block's disc, radius_k ``||S_k||``."""
        return _worst_case(self.S, self.tol, self.blocks)

    def worst_case_of(self, row: np.ndarray, mask: np.ndarray | None = None) -> float:
        """The worst case of the combination ``row @ dX`` of the parameters' deviations (a row of
        S, or u^T S for a direction u): sum_j ``|row_j|`` tol_j over ``mask`` (default: every parameter)
        plus radius_k ``||(row_kx, row_ky)||`` for each block."""
        row = np.asarray(row, dtype=float)
        linear = np.abs(row) @ (self.tol if mask is None else np.where(mask, self.tol, 0.0))
        return float(linear + sum(b.radius * math.hypot(row[b.columns[0]], row[b.columns[1]]) for b in self.blocks))

    @property
    def covariance(self) -> np.ndarray:
        """Output covariance S Sigma_X S^T: (4.19)-(4.20), with the parameters' correlations."""
        return self.S @ self.parameter_covariance @ self.S.T

    @property
    def variance_components(self) -> np.ndarray:
        """S_ij^2 sigma_j^2, shape (n_outputs, n_parameters): the terms of (4.18)."""
        return self.S**2 * self.sigma**2

    @property
    def rss(self) -> np.ndarray:
        """Standard deviation of each output, sqrt(S Sigma_X S^T) (4.18 when uncorrelated)."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def correlated_pairs(self) -> list[tuple[int, int]]:
        """Index pairs (j, k), j < k, of correlated parameters."""
        C = self.parameter_covariance
        n = len(self.parameter_names)
        return [(j, k) for j in range(n) for k in range(j + 1, n) if C[j, k] != 0.0]

    @property
    def covariance_terms(self) -> np.ndarray:
        """2 S_ij S_ik Cov(X_j, X_k) for each correlated pair, shape (n_outputs, n_pairs).

        With the variance components they sum to each output's variance.
        """
        pairs = self.correlated_pairs
        C = self.parameter_covariance
        return np.array([[2 * self.S[i, j] * self.S[i, k] * C[j, k] for j, k in pairs]
                         for i in range(len(self.output_names))]).reshape(len(self.output_names), len(pairs))

    @property
    def contribution(self) -> np.ndarray:
        """Each parameter's own share of each output's variance, S_ij^2 sigma_j^2 / Var(y_i).

        Without correlation the rows sum to 1. With it they do not: the rest (which may
        be negative) is in :attr:`correlation_contribution`, pair by pair. NaN for an
        output whose variance is zero.
        """
        total = np.diag(self.covariance)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, self.variance_components / np.where(total > 0, total, 1.0), np.nan)

    @property
    def correlation_contribution(self) -> np.ndarray:
        """Share of each output's variance from each correlated pair (see :attr:`covariance_terms`)."""
        total = np.diag(self.covariance)[:, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, self.covariance_terms / np.where(total > 0, total, 1.0), np.nan)

    @property
    def source_contribution(self) -> np.ndarray:
        """Each source's own share of each output's variance, shape (n_outputs, n_sources): the
        toleranced parameters' as :attr:`contribution`, a block's the sum of its two columns'."""
        share = self.contribution
        return np.concatenate([share[:, self._own]]
                              + [share[:, list(b.columns)].sum(axis=1, keepdims=True) for b in self.blocks], axis=1)

    def of(self, output: str) -> dict[str, float]:
        """The sensitivities of one output, ``{parameter: dy/dX}``."""
        return dict(zip(self.parameter_names, self.S[self.output_names.index(output)].tolist()))

    def _repr_html_(self) -> str:
        names = self.sources
        share = self.source_contribution
        rows = [[o, self.worst_case[i], self.rss[i]] + [100 * v for v in share[i]] for i, o in enumerate(self.output_names)]
        return html_table(["output", "worst case +-", "RSS sigma"] + [f"{n} (% var)" for n in names], rows,
                          caption="DLM stack-ups and contributions (declared units)", digits=5)


def _worst_case(S: np.ndarray, tol: np.ndarray, blocks) -> np.ndarray:
    """sum_j |S_ij| tol_j (4.17) plus radius_k ||(S_ik,x, S_ik,y)|| of each block's disc, for S of
    shape (..., outputs, parameters): one position's :attr:`Sensitivity.worst_case`, or many."""
    linear = np.abs(S) @ tol
    if not blocks:
        return linear
    norms = np.stack([np.hypot(S[..., b.columns[0]], S[..., b.columns[1]]) for b in blocks], axis=-1)
    return linear + norms @ np.array([b.radius for b in blocks])


def sensitivity(solution: Solution) -> Sensitivity:
    """DLM sensitivities at an assembled position (thesis equations 4.9-4.16).

    Linearises the equations h(X, U; q) = 0 and the outputs y = g(X, U; q) at the position
    (A = dh/dX, B = dh/dU, C = dg/dX, D = dg/dU, all evaluated exactly by CasADi) and
    returns S = C - D B^-1 A and dU/dX = -B^-1 A, with the input derivatives dy/dq and
    dU/dq, converted to declared units. An explicit model (no unknowns) has S = C.
    Sensitivities are given for every parameter, exact ones included; only the
    toleranced ones contribute to the stack-ups. A warning is logged when dh/dU is
    ill-conditioned.

    Parameters
    ----------
    solution : Solution
        The assembled position (from :func:`mechtol.solve`, or a sweep's
        :meth:`~mechtol.Sweep.solution`).

    Returns
    -------
    sensitivity : Sensitivity
        S (dy/dX), dU/dX, dy/dq, dU/dq, the tolerances, sigmas and covariance of the
        parameters, and the condition number, all in declared units; its properties give
        the worst case, the RSS and the contributions.

    Raises
    ------
    SingularError
        dh/dU is singular at this position (a toggle): the sensitivities do not exist.
    NonFiniteError
        A sensitivity, a worst case or a variance is not finite (a square root of a
        negative number, an overflow ... in the model's expressions there).
    ArgumentError
        ``solution`` is not a Solution (a Model must be solved first).

    See Also
    --------
    sensitivity_along : the same at every position of a sweep.

    Notes
    -----
    Wittwer 2001, Section 4.3.1: eqs. (4.9)-(4.16); the stack-ups are eqs. (4.17)-(4.20)
    (see :class:`Sensitivity`).

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.3)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> s = mechtol.sensitivity(mechtol.solve(m))
    >>> s.S.tolist(), s.dU_dX.tolist(), round(float(s.worst_case[0]), 12)
    ([[1.0, -1.0]], [[1.0, -1.0]], 0.6)
    >>> bool(abs(s.rss[0] - 2 ** 0.5 * 0.1) < 1e-12)      # RSS = sqrt(2) * 0.1
    True
    """
    if not isinstance(solution, Solution):
        raise ArgumentError(f"sensitivity takes a Solution (mechtol.solve(model, at=...)), got "
                            f"{type(solution).__name__}")
    c = solution.compiled
    return _from_linearization(c, linearize(c, solution.X, solution.U, solution.q), solution.q)


def sensitivity_along(sweep: Sweep) -> list[Sensitivity]:
    """DLM sensitivities at every position of a sweep, from one batched linearization.

    The same as :func:`sensitivity` at each position of ``sweep``, in order, but faster:
    the linearization Function is mapped over the positions (one CasADi call) and the
    small dense solves are batched. The condition numbers are the sweep's own
    (:func:`~mechtol.solver.assembly.sweep` computed them at these very positions).

    Parameters
    ----------
    sweep : Sweep
        The positions (from :func:`mechtol.sweep`).

    Returns
    -------
    sensitivities : list of Sensitivity
        One per position of the sweep, in its order, in declared units.

    Raises
    ------
    SingularError
        dh/dU is singular at a position of the sweep (the first such one is named).
    NonFiniteError
        A sensitivity, a worst case or a variance is not finite at a position.

    Notes
    -----
    Wittwer 2001, Section 4.3.1, eq. (4.16) at every position (Section 4.4.2 evaluates the
    DLM error at 100 crank positions of a cycle).

    Examples
    --------
    A slider-crank, x = r2 cos(theta2) + sqrt(r3^2 - (r2 sin(theta2))^2): dx/dr2 is
    +1 at theta2 = 0, -r2/x at 90 deg and -1 at 180 deg:

    >>> import mechtol
    >>> m = mechtol.Model("slider-crank")
    >>> _ = m.parameter("r2", 1.0, tol=0.03); _ = m.parameter("r3", 3.0, tol=0.03)
    >>> _ = m.input("theta2", 90, unit="deg")
    >>> _ = m.unknown("theta3", -15, unit="deg"); _ = m.unknown("x", 3)
    >>> _ = m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"]); _ = m.output("x", "x")
    >>> along = mechtol.sensitivity_along(mechtol.sweep(m, "theta2", [0, 90, 180]))
    >>> [s.S.round(6).tolist() for s in along]
    [[[1.0, 1.0]], [[-0.353553, 1.06066]], [[-1.0, 1.0]]]
    """
    c = sweep.model.compiled
    n = len(sweep)
    mapped = c.memo(("linearization", n), lambda: c.linearization.map(n))
    outs = [np.array(m, dtype=float) for m in mapped(np.repeat(sweep.X[:, None], n, axis=1),
                                                      sweep.U.T, sweep.q.T)]
    # the map concatenates the n results horizontally: stack them, (n, rows, cols)
    lin = Linearization(*(m.reshape(m.shape[0], n, m.shape[1] // n).transpose(1, 0, 2) for m in outs))
    conds = np.asarray(sweep.condition, dtype=float)
    bad = np.flatnonzero(conds > condition_limit(c))
    if bad.size:             # the first singular position: the single-position path words the error
        k = int(bad[0])
        _from_linearization(c, Linearization(*(m[k] for m in lin)), sweep.q[k])
    return _sensitivities(c, conds, lin, sweep.q)


def _from_linearization(c, lin: Linearization, q) -> Sensitivity:
    cond, _ = condition(lin)
    if cond > condition_limit(c):
        raise singular_error(c, lin, c.format_at(q), "the mechanism is at a toggle position and has no "
                             "sensitivities there")
    return _sensitivities(c, np.array([cond]), Linearization(*(m[None] for m in lin)), q[None])[0]


def _sensitivities(c, conds, lin: Linearization, q) -> list[Sensitivity]:
    """S = C - D B^-1 A at n positions: ``lin`` the linearization stacked as (n, rows, cols)."""
    for k in np.flatnonzero(conds > COND_WARN * condition_limit(c) / COND_LIMIT):
        logger.warning("dh/dU is ill-conditioned (%.3g) at %s: sensitivities may be inaccurate",
                       conds[k], c.format_at(q[k]))
    A, B, C, D, Hq, Gq = lin.A, lin.B, lin.C, lin.D, lin.Hq, lin.Gq
    if B.shape[-1]:
        dU, dUq = -np.linalg.solve(B, A), -np.linalg.solve(B, Hq)
    else:
        dU, dUq = np.zeros((len(conds), 0, A.shape[-1])), np.zeros((len(conds), 0, Hq.shape[-1]))
    S = C + D @ dU
    Sq = Gq + D @ dUq
    # to declared units: d(y/ys)/d(x/xs) = S * xs / ys
    xs, qs, us, ys = c.x_scale[None, :], c.q_scale[None, :], c.u_scale[:, None], c.y_scale[:, None]
    tol, sig, cov = c.tol / c.x_scale, c.sigma / c.x_scale, c.parameter_covariance / np.outer(c.x_scale, c.x_scale)
    # a sensitivity that is not finite is never shown as a number
    rows = np.all(np.isfinite(S), axis=2) & np.all(np.isfinite(Sq), axis=2)          # (n, outputs)
    for k in np.flatnonzero(~rows.all(axis=1)):
        non_finite(c.output_names, np.where(rows[k], 0.0, np.nan), "the sensitivities of output", c.format_at(q[k]))
    S_d = S * xs / ys
    # nor a stack-up (a tolerance of 1e308 overflows one): Sensitivity.worst_case and the diagonal
    # of its covariance, at every position at once
    with np.errstate(over="ignore", invalid="ignore"):
        stack = _worst_case(S_d, tol, c.blocks) + np.einsum("kij,jl,kil->ki", S_d, cov, S_d)
    for k in np.flatnonzero(~np.all(np.isfinite(stack), axis=1)):
        non_finite(c.output_names, stack[k], "the worst case or the variance of output", c.format_at(q[k]))
    return [Sensitivity(c.output_names, c.parameter_names, c.unknown_names, S_d[k], dU[k] * xs / us,
                        tol, sig, float(conds[k]), Sq[k] * qs / ys, dUq[k] * qs / us, c.input_names, cov,
                        c.blocks)
            for k in range(len(conds))]
