"""Mechanisms as drawn (issue 26): joints in, loops derived; Pyslvs and PMKS imported.

References apart from the derivation: the vector-loop problem files of the same mechanisms (the same
DLM sensitivities to the same dimensions, by the name map their headers state), Pyslvs' published
foot position of Jansen's linkage, and a six-bar solved by circle intersections in the test.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mechtol
from mechtol.cli import main
from mechtol.errors import ProblemError
from mechtol.model.imports import parse_pmks, parse_pyslvs, problem_tables
from mechtol.model.iso2768 import iso2768
from mechtol.model.problem import problem_text

sys.path.insert(0, str(Path(__file__).resolve().parent / "data"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from pyslvs_examples import EXAMPLES  # noqa: E402
from reference_kinematics import circle_intersection, read_pyslvs, rigid_point  # noqa: E402

DATA = Path(__file__).resolve().parent / "data"

FOURBAR_NAMES = dict(r1="ground_O2_O4", r2="link2_O2_A", r3="coupler_A_B", r4="rocker_O4_B", r5="ground_O2_O6",
                     r6="crank_O6_C", r7="link7_C_D", r8="link2_O2_D", a3="coupler_P_x", b3="coupler_P_y")
SLIDER_NAMES = dict(r2="crank_O2_A", r3="coupler_A_B", e="ground_S_offset")


@pytest.mark.parametrize("loops, joints, names, at", [
    ("fourbar_fig41.toml", "fourbar_fig41_joints.toml", FOURBAR_NAMES, {"theta6": [120, 0, 250]}),
    ("slider_crank.toml", "slider_crank_joints.toml", SLIDER_NAMES, {"theta2": [60, 150, 290]}),
])
def test_the_joint_form_gives_the_vector_loop_forms_sensitivities(problems, loops, joints, names, at):
    a, b = mechtol.load(problems / loops), mechtol.load(problems / joints)
    (name, values), = at.items()
    point = a.point or ("x",)
    for v in values:
        sa = mechtol.sensitivity(mechtol.solve(a, at={name: v}))
        sb = mechtol.sensitivity(mechtol.solve(b, at={name: v}))
        for out in point:
            other = out if out in sb.output_names else {"x": "x"}[out]
            for k, n in names.items():
                # the same mechanism dimensioned the same way: equal to round-off (1e-10)
                assert sb.of(other)[n] == pytest.approx(sa.of(out)[k], abs=1e-10), (v, out, k)
    # and the same stack-ups over the declared tolerances
    assert mechtol.sensitivity(mechtol.solve(b)).rss[:len(point)] == pytest.approx(
        mechtol.sensitivity(mechtol.solve(a)).rss[:len(point)], rel=1e-10)


def test_the_derived_loops_count(problems):
    d = mechtol.load(problems / "fourbar_fig41_joints.toml").derivation
    assert d.mobility == 1 and len(d.loops) == 7 - 6 + 1
    assert d.point == "P" and len(d.dimensions) == 12


JANSEN = EXAMPLES["Jansen's linkage (Single)"]


def test_pyslvs_jansen_reaches_the_published_foot(tmp_path):
    # Pyslvs' README and test/test_core.py: joint 7 at (-43.170055, -91.753226) for input (0, 1) = 0 deg
    source = tmp_path / "jansen.txt"
    source.write_text(JANSEN[0])
    out = tmp_path / "jansen.toml"
    assert main(["import", "pyslvs", str(source), "--input", "0,1", "--out", str(out), "--quiet"]) == 0
    model = mechtol.load(out)
    foot = mechtol.solve(model, at={"input1": 0.0}).outputs
    # Pyslvs prints six decimals
    assert (foot["J7.x"], foot["J7.y"]) == pytest.approx((-43.170055, -91.753226), abs=5e-7)
    assert model.point == ("J7.x", "J7.y") and model.derivation.mobility == 1


def test_problems_jansen_runs_through_analyze_and_sweep(problems, capsys):
    import json

    path = str(problems / "jansen.toml")
    assert main(["analyze", path, "--samples", "2000", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mc"]["solved"] == 2000
    assert main(["sweep", path, "--samples", "2000", "--check-positions", "3", "--seed", "2", "--json"]) == 0
    band = json.loads(capsys.readouterr().out)
    check = band["mc_check"]
    dlm = [band["max_normal_error"][band["values"].index(v)] for v in check["values"]]
    # the foot's band checked by Monte Carlo: 2000 samples, 4 standard errors of an estimated sigma
    for linear, mc, se in zip(dlm, check["max_normal_error"], check["standard_error"]):
        assert abs(mc - linear) < 4 * se
    assert max(band["max_normal_error"]) > 0.5




def test_a_watt_six_bar_against_circle_intersections():
    # Pyslvs' "Watt I": a four-bar J0-J1-J3-J6 (L1, the ternary L2 and L5) and a second loop through
    # J2 (on L2), J4 and J5 (on L5); solved here by circle intersections, branch by continuity
    # (the drawing read by the tests' own reader, tests/model/reference_kinematics.py, not the importer's)
    expr, inputs = EXAMPLES["Watt I"]
    model = mechtol.loads(problem_text(problem_tables(parse_pyslvs(expr), inputs, name="Watt I")))
    P = {f"J{k}": np.array(j.at) for k, j in enumerate(read_pyslvs(expr))}
    crank = np.linalg.norm(P["J1"] - P["J0"])
    drawn = math.degrees(math.atan2(*(P["J1"] - P["J0"])[::-1]))
    values = drawn + np.linspace(0, 350, 36)
    cycle = mechtol.sweep(model, "input1", values)
    near = dict(P)
    for k, v in enumerate(values):
        t = math.radians(v)
        j1 = P["J0"] + crank * np.array([math.cos(t), math.sin(t)])
        j3 = circle_intersection(j1, np.linalg.norm(P["J3"] - P["J1"]), P["J6"], np.linalg.norm(P["J3"] - P["J6"]), near["J3"])
        j2 = rigid_point(j1, j3, P["J1"], P["J3"], P["J2"])
        j5 = rigid_point(P["J6"], j3, P["J6"], P["J3"], P["J5"])
        j4 = circle_intersection(j2, np.linalg.norm(P["J4"] - P["J2"]), j5, np.linalg.norm(P["J4"] - P["J5"]), near["J4"])
        near.update(J3=j3, J4=j4)
        s = cycle.solution(k).outputs
        for name, p in (("J3", j3), ("J2", j2), ("J5", j5), ("J4", j4)):
            # Newton to a scaled residual of 1e-9 on lengths of about 100: 1e-8 apart at most
            assert (s[f"{name}.x"], s[f"{name}.y"]) == pytest.approx(tuple(p), abs=1e-8), (v, name)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_every_pyslvs_example_imports_and_assembles(name):
    # the README's table: each example of Pyslvs' example.py imports and assembles at its drawing
    expr, inputs = EXAMPLES[name]
    model = mechtol.loads(problem_text(problem_tables(parse_pyslvs(expr), inputs, name=name)))
    assert model.derivation.mobility == len(inputs)
    # at its drawing every joint is where the expression puts it (read by the tests' own reader), to
    # Newton's scaled residual of 1e-9 on lengths of up to a few hundred: 5e-7; the positions away
    # from the drawing: tests/model/test_import_positions.py
    sol = mechtol.solve(model)
    for k, joint in enumerate(read_pyslvs(expr)):
        if f"J{k}.x" in sol.outputs:
            assert (sol.outputs[f"J{k}.x"], sol.outputs[f"J{k}.y"]) == pytest.approx(joint.at, abs=5e-7), k


@pytest.mark.parametrize("name", ["crankNslider", "slider_crank1", "QuickReturn", "4bar1"])
def test_pmks_examples_import_and_sweep(tmp_path, name):
    out = tmp_path / f"{name}.toml"
    assert main(["import", "pmks", str(DATA / "pmks" / f"{name}.txt"), "--out", str(out), "--quiet",
                 "--tolerance", "m"]) == 0
    model = mechtol.load(out)
    assert model.derivation.mobility == 1
    band = mechtol.error_band(mechtol.sweep(model, "input1"))
    assert np.all(np.isfinite(band.normal_error)) and band.normal_error.max() > 0


def test_pmks_reads_its_driver_and_tracer():
    entries, driver, _ = parse_pmks((DATA / "pmks" / "slider_crank1.txt").read_text())
    assert driver == 0 and entries[3].kind == "P" and entries[3].links == ("follower", "ground")
    entries, driver, _ = parse_pmks((DATA / "pmks" / "QuickReturn.txt").read_text())
    assert entries[1].kind == "RP" and entries[3].links == ("coupler",)       # the tracer is a point


BASE = """
[problem]
name = "{name}"
[joints]
{joints}
[inputs]
{inputs}
"""


def _loads(joints, inputs="theta = { drives = [\"O\", \"A\"] }"):
    return mechtol.loads(BASE.format(name="t", joints=joints, inputs=inputs), source="drawn.toml")


def test_a_structure_is_refused():
    # a triangle of links: 3 (3 - 1) - 2 x 3 = 0
    with pytest.raises(ProblemError, match=r"drawn.toml: \[joints\]: a structure: mobility .* = 0"):
        _loads('O = { at = [0, 0], links = ["ground", "a"] }\nA = { at = [1, 0], links = ["a", "b"] }\n'
               'B = { at = [0, 1], links = ["b", "ground"] }', inputs="")


def test_an_under_driven_linkage_is_refused():
    # a five-bar (mobility 2) with one driver
    with pytest.raises(ProblemError, match=r"\[inputs\]: under-driven: mobility 2 .* with 1 driver"):
        _loads('O = { at = [0, 0], links = ["ground", "a"] }\nA = { at = [0, 1], links = ["a", "b"] }\n'
               'B = { at = [1, 2], links = ["b", "c"] }\nC = { at = [2, 1], links = ["c", "d"] }\n'
               'D = { at = [2, 0], links = ["d", "ground"] }')


@pytest.mark.parametrize("joints, message", [
    ('O = { at = [0, 0], links = ["ground", "a"] }\nA = { at = [0, 1], links = ["a", "a"] }', "joins a link twice"),
    ('O = { at = [0, 0], links = ["ground", "a"] }\nA = { at = [0, 1], links = ["a", "b"] }',
     "link b is held by one joint only"),
    ('O = { at = [0, 0], links = ["ground", "a"], type = "Q" }', "unknown joint type 'Q'"),
    ('O = { at = [0, 0], links = ["ground", "a"], type = "P" }', "needs angle"),
    ('O = { at = [0], links = ["ground", "a"] }', r"at = \[x, y\]"),
])
def test_bad_joints_are_located(joints, message):
    with pytest.raises(ProblemError, match=message):
        _loads(joints)


def test_a_singular_drawing_is_refused():
    # a four-bar drawn at a toggle (coupler and rocker in line): mobility 1, but dh/dU is singular there
    joints = ('O = { at = [0, 0], links = ["ground", "a"] }\nA = { at = [0, 1], links = ["a", "b"] }\n'
              'B = { at = [2, 1], links = ["b", "c"] }\nC = { at = [4, 1], links = ["c", "ground"] }')
    with pytest.raises(ProblemError, match=r"singular at the drawn configuration: dh/dU has rank 2 of 3.*phi_b, phi_c"):
        _loads(joints, inputs='theta = { drives = ["O", "A"] }')


def test_iso_2768_general_tolerances():
    # ISO 2768-1, table 1 (linear, +- mm) and table 3 (angular, by the shorter leg)
    assert [iso2768("m", x) for x in (2, 5, 20, 100, 300, 800, 1500, 3000)] == [0.1, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0]
    assert [iso2768("f", 20), iso2768("c", 20), iso2768("v", 20)] == [0.1, 0.5, 1.0]
    assert iso2768("m", 2.0, unit="cm") == pytest.approx(0.02)          # 20 mm: +-0.2 mm
    assert [iso2768("m", leg, angle=True) * 60 for leg in (5, 30, 100, 300, 600)] == pytest.approx([60, 30, 20, 10, 5])
    with pytest.raises(ProblemError, match="gives no tolerance"):
        iso2768("v", 2.0)


def test_loops_prints_and_writes_the_vector_loop_form(problems, tmp_path, capsys):
    out = tmp_path / "derived.toml"
    assert main(["loops", str(problems / "slider_crank_joints.toml"), "--write", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "mobility 1" in text and "L = J - P + 1 = 4 - 4 + 1 = 1" in text and "ground_S_offset" in text
    derived, drawn = mechtol.load(out), mechtol.load(problems / "slider_crank_joints.toml")
    assert "[joints]" not in out.read_text() and "[[loop]]" in out.read_text()
    assert mechtol.solve(derived, at={"theta2": 200}).outputs == pytest.approx(
        mechtol.solve(drawn, at={"theta2": 200}).outputs, abs=1e-12)


def test_ten_thousand_joints_derive_in_linear_time_and_the_solve_refuses_up_front(tmp_path, capfd):
    # issue 38: `mechtol loops` grew faster than quadratically (2 s at 100 joints, 25 s at 400, no answer
    # at 10,000: a search of every edge per link); a chain of 3,334 dyads, 10,003 joints: the loops are
    # derived (one per dyad, mobility 1) in linear time (a second or two here; benchmarks time it), and
    # the solve, whose linear algebra is dense, refuses in one line with the size it takes
    n = 3334
    lines = ['[problem]', 'name = "a chain of dyads"', 'length_unit = "mm"', 'tolerance = 0.1', '[joints]',
             'G0 = { at = [0, 0], links = ["ground", "R0"] }']
    for i in range(1, n + 1):
        lines += [f'A{i} = {{ at = [{10.0 * i - 5}, 5.0], links = ["R{i - 1}", "L{i}"] }}',
                  f'B{i} = {{ at = [{10.0 * i + 2}, 8.0], links = ["L{i}", "R{i}"] }}',
                  f'G{i} = {{ at = [{10.0 * i}, 0.0], links = ["R{i}", "ground"] }}']
    lines += ['[inputs]', 'theta = { drives = ["G0", "A1"] }']
    path = tmp_path / "chain.toml"
    path.write_text("\n".join(lines) + "\n")
    model = mechtol.load(path, compile=False)
    assert len(model.derivation.joints) == 3 * n + 1 and model.derivation.mobility == 1
    assert len(model.derivation.loops) == n and len(model.unknowns) == 2 * n + 1
    assert main(["loops", str(path)]) == 0
    capfd.readouterr()
    assert main(["solve", str(path)]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "6,669 unknowns (from the drawing's 10,003 joints)" in err
    assert "takes at most 2,000 unknowns" in err
