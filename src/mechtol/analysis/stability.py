"""The stability of an equilibrium, and where along a path it changes (issue 41, its first part).

A beam frame's equations are its nodal equilibrium h(U) = f_int(U) - f_ext = 0, so dh/dU on the free
degrees of freedom is its tangent stiffness K_T: symmetric (the loads are conservative), positive
definite where the state is stable. :func:`stability` counts K_T's negative eigenvalues (its inertia,
which no scaling of the unknowns changes, Sylvester's law); a frame with rigid bodies has their
constraints' multipliers among its unknowns, dh/dU = [[K, A^T], [A, 0]], and the count on the
constraints' manifold is that matrix's negative count less the number of constraints (Haynsworth).
:func:`stability_changes` finds, along a sweep, each place where the count changes (a limit point
of the controlling input, or a bifurcation where a mode the path does not follow appears), located
by bisection of the input to the solver's tolerance, with the critical mode there.

Examples
--------
A column clamped at its root and pushed along its axis at the other end (held from turning and from
moving across): the straight state loses its stability at the Euler load 4 pi^2 E I / L^2 (a
corotational mesh's buckling load converges as 1/n^2: 0.9 % high with 20 elements, 0.06 % with 80).

>>> import math, mechtol
>>> text = '''
... [problem]
... length_unit = "um"
... [parameters]
... L = 200.0
... [inputs]
... u = { value = 0.0, unit = "um", sweep = [0.0, 0.2, 5] }
... [frame]
... force_unit = "uN"
... [frame.nodes]
... root = [0, 0]
... tip = ["L", 0]
... [frame.beams]
... column = { from = "root", to = "tip", E = 169000, w = 2, t = 10, elements = 80 }
... [frame.supports]
... root = "fixed"
... tip = { ux = "-u", uy = 0, rz = 0 }
... '''
>>> change = stability_changes(mechtol.sweep(mechtol.loads(text)))[0]
>>> N = 169000 * 20 * change.value / 200                  # the straight column's axial force there
>>> round(N / (4 * math.pi**2 * 169000 * (10 * 2**3 / 12) / 200**2), 3)    # the mesh's O(1/n^2)
1.001
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, MechtolError
from ..solver.assembly import Solution, Sweep, solve
from ..solver.inertia import ZERO, count, stiffness
from ..tables import summarized

__all__ = ["Stability", "stability", "StabilityChange", "stability_changes", "ZERO"]


@summarized
@dataclass(frozen=True)
class Stability:
    """The inertia of the tangent stiffness at one state.

    Parameters
    ----------
    negative : int
        The number of negative eigenvalues on the free degrees of freedom (0: stable).
    zero : int
        The number within :data:`~mechtol.solver.inertia.ZERO` of 0 (a state at a critical point).
    smallest : float
        The smallest eigenvalue of the (symmetrised, unit-scaled) stiffness.
    mode : ndarray
        Its eigenvector, over the unknowns (declared units; normalised to a largest entry of 1).

    Examples
    --------
    >>> import numpy as np
    >>> Stability(0, 0, 1.0, np.ones(2)).stable
    True
    """

    negative: int
    zero: int
    smallest: float
    mode: np.ndarray

    @property
    def stable(self) -> bool:
        return self.negative == 0 and self.zero == 0


def _stiffness(solution: Solution):
    """K on the positions' unknowns, declared units, and the number of constraint multipliers."""
    return stiffness(solution.compiled, solution.model.frame, solution.X, solution.U, solution.q)


def stability(solution: Solution) -> Stability:
    """The number of negative eigenvalues of the tangent stiffness dh/dU at ``solution``.

    Parameters
    ----------
    solution : Solution
        An equilibrium of a model whose equations are a potential's gradient (a beam frame).

    Returns
    -------
    stability : Stability

    Raises
    ------
    ArgumentError
        The model is not a beam frame, or its dh/dU is not symmetric: it has no stiffness to count.

    Examples
    --------
    >>> import mechtol
    >>> stability(mechtol.solve(mechtol.load("problems/fixed_guided.toml"))).stable     # doctest: +SKIP
    True
    """
    if solution.model.frame is None:
        # a linkage's loops or a pseudo-rigid-body model mix closures, angles and forces: their dh/dU is no
        # stiffness, and a symmetric one by chance (a drawing's zones) would be counted meaninglessly
        raise ArgumentError("stability counts a beam frame's tangent stiffness ([frame] in a problem file): "
                            f"{solution.model.name} has none")
    K, m = _stiffness(solution)
    if K.size == 0:
        raise ArgumentError("the model has no unknowns: there is no stiffness to count")
    asym = np.abs(K - K.T).max() / max(np.abs(K).max(), 1e-300)
    if asym > 1e-6:
        raise ArgumentError(f"dh/dU is not symmetric (by {asym:.1e} of its largest entry): its equations are not an "
                            "equilibrium of conservative forces (a beam frame's are), so they have no stability to count")
    return Stability(*count(K, m))


@summarized
@dataclass(frozen=True)
class StabilityChange:
    """A place along a sweep where the number of negative eigenvalues changes.

    Parameters
    ----------
    value : float
        The input's value there (declared unit), located to ``tolerance``.
    before, after : int
        The negative counts on either side.
    mode : ndarray
        The critical mode: the eigenvector of the eigenvalue that changes sign, over the unknowns.
    tolerance : float
        The bracket's width at the end of the bisection (declared unit).

    Examples
    --------
    >>> import numpy as np
    >>> StabilityChange(1.5, 0, 1, np.ones(3), 1e-9).after
    1
    """

    value: float
    before: int
    after: int
    mode: np.ndarray
    tolerance: float


def stability_changes(positions: Sweep, *, rtol: float = 1e-10) -> list[StabilityChange]:
    """Each place along ``positions`` where the tangent stiffness's negative count changes, by bisection
    of the swept input (solved from the bracket's nearer end) to ``rtol`` of the sweep's span.

    Parameters
    ----------
    positions : Sweep
        A sweep of an equilibrium model (a beam frame).
    rtol : float, default 1e-10
        The bracket's final width, relative to the sweep's span.

    Returns
    -------
    changes : list of StabilityChange

    Raises
    ------
    ArgumentError
        The model's dh/dU is not symmetric (see :func:`stability`).

    Examples
    --------
    The module's clamped column (its text ``text``): one change, 0 to 1 negative eigenvalue, at the
    Euler load.

    >>> import mechtol
    >>> [(c.before, c.after) for c in stability_changes(mechtol.sweep(mechtol.loads(text)))][:1]  # doctest: +SKIP
    [(0, 1)]
    """
    counts = [stability(positions.solution(k)) for k in range(len(positions.values))]
    span = float(abs(positions.values[-1] - positions.values[0])) or 1.0
    out = []
    for k in range(len(counts) - 1):
        if counts[k].negative == counts[k + 1].negative:
            continue
        lo, hi = float(positions.values[k]), float(positions.values[k + 1])
        s_lo, s_hi = positions.solution(k), positions.solution(k + 1)
        n_lo = counts[k].negative
        while abs(hi - lo) > rtol * span:
            mid = 0.5 * (lo + hi)
            try:
                s_mid = solve(positions.model, {**positions.solution(k).at, positions.input: mid},
                              guess=s_lo.unknowns, parameters=_declared(positions))
            except MechtolError:
                break
            if stability(s_mid).negative == n_lo:
                lo, s_lo = mid, s_mid
            else:
                hi, s_hi = mid, s_mid
        out.append(StabilityChange(0.5 * (lo + hi), n_lo, counts[k + 1].negative, stability(s_hi).mode, abs(hi - lo)))
    return out


def _declared(positions: Sweep) -> dict:
    """The sweep's parameters, declared units (a sweep of a non-nominal design keeps its design)."""
    c = positions.model.compiled
    return {n: float(v) for n, v in zip(c.parameter_names, positions.X / c.x_scale) if n in positions.model.parameters}
