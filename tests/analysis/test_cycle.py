"""The share of mechanisms that leave the band anywhere in the cycle (issue 28).

References apart from the code path: maxima over the cycle whose distribution is known in closed
form (a crank pin on a loose pivot: its path-normal error's maximum is Rayleigh; a single
toleranced radius: the maximum is |dr|; a scalar |dx0 + dr cos t|: its maximum |dx0| + |dr|), Rice's
rate of a stationary process in closed form, an assembly limit in closed form, the band's own
sigma, and the process' derivative against central differences along the sweep.
"""

import json
import math

import numpy as np
import pytest
from scipy import integrate, special, stats

import mechtol
from mechtol.analysis.cycle import cycle_reliability, process
from mechtol.analysis.montecarlo import sample
from mechtol.cli import main
from mechtol.errors import ArgumentError, MechtolError
from mechtol.solver.batch import OK, solve_many

SIGMA = 0.1          # the pivot's sigma (tol 0.3, a 3-sigma process)


def crank(pivot=True, radius_tol=None, count=73, usl=None):
    """A crank pin P = (x0, y0) + r (cos t, sin t); x0, y0 normal(0, SIGMA) if ``pivot``."""
    m = mechtol.Model("crank pin")
    tol = 3 * SIGMA if pivot else None
    m.parameter("x0", 0.0, tol=tol)
    m.parameter("y0", 0.0, tol=tol)
    m.parameter("r", 10.0, tol=radius_tol)
    m.input("theta", 0, unit="deg", sweep=(0, 360, count))
    m.output("P", vector=["x0 @ 0", "y0 @ 90deg", "r @ theta"])
    m.output("x", "x0 + r * cos(theta)", usl=usl)
    return m


def test_a_turning_error_direction_the_maximum_is_rayleigh():
    # e(t) = dx0 cos t + dy0 sin t: max |e| = |(dx0, dy0)|, so P = exp(-u^2 / 2), u = eps / sigma
    eps = 0.25
    u = eps / SIGMA
    r = cycle_reliability(mechtol.sweep(crank()), "P", limit=eps, samples=40_000, seed=3, directions=20_000)
    exact = math.exp(-u * u / 2)
    # on the fine grid (2.5 deg apart) the largest |e| is short of the true one by at most cos(1.25 deg)
    g = math.radians(360 / 72 / 2)
    assert math.exp(-u * u / (2 * math.cos(g / 2) ** 2)) - 4 * r.normal_standard_error <= r.normal
    assert r.normal <= exact + 4 * r.normal_standard_error
    # Rice for a stationary process, sigma' = sigma per radian: 2 e^(-u^2/2) entries a turn
    assert r.upcrossing == pytest.approx(1 - math.exp(-2 * exact), rel=1e-12)
    assert r.upcrossing_bound == pytest.approx(2 * special.ndtr(-u) + 2 * exact, rel=1e-12)
    assert r.pointwise_max == pytest.approx(2 * special.ndtr(-u), rel=1e-12)
    assert r.closed and "come in pairs" in " ".join(r.notes)
    # Monte Carlo through the (here linear) equations: 4 binomial standard errors
    assert abs(r.monte_carlo - exact) < 4 * math.sqrt(exact * (1 - exact) / 40_000)
    assert r.rejects["limit"] == round(r.monte_carlo * 40_000) and r.rejects["no_assembly"] == 0
    # the cycle is four times the worst single position's share: the two questions differ
    assert r.normal > 3 * r.pointwise_max


def test_one_toleranced_radius_fails_everywhere_alike():
    # e(t) = dr at every t: the cycle's probability is the single position's, 2 Phi(-u), and a sample
    # that fails never crosses: Rice's Poisson answer (no initial term on a closed cycle) gives 0
    eps = 0.25
    r = cycle_reliability(mechtol.sweep(crank(pivot=False, radius_tol=0.3)), "P", limit=eps, samples=20_000,
                          seed=4, directions=1000)
    exact = 2 * special.ndtr(-eps / SIGMA)
    assert r.normal == pytest.approx(exact, rel=1e-12)      # one dimension: every direction is exact
    assert r.pointwise_max == pytest.approx(exact, rel=1e-12)
    assert r.upcrossing_bound == pytest.approx(exact, rel=1e-9)
    assert r.upcrossing < 1e-12
    assert any("below the worst single position" in n for n in r.notes)
    assert abs(r.monte_carlo - exact) < 4 * math.sqrt(exact / 20_000)


def test_a_scalar_output_against_its_deviation_and_its_limits():
    # x = x0 + r cos t with x0, r normal(sigma): max |dx| = |dx0| + |dr| (at t = 0 or 180, grid points)
    m = crank(pivot=True, radius_tol=0.3)
    sw = mechtol.sweep(m)
    eps = 0.3
    r = cycle_reliability(sw, "x", limit=eps, directions=50_000, seed=5)
    inside, _ = integrate.quad(lambda a: math.exp(-a * a / (2 * SIGMA**2)) / (SIGMA * math.sqrt(2 * math.pi))
                               * (2 * special.ndtr((eps - abs(a)) / SIGMA) - 1), -eps, eps)
    assert abs(r.normal - (1 - inside)) < 4 * r.normal_standard_error
    # the output itself against usl = 10.35: x is largest at t = 0, x0 + r, whose sigma is sqrt(2) sigma
    r = cycle_reliability(mechtol.sweep(crank(pivot=True, radius_tol=0.3, usl=10.35)), "x", directions=20_000,
                          seed=5)
    exact = special.ndtr(-0.35 / (math.sqrt(2) * SIGMA))
    assert not r.deviation and r.limit is None
    assert r.pointwise_max == pytest.approx(exact, rel=1e-9) and r.worst_position == 0
    assert abs(r.normal - exact) < 4 * r.normal_standard_error + 1e-12


@pytest.mark.parametrize("start", [0.0, 7.5])
def test_a_peak_between_grid_positions_is_found(start):
    # an in-line slider-crank against x <= 4.03: x peaks at its dead centre, theta2 = 0, where
    # max over the turn of x = r2 + r3 exactly, so P = Phi(-0.03 / (sqrt(2) 0.01)) (closed form).
    # With the grid shifted by 7.5 deg the dead centre lies halfway between two of its midpoints:
    # refining only at the midpoints found 0.0024 (the grid's view); the bracket-halving finds it.
    m = mechtol.Model("slider-crank")
    m.parameter("r2", 1.0, tol=0.03); m.parameter("r3", 3.0, tol=0.03)
    m.input("theta2", 90, unit="deg", sweep=(start, start + 360, 13))
    m.unknown("theta3", -15, unit="deg"); m.unknown("x", 3)
    m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"])
    m.output("x", "x", usl=4.03)
    N = 20_000
    r = cycle_reliability(mechtol.sweep(m), "x", samples=N, directions=2000, seed=1)
    exact = float(special.ndtr(-0.03 / (2 ** 0.5 * 0.01)))
    se = math.sqrt(exact * (1 - exact) / N)
    assert abs(r.monte_carlo - exact) < 4 * se, (r.monte_carlo, exact, r.refinement)
    if start:       # the peak between grid positions: only the refinement finds its samples
        assert r.refinement["added"] > 0
    else:           # the peak on a grid position: the grid sees every sample that leaves
        assert r.refinement["added"] == 0


def test_failing_to_assemble_somewhere_in_the_cycle_is_a_reject():
    # an offset slider-crank whose coupler barely reaches at theta = 270 deg: r2 + e > r3 cannot assemble
    # there. With a limit it never meets, every reject is an assembly failure: P(r2 + e - r3 > 0)
    m = mechtol.Model("slider-crank at its limit")
    for name, nominal in (("r2", 20.0), ("r3", 30.5), ("e", 10.0)):
        m.parameter(name, nominal, tol=0.45)                  # sigma 0.15
    m.input("theta2", 0, unit="deg", sweep=(0, 360, 73))
    m.unknown("theta3", 19.1, unit="deg")
    m.unknown("x", 48.8)
    m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0", "-e @ 90deg"], name="loop")
    m.output("x", "x")
    n = 20_000
    r = cycle_reliability(mechtol.sweep(m), "x", limit=1e3, samples=n, seed=6, directions=1000)
    exact = special.ndtr(-0.5 / (math.sqrt(3) * 0.15))
    failed = sum(v for k, v in r.rejects.items() if k != "limit")
    assert r.rejects["limit"] == 0 and failed == round(r.monte_carlo * n)
    assert abs(r.monte_carlo - exact) < 4 * math.sqrt(exact * (1 - exact) / n)
    assert any("did not assemble" in note for note in r.notes)


@pytest.fixture(scope="module")
def fig41(fig41_module):
    return fig41_module


def test_the_fig41_cycle_by_monte_carlo_and_the_gaussian_process(fig41):
    # thesis Figure 4.4's mechanism: its four link tolerances drive every position alike, so the cycle's
    # share is close to the worst position's; Monte Carlo through the nonlinear equations agrees with the
    # first-order answers within 4 combined standard errors
    sw = mechtol.sweep(fig41)
    n = 40_000
    r = cycle_reliability(sw, "P", limit=0.05, samples=n, seed=1, directions=50_000)
    se = math.hypot(math.sqrt(r.normal / n), r.normal_standard_error)
    assert abs(r.monte_carlo - r.normal) < 4 * se
    assert r.pointwise_max - 3 * r.normal_standard_error <= r.normal <= r.upcrossing_bound + 3 * r.normal_standard_error
    assert r.normal < 1.1 * r.pointwise_max                   # nested failures: the two questions nearly coincide
    # the first-order sigma is the band's (Figure 4.4) at every position
    band = mechtol.error_band(sw)
    assert 3 * r.sigma[0::2] == pytest.approx(band.normal_error, rel=1e-10)
    assert r.monte_carlo_first_passage[-1] <= r.monte_carlo
    assert np.all(np.diff(r.monte_carlo_first_passage) >= 0)
    # the pointwise and first-passage shares are counts of the same samples, recounted here over the
    # first 20 positions: each sample solved at each position, its path-normal deviation against 0.05
    assert r.refinement["added"] == 0
    X = sample(fig41, n, 1)
    c = fig41.compiled
    idx = [c.index("outputs", o) for o in ("P.x", "P.y")]
    out = np.zeros((20, n), dtype=bool)
    for k in range(20):
        sol = sw.solution(k)
        res = solve_many(sol, X)
        assert np.all(res.status == OK)
        dev = (res.y[idx] - sol.y[idx][:, None]) / c.y_scale[idx][:, None]
        out[k] = np.abs(band.normal[k] @ dev) > 0.05
    assert np.array_equal(np.round(r.monte_carlo_pointwise[:20] * n), out.sum(axis=1))
    assert np.array_equal(np.round(r.monte_carlo_first_passage[:20] * n), np.cumsum(out, axis=0).astype(bool).sum(axis=1))
    # and at each position the share outside is the first-order one within 4 binomial standard errors
    p = r.pointwise[0::2][:20]
    assert np.all(np.abs(out.mean(axis=1) - p) <= 4 * np.sqrt(p * (1 - p) / n) + 1e-4)


def test_the_rate_of_the_error_is_its_derivative_along_the_cycle(fig41):
    # ds/dt (the path normal's own rate included) against central differences of s over 0.02 deg
    h = 0.01
    proc = process(fig41, "P", limit=0.05, values=[120 - h, 120, 120 + h])
    fd = (proc.s[4] - proc.s[0]) / (2 * h)
    # truncation h^2 |s'''| / 6 ~ 1e-9 of s; round-off 1e-15 / h ~ 1e-13
    assert proc.ds[2] == pytest.approx(fd, rel=1e-6, abs=1e-10)
    assert np.abs(proc.ds[2]).max() > 1e-5                  # it does move


def test_what_has_no_answer_is_refused(fig41, problems):
    with pytest.raises(ArgumentError, match="positive number"):
        cycle_reliability(fig41, "P", limit=-1)
    with pytest.raises(ArgumentError, match="give a limit"):
        cycle_reliability(fig41, "P")
    with pytest.raises(ArgumentError, match="neither a point nor an output"):
        cycle_reliability(fig41, "Q", limit=1)
    with pytest.raises(MechtolError, match="spatial point"):
        cycle_reliability(mechtol.load(problems / "rssr.toml"), "M", limit=1)
    m = crank(pivot=True)
    m.output("O", vector=["x0 @ 0", "y0 @ 90deg"])            # the pivot does not move with the crank
    with pytest.raises(MechtolError, match="stops"):
        cycle_reliability(m, "O", limit=1)


def test_sweep_limit_on_the_command_line(problems, capsys):
    # the CLI contract: "cycle": {NAME: {"limit", "monte_carlo", "monte_carlo_ci", "normal", "upcrossing",
    # "pointwise_max", "worst_position"}}, probabilities as fractions
    code = main(["sweep", str(problems / "fourbar_fig41.toml"), "--limit", "P=0.05", "--samples", "4000",
                 "--seed", "1", "--json"])
    assert code == 0
    record = json.loads(capsys.readouterr().out)["cycle"]["P"]
    for key in ("limit", "monte_carlo", "monte_carlo_ci", "normal", "upcrossing", "pointwise_max", "worst_position"):
        assert key in record
    assert record["limit"] == 0.05 and 0 < record["monte_carlo"] < 0.01
    assert record["monte_carlo_ci"][0] <= record["monte_carlo"] <= record["monte_carlo_ci"][1]
    # the interval is Wilson's 95 % score interval of the count (scipy's, independently)
    k = round(record["monte_carlo"] * record["samples"])
    wilson = stats.binomtest(k, record["samples"]).proportion_ci(0.95, method="wilson")
    assert record["samples"] == 4000 and record["monte_carlo_ci"] == pytest.approx([wilson.low, wilson.high], rel=1e-12)
    assert set(record["methods"]) == {"monte_carlo", "normal", "upcrossing", "upcrossing_bound", "pointwise_max"}
    main(["sweep", str(problems / "fourbar_fig41.toml"), "--limit", "P=0.05"])
    text = capsys.readouterr().out
    assert "leaving the band anywhere over theta6" in text and "worst single position" in text
    assert "Monte Carlo" not in text.split("leaving the band")[1]        # none asked for, none shown
    for bad, message in (("Q=1", "neither a point nor an output"), ("P=abc", "must be a number"),
                         ("P=-2", "positive number"), ("P", "give a limit")):
        assert main(["sweep", str(problems / "fourbar_fig41.toml"), "--limit", bad]) != 0
        assert message in capsys.readouterr().err


def test_sweep_limit_draws_the_shares(problems, tmp_path, capsys, figures):
    plot = tmp_path / "band.png"
    assert main(["sweep", str(problems / "fourbar_fig41.toml"), "--limit", "P=0.05", "--plot", str(plot),
                 "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert plot.stat().st_size > 10_000 and (tmp_path / "band_P.png").stat().st_size > 10_000
    # what is drawn is the record's (read back from the figures' artists): the band, then the cycle's
    # figure, its 3-sigma band about the mean above and the first-order share outside at each position below
    (band, _), (cycle, path) = figures
    assert np.allclose(band.axes[0].lines[0].get_ydata(), record["max_normal_error"], rtol=1e-12, atol=0)
    r = record["cycle"]["P"]
    top, bottom = cycle.axes
    assert path == tmp_path / "band_P.png"
    (fill,) = top.collections
    v = fill.get_paths()[0].vertices
    for x, sigma in list(zip(r["along"]["values"], r["along"]["sigma"]))[::9]:
        ys = v[np.isclose(v[:, 0], x, rtol=0, atol=1e-9), 1]      # the band's edges at this position
        assert (ys.max() - ys.min()) / 2 == pytest.approx(3 * sigma, rel=1e-9)
    (pointwise,) = [ln for ln in bottom.lines if ln.get_label() == "outside at this position (first order)"]
    # (the figure draws the fine grid, the record keeps the sweep's positions: compare where they meet)
    x, y = np.asarray(pointwise.get_xdata()), np.asarray(pointwise.get_ydata())
    at = [int(np.flatnonzero(np.isclose(x, value, rtol=0, atol=1e-9))[0]) for value in r["along"]["values"]]
    assert np.allclose(y[at], r["along"]["pointwise"], rtol=1e-12, atol=0)
    levels = {ln.get_label(): ln.get_ydata()[0] for ln in bottom.lines if ln.get_label().startswith("cycle,")}
    assert levels["cycle, first order"] == pytest.approx(r["normal"], rel=1e-12)
    assert levels["cycle, first-order bound"] == pytest.approx(r["upcrossing_bound"], rel=1e-12)


def test_allocating_against_the_cycle_matches_the_closed_form():
    # the loose pivot again, x0 and y0 at equal cost. At equal tolerances the bound is 2 Phi(-u) +
    # 2 exp(-u^2/2) (u = eps / sigma): the tolerances 3 eps / u* that make it p meet the spec, and the
    # least-cost ones cost no more. (The bound takes the share outside at theta = 0, which only x0
    # moves: the optimum leans a little, and the NLP's bound is the analysis' at its tolerances.)
    from scipy import optimize

    m = crank()
    for name in ("x0", "y0"):
        m.cost(name, "reciprocal", a=0.0, b=1.0, t_min=1e-3, t_max=1.0)
    m.spec("cycle", "cycle", point="P", limit=0.25, probability=0.01, over="theta")
    u = optimize.brentq(lambda u: 2 * special.ndtr(-u) + 2 * math.exp(-u * u / 2) - 0.01, 1, 10, xtol=1e-14)
    even = m.with_tolerances({"x0": 3 * 0.25 / u, "y0": 3 * 0.25 / u})
    assert cycle_reliability(mechtol.sweep(even), "P", limit=0.25, directions=1).upcrossing_bound == \
        pytest.approx(0.01, rel=1e-9)
    r = mechtol.allocate(m)
    assert r.specs["cycle"].achieved == pytest.approx(0.01, rel=1e-6) and r.specs["cycle"].met
    allocated = cycle_reliability(mechtol.sweep(m.with_tolerances(r.tolerances)), "P", limit=0.25, directions=1)
    assert _same_bound(allocated, r.specs["cycle"].achieved)
    assert r.cost <= 2 * u / (3 * 0.25) + 1e-9


def _same_bound(cycle, achieved) -> bool:
    """The NLP's bound (CasADi) is the analysis' (numpy) taken from one fixed position's share outside
    (chosen at the declared tolerances) where the analysis takes the smallest: the two differ by the
    share at that position less the smallest."""
    crossings = cycle.upcrossing_bound - cycle.pointwise.min()
    return bool(np.min(np.abs(cycle.pointwise + crossings - achieved)) < 1e-9 * achieved)


def test_the_fig41_cycle_spec_is_allocated_and_verified(problems):
    # problems/fourbar_fig41_cycle.toml: at most 0.1 % may leave 0.03 cm anywhere in the turn
    model = mechtol.load(problems / "fourbar_fig41_cycle.toml")
    r = mechtol.allocate(model, iterations=2, samples=20_000, seed=2)
    assert r.verified and r.checks["cycle"].passed
    m = model.with_tolerances(r.tolerances)
    again = cycle_reliability(mechtol.sweep(m), "P", limit=0.03, directions=20_000, seed=2)
    # the allocation holds the first-order bound, which bounds the first-order answer from above
    assert _same_bound(again, r.specs["cycle"].achieved)
    assert again.normal <= r.effective_limits["cycle"] + 4 * again.normal_standard_error
    assert r.cost < r.baselines["scaled"].cost


def test_a_cycle_spec_is_checked_where_it_is_declared(problems):
    from mechtol.errors import ProblemError

    text = (problems / "fourbar_fig41_cycle.toml").read_text()
    for old, new, message in (
            ('probability = 0.001, ', '', "0 < probability < 1"),
            ('probability = 0.001', 'probability = 1.5', "0 < probability < 1"),
            (', over = "theta6"', '', "holds over a sweep"),
            ('point = "P"', 'point = "P", output = "P.x"', "a point .* or a scalar output"),
            ('point = "P"', 'point = "Q"', "'Q' is not a vector output")):
        with pytest.raises(ProblemError, match=message):
            mechtol.loads(text.replace(old, new))
    with pytest.raises(ProblemError, match="probability belongs to a 'cycle' spec"):
        mechtol.loads(text.replace('type = "cycle"', 'type = "normal", sigma_level = 3'))


def test_the_report_shows_the_cycle_over_the_band(problems, tmp_path):
    # report.md gets an "Over the cycle" section from --limit; the page shows it in its band's section,
    # and a problem's cycle spec asks for its own
    out = tmp_path / "md"
    assert main(["report", str(problems / "fourbar_fig41.toml"), "--out", str(out), "--samples", "2000",
                 "--limit", "P=0.05", "--quiet"]) == 0
    text = (out / "report.md").read_text()
    assert "## Over the cycle" in text and "worst single position" in text and (out / "cycle_P.png").exists()
    page = tmp_path / "html"
    assert main(["report", str(problems / "fourbar_fig41_cycle.toml"), "--out", str(page), "--samples", "2000",
                 "--format", "html", "--quiet"]) == 0
    html = (page / "report.html").read_text()
    section = html[html.index("Over the cycle"):]
    assert "leaves |deviation| ≤ 0.03 anywhere over theta6" in section and "upcrossing rate (Rice)" in section
    csv = tmp_path / "csv"
    assert main(["report", str(problems / "fourbar_fig41_cycle.toml"), "--out", str(csv), "--samples", "2000",
                 "--format", "csv", "--quiet"]) == 0
    assert "first-order upper bound" in (csv / "cycle.csv").read_text()


def test_a_crossing_rate_the_grid_misses_is_said_so():
    # the same slider-crank on 13 positions with its dead centre on one: the error's rate is zero
    # there and the rate's peak lies between positions, so the Rice integral (9e-7) and its "upper
    # bound" fall far below the worst single position (0.017), which no cycle probability can be
    # under; the record says the grid does not resolve it, not that the tails are heavy (361 positions do)
    from mechtol.analysis.cycle import rice_converged
    m = mechtol.Model("slider-crank")
    m.parameter("r2", 1.0, tol=0.03); m.parameter("r3", 3.0, tol=0.03)
    m.input("theta2", 90, unit="deg", sweep=(0, 360, 13))
    m.unknown("theta3", -15, unit="deg"); m.unknown("x", 3)
    m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0"])
    m.output("x", "x", usl=4.03)
    r = cycle_reliability(mechtol.sweep(m), "x", samples=4000, directions=2000, seed=1)
    assert r.upcrossing_bound < r.pointwise_max and not rice_converged(r)
    assert any("not resolved by the grid" in n for n in r.notes)
    assert not any("tails are heavier" in n for n in r.notes)
    fine = mechtol.sweep(m, "theta2", np.linspace(0, 360, 361))
    assert rice_converged(cycle_reliability(fine, "x", directions=2000, seed=1))
