"""Independent references for the tests: mechanisms solved in closed form, with numpy only.

Nothing here imports mechtol: these are the second methods the tests hold mechtol's CasADi graph,
rootfinder, IPOPT and Monte Carlo against.

The Fig. 4.1 mechanism (thesis Figure 4.1 / A.1, dimensions of problems/fig41_reconstruction.md):
O2 at the origin, O4 at (r1, 0), the crank pivot O6 at (-r5, 0). The crank r6 at theta6 ends at C;
link 2 (r8 to the joint D of r7, r2 to the joint A of the coupler) turns about O2; the coupler r3
joins A to B on the rocker r4 about O4; the coupler point P is A + a3 along r3 + b3 normal to it.
Each loop is closed by intersecting two circles.
"""

import math

import numpy as np

#: the parameter order of problems/fourbar_fig41*.toml
FIG41_NAMES = ("r1", "r2", "r3", "r4", "r5", "r6", "r7", "r8", "a3", "b3")
#: the nominal branch: the intersections left of C->O2 and right of A->O4 (the sides that
#: reproduce the pose at theta6 = 120 deg printed in fig41_reconstruction.md)
FIG41_SIDES = (-1, 1)


def circles(cx, cy, r1, dx, dy, r2, side):
    """Intersection of the circle about c of radius r1 with the one about d of radius r2.

    ``side`` (+1 or -1) picks the point left or right of c -> d. Arrays broadcast; where the
    circles do not meet, the result is NaN.
    """
    ex, ey = dx - cx, dy - cy
    d = np.hypot(ex, ey)
    a = (r1**2 - r2**2 + d**2) / (2 * d)
    with np.errstate(invalid="ignore"):
        h = np.sqrt(r1**2 - a**2)
    ex, ey = ex / d, ey / d
    return cx + a * ex - side * h * ey, cy + a * ey + side * h * ex


def fig41(X, theta6, sides=FIG41_SIDES):
    """Angles (theta2, theta3, theta4, theta7, rad) and the coupler point P of the Fig. 4.1 mechanism.

    ``X`` is a sequence of the ten lengths in FIG41_NAMES order (numbers or arrays of samples),
    ``theta6`` the crank angle in radians. Returns ``(angles, P)`` with P = (P.x, P.y).
    """
    r1, r2, r3, r4, r5, r6, r7, r8, a3, b3 = (np.asarray(x, dtype=float) for x in X)
    Cx, Cy = -r5 + r6 * math.cos(theta6), r6 * math.sin(theta6)
    Dx, Dy = circles(0.0, 0.0, r8, Cx, Cy, r7, sides[0])
    th2 = np.arctan2(Dy, Dx)
    Ax, Ay = r2 * np.cos(th2), r2 * np.sin(th2)
    Bx, By = circles(Ax, Ay, r3, r1, 0.0, r4, sides[1])
    th3 = np.arctan2(By - Ay, Bx - Ax)
    th4 = np.arctan2(By, Bx - r1)
    th7 = np.arctan2(Dy - Cy, Dx - Cx)
    P = np.array([Ax + a3 * np.cos(th3) - b3 * np.sin(th3), Ay + a3 * np.sin(th3) + b3 * np.cos(th3)])
    return np.array([th2, th3, th4, th7]), P


def fig41_point(X, theta6, sides=FIG41_SIDES):
    """The coupler point P = (P.x, P.y) alone; see :func:`fig41`."""
    return fig41(X, theta6, sides)[1]


def hessian_diagonal(f, x, h):
    """d^2 f / dx_i^2 at x by central second differences of step h_i, for a vector-valued f.

    The truncation error is h^2 f''''/12; the round-off about 4 eps |f| / h^2.
    """
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x))
    out = np.empty((len(x),) + f0.shape)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h[i] if np.ndim(h) else h
        out[i] = (np.asarray(f(x + e)) - 2 * f0 + np.asarray(f(x - e))) / e[i] ** 2
    return out
