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

from ..errors import MechtolError
from ..model import clearances
from ..model.distributions import central_moments
from ..model.model import Model
from ..solver.assembly import Solution, solution_of

__all__ = ["SecondOrder", "second_order", "implicit_derivatives"]


@dataclass(frozen=True)
class SecondOrder:
    """Second-order moments of the outputs, declared units.

    Attributes
    ----------
    output_names : tuple
    nominal : ndarray
        y at the parameters' means.
    mean : ndarray
        Second-order mean, nominal + mean_shift.
    mean_shift : ndarray
        1/2 tr(H Sigma).
    std : ndarray
        Second-order standard deviation.
    first_order_std : ndarray
        sqrt(g^T Sigma g): the DLM's.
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
    """Mean shift and variance of every output to second order about ``solution`` (see the
    module docstring; ``(model, at)`` and ``reference=`` as in :func:`mechtol.solver.assembly.solution_of`).

    Raises
    ------
    MechtolError
        Correlated parameters of which one is not normal.
    """
    ref = solution_of(solution, at, reference=reference)
    model, c = ref.model, ref.compiled
    clearances.refuse(c, "the second-order moments")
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
    return SecondOrder(c.output_names, y / ys, y / ys + shift, shift, np.sqrt(var) / ys, np.sqrt(var1) / ys)
