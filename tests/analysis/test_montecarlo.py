"""Monte Carlo through the nonlinear equations: statistics, reproducibility, failure accounting."""

import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.montecarlo import BLOCK, monte_carlo, sample
from mechtol.solver.batch import solve_many

N = 40_000


@pytest.fixture(scope="module")
def stack(problems):
    return mechtol.load(problems / "linear_stack.toml")


def test_mean_and_covariance_against_dlm(problems):
    # a linear problem: Monte Carlo and DLM agree within the standard errors of the estimates
    model = mechtol.load(problems / "linear_stack.toml")
    s = mechtol.sensitivity(mechtol.solve(model))
    mc = monte_carlo(model, samples=N, seed=7)
    sigma = s.rss[0]
    # mean: standard error sigma/sqrt(N); variance: sigma^2 sqrt(2/(N-1)) (near-normal sum);
    # 4 standard errors: a seeded test that fails by chance once in ~16,000
    assert abs(mc.mean[0] - mc.nominal[0]) < 4 * sigma / math.sqrt(N)
    assert abs(mc.std[0] ** 2 - sigma**2) < 4 * sigma**2 * math.sqrt(2 / (N - 1))
    assert mc.solved == N and sum(mc.failed.values()) == 0


def test_fourbar_covariance_against_dlm(fig41):
    # near-linear at theta6 = 120 deg (tolerances 0.03 cm on links of 2-9 cm)
    model = fig41
    sol = mechtol.solve(model)
    V = mechtol.sensitivity(sol).covariance
    mc = monte_carlo(model, samples=N, seed=11, reference=sol)
    se = np.sqrt((V**2 + np.outer(np.diag(V), np.diag(V))) / (N - 1))   # of a sample covariance
    # second-order effects are far below one standard error here (mean shift ~1e-4 cm)
    assert np.all(np.abs(mc.covariance - V) < 4 * se)
    assert np.all(np.abs(mc.mean - mc.nominal) < 4 * np.sqrt(np.diag(V) / N) + 2e-4)


def test_sampled_distributions(stack):
    X = sample(stack, N, seed=3)
    c = stack.compiled
    p = stack.parameters
    # each distribution's mean (its nominal: all four are symmetric) and standard deviation, within 4
    # standard errors: sd / sqrt(N) for the mean, sd sqrt((kurtosis - 1) / 4N) for the sd (kurtosis 3
    # normal, 1.8 uniform, 2.4 triangular)
    for name, expected_sd, kurtosis in [("housing", 0.10 / 3, 3.0), ("a", 0.02, 3.0),
                                        ("b", 0.05 / math.sqrt(3), 1.8), ("c", 0.04 / math.sqrt(6), 2.4)]:
        x = X[c.parameter_names.index(name)]
        assert abs(x.mean() - p[name].nominal) < 4 * expected_sd / math.sqrt(N), name
        assert abs(x.std() - expected_sd) < 4 * expected_sd * math.sqrt((kurtosis - 1) / (4 * N)), name
    b = X[c.parameter_names.index("b")]
    assert b.min() >= p["b"].nominal - 0.05 and b.max() <= p["b"].nominal + 0.05     # bounded support
    c_ = X[c.parameter_names.index("c")]
    assert c_.min() >= p["c"].nominal - 0.04 and c_.max() <= p["c"].nominal + 0.04


def test_same_seed_same_numbers_whatever_the_chunking(fig41):
    model = fig41
    a = monte_carlo(model, samples=3 * BLOCK + 17, seed=5, keep_samples=True)
    b = monte_carlo(model, samples=3 * BLOCK + 17, seed=5, keep_samples=True)
    assert np.array_equal(a.values, b.values)
    ref = mechtol.solve(model)
    X = sample(model, 5000, seed=5)
    # a column's numbers never depend on the other columns of its call
    whole = solve_many(ref, X)
    parts = [solve_many(ref, X[:, k:k + 700]) for k in range(0, 5000, 700)]
    assert np.array_equal(whole.y, np.concatenate([p.y for p in parts], axis=1))
    # the first samples do not depend on how many are drawn
    assert np.array_equal(sample(model, 100, 5), sample(model, 5000, 5)[:, :100])
    assert not np.array_equal(sample(model, 100, 5), sample(model, 100, 6))


def test_batch_agrees_with_single_solves(problems):
    model = mechtol.load(problems / "slider_crank.toml")
    ref = mechtol.solve(model)
    X = sample(model, 50, seed=2)
    result = solve_many(ref, X)
    for k in range(0, 50, 7):
        params = dict(zip(model.compiled.parameter_names, X[:, k]))
        single = mechtol.solve(model, parameters=params)
        assert result.y[:, k] == pytest.approx(single.y, abs=1e-10)


def test_non_assembling_samples_are_counted_not_returned(problems):
    # slider-crank at theta2 = 270 deg: the coupler must climb e - r2 sin(270) = e + r2 (30 mm
    # nominal), so exactly the samples with r3 < e + r2 cannot be assembled; r3 ~ N(31, 1): ~16 %
    text = (problems / "slider_crank.toml").read_text().replace(
        "r3 = { nominal = 70.0, tol = 0.10 }", "r3 = { nominal = 31.0, sigma = 1.0 }").replace(
        "value = 60,", "value = 270,").replace('guess = -5, unit = "deg"', 'guess = 70, unit = "deg"').replace(
        "x      = { guess = 80 }", "x      = { guess = 10 }")
    model = mechtol.loads(text)
    X = sample(model, 1500, seed=9)
    r2, r3, e = (X[model.compiled.parameter_names.index(n)] for n in ("r2", "r3", "e"))
    cannot = int(np.count_nonzero(r3 < e + r2))
    mc = monte_carlo(model, samples=1500, seed=9, keep_samples=True)
    assert cannot > 150
    assert mc.failed["no_assembly"] == cannot           # every one counted, by kind
    assert mc.solved == 1500 - cannot and len(mc.values) == mc.solved
    assert np.all(np.isfinite(mc.values))              # none returned as a number
    result = solve_many(mechtol.solve(model), X[:, :100])
    assert 0 < np.count_nonzero(~result.ok) and np.all(np.isnan(result.y[:, ~result.ok]))


def test_retry_off_reports_the_first_pass_kinds(fig41):
    model = fig41
    ref = mechtol.solve(model)
    X = np.repeat(ref.X[:, None], 200, axis=1)
    X[:4] += np.random.default_rng(0).normal(0, 1.0, (4, 200))     # wildly off: many fail
    off = solve_many(ref, X, retry=False)
    on = solve_many(ref, X)
    assert off.counts()["no_assembly"] == 0 and sum(off.failed().values()) > 0
    assert sum(on.failed().values()) <= sum(off.failed().values())
    # every sample the retry recovered was a first-pass failure that is now assembled
    recovered = sum(on.retried[k] for k in ("not_converged", "branch_jump"))
    assert recovered > 0 and np.all(off.ok <= on.ok)
    assert on.counts()["ok"] - off.counts()["ok"] >= recovered


def test_the_95_percent_quantile_written_out_is_scipy_s():
    from scipy import special

    from mechtol.model.distributions import Z_95, normal_quantile
    assert Z_95 == float(special.ndtri(0.975)) and normal_quantile(0.975) == Z_95
    assert normal_quantile(0.9) == float(special.ndtri(0.9))


def test_wilson_interval():
    from mechtol.model.distributions import wilson
    f, lo, hi = wilson(98876, 100_000)
    # the Wilson score interval for 98,876 of 100,000 at 95 %
    z = 1.959963984540054
    n, p = 100_000, 0.98876
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (lo, hi) == pytest.approx((centre - half, centre + half), rel=1e-12)


def test_probability_below_first_order_and_mc(problems):
    from mechtol.analysis.reliability import interference, probability_below
    model = mechtol.load(problems / "force_gauge.toml")
    p = probability_below(model, "margin", 0.0, at={"d": 20}, samples=40_000, seed=1)
    # margin = Sy - S with S and Sy independent normals to first order: the interference formula
    S = mechtol.solve(model, at={"d": 20}).outputs["S"]
    sS = mechtol.sensitivity(mechtol.solve(model, at={"d": 20})).rss[1]
    assert p.first_order == pytest.approx(interference(S, sS, 1560.0, 128.0), rel=1e-12)
    frac, lo, hi = p.mc
    assert lo <= p.first_order <= hi       # seeded; a 95 % interval


def test_an_output_whose_spread_is_below_its_float_resolution():
    # y = 1e8 + 1e-9 x: first-order sigma 1e-10 against a float spacing of 1.5e-8 at 1e8, so its
    # histogram's bins have no width; the run must still summarise (found by benchmarks/chain.py)
    m = mechtol.Model("tiny spread")
    m.parameter("a", 1.0, tol=0.3)
    m.unknown("x", 1.0)
    m.equation("x = a")
    m.output("x", "x")
    m.output("big", "1e8 + 1e-9*x")
    mc = monte_carlo(mechtol.solve(m), samples=2000, seed=1)
    assert mc.solved == 2000 and mc.histograms["x"][1].sum() == 2000


def _chi_square_cdf_50_digits(n: float, dof: int) -> float:
    """P(chi-square(dof) <= n^2) for 1 or 2 dof to 50 digits: erf(n / sqrt 2) by its Taylor series,
    1 - exp(-n^2 / 2) by Decimal's exp."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 60
        if dof == 2:
            return float(1 - (-Decimal(n) * Decimal(n) / 2).exp())
        x = Decimal(n) / Decimal(2).sqrt()
        total, term, k = Decimal(0), x, 0
        while abs(term) > Decimal(10) ** -58 * max(total, x):
            total += term / (2 * k + 1)
            k += 1
            term = -term * x * x / k
        pi = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
        return float(total * 2 / pi.sqrt())


def test_the_light_formulas_are_scipy_stats_own():
    # distributions and ellipse compute with scipy.special what scipy.stats computes (its import
    # costs every command half a second): the same numbers, to the bit or to round-off
    from scipy import stats

    from mechtol.analysis.ellipse import contour_yield, sigma_level_of_probability
    from mechtol.model.distributions import fourth_moment, truncated_sigma, wilson

    for k, n in ((0, 10), (3, 10), (10, 10), (98876, 100_000), (1, 7), (499, 1000)):
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wilson(k, n)[1:] == (ci.low, ci.high)
    for n, dof in ((2.0, 3), (5.0, 4)):
        assert contour_yield(n, dof) == stats.chi2.cdf(n * n, dof)
    # one and two degrees of freedom in closed form (erf, expm1: no scipy.special to import): within an ulp
    # of the exact value (50-digit series, below), where scipy's chi-square is up to 37 ulps from it at
    # 1 dof; the same bits as scipy's at the default 3 sigma
    for n in np.linspace(0.05, 8.0, 200):
        for dof in (1, 2):
            exact = _chi_square_cdf_50_digits(float(n), dof)
            assert abs(contour_yield(n, dof) - exact) <= np.spacing(exact), (n, dof)
            assert contour_yield(n, dof) == pytest.approx(stats.chi2.cdf(n * n, dof), rel=1e-14)
    for dof in (1, 2):
        assert contour_yield(3.0, dof) == stats.chi2.cdf(9.0, dof)
    for p in (0.5, 0.98889, 0.999999):
        assert sigma_level_of_probability(p) == np.sqrt(stats.chi2.ppf(p, 2))
    for tol, s in ((3.0, 1.0), (1.0, 1.0), (0.3, 0.2), (10.0, 1.0)):
        a = tol / s
        assert truncated_sigma(tol, s) == pytest.approx(s * stats.truncnorm(-a, a).std(), rel=1e-12)
        assert fourth_moment("truncated_normal", 0, tol, s) == pytest.approx(
            s**4 * stats.truncnorm(-a, a).moment(4), rel=1e-11)
