"""Mechanisms whose answers are known in closed form: the offset slider-crank and a linear stack."""

import math

import numpy as np
import pytest

import mechtol
from references import slider_crank


@pytest.fixture(scope="module")
def slider(problems):
    return mechtol.load(problems / "slider_crank.toml")


@pytest.fixture(scope="module")
def stack(problems):
    return mechtol.load(problems / "linear_stack.toml")


#: position and sensitivities of the offset slider-crank (problems/slider_crank.toml), by hand
slider_exact = slider_crank


@pytest.mark.parametrize("theta2", [0.0, 60.0, 135.0, 250.0, 330.0])
def test_slider_crank(slider, theta2):
    sol = mechtol.solve(slider, at={"theta2": theta2})
    x, th3, dx, dth = slider_exact(20.0, 70.0, 10.0, math.radians(theta2))
    # Newton converges to 1e-9 of the term sizes (~100 mm): 1e-9 mm is far inside
    assert sol.outputs["x"] == pytest.approx(x, abs=1e-9)
    assert sol.outputs["theta3"] == pytest.approx(th3, abs=1e-9)
    s = mechtol.sensitivity(sol)
    for p in ("r2", "r3", "e"):
        assert s.of("x")[p] == pytest.approx(dx[p], rel=1e-9)
        assert s.of("theta3")[p] == pytest.approx(dth[p], rel=1e-9)


def test_slider_crank_sweep(slider):
    cycle = mechtol.sweep(slider)
    exact = [slider_exact(20.0, 70.0, 10.0, math.radians(t))[0] for t in cycle.values]
    assert np.allclose(cycle.output("x"), exact, atol=1e-9)


def test_linear_stack_is_exact(stack):
    # gap = housing - a - b - c: S = [1, -1, -1, -1]; worst case = sum tol (4.17);
    # RSS from the distributions' sigmas (4.18); all exact to rounding
    s = mechtol.sensitivity(mechtol.solve(stack))
    assert s.S.tolist() == [[1.0, -1.0, -1.0, -1.0]]
    assert s.worst_case[0] == pytest.approx(0.10 + 0.05 + 0.05 + 0.04, rel=1e-14)
    sigmas = [0.10 / 3, 0.02, 0.05 / math.sqrt(3), 0.04 / math.sqrt(6)]
    assert s.rss[0] == pytest.approx(math.sqrt(sum(v**2 for v in sigmas)), rel=1e-14)
    assert s.contribution[0] == pytest.approx(np.square(sigmas) / np.sum(np.square(sigmas)), rel=1e-12)
    assert mechtol.solve(stack).outputs["gap"] == pytest.approx(0.5, abs=1e-12)
