"""reproduce frames (issue 40): the fixed-guided flexure beside its elastica and its laws."""

from __future__ import annotations

import pytest

from mechtol.reproduce.frames import elastica, frames_study


@pytest.fixture(scope="module")
def study():
    return frames_study(samples=4000, seed=7)


def test_the_frame_is_the_elastica_at_20_um(study):
    # 40 elements: the corotational mesh is within 1e-5 of the exact two-half-cantilever elastica
    # (found 2e-6 and 9e-6); the issue asks 0.5 %
    assert study["force"]["frame"] == pytest.approx(elastica(20.0)["force"], rel=1e-4)
    assert study["root_stress"]["frame"] == pytest.approx(elastica(20.0)["root_stress"], rel=1e-4)
    assert study["root_stress"]["at"] == 0.0                  # at the root (the tip's equals it)


def test_the_sensitivities_follow_the_small_deflection_laws(study):
    # F ~ E t w^3 and sigma ~ E w d / L^2 hold to (d/L)^2 ~ 2e-3 at d/L = 0.04: within 1e-3 of each law's
    # own scale
    for q in study["quantities"].values():
        scale = max(abs(v) * p for v, p in zip(q["small_deflection_law"].values(), (5.0, 25.0, 169000.0)))
        for n, p in (("w", 5.0), ("t", 25.0), ("E", 169000.0)):
            assert q["sensitivity"][n] * p == pytest.approx(q["small_deflection_law"][n] * p, abs=1e-3 * scale)


def test_the_spread_is_the_rss_and_every_band_is_checked(study):
    # 4,000 samples: a standard deviation's standard error is 1.1 %: within 4 of them
    for q in study["quantities"].values():
        assert q["mc_std"] == pytest.approx(q["rss"], rel=0.045)
    assert not any(study["mc_failed"].values())
    for b in study["bands"].values():
        assert max(abs(z) for z in b["mc_z"]) < 4.5
