"""Distributions fitted to measurements (issue 29).

References apart from the code path: synthetic data drawn from known distributions (their true share
outside a band against the bootstrap interval of the fitted one), a bivariate normal's correlation,
the second-order variance of x^2 in closed form from the fitted moments, and scipy.stats' own
quantiles of the fitted families.
"""

import json
import math

import numpy as np
import pytest
from scipy import special, stats

import mechtol
from mechtol.cli import main
from mechtol.errors import ProblemError
from mechtol.model import fits


def test_a_normal_sample_is_fitted_normal():
    x = 5.0 + 0.2 * np.random.default_rng(11).standard_normal(400)
    f = fits.fit(x, "x")
    assert f.family == "normal" and f.p_value >= fits.ALPHA
    # the MLE's mean and sigma within 4 of their standard errors, 0.2 / sqrt(n) and 0.2 / sqrt(2n)
    assert abs(f.mean - 5.0) < 4 * 0.2 / 20 and abs(f.std - 0.2) < 4 * 0.2 / math.sqrt(800)
    assert "AIC" in f.reason and "Anderson-Darling" in f.reason


@pytest.mark.parametrize("family, draw", [
    ("weibull", lambda rng, n: 1.0 + 0.3 * rng.weibull(1.6, n)),
    ("lognormal", lambda rng, n: np.exp(0.4 * rng.standard_normal(n))),
])
def test_a_skewed_sample_is_recovered_within_its_interval(family, draw):
    # the true share above a limit lies in the parametric bootstrap's 95 % interval of the fitted one
    x = draw(np.random.default_rng(12), 300)
    f = fits.fit(x, "x")
    assert f.family != "normal" and f.skewness > 0.3            # a skewed family is chosen
    truth = {"weibull": lambda t: math.exp(-((t - 1.0) / 0.3) ** 1.6),
             "lognormal": lambda t: float(special.ndtr(-math.log(t) / 0.4))}[family]
    usl = float(np.quantile(x, 0.97))
    lsl = -1e9
    lo, hi = fits.bootstrap(f, lsl, usl, confidence=0.95, resamples=100, seed=3)["outside"]
    assert lo <= truth(usl) <= hi


def test_the_bootstrap_interval_of_cp_has_the_chi_square_width():
    # a normal fit of n values: each parametric resample's Cp is Cp_hat sigma_hat / s*, and n s*^2 /
    # sigma_hat^2 is chi-square with n - 1 degrees of freedom (maximum likelihood, ddof 0), so the 95 %
    # percentile interval is Cp_hat [sqrt(n / chi2_0.975), sqrt(n / chi2_0.025)]. 1000 resamples put
    # each end within about 2 % of it (the 2.5 % quantile of 1000 draws: +-0.5 % in probability); 4 %
    # allows twice that. The whole range of the resamples would be about 1.4 times as wide.
    n = 80
    x = np.random.default_rng(21).normal(10.0, 0.1, n)
    f = fits.fit(x, "x", family="normal")
    lsl, usl = 9.7, 10.3
    cp = (usl - lsl) / (6 * f.std)
    lo, hi = fits.bootstrap(f, lsl, usl, confidence=0.95, resamples=1000, seed=5)["cp"]
    assert lo == pytest.approx(cp * math.sqrt(n / stats.chi2.ppf(0.975, n - 1)), rel=0.04)
    assert hi == pytest.approx(cp * math.sqrt(n / stats.chi2.ppf(0.025, n - 1)), rel=0.04)


def test_the_quantiles_are_scipys():
    # the closed-form quantile maps (numpy and CasADi) against scipy.stats' ppf of the fitted families
    import casadi

    rng = np.random.default_rng(13)
    z = np.array([-2.5, -1.0, 0.0, 0.7, 2.2])
    x = 1.0 + 0.5 * rng.beta(2.0, 4.0, 400)           # positive, bounded, skewed: every family fits it
    zs = casadi.SX.sym("z")
    for family, dist in (("normal", stats.norm), ("lognormal", stats.lognorm), ("weibull", stats.weibull_min),
                         ("johnson_su", stats.johnsonsu), ("johnson_sb", stats.johnsonsb)):
        f = fits.fit(x, "x", family=family, test=False)
        expected = dist.ppf(special.ndtr(z), *f.params)
        assert f.quantile(z) == pytest.approx(expected, rel=1e-9), family
        q = casadi.Function("q", [zs], [f.quantile_sx(zs)])
        assert [float(q(v)) for v in z] == pytest.approx(expected, rel=1e-8), family


def test_many_measurements_of_no_family_are_their_own_distribution():
    # a bimodal process (two machines) rejects every family; from 500 rows the empirical one is used,
    # which has no tail beyond the data and no smooth quantile
    rng = np.random.default_rng(14)
    x = np.concatenate([10 + 0.02 * rng.standard_normal(300), 10.1 + 0.02 * rng.standard_normal(300)])
    f = fits.fit(x, "x")
    assert f.family == "empirical" and "rejected" in f.reason and "no tail beyond the data" in f.reason
    q = f.quantile(np.array([-9.0, 0.0, 9.0]))
    assert q[0] == x.min() and q[2] == x.max()
    with pytest.raises(ProblemError, match="no smooth quantile"):
        f.quantile_sx(0.0)


def test_the_rank_correlation_enters_the_copula():
    # bivariate normal, rho 0.6: Spearman's rho is (6/pi) asin(rho/2), and 2 sin(pi rho_S / 6) gives back rho
    rng = np.random.default_rng(15)
    z = rng.standard_normal((2, 4000))
    a, b = z[0], 0.6 * z[0] + 0.8 * z[1]
    rho = fits.copula_correlation({"a": np.exp(a), "b": b})[("a", "b")]      # ranks: a monotone map is no matter
    assert abs(rho - 0.6) < 4 * (1 - 0.36) / math.sqrt(4000)


def _problem(tmp_path, rows, entry='{ nominal = 2.0, data = "m.csv" }', header="w"):
    (tmp_path / "m.csv").write_text(header + "\n" + "\n".join(rows) + "\n")
    text = f"""
[parameters]
w = {entry}
[unknowns]
y = 1.0
[equations]
e = "y = w^2"
[outputs]
y = "y"
"""
    return text


def test_a_bad_column_is_refused_where_it_is(tmp_path):
    rng = np.random.default_rng(16)
    good = [f"{2 + 0.01 * v:.5f}" for v in rng.standard_normal(30)]
    cases = [(good[:5], "too few"), (good[:12] + ["n/a"] + good[12:], "row 14 holds 'n/a', not a number"),
             (["2.0"] * 30, "constant has no distribution"), (good[:12] + ["nan"] + good[12:], "not a finite number")]
    for rows, message in cases:
        with pytest.raises(ProblemError, match=message):
            mechtol.loads(_problem(tmp_path, rows), base=tmp_path)
    with pytest.raises(ProblemError, match="has no column 'v'"):
        mechtol.loads(_problem(tmp_path, good, '{ nominal = 2.0, data = "m.csv", column = "v" }'), base=tmp_path)
    with pytest.raises(ProblemError, match="give nominal .and tol. only"):
        mechtol.loads(_problem(tmp_path, good, '{ nominal = 2.0, data = "m.csv", sigma = 0.1 }'), base=tmp_path)
    with pytest.raises(ProblemError, match="cannot read the measurements"):
        mechtol.loads(_problem(tmp_path, good, '{ nominal = 2.0, data = "none.csv" }'), base=tmp_path)


def test_a_skewed_fit_enters_the_second_order_moments(tmp_path):
    # y = w^2 with w = mu + d: Var(y) = 4 mu^2 s^2 + 4 mu m3 + (m4 - s^4), exact to second order
    x = np.exp(0.3 * np.random.default_rng(17).standard_normal(300))
    text = _problem(tmp_path, [f"{v:.8f}" for v in x], '{ nominal = 1.0, data = "m.csv", family = "lognormal" }')
    model = mechtol.loads(text, base=tmp_path)
    f = model.parameters["w"].fit
    mu, s = f.mean, f.std
    var = 4 * mu**2 * s**2 + 4 * mu * f.third_moment + (f.fourth_moment - s**4)
    so = mechtol.second_order(mechtol.solve(model))
    assert so.std[0] == pytest.approx(math.sqrt(var), rel=1e-9)
    assert so.mean[0] == pytest.approx(mu**2 + s**2, rel=1e-12)


@pytest.fixture(scope="module")
def measured(problems):
    return problems / "fourbar_fig41_measured.toml"


def test_the_shipped_measurements_are_their_script(problems, tmp_path):
    import runpy

    script = runpy.run_path(str(problems / "data" / "fig41_links.py"))
    import csv

    with open(problems / "data" / "fig41_links.csv", newline="") as f:
        assert list(csv.reader(f)) == script["rows"]()


def test_a_measured_problem_runs_through_every_command(measured, tmp_path, capsys):
    # the chosen fits are stated by every command, in its JSON and above its text
    for command in (["solve"], ["sensitivity"], ["analyze", "--method", "all", "--samples", "4000"],
                    ["sweep", "--samples", "2000", "--check-positions", "2"],
                    ["allocate", "--verify", "--samples", "2000"]):
        assert main([command[0], str(measured), *command[1:], "--json"]) == 0, command
        record = json.loads(capsys.readouterr().out)
        assert set(record["fits"]) == {"r1", "r2", "r3", "r4"}, command
        assert record["fits"]["r2"]["family"] == "johnson_su" and record["fits"]["r1"]["family"] == "normal"
    assert main(["solve", str(measured)]) == 0
    assert "r4: fitted to data/fig41_links.csv:r4 (80 measurements): johnson_su" in capsys.readouterr().out
    assert main(["report", str(measured), "--out", str(tmp_path), "--samples", "2000", "--format", "html",
                 "--quiet"]) == 0
    page = (tmp_path / "report.html").read_text()
    assert "r2 is fitted to data/fig41_links.csv:r2 (80 measurements): johnson_su" in page
    assert main(["report", str(measured), "--out", str(tmp_path / "md"), "--samples", "2000", "--quiet"]) == 0
    assert "- r4: data/fig41_links.csv:r4 (80 rows), johnson_su" in (tmp_path / "md" / "report.md").read_text()
    assert set(json.loads((tmp_path / "md" / "summary.json").read_text())["fits"]) == {"r1", "r2", "r3", "r4"}
    model = mechtol.load(measured)
    # the analyses centre on the fitted means, and r3, r4 (one fixture) are correlated in the copula
    assert model.compiled.nominal[0] == pytest.approx(model.parameters["r1"].fit.mean)
    assert model.correlations[("r3", "r4")] > 0.4


def test_fit_on_the_command_line(problems, capsys):
    data = str(problems / "data" / "fig41_links.csv")
    assert main(["fit", data, "--limits", "r1=2.2435,2.3035", "--confidence", "0.9", "--resamples", "20",
                 "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["skipped"] == {"part": "not numeric (row 2 holds 'P-001')"}
    r1 = record["columns"]["r1"]
    assert r1["family"] == "normal" and r1["capability"]["cp"] == pytest.approx(0.06 / (6 * r1["std"]))
    lo, hi = r1["intervals"]["cp"]
    assert lo < r1["capability"]["cp"] < hi
    assert r1["toml"].startswith('r1 = { nominal = 2.2735, data = ') and 'family = "normal"' in r1["toml"]
    assert main(["fit", data, "--column", "r3"]) == 0
    text = capsys.readouterr().out
    assert "column part" not in text and "[parameters] entries" in text     # only the column asked for
    assert main(["fit", data, "--limits", "r1=3,2"]) == 2


def test_the_allocation_holds_the_measured_correlation(measured):
    # r3 and r4 are correlated (one fixture): at the allocated tolerances the band over the cycle, which
    # takes the full covariance (mechtol.analysis.bands), touches the spec's 0.05 cm at its worst position
    # (iterations=0: the DLM's allocation itself; by default these non-normal fits are re-allocated)
    model = mechtol.load(measured)
    r = mechtol.allocate(model, iterations=0)
    band = mechtol.error_band(mechtol.sweep(model.with_tolerances(r.tolerances), "theta6"))
    assert np.nanmax(band.normal_error) == pytest.approx(0.05, rel=1e-6)
    # re-allocated, the band touches the limit the Monte Carlo check tightened it to
    r = mechtol.allocate(model, samples=4000)
    band = mechtol.error_band(mechtol.sweep(model.with_tolerances(r.tolerances), "theta6"))
    assert r.effective_limits["path"] < 0.05
    assert np.nanmax(band.normal_error) == pytest.approx(r.effective_limits["path"], rel=1e-6)


def test_a_cached_fit_is_checked_before_it_is_used(tmp_path, monkeypatch, caplog):
    # issue 38: the fits cache had no checksum: an edited entry, or another column's fit copied under
    # this column's name, was used silently. Each entry now holds its key and the checksum of its fit.
    monkeypatch.setenv("MECHTOL_CACHE_DIR", str(tmp_path))
    rng = np.random.default_rng(31)
    a, b = rng.normal(10.0, 0.1, 60), rng.normal(20.0, 0.5, 60)
    fa = fits.fit_cached(a, "a")
    fits.fit_cached(b, "b")
    (entry_a,) = [p for p in (tmp_path / "fits").glob("*.json") if json.loads(p.read_text())["fit"]["mean"] == fa.mean]
    (entry_b,) = [p for p in (tmp_path / "fits").glob("*.json") if p != entry_a]
    back = fits.fit_cached(a, "a")
    assert back == fa and list(back.criteria) == list(fa.criteria)        # read back as computed, in order
    entry_a.write_text(entry_b.read_text())                               # another column's fit here
    with caplog.at_level("WARNING", logger="mechtol.model.fits"):
        again = fits.fit_cached(a, "a")
    assert again.mean == pytest.approx(np.mean(a), rel=1e-12) and "refitted" in caplog.text
    edited = json.loads(entry_a.read_text())
    edited["fit"]["std"] *= 2                                             # an entry edited by hand
    entry_a.write_text(json.dumps(edited))
    caplog.clear()
    with caplog.at_level("WARNING", logger="mechtol.model.fits"):
        assert fits.fit_cached(a, "a").std == pytest.approx(fa.std, rel=1e-12)
    assert "checksum" in caplog.text
    assert not list((tmp_path / "fits").glob("*.tmp"))


def test_measurements_too_large_to_fit_are_refused():
    # issue 38: a column near 1e300 ended in an internal IndexError (every family's fit overflowed)
    x = 1e300 * (1 + 0.01 * np.random.default_rng(4).standard_normal(50))
    with pytest.raises(ProblemError, match=r"beyond the 1e\+75 a fit can take .*another unit"):
        fits.fit(x, "r1")


def test_a_large_column_is_tested_on_a_sample_of_it():
    # issue 38: the Anderson-Darling test's parametric bootstrap refitted every resample at full size
    # (10^6 rows: over a minute, 7 GiB); above GOF_ROWS it runs on a seeded random sample, and says so
    x = np.random.default_rng(41).normal(10.0, 0.1, 3 * fits.GOF_ROWS)
    f = fits.fit(x, "r1", family="normal")
    assert f"on a random {fits.GOF_ROWS:,} of the {3 * fits.GOF_ROWS:,} measurements" in f.reason
    assert 0.0 <= f.p_value <= 1.0
    assert f.mean == pytest.approx(np.mean(x), rel=1e-12)             # the fit itself takes every row
    small = fits.fit(x[:200], "r1", family="normal")
    assert "random" not in small.reason


# the polish's parameters p (fits._GRADIENTS) at a point inside each family's support
_AT = {"johnson_su": (0.4, math.log(1.6), 0.2, math.log(0.9)),
       "johnson_sb": (0.3, math.log(1.3), -4.0, 4.5),
       "weibull": (math.log(2.5), -6.0, math.log(3.1))}


@pytest.mark.parametrize("family", sorted(_AT))
def test_the_polish_gradient_is_the_central_difference_of_scipys_likelihood(family):
    # the gradient is hand-written; scipy's logpdf, an independent formula, is differentiated here by
    # central differences (step 1e-6: truncation ~1e-12, rounding ~1e-10 on a mean of order 1)
    y = np.random.default_rng(7).standard_normal(5000)
    nll, _, from_p = fits._GRADIENTS[family]
    dist, _ = fits._scipy(family)

    def scipys(p):
        return -float(np.mean(dist.logpdf(y, *from_p(*p))))

    value, grad = nll(_AT[family], y)
    assert value == pytest.approx(scipys(_AT[family]), rel=1e-12)
    h = 1e-6
    for i in range(len(grad)):
        up, down = list(_AT[family]), list(_AT[family])
        up[i] += h
        down[i] -= h
        assert grad[i] == pytest.approx((scipys(up) - scipys(down)) / (2 * h), rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("family, draw", [
    ("johnson_su", lambda rng, n: stats.johnsonsu.rvs(0.8, 1.7, loc=2.0, scale=0.3, size=n, random_state=rng)),
    ("johnson_sb", lambda rng, n: stats.johnsonsb.rvs(0.5, 1.2, loc=1.0, scale=2.0, size=n, random_state=rng)),
    ("weibull", lambda rng, n: stats.weibull_min.rvs(2.2, loc=5.0, scale=0.4, size=n, random_state=rng)),
    ("johnson_su", lambda rng, n: rng.normal(10.0, 0.1, n)),
])
def test_a_large_column_is_fitted_at_least_as_well_as_scipy_fits_all_of_it(family, draw):
    # issue 38: on 10^6 rows scipy's Nelder-Mead took 4-13 s per family (22 s in all); above
    # POLISH_FROM the fit starts on a sample and is polished on every row. Its likelihood must be at
    # least scipy's own full fit's, less 0.01 (an AIC 0.02 worse: a fifth of the 0.1 the AIC is printed
    # to; on the normal column the Johnson SU's likelihood is flat towards its normal limit, b -> inf)
    x = draw(np.random.default_rng(5), 5 * fits.POLISH_FROM)
    dist, fixed = fits._scipy(family)
    polished = fits._polished(family, x, 0)
    assert polished is not None
    with np.errstate(all="ignore"):
        ours = float(np.sum(dist.logpdf(x, *polished)))
        scipys = float(np.sum(dist.logpdf(x, *dist.fit(x, **fixed))))
    assert ours >= scipys - 0.01
    got = fits.fit(x, "r1", family=family, test=False)
    assert got.params == polished and got.criteria[family] == pytest.approx(2 * len(polished) - 2 * ours)
