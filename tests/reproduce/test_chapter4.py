"""The Chapter 4 reproductions against the thesis' numbers (Figures 4.2-4.5)."""

import math

import numpy as np
import pytest

from mechtol.reproduce import chapter4, thesis


@pytest.fixture(scope="module")
def fig42():
    return chapter4.fig4_2()


def test_fig4_2_dlm_box(fig42):
    # issue 3 / thesis Appendix A: the DLM half-widths 0.1005 and 0.1969 cm follow from the
    # published matrix; mechtol's exact S differs from it by < 0.0005 per entry, so the
    # half-widths agree within 4 x 0.0005 x 0.03 = 6e-5 cm
    assert fig42["dlm_box"] == pytest.approx([0.1005, 0.1969], abs=6e-5)
    assert fig42["thesis_dlm_box"] == pytest.approx([0.1005, 0.19692], abs=1e-10)


def test_fig4_2_vertices_and_optimum(fig42):
    assert len(fig42["vertices"]) == 16
    # thesis: "almost all the points lie within this box"
    assert 0 < fig42["vertices_outside_dlm_box"] <= 3
    # thesis: the optimisation result corresponds with one of the vertices
    o = fig42["optimize"]
    assert o["at_vertex"] and o["magnitude"] == pytest.approx(o["best_vertex_magnitude"], rel=1e-9)


@pytest.fixture(scope="module")
def fig43():
    return chapter4.fig4_3(large=0)   # the 10^6-sample run belongs to the reproduction, not the tests


def test_fig4_3_monte_carlo(fig43):
    # thesis Section 4.4.2: 98.876 % of 100,000 samples inside the 3-sigma ellipse, against 98.889 %
    # expected; the standard error of such a fraction is sqrt(p(1-p)/N) = 0.033 %: this seeded run
    # lies within 4 of them of both numbers
    frac, lo, hi = fig43["inside_3sigma"]
    se = math.sqrt(0.98889 * 0.01111 / thesis.FIG_4_3_SAMPLES)
    assert abs(frac - thesis.FIG_4_3_EXPECTED) < 4 * se
    assert abs(frac - thesis.FIG_4_3_MC_INSIDE) < 4 * se
    assert lo < thesis.FIG_4_3_EXPECTED < hi
    assert fig43["expected_3sigma"] == pytest.approx(thesis.FIG_4_3_EXPECTED, abs=5e-6)
    assert fig43["mc"]["solved"] == thesis.FIG_4_3_SAMPLES


def test_fig4_3_ellipse(fig43):
    e = fig43["ellipse"]
    # (4.19)-(4.20) from the thesis' own Appendix A matrix (columns r1..r4, sigma 0.01 cm), not from
    # mechtol's: each printed entry carries +-0.0005, which moves V_ij by at most
    # sum_k sigma^2 (|S_ik| + |S_jk| + 0.0005) 0.0005
    S = np.array(thesis.APPENDIX_A_S)[:, :4]
    sigma2, d = 0.01**2, thesis.APPENDIX_A_ROUNDING
    V_thesis = sigma2 * S @ S.T
    slack = sigma2 * (np.abs(S).sum(axis=1)[:, None] + np.abs(S).sum(axis=1)[None, :] + 4 * d) * d
    V = np.array(e["covariance"])
    assert np.all(np.abs(V - V_thesis) <= slack)
    w = np.linalg.eigvalsh(V)
    assert [e["V2"], e["V1"]] == pytest.approx(w.tolist(), rel=1e-9)
    # the RSS box is 3 sigma of each coordinate (4.18): the printed rounding moves sigma by at most
    # 0.0005 / 0.641, 0.08 %, of an entry
    assert fig43["rss_box"] == pytest.approx((3 * np.sqrt(np.diag(V_thesis))).tolist(), rel=1e-3)


def test_fig4_4_band():
    r = chapter4.fig4_4(check_positions=3, samples=10_000)
    assert len(r["input_deg"]) == thesis.FIG_4_4_POSITIONS
    assert np.all(np.abs(r["mc_check"]["z"]) < 4)       # seeded, 4 standard errors


def test_fig4_5():
    r = chapter4.fig4_5()
    for c in r["contours"]:
        # thesis Section 4.4.3: yields printed to 5 or 8 decimals of the fraction
        digits = 8 if c["n"] == 6.0 else 5
        assert c["yield"] == pytest.approx(c["thesis_yield"], abs=0.5 * 10**-digits)
    # DESIGN quirks: 7.42 sigma cannot follow from the linear model; the linear vertices lie
    # within 6 sigma (a projection of a vector of length 6 in standard units), the nonlinear
    # optimum a little beyond
    assert 6.0 < r["optimum_sigma_level"] < 6.5
    assert r["optimum_sigma_level"] == pytest.approx(r["max_vertex_sigma_level"], rel=1e-9)


def test_linear_vertices_lie_within_six_sigma():
    # the bound quoted in the fig4.5 README: for the linear model every vertex is <= 6 sigma out
    from mechtol.analysis.ellipse import Ellipse
    import itertools
    import mechtol
    from mechtol.reproduce import problem_file
    model = mechtol.load(problem_file("fourbar_fig41.toml"))
    s = mechtol.sensitivity(mechtol.solve(model))
    S = s.S[:, :4]
    e = Ellipse(np.zeros(2), s.covariance)
    vertices = [np.array(v) * 0.03 for v in itertools.product((-1, 1), repeat=4)]
    levels = [e.sigma_level(S @ v) for v in vertices]
    assert max(levels) <= 6.0 + 1e-12
    # each level is the Mahalanobis length sqrt(d^T V^-1 d) of d = S v, by numpy (V = S diag(sigma^2) S^T)
    V = S @ np.diag(np.full(4, 0.01**2)) @ S.T
    mahalanobis = [math.sqrt((S @ v) @ np.linalg.solve(V, S @ v)) for v in vertices]
    assert levels == pytest.approx(mahalanobis, rel=1e-9)
