"""Tolerance allocation: closed-form optima, infeasibility, baselines, verification, the format."""

import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.allocation import AllocationError, allocate, verify
from mechtol.errors import ProblemError


def stack(b=(1.0, 8.0, 27.0), signs=(1, -1, -1), limit=0.3, kind="statistical", n=3.0):
    m = mechtol.Model("stack")
    names = [f"x{k}" for k in range(len(b))]
    for name, bj in zip(names, b):
        m.parameter(name, 10.0, tol=0.1)
        m.cost(name, "reciprocal", a=0.0, b=bj, t_min=1e-5, t_max=10.0)
    m.unknown("gap", 0.0)
    m.equation("gap = " + " + ".join(f"({s})*{x}" for s, x in zip(signs, names)))
    m.output("gap", "gap")
    m.spec("fit", kind, output="gap", limit=limit, sigma_level=n)
    return m, names


def test_statistical_spec_matches_lagrange():
    # min sum b_j/t_j  s.t.  n sqrt(sum (t_j/k)^2) = T, k = 3:  t_j = R b_j^(1/3) / sqrt(sum b_i^(2/3)),
    # R = k T / n (Lagrange multipliers); IPOPT's tolerance 1e-12 leaves 1e-6 with a wide margin
    b, T, n, k = (1.0, 8.0, 27.0), 0.3, 3.0, 3.0
    m, names = stack(b, limit=T, n=n)
    r = allocate(m)
    R = k * T / n
    exact = [R * bj ** (1 / 3) / math.sqrt(sum(bi ** (2 / 3) for bi in b)) for bj in b]
    assert [r.tolerances[x] for x in names] == pytest.approx(exact, rel=1e-6)
    assert r.cost == pytest.approx(sum(bj / tj for bj, tj in zip(b, exact)), rel=1e-6)
    assert r.specs["fit"].achieved <= T * (1 + 1e-9)


def test_worst_case_spec_matches_lagrange():
    # min sum b_j/t_j  s.t.  sum t_j = T:  t_j = T sqrt(b_j) / sum sqrt(b_i)
    b, T = (1.0, 4.0, 9.0), 0.6
    m, names = stack(b, limit=T, kind="worst_case")
    r = allocate(m)
    exact = [T * math.sqrt(bj) / sum(math.sqrt(bi) for bi in b) for bj in b]
    assert [r.tolerances[x] for x in names] == pytest.approx(exact, rel=1e-6)


def test_cheaper_than_both_baselines():
    m, _ = stack()
    r = allocate(m)
    for b in r.baselines.values():
        assert b.feasible and b.cost >= r.cost * (1 - 1e-9)
        assert b.saving >= -1e-9


def test_infeasible_spec_is_a_clear_error():
    m, _ = stack(limit=1e-6)
    with pytest.raises(AllocationError) as err:
        allocate(m)
    message = str(err.value)
    assert "cannot be met" in message and "process minimum" in message and "fit" in message
    assert "Traceback" not in message and "IPOPT" not in message


def _lagrange(b, T, n=3.0, k=3.0, fixed_variance=0.0):
    """min sum b_j/t_j s.t. n sqrt(sum (t_j/k)^2 + fixed_variance) = T: t_j = R b_j^(1/3) / sqrt(sum b_i^(2/3))
    with R = k sqrt((T/n)^2 - fixed_variance) (Lagrange multipliers)."""
    R = k * math.sqrt((T / n) ** 2 - fixed_variance)
    return [R * bj ** (1 / 3) / math.sqrt(sum(bi ** (2 / 3) for bi in b)) for bj in b]


def test_fixed_parameters_use_up_the_budget():
    # a toleranced parameter without a cost model is not allocated, but its variance is part of the
    # stack: the allocated ones share what is left, (T/n)^2 - sigma_h^2 (a wrong allocation that
    # ignored it would give the Lagrange optimum of the stack without it, and miss the spec)
    b, T = (1.0, 8.0, 27.0), 0.25
    m = mechtol.Model("stack with a housing")
    names = [f"x{k}" for k in range(3)]
    for name, bj in zip(names, b):
        m.parameter(name, 10.0, tol=0.1)
        m.cost(name, "reciprocal", a=0.0, b=bj, t_min=1e-5, t_max=10.0)
    m.parameter("housing", 50.0, tol=0.1)           # sigma 0.1/3, held
    m.unknown("gap", 0.0)
    m.equation("gap = housing - x0 - x1 - x2")
    m.output("gap", "gap")
    m.spec("fit", "statistical", output="gap", limit=T, sigma_level=3)
    r = allocate(m)
    assert "housing" not in r.tolerances
    assert [r.tolerances[x] for x in names] == pytest.approx(_lagrange(b, T, fixed_variance=(0.1 / 3) ** 2),
                                                             rel=1e-6)
    # a toleranced parameter that does not move the output takes nothing from the budget
    m2, names2 = stack(b, limit=T)
    m2.parameter("unused", 5.0, tol=0.3)
    r2 = allocate(m2)
    assert [r2.tolerances[x] for x in names2] == pytest.approx(_lagrange(b, T), rel=1e-6)


def test_verification_of_a_linear_stack():
    m, _ = stack()
    r = allocate(m)
    v = verify(m, r, samples=40_000, seed=3)["fit"]
    # linear and normal: the yield inside the limit is the promised 99.73 %, within the seeded interval
    assert v.passed and v.interval[0] <= v.target <= v.interval[1]


def test_worst_case_verified_by_vertices(problems):
    model = mechtol.load(problems / "slider_crank.toml")
    r = allocate(model, iterations=3)
    v = verify(model, r)["stroke"]
    assert v.method == "vertex enumeration" and v.passed
    assert v.nonlinear_worst <= 0.1 * (1 + 1e-9)


def test_model_with_tolerances_keeps_everything_else(fig41):
    model = fig41
    new = model.with_tolerances({"r1": 0.01})
    assert new.parameters["r1"].tol == 0.01 and new.parameters["r1"].sigma == pytest.approx(0.01 / 3)
    assert new.parameters["r2"] == model.parameters["r2"]
    s0 = mechtol.sensitivity(mechtol.solve(model))
    s1 = mechtol.sensitivity(mechtol.solve(new))
    assert np.array_equal(s0.S, s1.S)


@pytest.mark.parametrize("table, fragment", [
    ('[allocation]\nr9 = { cost = "reciprocal", b = 1, t_min = 0.01, t_max = 0.1 }', "not a declared parameter"),
    ('[allocation]\nr1 = { cost = "linear", b = 1, t_min = 0.01, t_max = 0.1 }', "unknown cost model"),
    ('[allocation]\nr1 = { cost = "reciprocal", b = 1, t_min = 0.1, t_max = 0.01 }', "must be below t_max"),
    ('[allocation]\nr1 = { cost = "power", b = 1, t_min = 0.01, t_max = 0.1 }', "k (the exponent"),
    ('[allocation]\nr1 = { cost = "reciprocal", b = 1, t_max = 0.1 }', "missing 't_min'"),
    ('[specs]\ns = { type = "normal", point = "Q", limit = 0.1 }', "is not a vector output"),
    ('[specs]\ns = { type = "worst_case", output = "P.z", limit = 0.1 }', "is not an output"),
    ('[specs]\ns = { type = "statistical", output = "P.x", limit = 0 }', "limit must be positive"),
    ('[specs]\ns = { type = "normal", point = "P", limit = 0.1, over = "r1" }', "must name an input"),
    ('[specs]\ns = { type = "worst", output = "P.x", limit = 0.1 }', "did you mean 'worst_case'"),
])
def test_bad_allocation_tables(problems, table, fragment):
    text = (problems / "fourbar_fig41.toml").read_text().split("[allocation]")[0] + table + "\n"
    with pytest.raises(ProblemError) as err:
        mechtol.loads(text, source="bad.toml")
    assert fragment in str(err.value) and str(err.value).startswith("bad.toml")


def test_cli_allocate(capsys, problems):
    import json
    from mechtol.cli import main
    code = main(["allocate", str(problems / "force_gauge.toml"), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and set(data["tolerances"]) == {"w", "h", "d_err"}
    assert data["specs"]["force"]["achieved"] <= 55.45 * (1 + 1e-9)
    assert data["baseline_costs"]["scaled"] > data["cost"]
    code = main(["allocate", str(problems / "linear_stack.toml")])
    assert code == 2 and "no parameter has a cost model" in capsys.readouterr().err


def test_reallocation_and_verification_are_one_decision(problems, capsys, fig41):
    # issue 25: `allocate --iterations 3 --verify` (the README's example) ended with its own check
    # FAILED, the re-allocation's test and the verification drawing other samples. Now the
    # re-allocation checks with verify()'s test and samples: the final tolerances pass, and
    # verify() with the same seed gives the same check
    import json

    from mechtol.cli import main

    model = fig41
    r = allocate(model, iterations=3, samples=20_000, seed=0)
    assert r.verified is True and r.unverified is None
    again = verify(model, r, samples=20_000, seed=0)["path"]
    assert again == r.checks["path"]
    assert main(["allocate", str(problems / "fourbar_fig41.toml"), "--iterations", "3", "--verify", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["verified"] is True and record["verification"]["path"]["passed"] is True


def test_reallocation_that_runs_out_says_so(problems):
    # all ten lengths need more than one re-allocation (their second-order effect on the normal
    # error): with one allowed, the result says it is not verified, and why
    model = mechtol.load(problems / "fourbar_fig41_all10.toml")
    r = allocate(model, iterations=1, samples=20_000, seed=6)
    assert r.verified is None and "after 1 re-allocation the nonlinear check still fails for path" in r.unverified
    assert not r.checks["path"].passed


WORST_CASE_STACK = """
[parameters]
a = { nominal = 10.0, tol = 0.1 }
b = { nominal = 4.0, tol = 0.1 }
[unknowns]
gap = 6.0
[equations]
closure = "gap = a - b"
[outputs]
gap = "gap"
[allocation]
a = { cost = "reciprocal", b = 1.0, t_min = 0.001, t_max = 1.0 }
b = { cost = "reciprocal", b = 4.0, t_min = 0.001, t_max = 1.0 }
[specs]
fit = { type = "worst_case", output = "gap", limit = 0.3 }
"""


def test_an_exactly_linear_worst_case_allocation_passes_its_check():
    # the allocation meets the limit to its 1e-9 slack and the vertices, solved to round-off, landed
    # 7e-16 beyond it: the check failed what the closed form (Lagrange: t ~ sqrt(b), 0.1 + 0.2)
    # says is exactly at the limit
    m = mechtol.loads(WORST_CASE_STACK)
    r = mechtol.allocate(m)
    assert r.tolerances["a"] == pytest.approx(0.1, rel=1e-6) and r.tolerances["b"] == pytest.approx(0.2, rel=1e-6)
    assert mechtol.verify(m, r)["fit"].passed


def test_a_check_that_needs_samples_refuses_none():
    from mechtol.errors import ArgumentError
    m = mechtol.loads(WORST_CASE_STACK.replace('"worst_case"', '"statistical"'))
    r = mechtol.allocate(m)
    with pytest.raises(ArgumentError, match="needs samples >= 1"):
        mechtol.verify(m, r, samples=0)


CYCLE_SLIDER_CRANK = """
[parameters]
r2 = { nominal = 1.0, tol = 0.03 }
r3 = { nominal = 3.0, tol = 0.03 }
[inputs]
theta2 = { value = 90, unit = "deg", sweep = [0, 360, POSITIONS] }
[unknowns]
theta3 = { guess = -15, unit = "deg" }
x = 3
[[loop]]
vectors = ["r2 @ theta2", "r3 @ theta3", "-x @ 0"]
[outputs]
x = "x"
[allocation]
r2 = { cost = "reciprocal", b = 1.0, t_min = 0.001, t_max = 0.1 }
r3 = { cost = "reciprocal", b = 1.0, t_min = 0.001, t_max = 0.1 }
[specs]
stroke = { type = "cycle", output = "x", limit = 0.03, probability = 0.001, over = "theta2" }
"""


def test_a_cycle_spec_on_a_sweep_too_coarse_for_its_bound_is_refused():
    # the cycle constraint is the first-order bound, a trapezoid of the crossing rate over the
    # sweep: on 7 positions it changes by more than 10 % with every other one left out, and an
    # allocation against it would meet a number that is not the bound; 13 positions resolve it
    with pytest.raises(AllocationError, match="does not resolve the crossing rate"):
        mechtol.allocate(mechtol.loads(CYCLE_SLIDER_CRANK.replace("POSITIONS", "7")))
    r = mechtol.allocate(mechtol.loads(CYCLE_SLIDER_CRANK.replace("POSITIONS", "13")))
    assert set(r.tolerances) == {"r2", "r3"}


def test_inputs_that_are_not_normal_are_allocated_with_a_nonlinear_check_by_default(problems):
    # the DLM's n sigma gives the yield Phi(n) only for normal outputs: with non-normal inputs the
    # default re-allocates, checked by Monte Carlo, and says so; with normal ones it does not
    m, names = stack()
    r = allocate(m)
    assert r.iterations == 0 and r.verified is None and r.notes == ()
    u = mechtol.Model("stack, uniform")
    for name, bj in zip(names, (1.0, 8.0, 27.0)):
        u.parameter(name, 10.0, tol=0.1, distribution="uniform")
        u.cost(name, "reciprocal", a=0.0, b=bj, t_min=1e-5, t_max=10.0)
    u.unknown("gap", 0.0)
    u.equation("gap = x0 - x1 - x2")
    u.output("gap", "gap")
    u.spec("fit", "statistical", output="gap", limit=0.3, sigma_level=3.0)
    r = allocate(u, samples=4000)
    assert r.verified is True and r.checks is not None
    assert len(r.notes) == 1 and "x0, x1, x2 are not normal" in r.notes[0]
    assert allocate(u, iterations=0).notes == ()
    with pytest.raises(AllocationError, match="whole number"):
        allocate(u, iterations=-1)
    # inputs fitted to measurements (two of them Johnson SU, kurtosis 36 and 6.6): the DLM alone misses
    # the 3-sigma yield it promises; the default meets it, by a check with other samples (seed 9)
    fitted = mechtol.load(problems / "fourbar_fig41_measured.toml")
    alone = allocate(fitted, iterations=0)
    assert not verify(fitted, alone, samples=4000, seed=9, positions=3)["path"].passed
    default = allocate(fitted, samples=4000)
    assert default.verified is True and "r1, r2, r3, r4 are not normal" in default.notes[0]
    assert verify(fitted, default, samples=4000, seed=9, positions=3)["path"].passed
