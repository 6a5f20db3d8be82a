"""ISO 2768-1 general tolerances: what a drawing's "ISO 2768-m" gives a length or an angle.

Table 1 (linear dimensions, +- mm, by nominal size) and table 3 (angular dimensions, by the length of
the shorter leg) for the classes f (fine), m (medium), c (coarse) and v (very coarse).

>>> iso2768("m", 50.0), iso2768("f", 2.0), round(iso2768("m", 60.0, angle=True) * 60)
(0.3, 0.05, 20)
"""

from __future__ import annotations

import math

from ..errors import ProblemError, did_you_mean

__all__ = ["iso2768", "ISO_2768_CLASSES"]

#: ISO 2768-1 general tolerances. Linear: (upper end of the nominal range, mm) -> +- mm per class f, m,
#: c, v (None: not given); angular: (upper end of the shorter leg, mm) -> +- degrees
_LINEAR = ((3, (0.05, 0.1, 0.2, None)), (6, (0.05, 0.1, 0.3, 0.5)), (30, (0.1, 0.2, 0.5, 1.0)),
           (120, (0.15, 0.3, 0.8, 1.5)), (400, (0.2, 0.5, 1.2, 2.5)), (1000, (0.3, 0.8, 2.0, 4.0)),
           (2000, (0.5, 1.2, 3.0, 6.0)), (4000, (None, 2.0, 4.0, 8.0)))
_ANGULAR = ((10, (1.0, 1.0, 1.5, 3.0)), (50, (0.5, 0.5, 1.0, 2.0)), (120, (1 / 3, 1 / 3, 0.5, 1.0)),
            (400, (1 / 6, 1 / 6, 0.25, 0.5)), (math.inf, (1 / 12, 1 / 12, 1 / 6, 1 / 3)))
ISO_2768_CLASSES = ("f", "m", "c", "v")
#: a length unit's size in mm, for the ISO 2768 tables
_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "um": 1e-3, "in": 25.4}


def iso2768(cls: str, nominal: float, *, angle: bool = False, unit: str = "mm") -> float:
    """The ISO 2768-1 general tolerance (+-) of class ``cls`` for a length (in ``unit``) or, with
    ``angle``, for an angle whose shorter leg is ``nominal`` long (degrees).

    A length below 0.5 mm takes the first row (ISO 2768 leaves it to the drawing; a coordinate 0 of
    collinear joints is one).

    """
    if cls not in ISO_2768_CLASSES:
        raise ProblemError(f"unknown ISO 2768 class {cls!r} (f, m, c or v)", hint=did_you_mean(str(cls),
                                                                                           ISO_2768_CLASSES))
    if unit not in _MM:
        raise ProblemError(f"ISO 2768 needs a length unit of {', '.join(_MM)}, got {unit!r}")
    size = abs(nominal) * _MM[unit]
    k = ISO_2768_CLASSES.index(cls)
    rows = _ANGULAR if angle else _LINEAR
    for upper, tolerances in rows:
        if size <= upper:
            t = tolerances[k]
            if t is None:
                raise ProblemError(f"ISO 2768-{cls} gives no tolerance for a nominal size of {size:g} mm")
            return t if angle else t / _MM[unit]
    raise ProblemError(f"ISO 2768 stops at 4000 mm, got a nominal size of {size:g} mm")
