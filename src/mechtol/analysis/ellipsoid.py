"""The trivariate normal model of a spatial point's position error: the error ellipsoid.

The three-dimensional counterpart of thesis Section 4.4 (:mod:`mechtol.analysis.ellipse`): a spatial
point P = (P.x, P.y, P.z) has the covariance V = S Sigma_X S^T (4.19-4.20 with a third row);
its principal variances V1 >= V2 >= V3 and axes are V's eigenvalues and eigenvectors, and its
contours of equal probability are ellipsoids with semi-axes n sigma_i. The probability of
lying inside the n-sigma ellipsoid is chi-square with 3 degrees of freedom at n^2 (97.071 % for
n = 3, against 98.889 % for the ellipse: the same sigma level holds less in 3-D).

The error normal to a spatial path is the error in the plane normal to its tangent dP/dq: the
2-D ellipse there (covariance N^T V N, N an orthonormal basis of the plane), and its n-sigma
extent n sqrt(lambda_max(N^T V N)), reached along the plane's direction of largest spread. In
the plane this is (4.26)-(4.27) again; a planar path's normal "plane" is its normal line.

Examples
--------
>>> import numpy as np
>>> e = Ellipsoid(np.zeros(3), np.diag([4.0, 1.0, 9.0]))
>>> e.sigmas.tolist(), e.axes[:, 0].tolist()
([3.0, 2.0, 1.0], [0.0, 0.0, 1.0])
>>> round(contour_yield(3.0, 3), 5)
0.97071
>>> spread, u = normal_spread([1.0, 0.0, 0.0], np.diag([5.0, 4.0, 1.0]))
>>> float(spread), u.round(12).tolist()           # the path along x: the y-z plane, largest along y
(2.0, [0.0, 1.0, 0.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..tables import summarized
from .dlm import Sensitivity
from .ellipse import Ellipse, contour_yield, path_normal

__all__ = ["Ellipsoid", "ellipsoid", "normal_plane", "normal_spread", "contour_yield"]


def _fixed_signs(vectors: np.ndarray) -> np.ndarray:
    """Each column turned so that its largest component is positive (a unique answer)."""
    k = np.argmax(np.abs(vectors), axis=0)
    return vectors * np.sign(vectors[k, np.arange(vectors.shape[1])])


def normal_plane(tangent) -> np.ndarray:
    """An orthonormal basis (3 x 2) of the plane normal to a spatial path's tangent.

    NaN where the tangent is zero: the point does not move there.
    """
    t = np.asarray(tangent, dtype=float)
    norm = np.linalg.norm(t)
    if not norm > 0:
        return np.full((3, 2), np.nan)
    t = t / norm
    # the coordinate axis least along t, made orthogonal to t, then the third by the cross product
    e = np.eye(3)[int(np.argmin(np.abs(t)))]
    n1 = e - (e @ t) * t
    n1 /= np.linalg.norm(n1)
    return np.stack([n1, np.cross(t, n1)], axis=1)


def normal_spread(tangent, covariance) -> tuple[float, np.ndarray]:
    """The standard deviation of a point's error normal to its path, and the direction it is
    largest along: along the path normal (a planar point) or, in 3-D, the largest spread of
    the 2-D ellipse in the normal plane, sqrt(lambda_max(N^T V N))."""
    V = np.asarray(covariance, dtype=float)
    if V.shape == (2, 2):
        u = path_normal(tangent)
        return float(math.sqrt(max(u @ V @ u, 0.0))), u
    N = normal_plane(tangent)
    if not np.all(np.isfinite(N)):
        return float("nan"), np.full(3, np.nan)
    w, v = np.linalg.eigh(N.T @ V @ N)
    u = N @ v[:, -1]
    return float(math.sqrt(max(w[-1], 0.0))), _fixed_signs(u[:, None])[:, 0]


@summarized
@dataclass(frozen=True)
class Ellipsoid:
    """The trivariate normal model of a spatial point: centre (nominal position) and covariance.

    Attributes
    ----------
    center : ndarray, shape (3,)
    covariance : ndarray, shape (3, 3)
    names : tuple of str
        The three outputs, e.g. ("M.x", "M.y", "M.z").
    """

    center: np.ndarray
    covariance: np.ndarray
    names: tuple[str, str, str] = ("x", "y", "z")

    @property
    def variances(self) -> np.ndarray:
        """The principal variances V1 >= V2 >= V3 (round-off below 0 clipped)."""
        return np.maximum(np.linalg.eigvalsh(self.covariance)[::-1], 0.0)

    @property
    def sigmas(self) -> np.ndarray:
        return np.sqrt(self.variances)

    @property
    def axes(self) -> np.ndarray:
        """The principal axes as columns (3 x 3), in the order of :attr:`variances`; each turned
        so that its largest component is positive."""
        _, v = np.linalg.eigh(self.covariance)
        return _fixed_signs(v[:, ::-1])

    def sigma_level(self, point) -> float:
        """The sigma level of a point: its Mahalanobis distance from the centre."""
        d = np.asarray(point, dtype=float) - self.center
        return float(math.sqrt(d @ np.linalg.solve(self.covariance, d)))

    def inside(self, points, n: float) -> np.ndarray:
        """Mask of the points (k x 3, absolute) inside the n-sigma ellipsoid."""
        d = np.asarray(points, dtype=float) - self.center
        m2 = np.einsum("ki,ij,kj->k", d, np.linalg.inv(self.covariance), d)
        return m2 <= n * n

    def yield_(self, n: float) -> float:
        """P(inside the n-sigma ellipsoid) of the normal model: chi-square(3) at n^2."""
        return contour_yield(n, 3)

    def projection(self, i: int, j: int) -> Ellipse:
        """The shadow of the ellipsoid on the plane of outputs i and j: the marginal 2-D normal,
        whose n-sigma ellipse is exactly the outline of the n-sigma ellipsoid seen along the third axis."""
        k = [i, j]
        return Ellipse(self.center[k], self.covariance[np.ix_(k, k)], (self.names[i], self.names[j]))

    def max_normal_error(self, tangent, n: float = 3.0) -> tuple[float, np.ndarray]:
        """The n-sigma error normal to the path in the normal plane, and its direction."""
        spread, u = normal_spread(tangent, self.covariance)
        return n * spread, u


def ellipsoid(sens: Sensitivity, center, outputs: tuple[str, str, str]) -> Ellipsoid:
    """The trivariate normal model of three outputs from DLM sensitivities."""
    i = [sens.output_names.index(o) for o in outputs]
    return Ellipsoid(np.asarray(center, dtype=float), sens.covariance[np.ix_(i, i)], tuple(outputs))
