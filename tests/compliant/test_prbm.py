"""Pseudo-rigid-body model constants and relations."""

import pytest

from mechtol.compliant import prbm
from mechtol.errors import MechtolError


def test_fixed_pinned_constants_follow_from_the_exact_cantilever():
    # the thesis' gamma = 0.85 and K_Theta = 2.61 (Section 5.2), re-derived from the elliptic-integral
    # solution over tip angles up to 77 deg (pseudo-rigid-body angles up to about 65 deg); the fit's
    # own dependence on that range is about 0.01 in gamma and 0.05 in K_Theta
    gamma, k_theta = prbm.fit_fixed_pinned(77.0)
    assert gamma == pytest.approx(prbm.GAMMA, abs=0.01)
    assert k_theta == pytest.approx(prbm.K_THETA, abs=0.02)


def test_spring_constants():
    E, I, L = 162000.0, 2 * 27 / 12, 200.0
    # (5.1)
    assert prbm.spring_constant("fixed-pinned", E=E, I=I, L=L) == pytest.approx(0.85 * 2.61 * E * I / L)
    # fixed-guided: two fixed-pinned halves of length L/2
    assert prbm.spring_constant("fixed-guided", E=E, I=I, L=L) == pytest.approx(
        prbm.spring_constant("fixed-pinned", E=E, I=I, L=L / 2))
    assert prbm.spring_constant("small-length flexural pivot", E=E, I=I, L=L) == pytest.approx(E * I / L)
    assert prbm.prb_length("fixed-pinned", 200) == pytest.approx(170)
    with pytest.raises(MechtolError, match="unknown PRBM configuration"):
        prbm.spring_constant("pinned-pinned", E=E, I=I, L=L)
