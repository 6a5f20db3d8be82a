"""Shared process offsets (issue 29).

References apart from the code path: the equivalent correlated-parameter problem, whose covariance
is written by hand from the offsets' sigmas and coefficients (the same second moments, a different
worst case: by how much, by hand); and the offsets' contributions summed against the shares of their
parameters.
"""

import json
import math

import pytest

import mechtol
from mechtol.cli import main
from mechtol.errors import ProblemError

LEVELS = {"wafer": 0.015, "die": 0.010, "within": 0.010}       # problems/force_gauge_process.toml
SHARED = LEVELS["wafer"] ** 2 + LEVELS["die"] ** 2


@pytest.fixture(scope="module")
def gauge(problems):
    return mechtol.load(problems / "force_gauge_process.toml")


def correlated(problems):
    """force_gauge_process.toml's equivalent without offsets: h and L with the totals' sigmas and the
    shared levels' covariance, Cov(h, L) = (-2)(2)(wafer^2 + die^2)."""
    text = (problems / "force_gauge_process.toml").read_text()
    start = text.index("[process]")
    text = text[:start] + text[text.index("[inputs]"):]
    var_h = 0.028284**2 + 4 * sum(v * v for v in LEVELS.values())
    var_l = 0.091104**2 + 4 * sum(v * v for v in LEVELS.values())
    text = text.replace("sigma = 0.028284,", f"sigma = {math.sqrt(var_h)!r},")
    text = text.replace("sigma = 0.091104,", f"sigma = {math.sqrt(var_l)!r},")
    rho = -4 * SHARED / math.sqrt(var_h * var_l)
    return mechtol.loads(text + f'\n[correlation]\npairs = [["h", "L", {rho!r}]]\n')


def test_the_offsets_are_parameters_of_the_graph(gauge):
    names = list(gauge.parameters)
    assert names[-4:] == ["overetch_wafer", "overetch_die", "overetch_within_h", "overetch_within_L"]
    s = mechtol.sensitivity(mechtol.solve(gauge))
    F = s.of("F")
    # each offset moves F through the dimensions it applies to: dF/d(wafer) = -2 dF/dh + 2 dF/dL
    assert F["overetch_wafer"] == pytest.approx(-2 * F["h"] + 2 * F["L"], rel=1e-12)
    assert F["overetch_within_h"] == pytest.approx(-2 * F["h"], rel=1e-12)
    assert F["overetch_within_L"] == pytest.approx(2 * F["L"], rel=1e-12)


def test_the_process_form_has_the_correlated_forms_second_moments(gauge, problems):
    # the same covariance of every output (so the same RSS and the same total of the contributions),
    # to round-off; the worst case differs: the offset form adds each level's extremes linearly
    # and knows the sign the offset moves h and L with, the correlated form takes h and L whole
    a = mechtol.sensitivity(mechtol.solve(gauge))
    b = mechtol.sensitivity(mechtol.solve(correlated(problems)))
    assert a.covariance == pytest.approx(b.covariance, rel=1e-9)
    assert a.rss == pytest.approx(b.rss, rel=1e-9)
    i = a.output_names.index("F")
    F = a.of("F")
    by_hand = (abs(F["h"]) * 3 * 0.028284 + abs(F["L"]) * 3 * 0.091104
               + abs(-2 * F["h"] + 2 * F["L"]) * 3 * (LEVELS["wafer"] + LEVELS["die"])
               + abs(2 * F["h"]) * 3 * LEVELS["within"] + abs(2 * F["L"]) * 3 * LEVELS["within"])
    others = sum(abs(F[n]) * gauge.parameters[n].tol for n in ("E", "w", "d_err"))
    assert a.worst_case[i] == pytest.approx(by_hand + others, rel=1e-9)
    assert a.worst_case[i] > b.worst_case[i] * 1.3        # the split variance stacks up: here by 30 % and more


def test_the_process_form_agrees_with_monte_carlo_of_the_correlated_form(gauge, problems):
    n = 20_000
    a = mechtol.monte_carlo(mechtol.solve(gauge), samples=n, seed=3)
    b = mechtol.monte_carlo(mechtol.solve(correlated(problems)), samples=n, seed=4)
    for k in range(len(a.std)):
        se = a.std[k] * math.sqrt(2.0 / (n - 1))            # two estimated sigmas
        assert abs(a.std[k] - b.std[k]) < 4 * se


def test_contributions_by_offset_and_by_level(gauge, capsys, problems):
    assert main(["sensitivity", str(problems / "force_gauge_process.toml"), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    share = record["contribution"]["F"]
    by = record["contribution_by_process"]["F"]
    offsets = ["overetch_wafer", "overetch_die", "overetch_within_h", "overetch_within_L"]
    assert by["offsets"]["overetch"] == pytest.approx(sum(share[n] for n in offsets), rel=1e-12)
    assert by["levels"]["within"] == pytest.approx(share["overetch_within_h"] + share["overetch_within_L"], rel=1e-12)
    assert by["levels"]["wafer"] == pytest.approx(share["overetch_wafer"], rel=1e-12)
    assert sum(by["offsets"].values()) + sum(by["dimensions"].values()) == pytest.approx(1.0, rel=1e-9)
    assert main(["sensitivity", str(problems / "force_gauge_process.toml")]) == 0
    assert "percent variance by shared process offset, by level" in capsys.readouterr().out


@pytest.mark.parametrize("entry, message", [
    ('{ levels = { wafer = 0.01, chip = 0.01 }, applies = { h = -2 } }', "unknown level 'chip'"),
    ('{ sigma = 0.01, applies = { q = -2 } }', "'q' is not a declared parameter"),
    ('{ sigma = 0.01, applies = { h = 0 } }', "the coefficient of h is 0"),
    ('{ applies = { h = -2 } }', "gives its sigma"),
    ('{ sigma = 0.01, levels = { die = 0.01 }, applies = { h = -2 } }', "gives its sigma"),
    ('{ sigma = 0.01 }', "applies names the dimensions"),
    ('{ sigma = -0.01, applies = { h = -2 } }', "sigma"),
])
def test_a_bad_offset_is_refused_where_it_is(problems, entry, message):
    text = (problems / "force_gauge_process.toml").read_text()
    start = text.index("overetch = {")
    end = text.index("\n", start)
    with pytest.raises(ProblemError, match=message) as err:
        mechtol.loads(text[:start] + "overetch = " + entry + text[end:])
    assert "[process] overetch" in str(err.value)


def test_an_offset_name_that_clashes_is_refused():
    m = mechtol.Model("clash")
    m.parameter("h", 3.0, sigma=0.03)
    m.parameter("etch_die", 1.0)
    with pytest.raises(ProblemError, match="already a parameter"):
        m.process("etch", levels={"die": 0.01}, applies={"h": -2})
    # named apart, the same offset is taken: w = 2 h, h's own sigma 0.03 and the etch's 2 x 0.01, so
    # sigma_w = 2 sqrt(0.03^2 + 0.02^2)
    sol = mechtol.solve(mechtol.loads('[parameters]\nh = { nominal = 3.0, sigma = 0.03 }\n'
                                      '[process]\netch = { sigma = 0.01, applies = { h = -2 } }\n'
                                      '[outputs]\nw = "2*h"\n'))
    assert sol.outputs["w"] == 6.0
    assert mechtol.sensitivity(sol).rss[0] == pytest.approx(2 * math.hypot(0.03, 0.02), rel=1e-12)
