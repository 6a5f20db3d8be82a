"""Monte Carlo's moments, sampling designs and precision; capability and the fitted tail (issue 16)."""

import math

import numpy as np
import pytest
from scipy import stats

import mechtol
from mechtol.analysis.capability import QUANTILES, indices, johnson_fit
from mechtol.analysis.precision import intervals, needed_for_fraction, needed_for_mean, needed_for_std


def _linear():
    m = mechtol.Model("linear")
    for name, s in (("a", 0.1), ("b", 0.3), ("c", 0.2)):
        m.parameter(name, 1.0, sigma=s)
    m.output("y", "2*a - b + 0.5*c")
    return m, math.sqrt(4 * 0.01 + 0.09 + 0.25 * 0.04)


def test_skewness_and_kurtosis_merged_over_blocks_are_the_samples_own(problems):
    # 50,000 samples in 7 blocks, merged by Pebay's formulas: the moments of the kept samples
    model = mechtol.load(problems / "slider_crank.toml")
    mc = mechtol.monte_carlo(mechtol.solve(model), samples=50_000, seed=8, keep_samples=True)
    for k in range(len(mc.output_names)):
        v = mc.values[:, k]
        assert mc.skewness[k] == pytest.approx(stats.skew(v), rel=1e-9, abs=1e-12)
        assert mc.kurtosis[k] == pytest.approx(stats.kurtosis(v, fisher=False), rel=1e-9)


@pytest.mark.parametrize("design", ["lhs", "qmc"])
def test_stratified_designs_converge_faster(design):
    # a linear output over 8 seeds, each design's error against the exact values: stratification
    # only shrinks it for a smooth output (a Latin hypercube all but removes an additive output's
    # mean error; a scrambled Sobol sequence's variance falls faster than 1/N, its std's too)
    m, sigma = _linear()
    sol = mechtol.solve(m)
    runs = {d: [mechtol.monte_carlo(sol, samples=8192, seed=s, sampling=d) for s in range(8)]
            for d in ("random", design)}
    rms = {d: (np.sqrt(np.mean([(r.mean[0] - 1.5) ** 2 for r in rs])),
               np.sqrt(np.mean([(r.std[0] - sigma) ** 2 for r in rs]))) for d, rs in runs.items()}
    assert rms[design][0] < 0.1 * rms["random"][0]
    if design == "qmc":
        assert rms[design][1] < 0.5 * rms["random"][1]
    assert all(r.sampling == design for r in runs[design])


def test_sampling_design_is_checked():
    m, _ = _linear()
    with pytest.raises(mechtol.ArgumentError, match="sampling design"):
        mechtol.monte_carlo(mechtol.solve(m), samples=100, sampling="sobol")


def test_intervals_hold_the_exact_values():
    # a linear normal output: its exact mean, sigma, skewness 0 and kurtosis 3 inside the 95 % intervals
    m, sigma = _linear()
    mc = mechtol.monte_carlo(mechtol.solve(m), samples=100_000, seed=9)
    ci = intervals(mc)["y"]
    assert ci["mean"][0] <= 1.5 <= ci["mean"][1]
    assert ci["std"][0] <= sigma <= ci["std"][1]
    assert ci["skewness"][0] <= 0 <= ci["skewness"][1]
    assert ci["kurtosis"][0] <= 3 <= ci["kurtosis"][1]
    # and they are as wide as a normal sample's: 1.96 times sigma/sqrt(n), sigma/sqrt(2n), sqrt(6/n),
    # sqrt(24/n) (the estimated sigma and kurtosis in them move the widths by well under 5 %)
    n, z = 100_000, stats.norm.ppf(0.975)
    for key, se in (("mean", sigma / math.sqrt(n)), ("std", sigma / math.sqrt(2 * n)),
                    ("skewness", math.sqrt(6 / n)), ("kurtosis", math.sqrt(24 / n))):
        assert (ci[key][1] - ci[key][0]) / 2 == pytest.approx(z * se, rel=0.05), key


def test_samples_needed_deliver_their_precision():
    # what the sample sizes are for, by simulation (seeded): with needed_for_std(0.05) normal samples
    # the std lies within 5 % of sigma in 95 % of runs; with needed_for_fraction(0.2, 0.05) samples a
    # 5 % reject rate within 20 % of itself in 95 % of runs (each within 4 binomial standard errors
    # of 2000 runs, plus the normal approximation's own error of a few tenths of a per cent)
    rng = np.random.default_rng(21)
    runs = 2000
    n = needed_for_std(0.05)
    s = rng.standard_normal((runs, n)).std(axis=1, ddof=1)
    share = np.mean(np.abs(s - 1) < 0.05)
    assert abs(share - 0.95) < 4 * math.sqrt(0.95 * 0.05 / runs) + 0.005
    n = needed_for_fraction(0.2, 0.05)
    p = rng.binomial(n, 0.05, runs) / n
    share = np.mean(np.abs(p / 0.05 - 1) < 0.2)
    assert abs(share - 0.95) < 4 * math.sqrt(0.95 * 0.05 / runs) + 0.005


def test_samples_needed():
    z = stats.norm.ppf(0.975)
    assert needed_for_mean(0.01) == math.ceil((z / 0.01) ** 2)
    # a normal output's std to 1 %: z^2 / (2 r^2); a uniform one (b2 = 1.8) needs 0.4 of that
    assert needed_for_std(0.01) == math.ceil(z * z / (2 * 1e-4))
    assert needed_for_std(0.01, 1.8) == math.ceil(z * z * 0.8 / (4 * 1e-4))
    assert needed_for_fraction(0.1, 1e-3) == math.ceil(z * z * 0.999 / (1e-3 * 0.01))
    assert needed_for_fraction(0.1, 0.0) is None


def test_the_percentile_method_s_quantiles_are_phi_of_minus_and_plus_three():
    from scipy import special

    # written out in the module (importing scipy.special costs every command 0.3 s): scipy's, to the bit
    assert QUANTILES == (float(special.ndtr(-3.0)), 0.5, float(special.ndtr(3.0)))


def test_capability_indices_by_hand():
    # a normal output: Pp = Cp and Ppk = Cpk; a one-sided spec has no Cp
    r = indices(0.35, 0.65, 0.5, 0.05)
    assert r["cp"] == pytest.approx(1.0) and r["cpk"] == pytest.approx(1.0)
    assert r["pp"] == pytest.approx(1.0) and r["ppk"] == pytest.approx(1.0)
    r = indices(None, 0.65, 0.55, 0.05)
    assert r["cp"] is None and r["cpk"] == pytest.approx(0.1 / 0.15)
    # percentile form: a quantile gap twice as wide halves Pp
    assert indices(0.35, 0.65, 0.5, 0.05, (0.2, 0.5, 0.8))["pp"] == pytest.approx(0.5)


@pytest.mark.parametrize("family, sample", [
    ("johnson_su", lambda rng: rng.standard_t(8, 400_000)),
    ("johnson_sb", lambda rng: rng.beta(2, 5, 400_000)),
    ("lognormal", lambda rng: rng.lognormal(0.0, 0.3, 400_000)),
])
def test_johnson_fit_has_the_four_moments(family, sample):
    x = sample(np.random.default_rng(10))
    m, s, g, b2 = x.mean(), x.std(), stats.skew(x), stats.kurtosis(x, fisher=False)
    frozen, got = johnson_fit(m, s, g, b2, len(x))
    assert got == family
    # the fitted curve has the four moments: its own samples' (drawn by scipy, seeded) within
    # 4 standard errors of the targets (the SEs of a normal sample's, widened 3x for these tails)
    y = frozen.ppf(np.random.default_rng(11).uniform(size=400_000))
    n = len(y)
    assert abs(y.mean() - m) < 4 * s / math.sqrt(n)
    assert abs(y.std() - s) < 4 * s * math.sqrt(max(b2 - 1, 0) / (4 * n))
    assert abs(stats.skew(y) - g) < 12 * math.sqrt(6 / n)
    assert abs(stats.kurtosis(y, fisher=False) - b2) < 12 * math.sqrt(24 / n)
    # and the upper tail's 99.865 % quantile within a few per cent of the samples' (t(8) is not
    # Johnson SU, beta not SB: a four-moment curve, not the distribution itself)
    assert float(frozen.ppf(0.99865)) == pytest.approx(np.quantile(x, 0.99865), rel=0.03)


def test_capability_and_fitted_tail_of_the_stack(problems):
    model = mechtol.load(problems / "linear_stack.toml")
    result = mechtol.compare(mechtol.solve(model), methods=["dlm", "mc"], samples=100_000, seed=11)
    cap = result.capability["gap"]
    # the gap's sigma from the declared distributions (problems/linear_stack.toml): housing tol/3,
    # a sigma 0.02, b uniform tol/sqrt(3), c triangular tol/sqrt(6)
    sigma = math.sqrt((0.10 / 3) ** 2 + 0.02**2 + 0.05**2 / 3 + 0.04**2 / 6)
    cp = (0.65 - 0.35) / (6 * sigma)
    assert cap.cp == pytest.approx(cp, rel=1e-12)
    mcm = cap.methods["monte_carlo"]
    # the samples' Cp: within 4 of its standard errors, Cp/sqrt(2n) to first order, of the exact one;
    # the 95 % interval holds it, and is 2 x 1.96 of those standard errors wide (Bissell, 5 %)
    n = 100_000
    assert abs(mcm["cp"] - cp) < 4 * cp / math.sqrt(2 * n)
    assert mcm["cp_ci"][0] < cp < mcm["cp_ci"][1]
    assert mcm["cp_ci"][1] - mcm["cp_ci"][0] == pytest.approx(2 * 1.96 * cp / math.sqrt(2 * (n - 1)), rel=0.05)
    # the fitted tail against the samples' own reject count: within its Wilson interval
    r = result.rejects["gap"]
    assert r.fitted_family is not None and r.mc[1] <= r.fitted <= r.mc[2]


def test_intervals_say_what_they_assume():
    # an output that does not vary has no skewness or kurtosis: the intervals take a normal
    # output's (0, 3) and say so; one that varies assumes nothing
    m = mechtol.Model("constant")
    m.parameter("a", 1.0, sigma=0.1)
    m.output("y", "2*a")
    m.output("k", "3 + 0*a")
    ci = intervals(mechtol.monte_carlo(mechtol.solve(m), samples=2000, seed=1))
    assert ci["y"]["assumed"] == []
    assert len(ci["k"]["assumed"]) == 2 and "kurtosis 3" in ci["k"]["assumed"][0]
