"""The bivariate normal model of a point's position error (thesis Section 4.4).

The covariance of a planar point P = (P.x, P.y),

    V = [[Vx, Vxy], [Vxy, Vy]]                         (4.19), Vxy = sum_j S_xj S_yj sigma_j^2 (4.20)

has the principal variances

    V1,2 = (Vx + Vy)/2 +- sqrt(Vxy^2 + ((Vy - Vx)/2)^2)  (4.21), (4.22)

and its contours of equal probability are ellipses with semi-axes n sigma1 and
n sigma2 (sigma_i = sqrt(V_i)) for the sigma level n. The rotation

    theta_R = 1/2 atan2(2 Vxy, Vy - Vx)                  (4.23, with atan2)

is the angle from the +y axis to the major axis, measured towards +x
(clockwise): the major axis points along (sin theta_R, cos theta_R). With
atan2, theta_R always lands on the major axis, never the minor one (the
ambiguity the thesis notes for the plain arctangent).

The probability of lying inside the n-sigma contour is the chi-square
distribution with 2 degrees of freedom at n^2 (98.889 % for n = 3); the sigma
level of a point is its Mahalanobis distance from the centre.

The error normal to a point's path is measured along the path's unit normal
u (:func:`path_normal`, the tangent dP/dq turned a quarter turn): the n-sigma
maximum normal error is n sqrt(u^T V u) (4.26-4.27).

Examples
--------
>>> import numpy as np
>>> e = Ellipse(np.zeros(2), np.array([[1.0, 0.0], [0.0, 4.0]]))
>>> float(e.sigma1), float(e.sigma2), float(np.degrees(e.theta_R))
(2.0, 1.0, 0.0)
>>> round(contour_yield(3), 5)
0.98889
>>> round(sigma_level_of_probability(0.98889), 3)
3.0
>>> path_normal([3.0, 0.0]).tolist()
[-0.0, 1.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from ..tables import summarized
from .dlm import Sensitivity

__all__ = ["Ellipse", "ellipse", "contour_yield", "sigma_level_of_probability", "path_normal"]


def contour_yield(n: float, dof: int = 2) -> float:
    """Probability of lying inside the n-sigma contour: chi-square(dof) at n^2.

    One and two degrees of freedom in closed form, erf(n / sqrt 2) and 1 - exp(-n^2 / 2): within an ulp
    of the exact value (scipy's chdtr is up to 37 ulps from it at one degree; the tests check both), and
    no scipy.special to import (0.3 s of every Monte Carlo command's start); more by scipy.special.chdtr.
    """
    if dof == 1:
        return math.erf(n / math.sqrt(2.0))
    if dof == 2:
        return -math.expm1(-0.5 * n * n)
    from scipy import special
    return float(special.chdtr(dof, n * n))


def sigma_level_of_probability(p: float, dof: int = 2) -> float:
    """The sigma level n whose contour holds probability p (the inverse of :func:`contour_yield`)."""
    from scipy import special
    if not 0.0 <= p < 1.0:
        raise ArgumentError(f"a probability in [0, 1) is needed, got {p}")
    return float(math.sqrt(2 * special.gammaincinv(dof / 2, p)))      # the chi-square quantile


def path_normal(tangent) -> np.ndarray:
    """The unit normal of a planar path from its tangent dP/dq: (-t_y, t_x) / ``|t|``.

    ``tangent`` has shape (2,) or (n, 2) (one row per position). NaN where the tangent
    is zero: the point does not move there and its path has no normal.
    """
    t = np.asarray(tangent, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        if t.ndim == 1:
            return np.array([-t[1], t[0]]) / np.linalg.norm(t)
        return np.stack([-t[:, 1], t[:, 0]], axis=1) / np.linalg.norm(t, axis=1)[:, None]


@summarized
@dataclass(frozen=True)
class Ellipse:
    """The bivariate normal model of a point: centre (nominal position) and covariance.

    The DLM's model of a planar point's position error (thesis Section 4.4): its
    contours of equal probability are ellipses with semi-axes n sigma1 and n sigma2 for
    the sigma level n, rotated by ``theta_R``. The methods give the n-sigma contour
    (:meth:`contour`), the sigma level of a point (:meth:`sigma_level`, its Mahalanobis
    distance from the centre), which points lie inside a contour (:meth:`inside`) and the
    largest error normal to the point's path (:meth:`max_normal_error`). The probability
    of lying inside the n-sigma contour is chi-square with 2 degrees of freedom at n^2
    (:func:`mechtol.analysis.ellipse.contour_yield`: 98.889 % for n = 3).

    Parameters
    ----------
    center : ndarray, shape (2,)
        The nominal position of the point (absolute), in the outputs' declared length unit.
    covariance : ndarray, shape (2, 2)
        V = [[Vx, Vxy], [Vxy, Vy]], in that unit squared: thesis eq. (4.19), from the DLM
        as S Sigma_X S^T (:attr:`mechtol.Sensitivity.covariance`).
    names : tuple of str, default ("x", "y")
        The two outputs, e.g. ("P.x", "P.y").

    Attributes
    ----------
    Vx : float
        ``covariance[0, 0]``, the variance of x (unit squared).
    Vy : float
        ``covariance[1, 1]``, the variance of y (unit squared).
    Vxy : float
        ``covariance[0, 1]``, the covariance of x and y (unit squared), eq. (4.20).
    V1 : float
        Major principal variance, eq. (4.21) (unit squared).
    V2 : float
        Minor principal variance, eq. (4.22), clipped at 0 against round-off.
    sigma1 : float
        sqrt(V1): the major semi-axis of the 1-sigma contour (length unit).
    sigma2 : float
        sqrt(V2): the minor semi-axis of the 1-sigma contour (length unit).
    theta_R : float
        Rotation, eq. (4.23) with atan2, in radians: the angle from the +y axis to the major
        axis, measured towards +x (clockwise); the major axis points along
        (sin theta_R, cos theta_R).
    axes : tuple of ndarray
        Unit vectors of the (major, minor) axes in the x-y frame.

    Raises
    ------
    ArgumentError
        A centre or covariance of the wrong shape or not finite, a covariance that is not
        symmetric positive semi-definite; :meth:`sigma_level`, :meth:`inside` and
        :meth:`contour` of a singular one; :meth:`max_normal_error` for a zero tangent.

    Notes
    -----
    Wittwer 2001, Section 4.4.1: eqs. (4.19)-(4.23) for the covariance, principal variances
    and rotation, (4.25) for the contour and (4.26)-(4.27) for the maximum normal error;
    the yield is chi-square with 2 degrees of freedom. With atan2, ``theta_R`` always lands
    on the major axis, never the minor one (the ambiguity the thesis notes for the plain
    arctangent). An Ellipse is usually made by :func:`mechtol.compare` (its ``ellipse``,
    for the model's point) or :func:`mechtol.analysis.ellipse.ellipse`.

    Examples
    --------
    A point P = (a, b) with sigma_a = 0.1 and sigma_b = 0.2 (tol/3): the major axis is +y.

    >>> import math
    >>> import mechtol
    >>> m = mechtol.Model("point")
    >>> _ = m.parameter("a", 2.0, tol=0.3); _ = m.parameter("b", 1.0, tol=0.6)
    >>> _ = m.output("P", vector=["a @ 0", "b @ pi/2"])
    >>> e = mechtol.compare(mechtol.solve(m), methods=["dlm"]).ellipse
    >>> e.names, round(e.sigma1, 6), round(e.sigma2, 6), round(math.degrees(e.theta_R), 6)
    (('P.x', 'P.y'), 0.2, 0.1, 0.0)
    >>> e.contour(n=3, num=5).round(6).tolist()
    [[2.3, 1.0], [2.0, 1.6], [1.7, 1.0], [2.0, 0.4], [2.3, 1.0]]
    >>> round(e.sigma_level([2.3, 1.0]), 6), e.inside([[2.29, 1.0], [2.31, 1.0]], n=3).tolist()
    (3.0, [True, False])

    The 3-sigma error normal to a path at 45 deg is 3 sqrt(u^T V u), u = (-1, 1)/sqrt(2):

    >>> import numpy as np
    >>> e = mechtol.Ellipse(np.array([2.0, 1.0]), np.array([[0.01, 0.0], [0.0, 0.04]]), ("P.x", "P.y"))
    >>> distance, _ = e.max_normal_error([1.0, 1.0], n=3)
    >>> bool(abs(distance - 3 * math.sqrt((0.01 + 0.04) / 2)) < 1e-12)
    True
    """

    center: np.ndarray
    covariance: np.ndarray
    names: tuple[str, str] = ("x", "y")

    def __post_init__(self):
        # a list is taken as the array it means; anything else is refused here, not deep in a property
        center = np.asarray(self.center, dtype=float)
        covariance = np.asarray(self.covariance, dtype=float)
        if center.shape != (2,) or covariance.shape != (2, 2) or not (np.all(np.isfinite(center))
                                                                    and np.all(np.isfinite(covariance))):
            raise ArgumentError(f"an Ellipse needs a finite centre of 2 and a finite 2 x 2 covariance, got shapes "
                                f"{center.shape} and {covariance.shape}")
        if not np.allclose(covariance, covariance.T, rtol=1e-12, atol=0.0) or np.linalg.eigvalsh(covariance)[0] < \
                -1e-12 * max(abs(covariance).max(), 1e-300):
            raise ArgumentError("an Ellipse's covariance must be symmetric and positive semi-definite")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "covariance", covariance)

    def _regular(self, what: str) -> None:
        if self.V2 <= 0:
            raise ArgumentError(f"the covariance is singular: {what} (the contour is a line, not an ellipse)")

    @property
    def Vx(self) -> float:
        return float(self.covariance[0, 0])

    @property
    def Vy(self) -> float:
        return float(self.covariance[1, 1])

    @property
    def Vxy(self) -> float:
        return float(self.covariance[0, 1])

    @property
    def V1(self) -> float:
        """Major principal variance (4.21)."""
        return (self.Vx + self.Vy) / 2 + math.hypot(self.Vxy, (self.Vy - self.Vx) / 2)

    @property
    def V2(self) -> float:
        """Minor principal variance (4.22); clipped at 0 against round-off."""
        return max(0.0, (self.Vx + self.Vy) / 2 - math.hypot(self.Vxy, (self.Vy - self.Vx) / 2))

    @property
    def sigma1(self) -> float:
        return math.sqrt(self.V1)

    @property
    def sigma2(self) -> float:
        return math.sqrt(self.V2)

    @property
    def theta_R(self) -> float:
        """Rotation (4.23) in radians: from +y to the major axis, towards +x."""
        return 0.5 * math.atan2(2 * self.Vxy, self.Vy - self.Vx)

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors of the (major, minor) axes in the x-y frame."""
        t = self.theta_R
        return np.array([math.sin(t), math.cos(t)]), np.array([math.cos(t), -math.sin(t)])

    def _principal(self, phi):
        """Points of the unit-n contour at polar angle phi of the principal frame (4.25).

        In the principal frame the first coordinate runs along the minor axis
        (sigma2) and the second along the major axis (sigma1).
        """
        r = 1.0 / np.sqrt(np.cos(phi) ** 2 / self.V2 + np.sin(phi) ** 2 / self.V1)
        return r * np.cos(phi), r * np.sin(phi)

    def _to_xy(self, a, b):
        major, minor = self.axes
        return np.outer(a, minor) + np.outer(b, major)

    def contour(self, n: float = 3.0, num: int = 361) -> np.ndarray:
        """Points (num x 2, absolute positions) of the n-sigma contour, from (4.25)."""
        if self.V2 <= 0:
            raise ArgumentError("the covariance is singular: the contour is a line, not an ellipse")
        a, b = self._principal(np.linspace(0.0, 2 * np.pi, num))
        return self.center + n * self._to_xy(a, b)

    def sigma_level(self, point) -> float:
        """The sigma level of a point: its Mahalanobis distance from the centre."""
        self._regular("no point has a sigma level")
        d = np.asarray(point, dtype=float) - self.center
        return float(math.sqrt(d @ np.linalg.solve(self.covariance, d)))

    def max_normal_error(self, tangent, n: float = 3.0) -> tuple[float, np.ndarray]:
        """Largest distance of the n-sigma contour from the path line, and the point there.

        ``tangent`` is the direction of the path (dP/dq). Equations (4.26)-(4.27):
        in the principal frame the contour point whose tangent is parallel to
        the path has polar angle phi with tan(phi) = -(1/m_o) V1/V2, m_o the
        path's slope in that frame; (4.25) gives its radius. The distance
        equals n sqrt(u^T V u) for the unit normal u of the path (checked in
        the tests). Returns (distance, point relative to the centre).
        """
        t = np.asarray(tangent, dtype=float)
        if t.shape != (2,) or not np.all(np.isfinite(t)) or not np.any(t):
            raise ArgumentError(f"the path's tangent must be a finite, nonzero 2-vector, got {tangent!r}: a point "
                                "that does not move has no path normal")
        t = t / np.linalg.norm(t)
        major, minor = self.axes
        tx, ty = t @ minor, t @ major          # path direction in the principal frame
        if self.V2 <= 0:
            point = n * self.sigma1 * major
        else:
            # slope m_o = ty/tx; tan(phi) = -(tx/ty) V1/V2, written with atan2 (no division by 0)
            phi = math.atan2(-tx * self.V1, ty * self.V2)
            a, b = self._principal(phi)
            point = n * self._to_xy(np.atleast_1d(a), np.atleast_1d(b))[0]
        distance = float(point @ path_normal(tangent))
        if distance < 0:
            point, distance = -point, -distance
        return distance, point

    def inside(self, points, n: float) -> np.ndarray:
        """Mask of the points (k x 2, absolute) inside the n-sigma contour."""
        self._regular("inside a contour is undefined")
        d = np.asarray(points, dtype=float) - self.center
        m2 = np.einsum("ki,ij,kj->k", d, np.linalg.inv(self.covariance), d)
        return m2 <= n * n


def ellipse(sens: Sensitivity, center, outputs: tuple[str, str]) -> Ellipse:
    """The bivariate normal model of two outputs from DLM sensitivities (4.19)-(4.20)."""
    i = [sens.output_names.index(o) for o in outputs]
    V = sens.covariance[np.ix_(i, i)]
    return Ellipse(np.asarray(center, dtype=float), V, tuple(outputs))
