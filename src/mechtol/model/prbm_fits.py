"""gamma(n) and K_Theta(n) of the fixed-pinned (end-loaded) segment as smooth expressions.

The pseudo-rigid-body constants depend on the direction of the load at the segment's free end,
Howell's load ratio n (the axial component over the transverse, P (-n, 1) in the segment's frame;
n > 0 compressive). :func:`mechtol.compliant.prbm.fit_load_ratio` finds them from the exact elastica by
Howell and Midha's criterion at n = -5, -4.75, ..., 10; here they are least-squares polynomials
in the load angle phi = atan2(1, -n), smooth, so that a problem file can make them depend on
unknown forces (``prbm_gamma(n)``, ``prbm_ktheta(n)`` in the expression language) and the graph
stays differentiable. n outside [-5, 10] is held at the ends. The coefficients are the fit's
(:func:`mechtol.compliant.prbm.load_ratio_polynomials`, which the tests rerun and compare); they lie within
0.002 (gamma) and 0.018 (K_Theta) of the fitted values, the larger deviations where the
criterion changes regime (n near -1.25: below it the beam's reach is set by the load's direction).

Examples
--------
>>> round(gamma_of_n(0.0), 4), round(k_theta_of_n(0.0), 3)     # the fit's own at n = 0: 0.8519, 2.693
(0.8516, 2.689)
"""

from __future__ import annotations

import math

import casadi
import numpy as np

__all__ = ["gamma_of_n", "k_theta_of_n", "DEGREE", "GAMMA_COEFFICIENTS", "K_THETA_COEFFICIENTS", "N_RANGE"]

#: the polynomials' degree in phi, and the load ratios they hold over
DEGREE = 6
N_RANGE = (-5.0, 10.0)
GAMMA_COEFFICIENTS = (0.0004738262396386709, -0.0029769669251928127, 0.0005574092683253892, 0.030285380511150845, -0.072562014621033, 0.03791890301073444, 0.8716054619093023)
K_THETA_COEFFICIENTS = (0.0033238820803358016, -0.01755894515977673, -0.020833959863325677, 0.29571653186744595, -0.5921754828528178, 0.33810803974331494, 2.7177948020829583)
_PHI = (math.atan2(1.0, -N_RANGE[0]), math.atan2(1.0, -N_RANGE[1]))


def _angle(n):
    """phi = atan2(1, -n), held within the fitted range (numbers, arrays or CasADi)."""
    if isinstance(n, (casadi.SX, casadi.MX, casadi.DM)):
        return casadi.fmin(casadi.fmax(casadi.atan2(1.0, -n), _PHI[0]), _PHI[1])
    return np.clip(np.arctan2(1.0, -np.asarray(n, dtype=float)), _PHI[0], _PHI[1])


def _horner(coefficients, x):
    value = 0.0 * x + coefficients[0]
    for c in coefficients[1:]:
        value = value * x + c
    return value


def _value(coefficients, n):
    value = _horner(coefficients, _angle(n))
    if isinstance(value, (casadi.SX, casadi.MX, casadi.DM)):
        return value
    return float(value) if np.ndim(value) == 0 else value


def gamma_of_n(n):
    """The characteristic radius factor at load ratio n (a number, an array or a CasADi expression)."""
    return _value(GAMMA_COEFFICIENTS, n)


def k_theta_of_n(n):
    """The stiffness coefficient at load ratio n (a number, an array or a CasADi expression)."""
    return _value(K_THETA_COEFFICIENTS, n)
