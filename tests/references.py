"""Independent references for the tests: mechanisms solved in closed form, with numpy only.

Nothing here imports mechtol: these are the second methods the tests hold mechtol's CasADi graph,
rootfinder, IPOPT and Monte Carlo against. One copy of each, shared by every test that needs it
(tests/model/reference_kinematics.py, the independent reader and solver of Pyslvs and PMKS
sources, builds on :func:`circles`).

The offset slider-crank (problems/slider_crank.toml; Shigley & Uicker, Theory of Machines and
Mechanisms, the slider-crank's position analysis): the crank r2 at theta2 about the origin, the
coupler r3 to the slider on the line y = e. The coupler climbs s = e - r2 sin theta2, so
sin theta3 = s / r3 and the slider sits at x = r2 cos theta2 + sqrt(r3^2 - s^2).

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


def slider_crank_x(r2, r3, e, theta2):
    """The offset slider-crank's slider position x = r2 cos theta2 + sqrt(r3^2 - (e - r2 sin theta2)^2)
    (theta2 in radians; arrays broadcast)."""
    return r2 * np.cos(theta2) + np.sqrt(r3**2 - (e - r2 * np.sin(theta2)) ** 2)


def slider_crank(r2, r3, e, theta2):
    """The offset slider-crank at theta2 (radians): x, theta3 (deg), and their derivatives in r2, r3
    and e, by hand ({name: dx/dz}, {name: dtheta3/dz in deg per length}).

    With s = e - r2 sin theta2 and w = sqrt(r3^2 - s^2) = r3 cos theta3: dx/dr2 = cos theta2 +
    s sin theta2 / w, dx/dr3 = r3 / w, dx/de = -s / w; dtheta3/dz = d(s/r3)/dz / cos theta3.
    """
    s = e - r2 * math.sin(theta2)         # height the coupler has to climb
    w = math.sqrt(r3**2 - s**2)           # its horizontal extent, r3 cos(theta3)
    x = r2 * math.cos(theta2) + w
    theta3 = math.asin(s / r3)
    dx = {"r2": math.cos(theta2) + s * math.sin(theta2) / w, "r3": r3 / w, "e": -s / w}
    dth = {"r2": -math.sin(theta2) / w, "r3": -s / (r3 * w), "e": 1.0 / w}
    return x, math.degrees(theta3), dx, {k: math.degrees(v) for k, v in dth.items()}


def circle_nearest(c1, r1, c2, r2, near):
    """The intersection of the circles (c1, r1) and (c2, r2) nearest the point ``near``: a dyad closed
    on the branch it was on (2-vectors)."""
    points = [np.array(circles(c1[0], c1[1], r1, c2[0], c2[1], r2, side), dtype=float) for side in (1, -1)]
    if not np.all(np.isfinite(points)):
        raise ValueError(f"the circles about {c1} (radius {r1}) and {c2} (radius {r2}) do not meet")
    return min(points, key=lambda p: np.linalg.norm(p - np.asarray(near, dtype=float)))

