"""Sobol indices (issue 16) against the Ishigami function's closed form, linear models and the DLM."""

import json
import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.sobol import sobol
from mechtol.cli import main
from mechtol.errors import ArgumentError, MechtolError

# Ishigami and Homma (1990), a = 7, b = 0.1: the closed-form variances (problems/ishigami.toml)
A, B = 7.0, 0.1
V1 = (1 + B * math.pi**4 / 5) ** 2 / 2
V2 = A * A / 8
V13 = 8 * B * B * math.pi**8 / 225
V = V1 + V2 + V13
FIRST = [V1 / V, V2 / V, 0.0]
TOTAL = [(V1 + V13) / V, V2 / V, V13 / V]


@pytest.fixture(scope="module")
def ishigami(problems):
    return mechtol.load(problems / "ishigami.toml")


def test_ishigami_indices_within_their_intervals(ishigami):
    r = sobol(mechtol.solve(ishigami), samples=8192, seed=1)
    assert r.sources == ("x1", "x2", "x3") and r.samples == 8192 and r.evaluations == 8192 * 5
    for j in range(3):
        # the analytic index inside its 95 % bootstrap interval, first order and total
        assert r.first_ci[0, j, 0] <= FIRST[j] <= r.first_ci[0, j, 1], (j, r.first_ci[0, j], FIRST[j])
        assert r.total_ci[0, j, 0] <= TOTAL[j] <= r.total_ci[0, j, 1], (j, r.total_ci[0, j], TOTAL[j])
    # the DLM sees only x1 (the slopes to x2 and x3 vanish at the nominal point): flagged
    assert r.dlm[0].tolist() == pytest.approx([1.0, 0.0, 0.0])
    assert r.flagged == ("f",)


def test_ishigami_standard_deviation_is_the_closed_form(ishigami):
    mc = mechtol.monte_carlo(mechtol.solve(ishigami), samples=200_000, seed=2)
    # sqrt(V) = 3.7208; standard error of a std about sd sqrt((b2 - 1)/4N), b2 ~ 3.5 here: 4 of them
    assert abs(mc.std[0] - math.sqrt(V)) < 4 * math.sqrt(V) * math.sqrt(2.5 / (4 * 200_000))


def test_linear_model_indices_are_the_dlm_contributions():
    # y = 2a - b + 0.5c: additive and linear, so S_i = S_Ti = S_i^2 sigma_i^2 / Var(y)
    m = mechtol.Model("linear")
    for name, s in (("a", 0.1), ("b", 0.3), ("c", 0.2)):
        m.parameter(name, 1.0, sigma=s, distribution="normal")
    m.output("y", "2*a - b + 0.5*c")
    r = sobol(mechtol.solve(m), samples=4096, seed=3)
    share = np.array([4 * 0.01, 0.09, 0.25 * 0.04]) / (4 * 0.01 + 0.09 + 0.25 * 0.04)
    assert r.dlm[0] == pytest.approx(share, rel=1e-12)
    for j in range(3):
        assert r.first_ci[0, j, 0] <= share[j] <= r.first_ci[0, j, 1]
        assert r.total_ci[0, j, 0] <= share[j] <= r.total_ci[0, j, 1]
    assert r.flagged == ()


def test_the_intervals_cover_at_their_level_and_are_as_wide_as_the_spread_over_seeds():
    # the intervals are Student's t over R = 8 independently scrambled replicates: repeated with 40
    # independent seeds on the linear model (S_i known), they must cover at about 95 % and be as wide
    # as the indices' own spread over the seeds says: mean width = 2 t_7 E[s] / sqrt(R) against
    # 2 z sd_seeds, a ratio of t_7 / z c4(8) = 2.365 / 1.96 x 0.965 = 1.16. The spread's estimate from
    # 40 seeds is good to 1/sqrt(2 x 39) = 11 %: [0.8, 1.6] is 3 of those either side. (A bootstrap
    # over the rows of one scrambled sequence came out 5-8 times too wide here; a 0.9999 level 3.3.)
    m = mechtol.Model("linear")
    for name, s in (("a", 0.1), ("b", 0.3), ("c", 0.2)):
        m.parameter(name, 1.0, sigma=s, distribution="normal")
    m.output("y", "2*a - b + 0.5*c")
    sol = mechtol.solve(m)
    share = np.array([4 * 0.01, 0.09, 0.25 * 0.04]) / (4 * 0.01 + 0.09 + 0.25 * 0.04)
    runs = [sobol(sol, samples=256, seed=100 + k) for k in range(40)]
    first = np.array([r.first[0] for r in runs])
    ci = np.array([r.first_ci[0] for r in runs])                     # (seeds, sources, 2)
    covered = (ci[..., 0] <= share) & (share <= ci[..., 1])
    # 95 % of 40 is 38, binomial sd 1.4: 32 is over 4 of them below
    assert np.all(covered.sum(axis=0) >= 32), covered.sum(axis=0)
    ratio = (ci[..., 1] - ci[..., 0]).mean(axis=0) / (2 * 1.959964 * first.std(axis=0, ddof=1))
    assert np.all((0.8 <= ratio) & (ratio <= 1.6)), ratio
    assert runs[0].replicates == 8 and runs[0].confidence == 0.95 and runs[0].samples == 256


def test_fourbar_indices_match_the_dlm(fig41):
    # thesis Fig 4.1 at theta6 = 120: nearly linear at +-0.03 cm, so the Sobol indices of P.x, P.y
    # agree with the DLM contributions (within 0.02 of each, the bootstrap's own width)
    model = fig41
    r = sobol(mechtol.solve(model, at={"theta6": 120}), samples=4096, seed=4)
    assert np.abs(r.first - r.dlm).max() < 0.02 and np.abs(r.total - r.dlm).max() < 0.02
    assert r.flagged == ()


def test_a_joint_is_one_source(problems):
    model = mechtol.load(problems / "slider_crank_clearance.toml")
    r = sobol(mechtol.solve(model, at={"theta2": 60}), samples=2048, seed=5, outputs=["x"])
    assert r.sources == ("r2", "r3", "e", "d_pin", "d_hole", "crank_pin")
    k = r.sources.index("crank_pin")
    # the pin's DLM share (its block's two columns) within its Sobol interval, nearly linear here
    assert r.first_ci[0, k, 0] - 0.02 <= r.dlm[0, k] <= r.first_ci[0, k, 1] + 0.02


def test_failed_rows_are_dropped_and_counted(problems):
    model = mechtol.load(problems / "clutch.toml")
    r = sobol(mechtol.solve(model), samples=1024, seed=6)
    assert r.dropped > 0 and sum(r.failed.values()) > 0
    assert r.samples == 512 and r.samples + r.dropped == 1024


def test_sobol_refuses_what_it_cannot_do(fig41):
    sol = mechtol.solve(fig41)
    with pytest.raises(ArgumentError, match="power of two"):
        sobol(sol, samples=1000)
    m = mechtol.Model("correlated")
    m.parameter("a", 1.0, sigma=0.1)
    m.parameter("b", 1.0, sigma=0.1)
    m.correlate("a", "b", 0.5)
    m.output("y", "a + b")
    with pytest.raises(MechtolError, match="independent"):
        sobol(mechtol.solve(m), samples=64)


def test_analyze_json_sobol(capsys, problems):
    code = main(["analyze", str(problems / "ishigami.toml"), "--method", "sobol", "--sobol-samples", "1024",
                 "--json"])
    data = json.loads(capsys.readouterr()[0])
    assert code == 0
    entry = data["sobol"]["f"]["x2"]
    assert set(entry) == {"first", "total", "first_ci", "total_ci", "dlm"}
    assert data["sobol_run"]["flagged"] == ["f"] and data["sobol_run"]["evaluations"] == 1024 * 5
    assert "sobol" not in json.loads((main(["analyze", str(problems / "ishigami.toml"), "--method", "dlm",
                                            "--json"]), capsys.readouterr()[0])[1])


def test_toggle_press_the_dlm_misses_the_crank_error(problems):
    # at the dead centre x = r2 + r3 - (r2 + r2^2/r3) dtheta^2/2 - (r2 dtheta - e)^2/(2 r3) + ..., so
    # (normal parameters) Var x = s2^2 + s3^2 + (r2 + r2^2/r3)^2 s_t^4/2 + s_e^4/(2 r3^2)
    #                             + (r2/r3)^2 s_t^2 s_e^2; dtheta's first-order index is its quadratic term's share
    model = mechtol.load(problems / "toggle_press.toml")
    sol = mechtol.solve(model)
    s_l, s_e, s_t = 0.005 / 3, 0.05 / 3, math.radians(2 / 3)
    r2, r3 = 20.0, 70.0
    quad = (r2 + r2 * r2 / r3) ** 2 * s_t**4 / 2
    var = 2 * s_l**2 + quad + s_e**4 / (2 * r3 * r3) + (r2 / r3) ** 2 * s_t**2 * s_e**2
    mc = mechtol.monte_carlo(sol, samples=100_000, seed=12)
    # every sample assembles (the batch's yardstick of the y-loop, whose terms all vanish at the
    # dead centre, is the terms' reach over the tolerances), and sigma is the closed form's within
    # 4 standard errors, sd sqrt((b2 - 1)/4N)
    assert mc.solved == mc.samples
    assert abs(mc.std[0] - math.sqrt(var)) < 4 * math.sqrt(var) * math.sqrt((mc.kurtosis[0] - 1) / (4 * mc.samples))
    r = sobol(sol, samples=4096, seed=13)
    k = r.sources.index("dtheta")
    assert r.dlm[0, k] == 0.0
    assert r.first_ci[0, k, 0] <= quad / var <= r.first_ci[0, k, 1]
    assert r.flagged == ("x",)
    # the second-order moments are exact for this quadratic: their sigma is the closed form's
    assert mechtol.second_order(sol).std[0] == pytest.approx(math.sqrt(var), rel=2e-3)


def test_reproduction_sensitivity():
    # results/sensitivity: the Ishigami indices inside their intervals, the four-bar's at the DLM's
    # shares (thesis Fig 4.1 is near linear), the toggle press flagged, its fitted tail inside the
    # Monte Carlo interval
    from mechtol.reproduce.sensitivity import sensitivity_study

    r = sensitivity_study()
    assert all(r["ishigami"]["inside"])
    assert r["fourbar"]["max_difference"] < 0.01 and r["fourbar"]["flagged"] == []
    assert r["toggle"]["flagged"] == ["x"]
    rej = r["toggle"]["rejects"]
    assert rej["mc"][1] <= rej["fitted"] <= rej["mc"][2]
    assert rej["first_order"] < 0.01 * rej["mc"][0]          # the linear model misses it by 1000x


def test_a_share_the_dlm_cannot_give_is_missing_not_zero():
    # issue 25: x^2 about x = 0 has no first-order slope: the DLM gives y no variance, so its shares
    # are not defined; they used to show as 0 % beside Sobol's 100 %
    from mechtol.present.page import report_html
    from mechtol.present.records import comparison_record

    m = mechtol.Model("square")
    m.parameter("x", 0.0, sigma=0.1)
    m.parameter("z", 1.0, sigma=0.1)
    m.output("y", "x^2")
    result = mechtol.compare(mechtol.solve(m), methods=("dlm", "sobol"), sobol_options={"samples": 256, "seed": 1})
    si = result.sobol
    assert si.dlm_missing == ("y",) and np.all(np.isnan(si.dlm))
    assert si.flagged == ("y",)                            # the DLM's nothing against Sobol's x: flagged
    record = comparison_record(result)
    assert record["sobol"]["y"]["x"]["dlm"] is None and record["sobol_run"]["dlm_missing"] == ["y"]
    assert "No DLM share for y" in report_html(result)
