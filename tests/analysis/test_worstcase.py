"""Worst case through the nonlinear equations: vertices and IPOPT (thesis Section 4.3.3)."""

import math

import numpy as np
import pytest
import scipy.optimize

import mechtol
from references import FIG41_NAMES, fig41_point
from mechtol.analysis.worstcase import optimize, vertices
from mechtol.errors import MechtolError

POINT = ("P.x", "P.y")


@pytest.fixture(scope="module", params=["fourbar_fig41.toml", "fourbar_fig41_all10.toml"])
def fourbar(request, problems):
    return mechtol.load(problems / request.param)


def test_optimum_is_the_best_vertex(fourbar):
    # thesis Section 4.3.3: "the results of the optimization routine corresponds with one of the
    # extreme values found using the vertex analysis"; with 4 and with 10 tolerances
    v = vertices(fourbar)
    assert len(v.signs) == 2 ** len(v.parameter_names) and sum(v.failed.values()) == 0
    opt = optimize(fourbar, outputs=POINT)
    assert opt.status == "Solve_Succeeded" and opt.at_vertex
    best = v.best(POINT)
    # both are the same nonlinear solve at the same vertex: equal to round-off
    assert opt.magnitude == pytest.approx(v.magnitude(POINT)[best], rel=1e-9)
    assert opt.deviation == pytest.approx(v.deviations[best], abs=1e-9)
    signs = [1 if opt.parameters[n] > fourbar.parameters[n].nominal else -1 for n in v.parameter_names]
    assert signs == v.signs[best].tolist()


def test_optimum_against_an_independent_optimum(fourbar):
    # the largest |P - P0| over the tolerance box, found a second way: scipy's L-BFGS-B on the
    # mechanism solved by circle intersections (tests/references.py), from the nominal and seven
    # seeded random starts; no CasADi, no IPOPT, no vertex list. It catches an optimize() that
    # returns the best of its starts without optimizing, or stops at a local optimum
    names = FIG41_NAMES
    x0 = np.array([fourbar.parameters[n].nominal for n in names])
    tol = np.array([fourbar.parameters[n].tol or 0.0 for n in names])
    theta6 = math.radians(fourbar.inputs["theta6"].value)
    p0 = fig41_point(x0, theta6)

    def minus_squared(x):
        return -float(np.sum((fig41_point(x, theta6) - p0) ** 2))

    rng = np.random.default_rng(5)
    starts = [x0] + [x0 + rng.uniform(-1, 1, len(x0)) * tol for _ in range(7)]
    best = min((scipy.optimize.minimize(minus_squared, s, method="L-BFGS-B", bounds=list(zip(x0 - tol, x0 + tol)),
                                        options={"ftol": 1e-15, "gtol": 1e-12}) for s in starts),
               key=lambda r: r.fun)
    opt = optimize(fourbar, outputs=POINT)
    # both end at the same vertex of the box: equal to the round-off of the two solves
    assert opt.magnitude == pytest.approx(math.sqrt(-best.fun), rel=1e-10)
    # the optimum IPOPT reports is the closed form's deviation at its parameters
    at = np.array([opt.parameters.get(n, fourbar.parameters[n].nominal) for n in names])
    assert opt.deviation == pytest.approx(fig41_point(at, theta6) - p0, abs=1e-10)


def test_direction_objectives(fig41):
    model = fig41
    v = vertices(model)
    for d in ([1.0, 0.0], [0.0, -1.0], [1.0, 1.0]):
        opt = optimize(model, outputs=POINT, objective="direction", direction=d)
        u = np.array(d) / np.linalg.norm(d)
        # linear objective on a box: the best vertex along d, through the nonlinear equations
        assert opt.direction @ opt.deviation == pytest.approx(np.max(v.deviations @ u), rel=1e-9)
    normal = optimize(model, outputs=POINT, objective="normal")
    s = mechtol.sensitivity(mechtol.solve(model))
    t = s.dy_dq[:, 0] / np.linalg.norm(s.dy_dq[:, 0])
    assert normal.direction @ t == pytest.approx(0.0, abs=1e-12)   # perpendicular to the path
    assert normal.direction @ normal.deviation == pytest.approx(np.max(v.deviations @ normal.direction), rel=1e-9)


def test_linear_stack_vertices_are_exact(problems):
    model = mechtol.load(problems / "linear_stack.toml")
    v = vertices(model)
    # gap = housing - a - b - c: the extremes are -+ the sum of the tolerances, exactly
    assert v.low[0] == pytest.approx(-0.24, abs=1e-12) and v.high[0] == pytest.approx(0.24, abs=1e-12)
    assert optimize(model).magnitude == pytest.approx(0.24, abs=1e-9)


def test_too_many_vertices_is_refused(problems):
    model = mechtol.load(problems / "fourbar_fig41_all10.toml")
    with pytest.raises(MechtolError, match=r"2\^10 = 1,024 vertices, more than the limit of 512"):
        vertices(model, max_vertices=512)


def test_nothing_toleranced(problems):
    text = (problems / "slider_crank.toml").read_text()
    for tol in ("tol = 0.05 ", "tol = 0.10 "):
        text = text.replace(", " + tol.strip() + " }", " }")
    model = mechtol.loads(text)
    with pytest.raises(MechtolError, match="no parameter is toleranced"):
        vertices(model)


def test_nlp_is_built_once(fig41):
    model = fig41
    optimize(model)
    solvers = {k: v for k, v in model.compiled.cache.items() if k[0] == "worst_case"}
    optimize(model, at={"theta6": 200})
    optimize(model, objective="normal")
    after = {k: v for k, v in model.compiled.cache.items() if k[0] == "worst_case"}
    # one NLP, built by the first call and the same object after three
    assert len(solvers) == 1 and after.keys() == solvers.keys()
    assert all(after[k] is solvers[k] for k in solvers)


def test_the_analyses_refuse_what_they_cannot_take_with_their_own_error():
    # sensitivity(model) was an AttributeError; compare(methods="mc") ran "m" and "c"; "all" was
    # offered by the message but refused; samples in mc_options a TypeError
    from mechtol.errors import ArgumentError
    m = mechtol.Model("stack")
    m.parameter("a", 10.0, tol=0.3); m.parameter("b", 4.0, tol=0.3)
    m.unknown("gap", 6.0); m.equation("gap = a - b"); m.output("gap", "gap")
    with pytest.raises(ArgumentError, match="sensitivity takes a Solution"):
        mechtol.sensitivity(m)
    sol = mechtol.solve(m)
    assert sorted(mechtol.compare(sol, methods="dlm").timing_s) == ["dlm"]
    assert set(mechtol.compare(sol, methods=["all"], samples=2000).timing_s) == {"dlm", "vertex", "optimize", "mc"}
    with pytest.raises(ArgumentError, match="samples as compare's own argument"):
        mechtol.compare(sol, methods=["mc"], mc_options={"samples": 10})
