"""Cycle error bands (thesis Figure 4.4)."""

import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.bands import check_band, error_band
from mechtol.analysis.ellipse import ellipse


@pytest.fixture(scope="module")
def band(fig41_module):
    return error_band(fig41_module, "theta6")


def test_band_is_the_ellipse_construction_at_every_position(band):
    # at each position: (4.26)-(4.27) on the DLM ellipse with the path tangent dP/dtheta6
    model = band.sweep.model
    for k in (0, 17, 33, 50, 99):
        sol = band.sweep.solution(k)
        s = mechtol.sensitivity(sol)
        e = ellipse(s, [sol.outputs["P.x"], sol.outputs["P.y"]], ("P.x", "P.y"))
        distance, _ = e.max_normal_error(s.dy_dq[:, 0], 3.0)
        assert band.normal_error[k] == pytest.approx(distance, rel=1e-12)
        assert band.path[k] == pytest.approx([sol.outputs["P.x"], sol.outputs["P.y"]], abs=1e-12)
    assert len(band.values) == 100 and model is band.sweep.model


def test_tangent_is_the_derivative_of_the_path(band):
    # the unit tangent against a central difference of the solved path, +-0.001 deg
    model = band.sweep.model
    for k in (0, 25, 60, 90):
        t6 = band.values[k]
        ends = [mechtol.solve(model, at={"theta6": t6 + d}) for d in (1e-3, -1e-3)]
        chord = np.array([ends[0].outputs[o] - ends[1].outputs[o] for o in ("P.x", "P.y")])
        chord /= np.linalg.norm(chord)
        # truncation O(h^2) ~ 1e-13 and round-off ~ 1e-16/1e-5: the directions agree to 1e-8
        assert chord == pytest.approx(band.tangent[k], abs=1e-8)


def test_monte_carlo_check(band):
    model = band.sweep.model
    n = 10_000
    check = check_band(model, band, [0, 50], samples=n, seed=3)
    # the standard error of an n-sigma spread estimated from n normal samples: n sigma / sqrt(2 (n - 1)),
    # taken from the band (the linear model), not from the check under test
    se = band.normal_error[[0, 50]] / math.sqrt(2 * (n - 1))
    assert check.standard_error == pytest.approx(se, rel=0.05)
    # seeded; 4 standard errors of an estimated standard deviation
    assert np.all(np.abs(check.normal_error - band.normal_error[[0, 50]]) < 4 * se)


def test_worst_case_normal_is_the_vertices_largest_normal_deviation(fig41):
    # the linear worst case of u^T dP over the tolerance box sits at the vertex whose signs are
    # those of u^T S; the nonlinear deviation there differs from it by a second-order gap (a few
    # per cent at +-0.03 cm: the four-bar is that nonlinear), which halving every tolerance quarters
    model = fig41
    gaps = []
    for scale in (1.0, 0.5):
        m = model.with_tolerances({n: 0.03 * scale for n in ("r1", "r2", "r3", "r4")})
        band = mechtol.error_band(mechtol.sweep(m, "theta6", [0.0, 120.0, 240.0]))
        row = []
        for k in range(3):
            v = mechtol.vertices(band.sweep.solution(k))
            idx = [v.output_names.index(o) for o in band.outputs]
            s = mechtol.sensitivity(band.sweep.solution(k))
            signs = np.sign(band.normal[k] @ s.S[idx][:, [s.parameter_names.index(n) for n in v.parameter_names]])
            worst = int(np.flatnonzero(np.all(v.signs == signs, axis=1))[0])
            row.append(abs(v.deviations[worst, idx] @ band.normal[k]) - band.worst_case_normal[k])
        gaps.append(np.array(row))
    assert np.all(np.abs(gaps[0]) < 0.05 * 0.09)
    np.testing.assert_allclose(gaps[0] / gaps[1], 4.0, rtol=0.1)
