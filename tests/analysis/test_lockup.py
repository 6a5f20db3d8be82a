"""The share of builds that lock somewhere in the cycle (issue 35, item 3).

References apart from the code under test: the Grashof condition of a four-bar, a closed form per
sample (a crank-rocker whose margin p + q - s - l is negative cannot turn its crank through 180 deg),
and its normal probability Phi(-mean / sigma); the exact dead points of a slider-crank,
|e - r2 sin(theta)| <= r3.
"""

import json
import math

import numpy as np
import pytest
from scipy.special import ndtr

import mechtol
from mechtol.analysis import lockup as lockup_module
from mechtol.analysis.lockup import closures, lockup
from mechtol.analysis.montecarlo import sample
from mechtol.cli import main

# the four-bar of problems/fourbar_grashof_edge.toml: margin 0.5 mm, sigma sqrt(4 x 0.1^2) = 0.2 mm
EDGE = ndtr(-2.5)


@pytest.fixture(scope="module")
def edge(problems):
    return mechtol.load(problems / "fourbar_grashof_edge.toml")


def _margin(model, samples, seed):
    """p + q - s - l of each sample, from the samples themselves (the closed form of the Grashof limit)."""
    c = model.compiled
    X = sample(model, samples, seed) / c.x_scale[:, None]
    v = {n: X[k] for k, n in enumerate(c.parameter_names)}
    return v["coupler_A_B"] + v["rocker_O4_B"] - v["crank_O2_A"] - v["ground_O2_O4"]


def test_the_builds_that_lock_are_those_past_the_grashof_limit(edge):
    # every sample classified as the closed form says: locked exactly when its margin is negative
    r = lockup(mechtol.sweep(edge), samples=6000, seed=3)
    locked = _margin(edge, 6000, 3) < 0
    assert np.array_equal(r.kind != 0, locked)
    assert r.counts["no_assembly"] == locked.sum() and r.counts["not_converged"] == r.counts["branch_jump"] == 0
    assert r.worst_position == 180.0                  # where d = l + s is largest: the crank opposite O4


def test_the_share_against_the_closed_form(edge):
    # Monte Carlo: Phi(-2.5) inside its 95 % interval; first order within 5 % (the margin is linear in
    # the lengths at the extreme position, so the first order is exact to round-off here)
    r = lockup(mechtol.sweep(edge), samples=20000, seed=1)
    lo, hi = r.monte_carlo_ci
    assert lo < EDGE < hi
    assert r.first_order == pytest.approx(EDGE, rel=0.05)
    assert r.first_order == pytest.approx(EDGE, rel=1e-9)
    assert (r.slack, r.slack_sigma, r.slack_position) == pytest.approx((0.5, 0.2, 180.0), rel=1e-9)


def test_positions_between_the_grid_are_refined(edge, monkeypatch):
    # a grid that steps over 180 deg (7 deg apart, 180 between two positions): builds whose locking zone
    # lies between grid positions are found by the refinement near the dead point, and only so
    values = 93.0 + 7.0 * np.arange(52)
    assert 180.0 not in values
    sw = mechtol.sweep(edge, "theta2", values)
    locked = _margin(edge, 4000, 5) < 0
    r = lockup(sw, samples=4000, seed=5)
    assert np.array_equal(r.kind != 0, locked) and r.refined > 0
    monkeypatch.setattr(lockup_module, "REFINE", 0)
    monkeypatch.setattr(lockup_module, "_refinement", lambda sw, slack: np.zeros(0))
    coarse = lockup(sw, samples=4000, seed=5)
    assert coarse.locked < r.locked                   # the grid alone misses the narrow zones


def test_a_slider_crank_whose_dead_point_is_just_outside_its_stroke(problems):
    # slider_crank.toml (r2 = 20 +-0.05, e = 10 +-0.05) with a coupler r3 = 29.9 +-0.1: the loop closes while
    # e - r2 sin(theta2) <= r3, so the nominal's dead point is at sin(theta2) = -0.995, theta2 = 264.27 deg.
    # Swept 200 to 262 deg it runs; the builds whose own dead point falls inside the stroke lock at its end
    text = (problems / "slider_crank.toml").read_text().replace("r3 = { nominal = 70.0", "r3 = { nominal = 29.9")
    model = mechtol.loads(text, source="short_coupler.toml")
    c = model.compiled
    sw = mechtol.sweep(model, "theta2", np.linspace(200, 262, 32))
    r = lockup(sw, samples=3000, seed=2)
    X = sample(model, 3000, 2) / c.x_scale[:, None]
    v = {n: X[k] for k, n in enumerate(c.parameter_names)}
    # the closed form, per sample: locked where e - r2 sin(theta2) > r3 somewhere in the stroke (at its end)
    locked = v["e"] - v["r2"] * np.sin(np.radians(262.0)) > v["r3"]
    assert 0 < locked.sum() < 3000
    assert np.array_equal(r.kind != 0, locked)
    assert r.worst_position == 262.0
    # the first order: the slack r3 - (e - r2 sin theta) at the stroke's end, sigma from the three tolerances
    t = math.radians(262.0)
    mean = 29.9 - (10.0 - 20.0 * math.sin(t))
    sigma = math.sqrt((0.1 / 3) ** 2 + (0.05 / 3) ** 2 + (math.sin(t) * 0.05 / 3) ** 2)
    assert r.slack == pytest.approx(mean, rel=1e-9) and r.slack_sigma == pytest.approx(sigma, rel=1e-9)
    assert r.first_order == pytest.approx(ndtr(-mean / sigma), rel=1e-9)


def test_what_is_not_a_chain_of_dyads_has_no_first_order(problems):
    # the RSSR is a spatial loop: its closure is no planar dyad, and lock-up says so instead of a number
    model = mechtol.load(problems / "rssr.toml")
    shape = closures(model.compiled)
    assert shape.function is None and shape.reason.startswith("not a chain of dyads")
    r = lockup(mechtol.sweep(model), samples=200, seed=1)
    assert r.first_order is None and any("not a chain of dyads" in n for n in r.notes)


def test_the_sweep_command_reports_lockup_and_limit_counts_the_same(problems, capsys):
    # issue 35: `sweep --samples` gives lockup at the top level of its JSON; --limit's no_assembly rejects
    # are the same samples
    path = str(problems / "fourbar_grashof_edge.toml")
    assert main(["sweep", path, "--samples", "3000", "--seed", "4", "--limit", "B=5", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    lk = record["lockup"]
    assert set(lk) >= {"monte_carlo", "monte_carlo_ci", "first_order", "worst_position", "notes"}
    locked = int(np.count_nonzero(_margin(mechtol.load(path), 3000, 4) < 0))
    assert lk["locked"] == locked and lk["monte_carlo"] == pytest.approx(locked / 3000)
    assert record["cycle"]["B"]["rejects"]["no_assembly"] == locked
    assert lk["worst_position"] == 180.0 and lk["first_order"] == pytest.approx(EDGE, rel=1e-9)
    assert main(["sweep", path, "--samples", "500", "--seed", "4"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("lock-up:")]
    assert len(lines) == 1 and "of 500 samples" in lines[0] and "most at theta2 = 180 deg" in lines[0]
