"""The four-bar of thesis Figure 4.1 (dimensions reconstructed from Appendix A)."""

import math

import numpy as np
import pytest

import mechtol
from references import FIG41_NAMES, FIG41_SIDES, fig41
from mechtol.reproduce import thesis


@pytest.fixture(scope="module")
def model(fig41_module):
    return fig41_module


@pytest.fixture(scope="module")
def at120(model):
    return mechtol.solve(model, at={"theta6": 120})


def test_pose_at_120(at120):
    # problems/fig41_reconstruction.md: pose at theta6 = 120 deg, to the 4 decimals printed
    u = at120.unknowns
    for name, deg in {"theta2": 81.3645, "theta3": 18.1906, "theta4": 47.4276, "theta7": 23.5353}.items():
        assert u[name] == pytest.approx(deg, abs=5e-5)


def test_appendix_a(at120):
    # thesis Appendix A: [S] at theta6 = 120 deg, every entry within half a unit of the
    # third printed decimal (0.0005)
    s = mechtol.sensitivity(at120)
    for i, row in enumerate(thesis.APPENDIX_A_ROWS):
        for j, col in enumerate(thesis.APPENDIX_A_COLUMNS):
            assert s.of(row)[col] == pytest.approx(thesis.APPENDIX_A_S[i][j], abs=thesis.APPENDIX_A_ROUNDING)


def test_dlm_box(at120):
    # issue 3: the DLM worst-case half-widths 0.1005 and 0.1969 cm follow from Appendix A
    # (r1..r4 at +-0.03 cm); printed to 4 decimals
    s = mechtol.sensitivity(at120)
    assert s.worst_case == pytest.approx([0.1005, 0.1969], abs=5e-5)
    # only r1..r4 are toleranced; the others are exact and contribute nothing
    assert s.toleranced_names == ("r1", "r2", "r3", "r4")
    assert np.allclose(s.contribution.sum(axis=1), 1.0)


def test_continuation_over_the_full_cycle(model):
    # issue 2: theta2 stays between about 56 and 100 deg and never jumps branch; checked
    # against the closed-form assembly on the nominal branch at all 100 crank positions
    cycle = mechtol.sweep(model, "theta6")
    assert len(cycle) == 100
    th2 = cycle.unknown("theta2")
    assert 56 < th2.min() < 57 and 99 < th2.max() < 100
    X = [model.parameters[n].nominal for n in FIG41_NAMES]
    # which intersection is the nominal branch: pick the sides that reproduce 120 deg
    nominal = mechtol.solve(model, at={"theta6": 120})
    want = np.array([nominal.unknowns[n] for n in ("theta2", "theta3", "theta4", "theta7")])
    sides = min(((a, b) for a in (1, -1) for b in (1, -1)),
                key=lambda s: np.abs(np.degrees(fig41(X, math.radians(120), s)[0]) - want).max())
    assert sides == FIG41_SIDES
    for k, t6 in enumerate(cycle.values):
        exact = np.degrees(fig41(X, math.radians(t6), sides)[0])
        got = np.array([cycle.unknown(n)[k] for n in ("theta2", "theta3", "theta4", "theta7")])
        # Newton to 1e-9 relative residual: angles agree to far better than 1e-6 deg
        assert np.abs((got - exact + 180) % 360 - 180).max() < 1e-6, t6
    # the first and last positions are the same crank angle (0 and 360 deg)
    assert np.allclose(cycle.U[0], cycle.U[-1], atol=1e-10)
    assert cycle.condition.max() < 100   # never near a toggle (smallest transmission angle 22 deg)


def test_solve_far_from_the_guesses_stays_on_the_branch(model):
    # --at 300 is reached by continuation from the declared 120 deg, not by Newton from
    # guesses meant for 120 deg
    far = mechtol.solve(model, at={"theta6": 300})
    cycle = mechtol.sweep(model, "theta6", values=[120, 180, 240, 300])
    assert np.allclose(far.U, cycle.U[-1], atol=1e-9)
