"""The Python API builds the same Model as a problem file."""

import numpy as np
import pytest

import mechtol
from mechtol.errors import ProblemError


def fourbar_by_hand():
    m = mechtol.Model("Four-bar driven by a crank (thesis Fig. 4.1, reconstructed)", length_unit="cm")
    for name, value in {"r1": 2.2735, "r2": 4.0, "r3": 8.0, "r4": 8.7614}.items():
        m.parameter(name, value, tol=0.03, sigma=0.01)
    for name, value in {"r5": 2.6096, "r6": 0.5, "r7": 3.4168, "r8": 1.818, "a3": 9.4528,
                        "b3": 0.7887}.items():
        m.parameter(name, value)
    m.input("theta6", 120, unit="deg", sweep=(0, 360, 100))
    for name, guess in {"theta2": 81.4, "theta3": 18.2, "theta4": 47.4, "theta7": 23.5}.items():
        m.unknown(name, guess, unit="deg")
    m.loop(["r6 @ theta6", "r7 @ theta7", "-r8 @ theta2", "-r5 @ 0"], name="crank")
    m.loop(["r2 @ theta2", "r3 @ theta3", "-r4 @ theta4", "-r1 @ 0"], name="main")
    m.output("P", vector=["r2 @ theta2", "a3 @ theta3", "b3 @ theta3 + 90deg"])
    return m


def test_same_model_as_the_file(fig41):
    by_hand = fourbar_by_hand()
    from_file = fig41
    a, b = by_hand.compiled, from_file.compiled
    assert a.names == b.names
    assert np.array_equal(a.nominal, b.nominal) and np.array_equal(a.sigma, b.sigma)
    rng = np.random.default_rng(1)
    X, U, q = rng.normal(size=10), rng.normal(size=4), rng.normal(size=1)
    for fa, fb in zip(a.linearization(X, U, q), b.linearization(X, U, q)):
        assert np.array_equal(np.array(fa), np.array(fb))


def test_compiled_once_and_reused():
    m = fourbar_by_hand()
    assert m.compiled is m.compiled
    m.output("theta3", "theta3", unit="deg")     # declaring more discards the compiled form
    assert "theta3" in m.compiled.output_names


def test_api_errors_name_table_and_key():
    m = mechtol.Model()
    with pytest.raises(ProblemError, match=r"\[parameters\] r1: tol must be positive"):
        m.parameter("r1", 1.0, tol=-1)
    m.parameter("r1", 1.0)
    with pytest.raises(ProblemError, match="declared twice"):
        m.unknown("r1", 0.0)
    m.unknown("x", 0.0)
    m.equation("x - r2", name="bad")
    with pytest.raises(ProblemError, match=r"\[equations\] bad: undeclared name 'r2'.*did you mean 'r1'"):
        m.check()


def test_distributions_set_sigma():
    m = mechtol.Model()
    assert m.parameter("a", 1.0, tol=0.3).sigma == pytest.approx(0.1)
    assert m.parameter("b", 1.0, sigma=0.1).tol == pytest.approx(0.3)
    assert m.parameter("c", 1.0, tol=0.3, distribution="uniform").sigma == pytest.approx(0.3 / 3**0.5)
    assert m.parameter("d", 1.0, tol=0.3, distribution="triangular").sigma == pytest.approx(0.3 / 6**0.5)
    assert not m.parameter("e", 1.0).toleranced


def test_with_tolerances_refuses_a_name_it_would_ignore(fig41):
    # a misspelt parameter was silently ignored: the copy kept r1's declared tolerance
    model = fig41
    with pytest.raises(ProblemError, match="'r11' is not a declared parameter.*did you mean 'r1'"):
        model.with_tolerances({"r11": 0.01})


@pytest.mark.parametrize("values", ["abc", [None], [[1.0, 2.0]], [], 5.0])   # 5.0: a raw TypeError before
def test_sweep_values_that_are_not_numbers(fig41, values):
    model = fig41
    with pytest.raises(ProblemError, match="sweep values must be a non-empty list of finite numbers"):
        mechtol.sweep(model, "theta6", values=values)


@pytest.mark.parametrize("limit", [0, -1.0, float("nan"), float("inf"), "1e6", True])
def test_a_condition_limit_that_is_no_condition_number_is_refused(limit):
    # 0 silently meant the default (condition_limit(c) takes `or`); nan made every position singular
    with pytest.raises(ProblemError, match="condition_limit must be a finite number >= 1"):
        mechtol.Model("m", condition_limit=limit)
