"""Pseudo-rigid-body model constants and relations."""

import math

import pytest
from scipy.optimize import brentq

from mechtol.compliant import beams, prbm
from mechtol.errors import MechtolError


def test_fixed_pinned_constants_follow_from_the_exact_cantilever():
    # the thesis' gamma = 0.85 and K_Theta = 2.61 (Section 5.2), re-derived from the elliptic-integral
    # solution over tip angles up to 77 deg (pseudo-rigid-body angles up to about 65 deg); the fit's
    # own dependence on that range is about 0.01 in gamma and 0.05 in K_Theta
    gamma, k_theta = prbm.fit_fixed_pinned(77.0)
    assert gamma == pytest.approx(prbm.GAMMA, abs=0.01)
    assert k_theta == pytest.approx(prbm.K_THETA, abs=0.02)


def _prb_angle(P, K, r, springs=1):
    """The pseudo-rigid-body angle under a transverse end force P: P r cos(Theta) = springs K Theta."""
    return brentq(lambda T: P * r * math.cos(T) - springs * K * T, 0.0, math.pi / 2)


# thesis (5.1), Howell's PRBM: the constants are checked by what they are for, the PRBM's prediction of
# the exact beam (the elliptic-integral cantilever, itself checked against the elastica's ODE in
# test_beams.py). With gamma = 0.85, K_Theta = 2.61 the deflection is within 2.5 % of the exact one
# up to PRB angles of about 65 deg (the small-load end is gamma/K_Theta = 0.326 against 1/3)
E, I, L = 162000.0, 2 * 27 / 12, 200.0
LOADS = [0.1, 0.5, 1.0, 2.0, 3.0, 5.0]               # P L^2 / EI: PRB angles 2 to 58 deg


@pytest.mark.parametrize("load", LOADS)
def test_fixed_pinned_spring_follows_the_exact_cantilever(load):
    P = load * E * I / L**2
    K, r = prbm.spring_constant("fixed-pinned", E=E, I=I, L=L), prbm.prb_length("fixed-pinned", L)
    theta = _prb_angle(P, K, r)
    exact = beams.end_loaded(P, L, E * I)
    assert r * math.sin(theta) == pytest.approx(exact.deflection, rel=0.025)               # b
    assert L - r + r * math.cos(theta) == pytest.approx(exact.horizontal, rel=0.025)      # a


@pytest.mark.parametrize("load", LOADS)
def test_fixed_guided_spring_follows_the_exact_beam(load):
    # a fixed-guided beam is two antisymmetric cantilevers of L/2: its exact deflection is twice
    # theirs; the PRBM is a parallel four-bar of links gamma L with two springs, P gamma L cos = 2 K Theta
    P = load * E * I / L**2
    K, r = prbm.spring_constant("fixed-guided", E=E, I=I, L=L), prbm.prb_length("fixed-guided", L)
    theta = _prb_angle(P, K, r, springs=2)
    exact = 2 * beams.end_loaded(P, L / 2, E * I).deflection
    assert r * math.sin(theta) == pytest.approx(exact, rel=0.025)


def test_spring_constants():
    # a small-length flexural pivot under a pure end moment bends at constant curvature M/EI: its
    # rotation is M L/EI exactly, so K = M/rotation = EI/L
    M = 1234.0
    assert prbm.spring_constant("small-length flexural pivot", E=E, I=I, L=L) * (M * L / (E * I)) == pytest.approx(M)
    with pytest.raises(MechtolError, match="unknown PRBM configuration"):
        prbm.spring_constant("pinned-pinned", E=E, I=I, L=L)
