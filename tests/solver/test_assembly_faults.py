"""Numerical faults end in a clear error, never in a number."""

import math

import numpy as np
import pytest

import mechtol
from mechtol.errors import AssemblyError, ConvergenceError, SingularError


@pytest.fixture(scope="module")
def slider(problems):
    return mechtol.load(problems / "slider_crank.toml")


def test_no_assembly_names_equations_and_unknowns(slider):
    # r3 = 5 < r2 - e = 10: the coupler cannot reach the slider line at theta2 = 60 deg
    with pytest.raises(ConvergenceError) as err:
        mechtol.solve(slider, parameters={"r3": 5.0})
    message = str(err.value)
    assert "did not converge at theta2 = 60 deg" in message
    assert "closure.y" in message and "theta3" in message


def test_a_runaway_angle_does_not_shrink_its_residual(problems):
    # issue 20: the RSSR with a coupler too short to reach (c = 7 mm) sent Newton's angles to
    # 1e8 rad, where sum |dh/dU U| grew with them and the scaled residual of a 30 mm gap fell
    # to 8e-9, within a factor 10 of "converged". An angle counts at most a full turn.
    m = mechtol.load(problems / "rssr.toml")
    c = m.compiled
    X, q = c.parameter_vector(None), c.input_values
    U = c.guess
    far = U + 2 * math.pi * 1.0e7               # the same position, ten million turns on
    near = np.array(c.linearization(X, U, q)[8]).ravel()
    away = np.array(c.linearization(X, far, q)[8]).ravel()
    assert np.all(away <= near + np.abs(np.array(c.linearization(X, U, q)[3])).sum(axis=1) * 2 * math.pi)
    with pytest.raises(ConvergenceError, match="cannot close"):
        mechtol.solve(m, parameters={"c": 7.0})


def test_sweep_leaving_the_assembly_range(slider):
    # r3 = 25: the coupler can climb only |e - r2 sin(theta2)| <= 25, i.e. sin(theta2) >= -0.75;
    # going up from 60 deg the mechanism stops at 180 + asin(0.75) = 228.59 deg
    with pytest.raises(AssemblyError) as err:
        mechtol.sweep(slider, parameters={"r3": 25.0})
    limit = 180 + math.degrees(math.asin(0.75))
    assert err.value.value == pytest.approx(limit, abs=0.05)   # 12 halvings of a 5 deg step
    assert "cannot be assembled beyond theta2 = 228.5" in str(err.value)


def test_sweep_through_a_toggle(slider):
    # r3 = 30 = r2 + e: at theta2 = 270 deg the coupler stands vertical, dh/dU is singular
    with pytest.raises((SingularError, AssemblyError)) as err:
        mechtol.sweep(slider, parameters={"r3": 30.0})
    assert "270" in str(err.value)


def test_no_sensitivities_at_a_toggle(slider):
    at_toggle = mechtol.solve(slider, at={"theta2": 270}, parameters={"r3": 30.0},
                              guess={"theta3": 89.99, "x": 0.01})
    with pytest.raises(SingularError) as err:
        mechtol.sensitivity(at_toggle)
    assert set(err.value.unknowns) == {"theta3", "x"}
    assert "theta2 = 270 deg" in str(err.value)


def test_near_a_toggle_is_still_answered(slider):
    # 1 deg from the toggle the position is sensitive but regular: answered, conditioned
    sol = mechtol.solve(slider, at={"theta2": 269}, parameters={"r3": 30.0},
                        guess={"theta3": 85, "x": 1})
    assert mechtol.sensitivity(sol).condition < 1e3


def test_angles_are_wrapped(slider):
    # a guess 360 deg away gives the same position, reported in (-180, 180]
    sol = mechtol.solve(slider, guess={"theta3": -5 + 720, "x": 80})
    assert -180 < sol.unknowns["theta3"] <= 180
    assert sol.unknowns["theta3"] == pytest.approx(mechtol.solve(slider).unknowns["theta3"], abs=1e-9)


def test_wrap_angle_range():
    from mechtol.solver.newton import wrap_angle
    a = np.array([-3 * np.pi, -np.pi, 0.0, np.pi, 3 * np.pi, 7.0])
    w = wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))


def test_a_solver_claiming_success_is_checked(slider, monkeypatch):
    # the residual check, not the solver's word, decides: a rootfinder that returns
    # its starting point unchanged "succeeds" with a large residual and must be refused
    # (mechtol's own refinement steps, which would repair it, are turned off here)
    import mechtol.solver.newton as newton

    c = slider.compiled
    monkeypatch.setattr(c, "rootfinder", lambda U0, p: U0)
    monkeypatch.setattr(newton, "REFINE_STEPS", 0)
    with pytest.raises(ConvergenceError):
        mechtol.solve(slider, guess={"theta3": 10, "x": 50})


def test_refinement_repairs_an_early_stop(slider, monkeypatch):
    # the same lazy rootfinder, with the refinement on: our exact Newton steps finish the job
    expected = mechtol.solve(slider).outputs["x"]
    c = slider.compiled
    monkeypatch.setattr(c, "rootfinder", lambda U0, p: U0)
    sol = mechtol.solve(slider, guess={"theta3": -5, "x": 79})
    assert sol.outputs["x"] == pytest.approx(expected, abs=1e-9)
    assert sol.residual <= 1e-9
