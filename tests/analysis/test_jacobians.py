"""Every problem's exact CasADi sensitivities against central differences of the nonlinear solve."""

import numpy as np
import pytest

import mechtol

from conftest import PROBLEMS

CASES = sorted(p.name for p in PROBLEMS.glob("*.toml"))


def central_difference(model, sol, name):
    """dy/dX_name by re-solving the nonlinear system at X -+ h and X -+ h/2 (declared units),
    Richardson-extrapolated: (4 D(h/2) - D(h)) / 3, truncation error O(h^4)."""
    # a joint clearance's components (J.x, J.y) are columns of X with nominal 0; the analyses sit at
    # the means (a shifted or measured parameter's mean is not its nominal)
    nominal = model.parameters[name].mean if name in model.parameters else 0.0
    guess = dict(sol.unknowns)

    def difference(h):
        ys, us = [], []
        for sign in (+1, -1):
            moved = mechtol.solve(model, sol.at, parameters={name: nominal + sign * h}, guess=guess)
            ys.append(np.array(list(moved.outputs.values())))
            us.append(np.array(list(moved.unknowns.values())))
        return (ys[0] - ys[1]) / (2 * h), (us[0] - us[1]) / (2 * h)

    # a beam frame's reactions are small differences of large internal forces (its stiff members' EA):
    # its solve's round-off, divided by a step of 1e-5, is ~1e-5 of them; 1e-3 steps keep the
    # Richardson truncation at ~1e-12 and the round-off below 1e-7
    h = (1e-3 if model.frame is not None else 1e-5) * max(1.0, abs(nominal))
    (y1, u1), (y2, u2) = difference(h), difference(h / 2)
    return (4 * y2 - y1) / 3, (4 * u2 - u1) / 3


@pytest.mark.parametrize("case", CASES)
def test_sensitivity_matches_central_differences(case):
    model = mechtol.load(PROBLEMS / case)
    sol = mechtol.solve(model)
    s = mechtol.sensitivity(sol)
    for j, name in enumerate(s.parameter_names):
        dy, du = central_difference(model, sol, name)
        # truncation error O(h^4): the clutch lies 0.034 mm from its assembly boundary, with
        # h = 2.8e-4 mm that is (h/0.034)^4 ~ 5e-9; round-off ~ 1e-16 |y| / h ~ 1e-10: 1e-6 is wide.
        # A beam frame: its solve's round-off on a stiffness of condition ~1e12 leaves ~2e-6 even at its
        # larger steps (the Appendix B frame's K1000.Rx to w2): 1e-5
        rel = 1e-5 if model.frame is not None else 1e-6
        assert s.S[:, j] == pytest.approx(dy, rel=rel, abs=1e-6), name
        assert s.dU_dX[:, j] == pytest.approx(du, rel=rel, abs=1e-6), name


def test_sensitivity_along_a_sweep_is_the_single_position_one(fig41):
    # the batched path (bands, allocation) must be the same DLM as sensitivity() position by position
    from mechtol.analysis.dlm import sensitivity_along

    model = fig41
    sw = mechtol.sweep(model, "theta6", np.linspace(0.0, 350.0, 8))
    for k, s in enumerate(sensitivity_along(sw)):
        one = mechtol.sensitivity(sw.solution(k))
        # the same formulas on the same linearization; batched vs single LAPACK calls: round-off
        assert np.allclose(s.S, one.S, rtol=1e-12, atol=1e-13)
        assert np.allclose(s.dy_dq, one.dy_dq, rtol=1e-12, atol=1e-13)
        assert s.condition == pytest.approx(one.condition, rel=1e-12)


def test_sensitivity_along_a_sweep_with_a_subnormal_parameter():
    # a nominal of 2.2e-313 once overflowed the batched path's own copy of condition()
    from mechtol.analysis.dlm import sensitivity_along

    m = mechtol.Model()
    m.parameter("a", 2.2250738585e-313, tol=1.0)
    m.input("t", 0.0, sweep=(0.0, 1.0, 3))
    m.unknown("g", 0.0)
    m.equation("g = a + 2*t")
    m.output("g", "g")
    along = sensitivity_along(mechtol.sweep(m, "t"))
    assert [s.S[0, 0] for s in along] == [1.0, 1.0, 1.0]
    assert [s.dy_dq[0, 0] for s in along] == [2.0, 2.0, 2.0]
