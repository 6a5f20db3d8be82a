"""The inertia of a beam frame's tangent stiffness: how many of its eigenvalues are negative.

A beam frame's equations are its nodal equilibrium h(U) = f_int(U) - f_ext = 0, so dh/dU on the
positions' unknowns is its tangent stiffness K_T: symmetric (the loads are conservative), positive
definite where the state is stable. Its inertia does not change under a scaling of the unknowns
(Sylvester's law of inertia: the scaling is a congruence). A frame with rigid bodies has their
constraints' multipliers among its unknowns, dh/dU = [[K, A^T], [A, 0]], and the count on the
constraints' manifold is that matrix's negative count less the number of constraints (Haynsworth).

The solver counts it where it answers a frame's position (:func:`mechtol.solve` refuses a state
continued from rest that is unstable); :func:`mechtol.analysis.stability.stability` reports it.

Examples
--------
A diagonal stiffness with one negative and one vanishing eigenvalue, no rigid bodies:

>>> import numpy as np
>>> negative, zero, smallest, mode = count(np.diag([2.0, -1.0, 0.0]), 0)
>>> negative, zero, smallest, mode.tolist()
(1, 1, -1.0, [0.0, 1.0, 0.0])
"""

from __future__ import annotations

import numpy as np

from .newton import linearize

__all__ = ["ZERO", "count", "stiffness", "negative_count", "Counter", "constraints"]

#: an eigenvalue within this fraction of the largest |eigenvalue| counts as zero (neither sign)
ZERO = 1e-12


def stiffness(c, frame, X, U, q) -> tuple[np.ndarray, int]:
    """K on the positions' unknowns (rates and forces left out), scaled to declared units, and the
    number of constraint multipliers among them (``c`` a CompiledModel, ``frame`` its model's frame)."""
    n = c.n_positions
    B = linearize(c, X, U, q).B[:n, :n]
    # internal units -> declared ones (a congruence: the inertia does not change)
    return B * c.u_scale[:n][None, :], constraints(frame)


def count(K: np.ndarray, constraints: int) -> tuple[int, int, float, np.ndarray]:
    """(negative, zero, smallest, mode) of the symmetric part of K, less ``constraints`` multipliers.

    ``mode`` is the smallest eigenvalue's eigenvector, normalised to a largest entry of 1.
    """
    w, v = np.linalg.eigh(0.5 * (K + K.T))
    tol = ZERO * np.abs(w).max()
    negative = int(np.sum(w < -tol)) - constraints
    mode = v[:, 0] / np.abs(v[:, 0]).max()
    return max(negative, 0), int(np.sum(np.abs(w) <= tol)), float(w[0]), mode


def negative_count(c, frame, X, U, q) -> int:
    """The number of negative eigenvalues of the frame's tangent stiffness at (X, U, q)."""
    K, m = stiffness(c, frame, X, U, q)
    return count(K, m)[0] if K.size else 0


class Counter:
    """The negative count of a frame's tangent stiffness from dh/dU, for :func:`mechtol.solver.newton.walk`.

    ``negative`` is the count at the walk's last accepted state (None before its first); ``changes``
    lists each step across which it changed, as (s_before, s_after, count_before, count_after) in the
    walk's path parameter.
    """

    def __init__(self, c, frame):
        self.n, self.scale = c.n_positions, c.u_scale[:c.n_positions]
        self.m = constraints(frame)
        self.negative, self.changes = None, []

    def __call__(self, B) -> int:
        K = B[:self.n, :self.n] * self.scale[None, :]
        if not K.size:
            return 0
        if not self.m:
            # the common case, a stable state: a Cholesky factorisation succeeds (a tenth of the
            # eigenvalues' cost on a frame of 400 unknowns); a frame with rigid bodies (their
            # multipliers make K a saddle) and an unstable state have their eigenvalues counted
            try:
                np.linalg.cholesky(0.5 * (K + K.T))
                return 0
            except np.linalg.LinAlgError:
                pass
        return count(K, self.m)[0]


def constraints(frame) -> int:
    """The rigid bodies' constraint multipliers among a frame's unknowns (3 per rigid line)."""
    return 0 if frame is None else sum(3 for ln in frame.lines if ln.rigid)
