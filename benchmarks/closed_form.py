"""The Figure 4.1 four-bar solved in closed form (circle intersections), all samples at once: the
hand-written baseline of benchmarks/run.py. numpy and math only, so that the baseline scripts run as
whole processes pay numpy's import and nothing of mechtol's (they once imported run.py, and with it
mechtol and scipy.optimize: 0.8 s of the baseline's time).
"""

import math

import numpy as np


def _circles(cx, cy, R1, dx, dy, R2, side):
    """Vectorised circle intersection: centres (cx, cy) and (dx, dy); side picks the point."""
    ex, ey = dx - cx, dy - cy
    d = np.hypot(ex, ey)
    a = (R1**2 - R2**2 + d**2) / (2 * d)
    h = np.sqrt(R1**2 - a**2)
    ex, ey = ex / d, ey / d
    return cx + a * ex - side * h * ey, cy + a * ey + side * h * ex


def closed_form(X, theta6, sides):
    """The mechanism assembled by circle intersections, all samples at once (numpy)."""
    r1, r2, r3, r4, r5, r6, r7, r8, a3, b3 = X
    Cx, Cy = -r5 + r6 * math.cos(theta6), r6 * math.sin(theta6)
    Dx, Dy = _circles(0.0, 0.0, r8, Cx, Cy, r7, sides[0])
    th2 = np.arctan2(Dy, Dx)
    Ax, Ay = r2 * np.cos(th2), r2 * np.sin(th2)
    Bx, By = _circles(Ax, Ay, r3, r1, 0.0, r4, sides[1])
    th3 = np.arctan2(By - Ay, Bx - Ax)
    return np.array([Ax + a3 * np.cos(th3) - b3 * np.sin(th3), Ay + a3 * np.sin(th3) + b3 * np.cos(th3)])
