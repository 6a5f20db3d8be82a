"""Second-order statistics of the outputs: mean shift and variance beyond the DLM.

About the parameters' means mu, with d = X - mu, each output is expanded to
second order through the implicit solution U(X):

    y ~ y0 + g^T d + 1/2 d^T H d

with g and H the gradient and Hessian of y(X) = g(X, U(X)); CasADi
differentiates through the rootfinder (the implicit function theorem), so H is
exact. For E[d] = 0 and Cov(d) = Sigma:

    E[y]   = y0 + 1/2 tr(H Sigma)
    Var[y] = g^T Sigma g + E[(g^T d)(d^T H d)] + 1/4 Var(d^T H d)

- normal inputs (correlated or not): the middle term vanishes and
  Var(d^T H d) = 2 tr((H Sigma)^2);
- independent inputs of any distribution: the middle term is sum_j g_j H_jj m3_j (0 for the
  symmetric ones; a skewed fit to measurements has m3_j = skewness sigma^3) and
  Var(d^T H d) = sum_j H_jj^2 (m4_j - sigma_j^4) + 2 sum_{j != k} H_jk^2 sigma_j^2 sigma_k^2,
  with m3_j, m4_j each distribution's third and fourth central moments.

Correlated non-normal inputs need moments of the copula that this first
correction does not carry, and are refused.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("square")
>>> _ = m.parameter("x", 2.0, sigma=0.1); _ = m.output("y", "x^2")
>>> r = second_order(mechtol.solve(m))
>>> round(float(r.mean_shift[0]), 12), round(float(r.std[0]) ** 2, 12)  # sigma^2; 4 mu^2 sigma^2 + 2 sigma^4
(0.01, 0.1602)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi
import numpy as np

from ..errors import MechtolError, non_finite
from ..model import clearances
from ..model.distributions import central_moments
from ..model.model import Model
from ..solver.assembly import Solution, solution_of
from ..tables import summarized

__all__ = ["SecondOrder", "second_order", "implicit_derivatives"]


@summarized
@dataclass(frozen=True)
class SecondOrder:
    """Second-order moments of the outputs, declared units.

    The record :func:`second_order` returns: each output's mean and standard deviation from
    its second-order expansion y ~ y0 + g^T d + 1/2 d^T H d about the parameters' means,
    beside the first-order (DLM) standard deviation. Every array has one entry per output,
    in that output's declared unit.

    Parameters
    ----------
    output_names : tuple of str
        The outputs, in the order of the arrays.
    nominal : ndarray, shape (n_outputs,)
        y at the parameters' means (y0).
    mean : ndarray, shape (n_outputs,)
        Second-order mean, nominal + mean_shift.
    mean_shift : ndarray, shape (n_outputs,)
        1/2 tr(H Sigma): how far the mean moves from the nominal.
    std : ndarray, shape (n_outputs,)
        Second-order standard deviation.
    first_order_std : ndarray, shape (n_outputs,)
        sqrt(g^T Sigma g): the DLM's (the RSS of :attr:`mechtol.Sensitivity.rss`).

    Examples
    --------
    y = x^2 about x = 2, sigma = 0.1: the mean moves by sigma^2 and the variance is
    4 mu^2 sigma^2 + 2 sigma^4:

    >>> import mechtol
    >>> m = mechtol.Model("square")
    >>> _ = m.parameter("x", 2.0, sigma=0.1); _ = m.output("y", "x^2")
    >>> r = mechtol.second_order(mechtol.solve(m))
    >>> round(float(r.nominal[0]), 12), round(float(r.mean[0]), 12), round(float(r.mean_shift[0]), 12)
    (4.0, 4.01, 0.01)
    >>> round(float(r.std[0]) ** 2, 12), round(float(r.first_order_std[0]), 12)
    (0.1602, 0.4)
    """

    output_names: tuple
    nominal: np.ndarray
    mean: np.ndarray
    mean_shift: np.ndarray
    std: np.ndarray
    first_order_std: np.ndarray


def implicit_derivatives(subject: Solution | Model, solution: Solution | None = None):
    """y, dy/dX and the Hessians d2y_i/dX2 of the implicit solution at a position (internal units).

    ``implicit_derivatives(solution)``; the first API's ``implicit_derivatives(model, solution)``
    is accepted too. One CasADi Function per model (kept in its memo), differentiating
    through the rootfinder.
    """
    solution = solution_of(subject, reference=solution)

    def build():
        X = casadi.MX.sym("X", c.X.shape[0])
        U0 = casadi.MX.sym("U0", c.U.shape[0])
        q = casadi.MX.sym("q", c.q.shape[0])
        U = c.rootfinder(U0, casadi.vertcat(X, q)) if c.rootfinder is not None else U0
        y = c.output(X, U, q)
        hessians = [casadi.hessian(y[i], X)[0] for i in range(y.shape[0])]
        return casadi.Function("implicit_derivatives", [X, U0, q], [y, casadi.jacobian(y, X), *hessians])

    c = solution.compiled
    out = c.memo("implicit derivatives", build)(solution.X, solution.U, solution.q)
    y, J, *H = (np.array(o, dtype=float) for o in out)
    return y.ravel(), J, np.array(H).reshape(len(y.ravel()), c.X.shape[0], c.X.shape[0])


def second_order(solution: Solution | Model, at: Mapping[str, float] | None = None, *,
                 reference: Solution | None = None) -> SecondOrder:
    """Mean shift and variance of every output to second order about ``solution``.

    Each output is expanded to second order in the parameters' deviations d = X - mu
    through the implicit solution U(X): y ~ y0 + g^T d + 1/2 d^T H d, with the gradient g
    and the Hessian H of y(X) = g(X, U(X)) exact (CasADi differentiates through the
    rootfinder). For E[d] = 0 and Cov(d) = Sigma:

    - E[y] = y0 + 1/2 tr(H Sigma);
    - Var[y] = g^T Sigma g + E[(g^T d)(d^T H d)] + 1/4 Var(d^T H d);
    - normal parameters (correlated or not): the middle term vanishes and
      Var(d^T H d) = 2 tr((H Sigma)^2);
    - independent parameters of any distribution: the middle term is sum_j g_j H_jj m3_j
      and Var(d^T H d) = sum_j H_jj^2 (m4_j - sigma_j^4) + 2 sum_{j != k} H_jk^2 sigma_j^2
      sigma_k^2, m3_j and m4_j each distribution's third and fourth central moments.

    Correlated parameters of which one is not normal are refused.

    Parameters
    ----------
    solution : Solution or Model
        The position (from :func:`mechtol.solve`): the expansion is about the parameters'
        means there. A Model is the first API's way, solved at ``at`` (or rebound to
        ``reference``; see :func:`mechtol.solver.assembly.solution_of`).
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit (default: the
        declared values).
    reference : Solution, optional
        With a Model only: a solution already solved, whose position is used.

    Returns
    -------
    moments : SecondOrder
        The nominal, second-order mean, mean shift, second-order and first-order standard
        deviations of every output, in each output's declared unit.

    Raises
    ------
    MechtolError
        Correlated parameters of which one is not normal (their copula's moments are not
        carried), or a model with joint clearances or position zones (use Monte Carlo).
    ArgumentError
        ``solution`` is neither a Solution nor a Model, or ``at``/``reference`` come with
        a Solution.
    SolveError
        A Model that does not assemble at ``at``.
    NonFiniteError
        A mean shift or a sigma is not finite (a Hessian that overflows in the model's
        expressions there).

    Notes
    -----
    Not in the thesis, which linearises (a first-order Taylor series, Wittwer 2001,
    Section 4.3.1): ``first_order_std`` is its RSS, eq. (4.18); the mean shift and the
    second-order variance are the next terms of the same expansion.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.Model("square")
    >>> _ = m.parameter("x", 2.0, sigma=0.1); _ = m.output("y", "x^2")
    >>> r = mechtol.second_order(mechtol.solve(m))
    >>> round(float(r.mean_shift[0]), 12), round(float(r.std[0]) ** 2, 12)  # sigma^2; 4 mu^2 sigma^2 + 2 sigma^4
    (0.01, 0.1602)
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    clearances.refuse(c, "the second-order method")
    y, g, H = implicit_derivatives(ref)
    Sigma = c.parameter_covariance
    params = list(model.parameters.values())
    varied = c.varied
    normal = all(params[k].distribution == "normal" for k in varied)      # a fitted normal too
    correlated = bool(np.any(c.correlation[np.ix_(varied, varied)] != np.eye(len(varied))))
    if correlated and not normal:
        raise MechtolError("second-order moments with correlated parameters need them all normal")
    sig = c.sigma
    m3, m4 = (np.array(m) for m in zip(*[central_moments(p, c.x_scale[k]) if p.toleranced else (0.0, 0.0)
                                         for k, p in enumerate(params)])) if params else (np.zeros(0), np.zeros(0))
    shift, var, var1 = [], [], []
    for i in range(len(y)):
        Hi = H[i]
        shift.append(0.5 * np.trace(Hi @ Sigma))
        first = float(g[i] @ Sigma @ g[i])
        if normal:
            quad = 2.0 * np.trace(Hi @ Sigma @ Hi @ Sigma)
        else:
            diag = np.diag(Hi)
            off = Hi**2 * np.outer(sig**2, sig**2)
            np.fill_diagonal(off, 0.0)
            quad = float(np.sum(diag**2 * (m4 - sig**4)) + 2.0 * np.sum(off))
            # a skewed parameter: the linear and the quadratic term covary, Cov(g_j x_j, H_jj x_j^2 / 2) x 2
            first = first + float(np.sum(g[i] * diag * m3))
        var1.append(float(g[i] @ Sigma @ g[i]))
        var.append(first + 0.25 * quad)
    ys = c.y_scale
    shift = np.array(shift) / ys
    # as the DLM's stack-ups: a Hessian that overflows (or a negative variance of round-off's making
    # gone below zero) is an error naming the output, not a NaN in the table
    where = c.format_at(ref.q)
    sigma = np.sqrt(np.maximum(var, 0.0))
    non_finite(c.output_names, shift, "the second-order mean shift of output", where)
    non_finite(c.output_names, sigma, "the second-order sigma of output", where)
    return SecondOrder(c.output_names, y / ys, y / ys + shift, shift, sigma / ys, np.sqrt(var1) / ys)
