"""Correlated and non-normal inputs, spec limits and rejects, second-order moments, FORM, importance sampling."""

import math

import numpy as np
import pytest
from scipy import stats

import mechtol
from references import FIG41_NAMES, fig41_point, hessian_diagonal
from mechtol.analysis.ellipse import contour_yield
from mechtol.analysis.moments import second_order
from mechtol.analysis.montecarlo import monte_carlo, sample
from mechtol.analysis.form import form
from mechtol.analysis.reliability import importance_sampling, rejects
from mechtol.errors import ProblemError

SIGMA = np.array([0.1, 0.2, 0.15])
RHO = {("a", "b"): 0.3, ("b", "c"): -0.4}


def correlated_stack(lsl=None, usl=None):
    m = mechtol.Model("correlated stack")
    for n, s in zip("abc", SIGMA):
        m.parameter(n, 10.0, sigma=s)
    for (x, y), r in RHO.items():
        m.correlate(x, y, r)
    m.unknown("g", 0.0)
    m.equation("g = a + 2*b - c")
    m.output("g", "g", lsl=lsl, usl=usl)
    return m


def exact_variance():
    g = np.array([1.0, 2.0, -1.0])
    R = np.eye(3)
    for (x, y), r in RHO.items():
        i, j = "abc".index(x), "abc".index(y)
        R[i, j] = R[j, i] = r
    Sigma = SIGMA[:, None] * R * SIGMA[None, :]
    return float(g @ Sigma @ g), g, Sigma


def test_correlated_variance_and_contributions():
    s = mechtol.sensitivity(mechtol.solve(correlated_stack()))
    var, g, Sigma = exact_variance()
    assert s.rss[0] ** 2 == pytest.approx(var, rel=1e-12)
    # the parameters' own shares and the pairs' shares together make up the variance
    own = np.nansum(s.contribution[0])
    pairs = np.sum(s.correlation_contribution[0])
    assert own + pairs == pytest.approx(1.0, rel=1e-12)
    assert s.contribution[0, 1] == pytest.approx((2 * 0.2) ** 2 / var, rel=1e-12)
    names = [f"{s.parameter_names[j]}*{s.parameter_names[k]}" for j, k in s.correlated_pairs]
    assert names == ["a*b", "b*c"]
    assert s.covariance_terms[0, 0] == pytest.approx(2 * 1 * 2 * 0.3 * 0.1 * 0.2, rel=1e-12)


def test_correlated_form_is_exact():
    m = correlated_stack()
    sd = math.sqrt(exact_variance()[0])
    for k in (2.0, 4.0):                        # the mean of g = a + 2b - c is 20
        r = form(m, "g", 20.0 + k * sd)
        assert r.beta == pytest.approx(k, rel=1e-8) and r.side == "upper"
        assert r.probability == pytest.approx(stats.norm.sf(k), rel=1e-6)


def test_correlated_sampling():
    m = correlated_stack()
    X = sample(m, 200_000, seed=4)
    C = np.cov(X)
    _, _, Sigma = exact_variance()
    # the standard error of a sample covariance is about sigma_i sigma_j / sqrt(N): 4 of them
    se = np.outer(SIGMA, SIGMA) / math.sqrt(200_000) * math.sqrt(2)
    assert np.all(np.abs(C - Sigma) < 4 * se)


def test_not_positive_definite_names_the_pair():
    m = mechtol.Model()
    for n in "abc":
        m.parameter(n, 1.0, sigma=0.1)
    m.correlate("a", "b", 0.6)
    m.correlate("b", "c", 0.6)                  # still positive definite (eigenvalues 1, 1 -+ 0.85)
    with pytest.raises(ProblemError, match=r"with the pair \(a, c, -0.6\) the correlation matrix is no longer"):
        m.correlate("a", "c", -0.6)


@pytest.mark.parametrize("table, fragment", [
    ('[correlation]\npairs = [["a", "z", 0.3]]', "'z' is not a declared parameter"),
    ('[correlation]\npairs = [["a", "b", 1.0]]', "strictly between -1 and 1"),
    ('[correlation]\npairs = [["a", "e", 0.3]]', "is exact"),
    ('[correlation]\npairs = [["a", "b"]]', "write"),
    ('[correlation]\npair = []', "did you mean 'pairs'"),
])
def test_bad_correlation_tables(table, fragment):
    text = '[parameters]\na = { nominal = 1, sigma = 0.1 }\nb = { nominal = 1, sigma = 0.1 }\ne = 2\n' \
           '[outputs]\ny = "a + b"\n' + table + "\n"
    with pytest.raises(ProblemError) as err:
        mechtol.loads(text, source="c.toml")
    assert fragment in str(err.value)


def test_shifted_and_asymmetric_tolerances():
    m = mechtol.Model()
    p = m.parameter("a", 10.0, tol_minus=0.01, tol_plus=0.05)
    assert p.shift == pytest.approx(0.02) and p.tol == pytest.approx(0.03) and p.mean == pytest.approx(10.02)
    m.output("y", "2*a")
    # the analyses are centred on the mean: the asymmetric tolerance's midpoint
    assert mechtol.solve(m).outputs["y"] == pytest.approx(20.04)
    q = m.parameter("b", 5.0, tol=0.03, cp=1.0)
    assert q.sigma == pytest.approx(0.01)
    r = m.parameter("c", 5.0, tol=0.03, cp=1.5, cpk=1.0)
    assert r.sigma == pytest.approx(0.03 / 4.5) and r.shift == pytest.approx(0.03 / 3)
    t = m.parameter("d", 5.0, tol=0.03, shift=-0.01, cpk=1.0)
    assert t.sigma == pytest.approx(0.02 / 3) and t.mean == pytest.approx(4.99)
    with pytest.raises(ProblemError, match="cannot exceed Cp"):
        m.parameter("e", 5.0, tol=0.03, cp=1.0, cpk=1.5)


def test_truncated_normal():
    m = mechtol.Model()
    p = m.parameter("a", 0.0, sigma=0.1, tol=0.15, distribution="truncated_normal")
    assert p.sigma == pytest.approx(stats.truncnorm(-1.5, 1.5, scale=0.1).std(), rel=1e-12)
    m.output("y", "a")
    X = sample(m, 100_000, seed=2)[0]
    assert X.min() >= -0.15 and X.max() <= 0.15
    assert X.std() == pytest.approx(p.sigma, rel=0.01)    # ~0.2 % standard error at this size
    s = mechtol.sensitivity(mechtol.solve(m))
    assert s.rss[0] == pytest.approx(p.sigma)                # first order uses the distribution's sigma


@pytest.mark.parametrize("distribution, parent", [("normal", None), ("uniform", None),
                                                  ("triangular", None), ("truncated_normal", 0.1)])
def test_the_two_copula_maps_agree(distribution, parent):
    # FORM differentiates the CasADi map, sampling uses the numpy one: they must be one function.
    # Both are exact formulas in double precision; 1e-12 of the tolerance allows erfinv vs ndtri.
    import casadi

    from mechtol.model.distributions import to_parameter, to_parameter_sx

    z = np.linspace(-4.0, 4.0, 81)
    zs = casadi.SX.sym("z")
    x = to_parameter_sx(distribution, 1.0, 0.05, 0.15, parent, zs)
    f = casadi.Function("f", [zs], [x, casadi.jacobian(x, zs)])
    via_casadi, slope = (np.array(v).ravel() for v in f(z))
    assert np.allclose(via_casadi, to_parameter(distribution, 1.0, 0.05, 0.15, parent, z), rtol=0, atol=0.15e-12)
    # FORM's gradient: central differences of the numpy map (step 1e-6: truncation ~1e-12,
    # round-off ~1e-10 of the slope); the triangular map's kink at z = 0 is skipped
    h = 1e-6
    central = (to_parameter(distribution, 1.0, 0.05, 0.15, parent, z + h)
               - to_parameter(distribution, 1.0, 0.05, 0.15, parent, z - h)) / (2 * h)
    smooth = np.abs(z) > 2 * h
    assert np.allclose(slope[smooth], central[smooth], rtol=1e-7, atol=1e-9)


def test_second_order_closed_forms():
    # y = x^2, x ~ N(2, 0.1^2): E y = mu^2 + sigma^2, Var y = 4 mu^2 sigma^2 + 2 sigma^4 (exact)
    m = mechtol.Model()
    m.parameter("x", 2.0, sigma=0.1)
    m.output("y", "x^2")
    r = second_order(m)
    assert r.mean_shift[0] == pytest.approx(0.01, rel=1e-10)
    assert r.std[0] ** 2 == pytest.approx(4 * 4 * 0.01 + 2 * 1e-4, rel=1e-10)
    # y = x1 x2 with independent uniforms: Var = mu2^2 s1^2 + mu1^2 s2^2 + s1^2 s2^2 (exact)
    m = mechtol.Model()
    m.parameter("x1", 3.0, tol=0.3, distribution="uniform")
    m.parameter("x2", 5.0, tol=0.6, distribution="triangular")
    m.output("y", "x1*x2")
    r = second_order(m)
    s1, s2 = 0.3 / math.sqrt(3), 0.6 / math.sqrt(6)
    assert r.mean_shift[0] == pytest.approx(0.0, abs=1e-14)
    assert r.std[0] ** 2 == pytest.approx(25 * s1**2 + 9 * s2**2 + s1**2 * s2**2, rel=1e-10)


def test_second_order_through_the_rootfinder():
    # an implicit y: y^3 + y = x, differentiated through Newton; against a Monte Carlo of it
    m = mechtol.Model()
    m.parameter("x", 10.0, sigma=0.5)
    m.unknown("y", 2.0)
    m.equation("y^3 + y = x")
    m.output("y", "y")
    r = second_order(m)
    mc = monte_carlo(m, samples=400_000, seed=8)
    se_mean = mc.std[0] / math.sqrt(400_000)
    assert abs((mc.mean[0] - mc.nominal[0]) - r.mean_shift[0]) < 4 * se_mean + 0.05 * abs(r.mean_shift[0])
    assert abs(mc.mean[0] - mc.nominal[0]) > 10 * se_mean          # the shift is real and resolved
    assert mc.std[0] == pytest.approx(r.std[0], rel=0.01)


def test_second_order_on_the_fourbar_all_ten(problems):
    # issue 7: fourbar_fig41 with all ten lengths toleranced. The mean shift of P is
    # (1/2) sum_i d2P/dx_i^2 sigma_i^2 for independent normals: here its Hessian comes from the
    # mechanism solved by circle intersections (tests/references.py) and central differences,
    # not from CasADi; then a Monte Carlo large enough to resolve the shift of P.y
    model = mechtol.load(problems / "fourbar_fig41_all10.toml")
    x0 = np.array([model.parameters[n].nominal for n in FIG41_NAMES])
    sigma = np.array([model.parameters[n].sigma for n in FIG41_NAMES])
    theta6 = math.radians(model.inputs["theta6"].value)
    # step 1e-3 cm: truncation (h^2/12) times the fourth derivative, ~1e-7 of each entry; round-off
    # 4 eps |P| / h^2 ~ 1e-8
    hessian = hessian_diagonal(lambda x: fig41_point(x, theta6), x0, 1e-3)
    closed = 0.5 * sigma**2 @ hessian
    r = second_order(model)
    assert r.mean_shift == pytest.approx(closed, rel=1e-4)
    n = 2_000_000
    mc = monte_carlo(model, samples=n, seed=12)
    se = mc.std / math.sqrt(n)
    shift = mc.mean - mc.nominal
    # within 4 standard errors of the closed form (fourth-order terms are ~sigma^2 smaller still)
    assert np.all(np.abs(shift - closed) < 4 * se)
    # P.y's shift is resolved: -4.2e-4 cm, about nine standard errors from zero, and of the closed
    # form's sign; P.x's (-0.9e-4 cm, two standard errors) is not, at any affordable sample size
    assert abs(closed[1]) > 8 * se[1] and np.sign(shift[1]) == np.sign(closed[1]) and abs(shift[1]) > 4 * se[1]
    assert mc.std == pytest.approx(r.std, rel=0.01)


def test_rejects_four_ways_on_a_linear_normal_problem():
    m = correlated_stack(lsl=19.5, usl=20.5)      # the mean of g is 20
    sd = math.sqrt(exact_variance()[0])
    exact = 1e6 * (stats.norm.cdf(-0.5 / sd) + stats.norm.sf(0.5 / sd))
    r = rejects(m, samples=200_000, seed=3)["g"]
    assert r.first_order == pytest.approx(exact, rel=1e-9)
    assert r.second_order == pytest.approx(exact, rel=1e-9)
    assert r.form == pytest.approx(exact, rel=1e-6)
    assert r.mc[1] <= exact <= r.mc[2]


def test_importance_sampling_of_a_linear_tail():
    # issue 7: the exact tail of a linear limit state at 5 and 6 sigma, seeded; 4 standard errors
    m = correlated_stack()
    sd = math.sqrt(exact_variance()[0])
    for k in (5.0, 6.0):
        mpp = form(m, "g", 20.0 + k * sd)
        r = importance_sampling(m, lambda y, k=k: y[0] > 20.0 + k * sd, shift=mpp.u, samples=20_000, seed=int(k))
        assert abs(r.probability - stats.norm.sf(k)) < 4 * r.standard_error
        assert r.standard_error < 0.05 * r.probability


def test_importance_sampling_of_ellipse_contours_on_a_linear_twin(fig41):
    # the estimator fig4.5 uses, on a linear twin of the four-bar (same S): the chi-square tail exactly
    model = fig41
    S = mechtol.sensitivity(mechtol.solve(model)).S[:, :4]
    twin = mechtol.Model("linear twin")
    for k in range(4):
        twin.parameter(f"r{k + 1}", 0.0, sigma=0.01)
    for i, name in enumerate(("Px", "Py")):
        twin.output(name, " + ".join(f"({float(S[i, k])!r})*r{k + 1}" for k in range(4)))
    V = mechtol.sensitivity(mechtol.solve(twin)).covariance
    Vi = np.linalg.inv(V)
    for n in (4.5, 6.0):
        r = importance_sampling(twin, lambda y, n=n: np.einsum("ik,ij,jk->k", y, Vi, y) > n * n,
                                samples=100_000, seed=int(2 * n), scale=n / 1.5)
        assert abs(r.probability - (1 - contour_yield(n))) < 4 * r.standard_error
@pytest.mark.parametrize("kwargs, match", [({"samples": 1}, "samples >= 2"), ({"samples": 0}, "samples >= 2"),
                                           ({"scale": 0.0}, "scale"), ({"scale": float("nan")}, "scale"),
                                           ({"shift": [1.0]}, "shift must be 2")])
def test_importance_sampling_refuses_what_gives_no_estimate(kwargs, match):
    # samples 0 or 1 gave a numpy error or a NaN standard error; scale <= 0 inf/NaN weights
    from mechtol.errors import ArgumentError
    m = mechtol.Model("stack")
    m.parameter("a", 10.0, tol=0.3); m.parameter("b", 4.0, tol=0.3)
    m.unknown("gap", 6.0); m.equation("gap = a - b"); m.output("gap", "gap")
    with pytest.raises(ArgumentError, match=match):
        mechtol.importance_sampling(mechtol.solve(m), lambda y: y[0] < 5.4, **kwargs)
