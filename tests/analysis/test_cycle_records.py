"""Cycle probabilities that are consistent with themselves (issue 36's three cases).

- a limit on a rate: the margin's own rate comes from central differences along the fine grid
  (a third time derivative in the graph), and the rate is the model's, at its inputs' own speeds;
- the first-order value within its own bounds, and below 1e-12 reported as below it;
- a mechanism as drawn gives the cycle share of the same mechanism as vector loops.
"""

import json
import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.cycle import FLOOR, along, process
from mechtol.cli import main


def test_along_is_second_order_on_open_and_closed_grids():
    # d/dt sin(t) = cos(t): central differences err by h^2/6 |sin'''| at most
    for closed, t in ((False, np.linspace(0.0, 2.0, 41)), (True, np.linspace(0.0, 2 * math.pi, 73))):
        h = t[1] - t[0]
        d = along(t, np.sin(t)[:, None], closed)[:, 0]
        bound = h * h / 6 * (1 if closed else 2)    # the one-sided ends of an open grid: h^2/3
        assert np.max(np.abs(d - np.cos(t))) <= bound * 1.01


@pytest.fixture(scope="module")
def motion(problems):
    return mechtol.sweep(mechtol.load(problems / "slider_crank_motion.toml"))


def test_a_limit_on_an_acceleration_is_computed(motion):
    # the motion problem's natural question: was refused as 'a third time derivative'
    proc = process(motion, "a", limit=20.0)
    assert proc.rates_by.startswith("central differences")
    r = mechtol.cycle_reliability(motion, "a", limit=8.0, samples=2000, seed=1, directions=20_000)
    lo, hi = r.monte_carlo_ci
    # the first-order answer, within Monte Carlo's 95 % interval widened by 3 of its own errors
    assert lo - 3 * r.normal_standard_error <= r.normal <= hi + 3 * r.normal_standard_error


def test_a_rate_is_limited_at_the_inputs_own_speed(motion):
    # v at 10 rad/s: the rate model (the input at 1 deg/s) had made its first-order share 0 against
    # Monte Carlo's 2 % (tested here by Monte Carlo: the two agree within 3 standard errors)
    r = mechtol.cycle_reliability(motion, "v", limit=0.5, samples=4000, seed=2, directions=20_000)
    se = math.sqrt(r.monte_carlo * (1 - r.monte_carlo) / r.samples)
    assert r.normal > 0.01
    assert abs(r.monte_carlo - r.normal) <= 3 * math.hypot(se, r.normal_standard_error) + 0.1 * r.normal


def test_the_first_order_value_stays_within_its_bounds_and_below_the_floor_says_so(problems, capsys):
    path = str(problems / "force_gauge.toml")
    r = mechtol.cycle_reliability(mechtol.sweep(mechtol.load(path)), "margin", limit=1500, seed=0)
    assert r.pointwise_max <= r.normal <= max(r.upcrossing_bound, r.pointwise_max)
    assert main(["sweep", path, "--output", "margin", "--limit", "margin=1500", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)["cycle"]["margin"]
    assert rec["normal"] is None and rec["below"]["normal"] == FLOOR
    assert main(["sweep", path, "--output", "margin", "--limit", "margin=1500"]) == 0
    text = capsys.readouterr().out
    assert "< 1e-12" in text and "e-25" not in text


def test_the_fig41_point_as_drawn_has_the_vector_loops_cycle_share(problems):
    # thesis Fig. 4.1's coupler point P, as [joints] and as vector loops: the same mechanism
    shares = {}
    for name in ("fourbar_fig41", "fourbar_fig41_joints"):
        sw = mechtol.sweep(mechtol.load(problems / f"{name}.toml"))
        shares[name] = r = mechtol.cycle_reliability(sw, "P", limit=0.05, samples=1000, seed=3)
        assert {k: v for k, v in r.rejects.items() if k != "limit"} == {"not_converged": 0, "branch_jump": 0,
                                                                          "no_assembly": 0}
    a, b = shares.values()
    assert abs(a.normal - b.normal) <= 3 * math.hypot(a.normal_standard_error, b.normal_standard_error)
