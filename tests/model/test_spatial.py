"""Spatial mechanisms (issue 15): 3-D loops, orientation closures, the error ellipsoid.

The RSSR four-bar of problems/rssr.toml has a closed form, a Freudenstein-type equation
K1 cos phi + K2 sin phi = K3 (see the file's header); the references below evaluate it in numpy
(and differentiate it by central differences), independently of mechtol's graph.
"""

import json
import dataclasses
import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import mechtol
from mechtol.analysis.ellipsoid import Ellipsoid, normal_plane, normal_spread
from mechtol.cli import main
from mechtol.errors import ProblemError

NOMINAL = {"a": 15.0, "b": 55.0, "c": 70.0, "d": 40.0, "h": 15.0}
TOL = {"a": 0.05, "b": 0.05, "c": 0.08, "d": 0.05, "h": 0.05}


def rssr_phi(theta, a, b, c, d, h):
    """The rocker angle (rad) of the branch that starts near 38 deg, closed form."""
    K1, K2 = -2 * a * b * np.sin(theta), 2 * h * b
    K3 = c * c - a * a - b * b - d * d - h * h + 2 * a * d * np.cos(theta)
    return np.arctan2(K2, K1) - np.arccos(K3 / np.hypot(K1, K2))


def rssr_outputs(theta, p):
    """phi (deg) and the coupler's midpoint M = (A + B)/2, closed form."""
    phi = rssr_phi(theta, p["a"], p["b"], p["c"], p["d"], p["h"])
    A = np.array([p["a"] * np.cos(theta), p["a"] * np.sin(theta), 0.0])
    B = np.array([p["d"], p["b"] * np.cos(phi), p["h"] + p["b"] * np.sin(phi)])
    return np.concatenate([[np.degrees(phi)], (A + B) / 2])


def closed_form_S(theta):
    """d(phi, M)/d(a, b, c, d, h) by central differences of the closed form (h = 1e-6: error ~1e-10)."""
    cols = []
    for name in NOMINAL:
        step = 1e-6
        hi, lo = dict(NOMINAL), dict(NOMINAL)
        hi[name] += step
        lo[name] -= step
        cols.append((rssr_outputs(theta, hi) - rssr_outputs(theta, lo)) / (2 * step))
    return np.array(cols).T


@pytest.fixture(scope="module")
def rssr(problems):
    return mechtol.load(problems / "rssr.toml")


def test_rssr_solves_the_closed_form_over_the_whole_turn(rssr):
    sw = mechtol.sweep(rssr, "theta")
    phi = rssr_phi(np.radians(sw.values), **NOMINAL)
    # one continuous branch: phi within round-off of the closed form at every position (deg, wrapped)
    diff = (sw.output("phi") - np.degrees(phi) + 180) % 360 - 180
    assert np.abs(diff).max() < 1e-9
    assert abs(sw.output("phi")[0] - 38.4) < 0.1              # the branch the issue names
    assert sw.output("M.z") == pytest.approx(
        (NOMINAL["h"] + NOMINAL["b"] * np.sin(phi)) / 2, abs=1e-9)


def test_rssr_outputs_are_spatial(rssr):
    assert rssr.outputs["M"].components == ("M.x", "M.y", "M.z")
    assert rssr.point == ("M.x", "M.y", "M.z")
    assert rssr.compiled.names.equations == ("closure.x", "closure.y", "closure.z")


def test_rssr_analyze_all_agrees_with_the_closed_form(capsys, problems):
    # the done-means: analyze --at theta=60 --method all --json against the closed form
    code = main(["analyze", str(problems / "rssr.toml"), "--at", "theta=60", "--method", "all", "--json",
                 "--samples", "40000", "--seed", "5"])
    out, err = capsys.readouterr()
    assert code == 0
    data = json.loads(out)
    for key in ("sensitivity", "worst_case", "rss", "covariance", "contribution", "vertex", "optimize", "mc"):
        assert data[key] is not None, key
    theta = math.radians(60)
    ref = rssr_outputs(theta, NOMINAL)
    names = ["phi", "M.x", "M.y", "M.z"]
    for k, o in enumerate(names):
        assert data["outputs"][o] == pytest.approx(ref[k], abs=1e-9)
    S = closed_form_S(theta)
    tol = np.array(list(TOL.values()))
    sigma = tol / 3
    for k, o in enumerate(names):
        row = np.array([data["sensitivity"][o][p] for p in NOMINAL])
        # central differences of the closed form: truncation ~ h^2 |f'''| ~ 1e-10, round-off ~ 1e-10 / 1e-6
        np.testing.assert_allclose(row, S[k], rtol=1e-6, atol=1e-7)
        assert data["worst_case"][o] == pytest.approx(np.abs(S[k]) @ tol, rel=1e-6)
        assert data["rss"][o] == pytest.approx(math.sqrt((S[k] ** 2) @ sigma**2), rel=1e-6)
    # the vertices through the closed form, all 32 of them
    import itertools
    devs = np.array([rssr_outputs(theta, {p: NOMINAL[p] + s * TOL[p] for p, s in zip(NOMINAL, signs)}) - ref
                     for signs in itertools.product((-1, 1), repeat=5)])
    for k, o in enumerate(names):
        assert data["vertex"][o] == pytest.approx([devs[:, k].min(), devs[:, k].max()], abs=1e-9)
    # IPOPT's optimum of |dM| is the best vertex (the box's corners hold it here) or beyond it
    assert data["optimize"]["max_magnitude"] >= np.linalg.norm(devs[:, 1:], axis=1).max() - 1e-9
    # the ellipsoid: the eigen-decomposition of the closed form's covariance
    V = S[1:] @ np.diag(sigma**2) @ S[1:].T
    assert data["ellipsoid"]["sigmas"] == pytest.approx(np.sqrt(np.linalg.eigvalsh(V)[::-1]).tolist(), rel=1e-6)
    assert data["ellipsoid"]["yields"]["3"] == pytest.approx(stats.chi2.cdf(9, 3), rel=1e-12)
    assert data["ellipse"] is None
    # Monte Carlo through the nonlinear equations: sigma within 4 standard errors, sd/sqrt(2n)
    n = data["mc"]["samples"]
    for k, o in enumerate(names):
        assert abs(data["mc"]["std"][o] - data["rss"][o]) < 4 * data["rss"][o] / math.sqrt(2 * n)
    frac, lo, hi = data["mc"]["inside"]["3"]
    assert lo - 0.002 < stats.chi2.cdf(9, 3) < hi + 0.002      # mildly nonlinear: a hair outside allowed


def test_ellipsoid_yields_follow_chi_square_with_three_dof():
    # a linear spatial point (an explicit model): its Monte Carlo counts inside the n-sigma
    # ellipsoid are binomial about chi2.cdf(n^2, 3); the 95 % Wilson interval must hold it
    m = mechtol.Model("linear point")
    for k, s in enumerate((0.3, 0.2, 0.1, 0.25)):
        m.parameter(f"x{k}", 1.0, sigma=s)
    m.output("P", vector=["[x0 + x1, x1 - 2*x2, x0 + x2 + x3]"])
    result = mechtol.monte_carlo(mechtol.solve(m), samples=200_000, seed=15, levels=(1.0, 2.0, 3.0))
    for n in (1.0, 2.0, 3.0):
        frac, lo, hi = result.inside[n]
        assert result.expected[n] == pytest.approx(stats.chi2.cdf(n * n, 3), rel=1e-12)
        assert lo <= stats.chi2.cdf(n * n, 3) <= hi, n


def test_ellipsoid_geometry():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(3, 3))
    V = A @ A.T
    e = Ellipsoid(np.zeros(3), V)
    w, _ = np.linalg.eigh(V)
    assert e.variances == pytest.approx(w[::-1])
    for k in range(3):          # V a_k = V_k a_k, unit axes
        np.testing.assert_allclose(V @ e.axes[:, k], e.variances[k] * e.axes[:, k], atol=1e-12)
    # the shadow of the n-sigma ellipsoid on the x-y plane: the largest |x| over the ellipsoid is
    # n sqrt(V_xx), which is the marginal ellipse's own extent
    proj = e.projection(0, 1)
    assert np.abs(proj.contour(3.0, num=20001)[:, 0]).max() == pytest.approx(3 * math.sqrt(V[0, 0]), rel=1e-6)
    # the error in the plane normal to a tangent: lambda_max of the 2x2 covariance in that plane,
    # checked against a brute-force maximum of sqrt(u^T V u) over unit u normal to t
    t = rng.normal(size=3)
    spread, u = normal_spread(t, V)
    N = normal_plane(t)
    assert N.T @ N == pytest.approx(np.eye(2)) and np.abs(N.T @ t).max() < 1e-12
    angles = np.linspace(0, np.pi, 200001)
    us = N @ np.stack([np.cos(angles), np.sin(angles)])
    assert spread == pytest.approx(np.sqrt(np.einsum("ik,ij,jk->k", us, V, us).max()), rel=1e-9)
    assert abs(u @ t) < 1e-12


def test_spatial_band_is_checked_by_monte_carlo(rssr):
    band = mechtol.error_band(mechtol.sweep(rssr, "theta"), n=3.0)
    assert band.normal.shape == (73, 3) and np.abs(np.einsum("ki,ki->k", band.normal, band.tangent)).max() < 1e-12
    check = mechtol.check_band(band, [0, 24, 48], samples=20_000, seed=16)
    z = (check.normal_error - band.normal_error[[0, 24, 48]]) / check.standard_error
    assert np.abs(z).max() < 4
    # the worst case in the normal plane is at least the worst case along the band's direction
    for k in (0, 24, 48):
        s = mechtol.sensitivity(band.sweep.solution(k))
        assert band.worst_case_normal[k] >= s.worst_case_of(band.normal[k] @ s.S[1:]) - 1e-12


# -- orientation closure -----------------------------------------------------------------------


def test_orientation_closure_finds_the_euler_angles():
    # Rz(gamma) Ry(beta) Rx(alpha) = Rx(p) Ry(q): the loop of rotations closes; the reference is
    # scipy's decomposition of the same rotation into intrinsic z-y-x angles
    m = mechtol.Model("wrist")
    m.parameter("p", 0.4, tol=0.01)
    m.parameter("q", -0.7, tol=0.01)
    for name in ("alpha", "beta", "gamma"):
        m.unknown(name, 0.1)
    m.loop(name="wrist", rotations=["rz(gamma) ry(beta) rx(alpha)", "ry(-q) rx(-p)"])
    for name in ("alpha", "beta", "gamma"):
        m.output(name, name)
    sol = mechtol.solve(m)
    # the closure R Ry(-q) Rx(-p) = I asks R = Rx(p) Ry(q)
    target = Rotation.from_matrix(Rotation.from_euler("x", 0.4).as_matrix() @ Rotation.from_euler("y", -0.7).as_matrix())
    gamma, beta, alpha = target.as_euler("ZYX")
    assert [sol.outputs[n] for n in ("alpha", "beta", "gamma")] == pytest.approx([alpha, beta, gamma], abs=1e-10)
    assert m.compiled.names.equations == ("wrist.rx", "wrist.ry", "wrist.rz")
    # well conditioned: the closure's Jacobian in the unknowns is nonsingular and moderate
    assert mechtol.sensitivity(sol).condition < 10


# -- the format's errors -------------------------------------------------------------------------

SPATIAL = """
[parameters]
a = 1.0
[unknowns]
x = 1.0
y = 0.0
z = 0.0
[[loop]]
vectors = ["{term}", "-[x, y, z]"]
[outputs]
x = "x"
"""


@pytest.mark.parametrize("term, message", [
    ("[a, 0]", "three expressions"),
    ("[a, 0, 0", "components are written"),
    ("a @ rz(0) + 1", "expected rotations"),
    ("a @ rq(0)", "not a function"),
    ("a @ rz(0", "unbalanced"),
    ("[a, 0, 0] @ 30deg", "rotate components"),
    ("a @ rz(b)", "undeclared name 'b'"),
    ("a @ rz(0) @ rx(0)", "has 2 '@'"),
])
def test_bad_spatial_terms_are_located(term, message):
    with pytest.raises(ProblemError, match=message):
        mechtol.loads(SPATIAL.format(term=term))


def test_bad_rotations_are_refused():
    with pytest.raises(ProblemError, match="rotations must be a list"):
        mechtol.loads('[unknowns]\na = 0.0\n[[loop]]\nname = "w"\nrotations = "rz(a)"\n')
    with pytest.raises(ProblemError, match="expected rotations"):
        mechtol.loads('[unknowns]\na = 0.0\n[[loop]]\nname = "w"\nrotations = ["sin(a)"]\n')


# -- the Stewart-Gough platform ------------------------------------------------------------------


def _rotation(alpha, beta, gamma):
    """Rz(gamma) Ry(beta) Rx(alpha), by scipy (intrinsic z-y-x): independent of mechtol's rotations."""
    return Rotation.from_euler("ZYX", [gamma, beta, alpha]).as_matrix()


def _stewart_points(values):
    B = np.array([[values[f"b{i}{a}"] for a in "xyz"] for i in range(1, 7)])
    T = np.array([[values[f"t{i}{a}"] for a in "xyz"] for i in range(1, 7)])
    return B, T


def inverse_kinematics(pose, B, T):
    """The leg lengths of a pose (x, y, z mm; alpha, beta, gamma rad): |p + R t_i - b_i|."""
    return np.linalg.norm(pose[:3] + T @ _rotation(*pose[3:]).T - B, axis=1)


@pytest.fixture(scope="module")
def stewart(problems):
    return mechtol.load(problems / "stewart.toml")


def test_stewart_forward_solve_is_the_inverse_of_the_inverse_kinematics(stewart):
    sol = mechtol.solve(stewart)
    values = {n: p.nominal for n, p in stewart.parameters.items()}
    B, T = _stewart_points(values)
    pose = np.array([sol.outputs[k] for k in ("p.x", "p.y", "p.z")]
                    + [math.radians(sol.outputs[k]) for k in ("alpha", "beta", "gamma")])
    L = np.array([values[f"L{i}"] for i in range(1, 7)])
    # the pose the six legs reach gives back the six legs, to the solver's tolerance
    np.testing.assert_allclose(inverse_kinematics(pose, B, T), L, atol=1e-9)
    # the legs were made from (10, -5, 310) mm, (2, -3, 5) deg and rounded to 1e-3 mm
    assert pose[:3] == pytest.approx([10, -5, 310], abs=1e-2)


def test_stewart_dlm_is_the_inverse_of_the_inverse_kinematics_jacobian(stewart):
    sol = mechtol.solve(stewart)
    sens = mechtol.sensitivity(sol)
    values = {n: p.nominal for n, p in stewart.parameters.items()}
    B, T = _stewart_points(values)
    pose = np.array([sol.outputs[k] for k in ("p.x", "p.y", "p.z")]
                    + [math.radians(sol.outputs[k]) for k in ("alpha", "beta", "gamma")])
    # J = dL/dpose of the explicit inverse kinematics, central differences (h = 1e-6: error ~1e-9)
    J = np.array([(inverse_kinematics(pose + e * 1e-6, B, T) - inverse_kinematics(pose - e * 1e-6, B, T)) / 2e-6
                  for e in np.eye(6)]).T
    # dpose/dL = J^-1; the DLM's angles are in degrees
    rows = [sens.output_names.index(o) for o in ("p.x", "p.y", "p.z", "alpha", "beta", "gamma")]
    cols = [sens.parameter_names.index(f"L{i}") for i in range(1, 7)]
    S = sens.S[np.ix_(rows, cols)].copy()
    S[3:] = np.radians(S[3:])
    np.testing.assert_allclose(S, np.linalg.inv(J), rtol=1e-5, atol=1e-8)
    # a base joint's x: the inverse kinematics moves leg 1 by -dL1/db1x, which the pose must undo
    db = np.zeros_like(B)
    db[0, 0] = 1e-6
    dL = (inverse_kinematics(pose, B + db, T) - inverse_kinematics(pose, B - db, T)) / 2e-6
    col = sens.parameter_names.index("b1x")
    expect = -np.linalg.inv(J) @ dL
    got = sens.S[rows, col].copy()
    got[3:] = np.radians(got[3:])
    np.testing.assert_allclose(got, expect, rtol=1e-5, atol=1e-8)


def test_stewart_monte_carlo_against_the_linear_model(stewart):
    sol = mechtol.solve(stewart)
    mc = mechtol.monte_carlo(sol, samples=20_000, seed=17)
    sens = mechtol.sensitivity(sol)
    assert mc.solved == mc.samples
    # each pose component's sigma within 4 standard errors (sd / sqrt(2n)) of the DLM's
    np.testing.assert_array_less(np.abs(mc.std - sens.rss), 4 * sens.rss / math.sqrt(2 * mc.samples))


# -- the reproduction (results/spatial) -----------------------------------------------------------


@pytest.fixture(scope="module")
def study():
    from mechtol.reproduce.spatial import spatial_study

    return spatial_study()


def test_study_rssr(study):
    r = study["rssr"]
    # the study's own closed form, and this file's: the same mechanism, two derivations
    ref = rssr_outputs(math.radians(60), NOMINAL)
    assert r["closed_form"]["phi_deg"] == pytest.approx(ref[0], abs=1e-12)
    assert r["M"] == pytest.approx(ref[1:].tolist(), abs=1e-9)
    assert r["phi_over_the_turn_max_difference_deg"] < 1e-9
    assert max(abs(z) for z in r["band"]["mc_check"]["z"]) < 4
    assert r["mc"]["solved"] == r["mc"]["samples"]


def test_study_stewart_budget_splits_as_the_effective_leg_argument_says(study):
    # to first order a joint acts only through its leg's length, so every pose component splits
    # its variance as sigma_L^2 : sigma_b^2 : sigma_t^2 (+-0.05 vs +-0.02 mm: 25 : 4 : 4)
    s = study["stewart"]
    assert s["predicted_groups"]["leg lengths"] == pytest.approx(25 / 33, rel=1e-12)
    for o, b in s["budget"].items():
        for group, share in s["predicted_groups"].items():
            assert b["groups"][group] == pytest.approx(share, abs=1e-9), (o, group)
        assert abs(b["mc_std"] - b["rss"]) < 4 * b["rss"] / math.sqrt(2 * s["mc"]["samples"])
    assert "vertex" in s["skipped"]


def test_allocation_on_a_spatial_point(rssr):
    # a normal spec on a spatial point holds along 36 directions of each normal plane; put back in
    # the model, the allocated tolerances give a band (the exact largest extent, an eigenvalue)
    # at the limit: at most 1/cos(2.5 deg) - 1 = 0.1 % above it, never below
    result = mechtol.allocate(rssr)
    band = mechtol.error_band(mechtol.sweep(rssr.with_tolerances(result.tolerances), "theta"), n=3.0)
    assert result.specs["path"].achieved == pytest.approx(0.2, rel=1e-6)
    assert 0.2 * (1 - 1e-9) <= band.normal_error.max() <= 0.2 / math.cos(math.radians(2.5))
    check = mechtol.verify(rssr, result, samples=4000, seed=3)["path"]
    assert check.samples == 4000 and check.worst_position is not None
    # the spec is 3 sigma: the allocation promises P(|Z| <= 3) inside, and at the limit the worst
    # position's yield is that, within its binomial standard error (4 of them)
    target = math.erf(3 / math.sqrt(2))
    assert check.target == pytest.approx(target, rel=1e-12)
    assert check.passed and abs(check.inside - target) < 4 * math.sqrt(target * (1 - target) / 4000)
    # tolerances 1.5 times wider put the limit at 2 sigma (95.4 %): the same check must fail
    wider = dataclasses.replace(result, tolerances={n: 1.5 * v for n, v in result.tolerances.items()})
    loose = mechtol.verify(rssr, wider, samples=4000, seed=3)["path"]
    assert not loose.passed and loose.inside < target - 0.02


def test_optimize_normal_on_a_spatial_path(rssr):
    # along the normal plane's direction of largest spread, a direction normal to the path; the
    # optimum is the linear worst case along it to second order (the RSSR's vertices leave the
    # DLM box by up to 1 % at these tolerances)
    sol = mechtol.solve(rssr, at={"theta": 60})
    opt = mechtol.optimize(sol, outputs=["M.x", "M.y", "M.z"], objective="normal")
    sens = mechtol.sensitivity(sol)
    tangent = sens.dy_dq[1:, 0]
    assert abs(opt.direction @ tangent) < 1e-12 * np.linalg.norm(tangent)
    linear = sens.worst_case_of(opt.direction @ sens.S[1:])
    assert opt.deviation @ opt.direction == pytest.approx(linear, rel=1e-2)
