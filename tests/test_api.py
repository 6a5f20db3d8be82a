"""The public API: analyses take the position they analyse; the first API's calls still work.

The reference for each new call is the first API's call of the same analysis (which the
rest of the suite checks against the thesis and closed forms): the two must agree to the bit.
"""

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import mechtol
from mechtol.analysis.ellipse import path_normal
from mechtol.analysis.moments import implicit_derivatives
from mechtol.solver.assembly import solution_of, sweep_of
from support import import_graph

SRC = Path(mechtol.__file__).resolve().parent


@pytest.fixture(scope="module")
def fourbar(fig41_module):
    return fig41_module


def test_the_script_of_the_issue(fourbar):
    # sol = mechtol.solve(model, at=...), then every analysis from mechtol itself
    sol = mechtol.solve(fourbar, at={"theta6": 120})
    v = mechtol.vertices(sol)
    o = mechtol.optimize(sol)
    mc = mechtol.monte_carlo(sol, samples=2000, seed=1)
    r = mechtol.compare(sol, samples=2000, seed=1)
    assert len(v.signs) == 16 and o.status == "Solve_Succeeded" and mc.solved == 2000
    # the same numbers as the first API's (model, at=...) calls
    assert np.array_equal(v.deviations, mechtol.vertices(fourbar, {"theta6": 120}).deviations)
    assert o.magnitude == mechtol.optimize(fourbar, {"theta6": 120}).magnitude
    old = mechtol.monte_carlo(fourbar, {"theta6": 120}, samples=2000, seed=1)
    assert np.array_equal(mc.mean, old.mean) and mc.inside == old.inside
    assert np.array_equal(r.mc.covariance, mc.covariance)
    assert r.optimum.magnitude == o.magnitude and r.best_vertex_magnitude == pytest.approx(o.magnitude, rel=1e-12)


def test_reference_keyword_still_works(fourbar):
    sol = mechtol.solve(fourbar, at={"theta6": 200})
    via_reference = mechtol.vertices(fourbar, reference=sol)
    assert np.array_equal(via_reference.deviations, mechtol.vertices(sol).deviations)
    assert mechtol.second_order(fourbar, reference=sol).std.tolist() == mechtol.second_order(sol).std.tolist()


def test_reference_of_a_copy_keeps_the_models_tolerances(fourbar):
    # the first API: the model's tolerances at the reference's position (reuse a solution for a copy)
    sol = mechtol.solve(fourbar)
    tighter = fourbar.with_tolerances({"r1": 0.003, "r2": 0.003})
    expected = mechtol.vertices(mechtol.solve(tighter))
    assert np.array_equal(mechtol.vertices(tighter, reference=sol).deviations, expected.deviations)
    assert mechtol.second_order(tighter, reference=sol).std.tolist() == mechtol.second_order(
        mechtol.solve(tighter)).std.tolist()
    other = mechtol.load(Path(__file__).resolve().parents[1] / "problems" / "slider_crank.toml")
    with pytest.raises(mechtol.ArgumentError, match="another mechanism"):
        mechtol.vertices(other, reference=sol)


def test_first_api_keyword_forms(fourbar):
    from mechtol.solver.batch import solve_many

    cycle = mechtol.sweep(fourbar, "theta6", [100, 110, 120])
    band = mechtol.error_band(cycle)
    assert np.array_equal(mechtol.error_band(fourbar, sweep=cycle).normal_error, band.normal_error)
    with pytest.raises(mechtol.ArgumentError, match="sweep= gives the positions already"):   # was: sweep= won silently
        mechtol.error_band(cycle, sweep=cycle)
    new = mechtol.check_band(band, [1], samples=300, seed=4).normal_error
    for old in (lambda: mechtol.check_band(fourbar, band, [1], samples=300, seed=4),
                lambda: mechtol.check_band(fourbar, band, positions=[1], samples=300, seed=4),
                lambda: mechtol.check_band(model=fourbar, band=band, positions=[1], samples=300, seed=4)):
        assert np.array_equal(old().normal_error, new)
    sol = cycle.solution(2)
    assert implicit_derivatives(fourbar, solution=sol)[0].tolist() == implicit_derivatives(sol)[0].tolist()
    X = np.repeat(sol.X[:, None], 3, axis=1)
    assert np.array_equal(solve_many(fourbar, sol, X).y, solve_many(sol, X).y)


def test_what_is_checked_before_anything_is_solved():
    # a model that cannot be solved at all: analyses that have nothing to do say so without solving
    m = mechtol.Model("no solution")
    m.parameter("a", -1.0, tol=0.1)
    m.unknown("x", 1.0)
    m.equation("x^2 = a")
    m.output("x", "x")
    assert mechtol.rejects(m) == {}                       # no spec limits: no rejects, no solve
    with pytest.raises(mechtol.MechtolError, match="no vector output"):
        mechtol.error_band(m)
    with pytest.raises(mechtol.ConvergenceError):
        mechtol.vertices(m)


def test_implicit_derivatives_old_and_new_order(fourbar):
    sol = mechtol.solve(fourbar)
    new, old = implicit_derivatives(sol), implicit_derivatives(fourbar, sol)
    assert all(np.array_equal(a, b) for a, b in zip(new, old))


def test_bands_take_the_sweep(fourbar):
    cycle = mechtol.sweep(fourbar, "theta6", np.linspace(0, 360, 13))
    band = mechtol.error_band(cycle)
    assert np.array_equal(band.normal_error, mechtol.error_band(fourbar, "theta6", values=cycle.values).normal_error)
    new = mechtol.check_band(band, [0, 6], samples=500, seed=2)
    old = mechtol.check_band(fourbar, band, [0, 6], samples=500, seed=2)
    assert np.array_equal(new.normal_error, old.normal_error)
    # the band's normal is the unit tangent turned a quarter turn
    assert np.allclose(band.normal, np.stack([-band.tangent[:, 1], band.tangent[:, 0]], axis=1), atol=1e-15)


def test_a_position_is_given_once(fourbar):
    sol = mechtol.solve(fourbar)
    assert solution_of(sol) is sol and solution_of(fourbar, reference=sol) is sol
    with pytest.raises(mechtol.ArgumentError, match="fixes the position already"):
        mechtol.vertices(sol, {"theta6": 100})
    with pytest.raises(mechtol.ArgumentError, match="expected a Solution"):
        mechtol.monte_carlo("problems/fourbar_fig41.toml", samples=10)
    cycle = mechtol.sweep(fourbar, "theta6", [0, 10, 20])
    assert sweep_of(cycle) is cycle
    with pytest.raises(mechtol.ArgumentError, match="fixes the positions already"):
        mechtol.error_band(cycle, "theta6")


def test_bad_arguments_raise_one_kind_of_error(fourbar):
    sol = mechtol.solve(fourbar)
    for call in (lambda: mechtol.monte_carlo(sol, samples=0),
                 lambda: mechtol.optimize(sol, objective="sideways"),
                 lambda: mechtol.compare(sol, methods=("dlm", "guess")),
                 lambda: mechtol.monte_carlo(sol, samples=10, backend="cloud"),
                 lambda: mechtol.compare(sol, samples=0)):     # not a method "skipped"
        with pytest.raises(mechtol.ArgumentError) as info:
            call()
        # one kind: a MechtolError (the CLI's exit status 2) and a ValueError (Python's convention)
        assert isinstance(info.value, mechtol.MechtolError) and isinstance(info.value, ValueError)


def test_driving_input_and_default_outputs(problems):
    m = mechtol.loads("""
        [parameters]
        r = 1.0
        [inputs]
        a = { value = 0, sweep = [0, 1, 3] }
        b = { value = 0, sweep = [0, 1, 3] }
        c = 0
        [unknowns]
        x = 1.0
        [equations]
        e = "x = r + a + b + c"
        [outputs]
        x = "x"
        P = { vector = ["x @ a", "r @ 0"] }
    """)
    assert m.driving_input() == "a"                       # the first that declares a sweep
    assert m.driving_input("c") == "c"
    with pytest.raises(mechtol.ProblemError, match="2 inputs declare a sweep"):
        m.driving_input(swept=True)
    with pytest.raises(mechtol.ProblemError, match="did you mean 'a'"):
        m.driving_input("aa")
    assert m.default_outputs() == ("P.x", "P.y")           # the first vector output
    assert m.default_outputs(["x"]) == ("x",)
    lonely = mechtol.Model("no inputs")
    lonely.parameter("a", 1.0, tol=0.1)
    lonely.output("y", "a")
    with pytest.raises(mechtol.MechtolError, match="no input"):
        lonely.driving_input()
    assert lonely.default_outputs() == ("y",)


def test_path_normal():
    t = np.array([[3.0, 4.0], [0.0, -2.0], [0.0, 0.0]])
    u = path_normal(t)
    assert np.allclose(u[:2], [[-0.8, 0.6], [1.0, 0.0]])
    assert np.allclose(np.einsum("ki,ki->k", u[:2], t[:2]), 0.0)      # normal to the tangent
    assert np.all(np.isnan(u[2]))                                      # no motion, no normal
    assert np.array_equal(path_normal(t[0]), u[0])


def test_with_tolerances_copies_the_whole_model(fig41):
    m = fig41
    m.review_note = "a field Model does not know of"
    new = m.with_tolerances({"r1": 0.06})     # (a name that is not a parameter is refused: test_model_api)
    assert new.review_note == m.review_note and new.condition_limit == m.condition_limit
    assert list(new.parameters) == list(m.parameters)                  # the order of X is kept
    assert new.parameters["r1"].tol == 0.06 and new.parameters["r1"].sigma == pytest.approx(0.02)
    assert m.parameters["r1"].tol == 0.03                              # the original is untouched
    new.parameter("extra", 1.0)
    assert "extra" not in m.parameters                                 # the copy's tables are its own


def test_results_are_frozen(fourbar):
    r = mechtol.compare(mechtol.solve(fourbar), methods=("dlm",))
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.mc = None


def test_the_import_graph_has_no_cycle():
    graph, _ = import_graph()
    state = {}

    def visit(m, path):
        state[m] = "open"
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                pytest.fail("import cycle: " + " -> ".join(path[path.index(n):] + [n]))
            if n not in state:
                visit(n, path + [n])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def _code_lines(text: str) -> int:
    """The lines of a module that are not docstrings (its numpydoc sections do not make it hold more)."""
    tree = ast.parse(text)
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                docs.update(range(first.lineno, first.end_lineno + 1))
    return len(text.splitlines()) - len(docs)


def test_no_module_outgrows_its_name():
    # docs/architecture.md: no source module above about 600 lines of code (docstrings aside)
    _, mods = import_graph()
    sizes = {m: _code_lines(f.read_text()) for m, f in mods.items()}
    assert max(sizes.values()) <= 600, sorted(sizes.items(), key=lambda kv: -kv[1])[:3]


def test_importing_mechtol_leaves_matplotlib_alone():
    # plots.py imports pyplot with the first figure: `import mechtol` neither pays its 0.3 s nor
    # sets a notebook's backend to Agg; a command that draws nothing does not load it
    import subprocess
    import sys

    code = "import sys, mechtol, mechtol.cli; print(sorted(m for m in sys.modules if m.startswith('matplotlib')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
