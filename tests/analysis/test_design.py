"""Design for precision (issue 18): the nominal dimensions optimised over the whole cycle."""

import dataclasses
import json

import numpy as np
import pytest

import mechtol
from conftest import PROBLEMS
from mechtol.analysis.design import _NLP, DesignSpec, design, with_nominals, write_nominals
from mechtol.cli import main
from mechtol.errors import ProblemError


@pytest.fixture(scope="module")
def fourbar(problems):
    return mechtol.load(problems / "fourbar_fig41_design.toml")


def test_nlp_objective_is_the_band(fourbar):
    # the NLP's symbolic DLM (S = C - D B^-1 A, the path's normal from G_q - D B^-1 H_q) at today's
    # design and today's solved positions is the band of mechtol.analysis.bands (Figure 4.4), another path
    spec = fourbar.design_spec
    today = mechtol.sweep(fourbar, "theta6")
    band = mechtol.error_band(today, n=3.0)
    c = fourbar.compiled
    ref = {"det": [1.0] * len(today.values), "path": []}
    nlp = _NLP(fourbar, dataclasses.replace(spec, at=(), within=None), "theta6", ("P.x", "P.y"),
               [today.q[k] for k in range(len(today.values))], [], ref)
    d0 = np.array([fourbar.parameters[n].nominal for n in spec.variables])
    errors = np.array(nlp.errors(d0, *[today.U[k] for k in range(len(today.values))])).ravel()
    np.testing.assert_allclose(errors, band.normal_error, rtol=1e-10)
    assert c.names.parameters  # compiled


def test_design_cli_json(capsys, problems, tmp_path):
    out = tmp_path / "new.toml"
    code = main(["design", str(problems / "fourbar_fig41_design.toml"), "--json", "--samples", "4000",
                 "--write", str(out), "--quiet"])
    data = json.loads(capsys.readouterr()[0])["design"]
    assert code == 0 and data["status"] == "Solve_Succeeded"
    # lower, by the nonlinear equations too, and every constraint met on the solved mechanism
    assert data["objective"]["after"] < 0.9 * data["objective"]["before"]
    assert data["verification"]["max_normal_error"] == pytest.approx(data["objective"]["after"], rel=1e-8)
    assert data["constraints"]["path"]["met"] and data["constraints"]["toggle"]["met"]
    assert data["constraints"]["path"]["max_deviation"] <= 0.05 + 1e-8
    assert max(abs(z) for z in data["verification"]["mc_check"]["z"]) < 4
    for name, v in data["variables"].items():
        assert v["bounds"][0] - 1e-9 <= v["after"] <= v["bounds"][1] + 1e-9
    # the written file: the new nominals, everything else as it was
    new = mechtol.load(out)
    for name, v in data["variables"].items():
        assert new.parameters[name].nominal == pytest.approx(v["after"], rel=1e-9)
    assert new.parameters["r1"].tol == 0.03 and "# The Figure 4.1 four-bar" in out.read_text()
    band = mechtol.error_band(mechtol.sweep(new, "theta6"))
    assert band.normal_error.max() == pytest.approx(data["verification"]["max_normal_error"], rel=1e-6)


def test_write_nominals_keeps_the_file():
    text = '# a comment\n[parameters]\na = 1.0   # bare\nb = { nominal = 2.0, tol = 0.1 }\n[inputs]\na = 3\n'
    out = write_nominals(text, {"a": 1.5, "b": 2.25})
    assert out == '# a comment\n[parameters]\na = 1.5   # bare\nb = { nominal = 2.25, tol = 0.1 }\n[inputs]\na = 3\n'
    with pytest.raises(ProblemError, match="cannot find"):
        write_nominals(text, {"c": 1.0})


def test_with_nominals_keeps_the_spread(fourbar):
    new = with_nominals(fourbar, {"r1": 2.5})
    assert new.parameters["r1"].nominal == 2.5 and new.parameters["r1"].sigma == fourbar.parameters["r1"].sigma
    assert fourbar.parameters["r1"].nominal == 2.2735


BASE = (PROBLEMS / "fourbar_fig41.toml").read_text()


@pytest.mark.parametrize("table, message", [
    ('[design]\nvariables = { r1 = [3.0, 4.0] }', "must hold its nominal"),
    ('[design]\nvariables = { r1 = [2.0, 3.0] }\npoint = "Q"', "'Q' must name a planar vector output"),
    ('[design]\nvariables = { r1 = [2.0, 3.0] }\nover = "r2"', "must name an input that declares a sweep"),
    ('[design]\nvariables = { rx = [1.0, 4.0] }', "not a declared parameter"),
    ('[design]\nvariables = { r1 = [2.0] }', "write \\[lo, hi\\]"),
    ('[design]\nvariables = { r1 = [2.0, 3.0] }\nwithin = 0.1', "needs the positions"),
    ('[design]\nvariables = { r1 = [2.0, 3.0] }\nobjective = "min_error"', "unknown design objective"),
    ('[design]\nvariables = { r1 = [2.0, 3.0] }\nshape = 1', "unknown key 'shape'"),
])
def test_bad_design_tables(table, message):
    # every fault of the table is found when the file loads (issue 20), before any solve
    with pytest.raises(ProblemError, match=message):
        mechtol.loads(BASE + table)


def test_design_checks_a_spec_given_in_python():
    model = mechtol.loads(BASE)
    with pytest.raises(ProblemError, match="must name a planar vector output"):
        design(model, DesignSpec({"r1": (2.0, 3.0)}, point="theta2"), starts=1, samples=100)
    with pytest.raises(mechtol.ArgumentError, match="unknown design objective"):
        design(model, DesignSpec({"r1": (2.0, 3.0)}, objective="least"), starts=1, samples=100)
