"""FORM and SORM (issue 25): every design point, the series system, SORM's three formulas.

References derived apart from the code under test: the toggle press solved in closed form and its
design points found by scipy's SLSQP on it; a Monte Carlo of that closed form in numpy; paraboloid
limit states whose exact probability is a one-dimensional chi-square quadrature; a linear limit,
whose beta is exact; scipy's multivariate normal for the union of half-spaces.
"""

import math

import numpy as np
import pytest
import scipy.optimize
from scipy import integrate, stats

import mechtol
import mechtol.solver.batch
from mechtol.analysis.form import _form_nlp, breitung, hohenbichler, series_probability, tvedt, union_probability
from mechtol.model.distributions import to_parameters
from references import FIG41_NAMES, fig41_point, slider_crank_x

# problems/toggle_press.toml: r2, r3, e (mm) and the crank's angular error dtheta (deg), normal, sigma tol/3
NOMINAL = np.array([20.0, 70.0, 0.0, 0.0])
SIGMA = np.array([0.005, 0.005, 0.05, 2.0]) / 3


def ram(u):
    """The ram's position x (mm) at the dead centre, theta2 = 0, for standard normals u (4 x N or 4):
    x = r2 cos(dtheta) + sqrt(r3^2 - (e - r2 sin dtheta)^2), the loop closed by hand."""
    r2, r3, e, dtheta = (NOMINAL + SIGMA * np.moveaxis(np.asarray(u, dtype=float), 0, -1)).T
    return slider_crank_x(r2, r3, e, np.radians(dtheta))


def ram_gradient(u):
    """dx/du of :func:`ram` by hand: with D = e - r2 sin t and W = sqrt(r3^2 - D^2),
    dx/dr2 = cos t + D sin t / W, dx/dr3 = r3 / W, dx/de = -D / W, dx/dt = -r2 sin t + r2 D cos t / W."""
    r2, r3, e, dtheta = NOMINAL + SIGMA * np.asarray(u, dtype=float)
    t = math.radians(dtheta)
    D = e - r2 * math.sin(t)
    W = math.sqrt(r3**2 - D * D)
    dx = np.array([math.cos(t) + D * math.sin(t) / W, r3 / W, -D / W,
                   (-r2 * math.sin(t) + r2 * D * math.cos(t) / W) * math.pi / 180])
    return dx * SIGMA


def design_point(start, limit=89.99):
    """The Lagrange conditions of min |u|^2/2 s.t. x(u) = limit, u = lambda grad x, solved by fsolve
    from ``start`` with the closed form and its hand gradient (to ~1e-13)."""
    def kkt(z):
        u, lam = z[:4], z[4]
        return np.concatenate([u - lam * ram_gradient(u), [ram(u) - limit]])
    z, info, ok, message = scipy.optimize.fsolve(kkt, np.concatenate([start, [-100.0]]), xtol=1e-14,
                                                 full_output=True)
    assert ok == 1, message
    return z[:4]


@pytest.fixture(scope="module")
def toggle(problems):
    model = mechtol.load(problems / "toggle_press.toml")
    return mechtol.solve(model)


@pytest.fixture(scope="module")
def lower(toggle):
    return mechtol.design_points(toggle, "x", 89.99, side="lower")


def test_the_toggle_has_two_design_points_and_a_saddle(lower):
    # the reference: the closed form's Lagrange conditions, from either side of the crank's error
    # (an approximate start: the quadratic model's dtheta = +-2.2); the design point also moves e and
    # the links
    reference = [design_point(np.array([0.0, 0.0, 0.0, 2.2 * side])) for side in (1.0, -1.0)]
    assert len(lower.points) == 2
    for point in lower.points:
        nearest = min(reference, key=lambda x: np.linalg.norm(x - point.u))
        # fsolve to 1e-14 and IPOPT to 1e-12 (its tol; the points agree to 4e-13 here)
        assert point.u == pytest.approx(nearest, abs=1e-10)
        assert point.beta == pytest.approx(math.sqrt(nearest @ nearest), rel=1e-9)
        assert abs(point.u[2]) > 0.01 and abs(point.u[0]) > 0.1          # e and the links move too
        assert np.all(1 + point.beta * point.curvatures > 0)              # a minimum
    assert lower.points[0].u[3] * lower.points[1].u[3] < 0                # one each side of dtheta
    # the first-order design point (along r2 and r3, beta 0.01 / sigma_x = 4.24) is found and refused
    assert lower.saddles == pytest.approx([0.01 / math.hypot(SIGMA[0], SIGMA[1])], rel=1e-6)


def test_form_and_sorm_of_the_toggle_against_monte_carlo(toggle):
    # Done means: the lower limit's FORM within 10 % and SORM within 5 % of Monte Carlo. Here a
    # Monte Carlo of the closed form, 4e6 samples: its relative standard error at 2.3 % is 0.33 %
    r = mechtol.rejects(toggle, samples=0)["x"]
    u = np.random.default_rng(25).standard_normal((4, 4_000_000))
    x = ram(u)
    lower, both = np.mean(x < 89.99), np.mean((x < 89.99) | (x > 90.01))
    dp = mechtol.design_points(toggle, "x", 89.99, side="lower")
    assert dp.form == pytest.approx(lower, rel=0.10)
    assert dp.sorm == pytest.approx(lower, rel=0.05)
    # the record's FORM and SORM are the union over both limits (the upper one a single point)
    assert r.form == pytest.approx(1e6 * both, rel=0.10) and r.sorm == pytest.approx(1e6 * both, rel=0.05)
    assert [p.side for p in r.form_points] == ["lower", "lower", "upper"]
    # and FORM now differs from the first-order model by a factor of a thousand, as Monte Carlo does
    assert r.form > 500 * r.first_order


def test_a_disagreeing_method_says_so(toggle):
    r = mechtol.rejects(toggle, samples=100_000, seed=1)["x"]
    flagged = {d["method"] for d in r.disagreements}
    # the first-order model (22 ppm) and the second-order moments (8000) against Monte Carlo's
    # 23,000: flagged; FORM (-7 %) and SORM (-2 %) right to their approximation: not
    assert flagged == {"first_order", "second_order"}
    assert any("trust Monte Carlo" in n for n in r.notes) and any("saddle" in n for n in r.notes)


def test_the_disagreement_rule():
    from mechtol.analysis.reliability import disagreements

    mc = (1000.0, 900.0, 1100.0)
    assert disagreements({"form": 950.0}, mc) == []            # inside the interval
    assert disagreements({"form": 1900.0}, mc) == []           # outside, but within a factor two
    assert [d["method"] for d in disagreements({"form": 2100.0, "sorm": 400.0}, mc)] == ["form", "sorm"]
    assert disagreements({"form": 0.5}, (0.0, 0.0, 36.9)) == []          # no reject seen: no verdict
    assert [d["method"] for d in disagreements({"form": 100.0}, (0.0, 0.0, 36.9))] == ["form"]


def test_a_single_design_point_is_the_search_from_the_linear_estimate(fig41):
    # the four-bar's P.y at a limit 0.1 cm below nominal: one design point, the one IPOPT finds from the
    # DLM's linear estimate alone (what FORM did before the multi-start search): FORM is unchanged
    model = fig41
    sol = mechtol.solve(model)
    limit = sol.outputs["P.y"] - 0.1
    dp = mechtol.design_points(sol, "P.y", limit)
    assert len(dp.points) == 1 and not dp.saddles
    c, k = sol.compiled, sol.compiled.index("outputs", "P.y")
    s = mechtol.sensitivity(sol)
    grad = s.S[k, c.varied] * s.sigma[c.varied]
    u0 = -0.1 / float(grad @ grad) * grad
    solver, n = _form_nlp(model, "P.y")
    # the NLP unscaled (every row and the limit's factor 1): FORM's scaled rows move no solution
    unscaled = np.concatenate([sol.q, [limit * c.y_scale[k]], np.ones(sol.U.size), [1.0]])
    z = np.array(solver(x0=np.concatenate([u0, sol.U]), p=unscaled, lbg=0, ubg=0)["x"], dtype=float).ravel()
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    assert dp.points[0].u == pytest.approx(z[:n], abs=1e-8)
    assert dp.form == pytest.approx(stats.norm.sf(np.linalg.norm(z[:n])), rel=1e-9)
    # and, independently of mechtol's graph and NLP: the same design point of the closed-form four-bar
    # (tests/references.py, circle intersections), min |u|^2 s.t. P.y(x0 + sigma u) = limit, by the
    # Hasofer-Lind-Rackwitz-Fiessler iteration u <- (grad g . u - g) grad g / |grad g|^2 with central
    # differences (step 1e-5: an error of h^2/6 of the third derivative, ~1e-11) until it stops moving
    names = [c.parameter_names[j] for j in c.varied]
    x0 = np.array([model.parameters[name].nominal for name in FIG41_NAMES])
    sd = np.array([model.parameters[name].sigma for name in names])
    at = [FIG41_NAMES.index(name) for name in names]

    def p_y(u):
        x = x0.copy()
        x[at] += sd * u
        return float(fig41_point(x, math.radians(120.0))[1])

    u = u0.copy()
    for _ in range(100):
        g = p_y(u) - limit
        grad = np.array([(p_y(u + 1e-5 * e) - p_y(u - 1e-5 * e)) / 2e-5 for e in np.eye(len(u))])
        step = (grad @ u - g) / (grad @ grad) * grad - u
        u += step
        if np.linalg.norm(step) < 1e-9:
            break
    # (the iteration settles to the noise of its differenced gradient, a few 1e-8)
    assert np.linalg.norm(step) < 1e-7 and abs(p_y(u) - limit) < 1e-12
    assert dp.points[0].u == pytest.approx(u, abs=1e-6)
    assert dp.points[0].beta == pytest.approx(np.linalg.norm(u), rel=1e-7)
    # mechtol's design point lies on the closed form's limit surface, to round-off
    assert abs(p_y(dp.points[0].u) - limit) < 1e-12


def test_a_linear_limit_has_its_exact_beta():
    m = mechtol.Model("stack")
    for name, s in (("a", 0.1), ("b", 0.3), ("c", 0.2)):
        m.parameter(name, 1.0, sigma=s)
    m.output("y", "2*a - b + 0.5*c", usl=2.0)
    dp = mechtol.design_points(mechtol.solve(m), "y", 2.0)
    sd = math.sqrt(4 * 0.01 + 0.09 + 0.25 * 0.04)           # y's mean is 1.5, the limit 0.5 above it
    assert len(dp.points) == 1 and dp.points[0].beta == pytest.approx(0.5 / sd, rel=1e-10)
    assert dp.points[0].curvatures == pytest.approx([0.0, 0.0], abs=1e-12)
    # flat: SORM is FORM
    assert dp.sorm == pytest.approx(dp.form, rel=1e-12) and dp.form == pytest.approx(stats.norm.sf(0.5 / sd), rel=1e-10)


def _paraboloid_exact(beta, kappa, m=3):
    """P(u_n > beta + kappa/2 |v|^2), v in R^m, by one quadrature over u_n of the chi-square cdf of |v|^2."""
    if kappa > 0:
        f = lambda t: stats.norm.pdf(t) * stats.chi2.cdf(2 * (t - beta) / kappa, m)       # noqa: E731
        return integrate.quad(f, beta, np.inf, epsabs=0, epsrel=1e-12)[0]
    f = lambda t: stats.norm.pdf(t) * stats.chi2.sf(2 * (beta - t) / -kappa, m)            # noqa: E731
    return stats.norm.sf(beta) + integrate.quad(f, -np.inf, beta, epsabs=0, epsrel=1e-12)[0]


@pytest.mark.parametrize("beta, kappa", [(3.0, 0.2), (3.0, -0.1), (2.0, 0.3)])
def test_sorm_on_a_paraboloid(beta, kappa):
    m = mechtol.Model("paraboloid")
    for i in range(4):
        m.parameter(f"u{i}", 0.0, sigma=1.0)
    m.output("y", f"u3 - 0.5*({kappa!r})*(u0^2 + u1^2 + u2^2)", usl=beta)
    dp = mechtol.design_points(mechtol.solve(m), "y", beta, side="upper")
    p = dp.points[0]
    exact = _paraboloid_exact(beta, kappa)
    # the curvatures from the exact Hessian through the implicit function: kappa itself
    assert len(dp.points) == 1 and p.curvatures == pytest.approx([kappa] * 3, rel=1e-9)
    # the formulas against the exact probability, to the accuracy each is known for at these
    # 1 + beta kappa (0.7 to 1.6): Tvedt's three terms within 2 %, Hohenbichler's within 5 %,
    # Breitung's asymptotic one within 17 %; FORM, which ignores the curvature, off by 40 % or more
    assert p.tvedt == pytest.approx(exact, rel=0.02)
    assert p.hohenbichler == pytest.approx(exact, rel=0.05)
    assert p.breitung == pytest.approx(exact, rel=0.17)
    assert abs(p.probability / exact - 1) > 0.4
    assert abs(p.tvedt / exact - 1) < abs(p.breitung / exact - 1)


def test_the_formulas_refuse_where_they_do_not_apply():
    assert breitung(3.0, [-0.4]) is None and tvedt(3.0, [-0.3]) is None and hohenbichler(3.0, [-0.4]) is None
    assert breitung(3.0, []) == tvedt(3.0, []) == hohenbichler(3.0, []) == pytest.approx(stats.norm.sf(3.0), rel=1e-12)


@pytest.mark.parametrize("betas, R", [
    ([1.0, 1.5], [[1.0, 0.6], [0.6, 1.0]]),
    ([2.0, 2.0], [[1.0, -0.8], [-0.8, 1.0]]),
    ([1.0, 1.2, 0.8], [[1.0, 0.3, -0.2], [0.3, 1.0, 0.5], [-0.2, 0.5, 1.0]]),
])
def test_the_union_against_scipy(betas, R):
    # 1 - Phi_m(beta; R) by scipy's multivariate normal at a tight tolerance (moderate probabilities,
    # where the difference from one is well resolved)
    R = np.array(R)
    ref = 1 - stats.multivariate_normal.cdf(np.array(betas), np.zeros(len(betas)), R, abseps=1e-12, releps=1e-12,
                                            maxpts=3_000_000, rng=np.random.default_rng(1))
    # scipy's quasi-Monte Carlo error at 3e6 points: a few 1e-8 in three dimensions (3.4e-8 in the
    # third case against 1e8 points), 1e-16 in two
    assert union_probability(betas, R) == pytest.approx(ref, abs=1e-7)
    # and the union is one minus the lower orthant, which the code computes as another upper one
    from mechtol.analysis.form import _orthant
    assert union_probability(betas, R) == pytest.approx(1 - _orthant([-b for b in betas], R), abs=1e-12)


def test_the_union_of_independent_and_of_identical_half_spaces():
    p = stats.norm.sf(4.0)
    assert union_probability([4.0, 4.0, 4.0], np.eye(3)) == pytest.approx(1 - (1 - p) ** 3, rel=1e-10)
    assert union_probability([4.0, 4.0], np.ones((2, 2))) == pytest.approx(p, rel=1e-10)
    # two opposite half-spaces are disjoint: the union is the sum, to the last digit at 1e-15
    assert union_probability([8.0, 8.0], np.array([[1.0, -1.0], [-1.0, 1.0]])) == pytest.approx(
        2 * stats.norm.sf(8.0), rel=1e-12)


def test_a_failure_sample_is_a_start(toggle):
    # a user's start and a Monte Carlo's failures enter the search; the points found do not depend
    # on where it started, only more starts are tried
    u = np.random.default_rng(3).standard_normal((4, 20_000))
    failing = u[:, ram(u) < 89.99].T
    dp = mechtol.design_points(toggle, "x", 89.99, side="lower", failures=failing, starts=[[0, 0, 0, 3.0]])
    plain = mechtol.design_points(toggle, "x", 89.99, side="lower")
    assert dp.starts > plain.starts and len(dp.points) == 2
    assert sorted(p.beta for p in dp.points) == pytest.approx(sorted(p.beta for p in plain.points), rel=1e-9)
    # and the closed form's failures are mechtol's: its batch solve puts them below the limit too
    result = mechtol.solver.batch.solve_many(toggle, to_parameters(toggle.model, failing[:50].T))
    assert result.ok.all() and np.all(result.y[toggle.compiled.index("outputs", "x")] < 89.99 * 1.0)


def test_series_of_no_points_is_zero():
    assert series_probability([]) == 0.0


def test_each_limit_is_tried_whatever_the_other_gives():
    # y = x^2 cannot go below 0: FORM at lsl -1 finds nothing, and says so; the usl is still searched
    m = mechtol.Model("square")
    m.parameter("x", 0.5, sigma=0.5)
    m.output("y", "x^2", lsl=-1.0, usl=4.0)
    r = mechtol.rejects(mechtol.solve(m), samples=0)["y"]
    assert any(n.startswith("FORM at -1:") for n in r.notes)
    assert [p.side for p in r.form_points] == ["upper", "upper"]
    # x = 2 and x = -2 both reach 4: two design points, beta (2 - 0.5)/0.5 = 3 and (2 + 0.5)/0.5 = 5
    assert sorted(p.beta for p in r.form_points) == pytest.approx([3.0, 5.0], rel=1e-9)
    assert r.form is None                      # one limit's search failed: no union is claimed


def test_design_points_refuses_a_side_it_does_not_know():
    # was the bare MechtolError; a bad argument is an ArgumentError
    from mechtol.errors import ArgumentError
    m = mechtol.Model("stack")
    m.parameter("a", 10.0, tol=0.3); m.parameter("b", 4.0, tol=0.3)
    m.unknown("gap", 6.0); m.equation("gap = a - b"); m.output("gap", "gap")
    with pytest.raises(ArgumentError, match="side must be"):
        mechtol.design_points(mechtol.solve(m), "gap", 5.4, side="below")
