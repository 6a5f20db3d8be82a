"""Robustness, round 2 (issue 20): no number from a non-finite evaluation, no raw warnings, resource
limits stated before they are hit. Each case is one the issue reports, tried as a user would."""

import logging
import math
import re
import warnings

import numpy as np
import pytest
from scipy import special

import mechtol
from mechtol.cli import _common, main
from mechtol.cli import solve as cli_solve
from mechtol.errors import MechtolError, NonFiniteError, ResourceError


def _edited(problems, tmp_path, name, old, new):
    text = (problems / name).read_text()
    edited, n = re.subn(re.escape(old), new, text, count=1)
    if n != 1:                      # the shipped file changed: the case must be rewritten, not skipped
        raise AssertionError(f"{old!r} not in {name}")
    path = tmp_path / name
    path.write_text(edited)
    return path


def _one_clear_line(capfd, code):
    out, err = capfd.readouterr()   # file-descriptor level: CasADi's C++ prints would show here
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("mechtol: error: "), err
    for raw in ("Warning", "WARNING", "Traceback", ".py:"):       # numpy's, CasADi's, a source path
        assert raw not in err, err
    return err


@pytest.mark.parametrize("command", [["solve"], ["analyze", "--samples", "500"], ["sensitivity"]])
def test_nan_output_is_an_error_not_zero_variation(problems, tmp_path, capfd, command):
    # issue 20: x = sqrt(-1) printed "worst case 0, rss sigma 0" and exited 0
    path = _edited(problems, tmp_path, "slider_crank.toml", 'x      = { expr = "x"', 'x      = { expr = "sqrt(-1)"')
    err = _one_clear_line(capfd, main([*command[:1], str(path), *command[1:]]))
    assert "output x (nan) is not finite at theta2 = 60 deg" in err


@pytest.mark.parametrize("old, new", [
    ("E     = { nominal = 162000,", "E     = { nominal = 1e308,"),    # a parameter
    ("d = { value = 20,", "d = { value = 1e308,"),                     # an input: every number was "-"
])
def test_huge_value_is_an_error(problems, tmp_path, capfd, old, new):
    path = _edited(problems, tmp_path, "force_gauge.toml", old, new)
    err = _one_clear_line(capfd, main(["analyze", str(path), "--samples", "500"]))
    assert "output F" in err and "not finite" in err


def test_overflowing_power_names_the_position(problems, tmp_path, capfd):
    # phi ** 10 ** 10 is 0 (honestly) where phi < 1 rad and overflows where phi > 1 rad
    path = _edited(problems, tmp_path, "rssr.toml", 'phi = { expr = "phi"', 'phi = { expr = "phi**10**10"')
    err = _one_clear_line(capfd, main(["sweep", str(path)]))
    assert re.search(r"output phi \(inf\) is not finite at theta = \d+ deg", err)


def test_huge_value_in_a_compliant_model_prints_no_casadi_warning(problems, tmp_path, capfd):
    # issue 20: refused, but after CasADi's "WARNING(... Inf detected ...)" and a numpy warning
    path = _edited(problems, tmp_path, "parallel_compliant.toml", "L2 = { nominal = 200,", "L2 = { nominal = 1e308,")
    _one_clear_line(capfd, main(["solve", str(path)]))


def test_caught_warnings_go_to_the_debug_log(problems, capfd, caplog, monkeypatch):
    # a warning raised anywhere under a command is not printed as Python prints it: it is a debug line
    def run(args):
        warnings.warn("overflow encountered in multiply", RuntimeWarning)
        return 0
    monkeypatch.setattr(cli_solve, "run", run)
    with caplog.at_level(logging.DEBUG, logger="mechtol"):
        assert main(["--debug", "solve", str(problems / "slider_crank.toml")]) == 0
    assert "RuntimeWarning" not in capfd.readouterr().err
    assert "RuntimeWarning: overflow encountered in multiply" in caplog.text


def test_the_api_raises_mechtols_own_error(problems):
    text = (problems / "slider_crank.toml").read_text().replace('{ expr = "x"', '{ expr = "sqrt(-1)"', 1)
    with pytest.raises(NonFiniteError, match="output x") as err:
        mechtol.solve(mechtol.loads(text))
    assert isinstance(err.value, MechtolError)


def test_a_non_finite_output_in_a_batch_is_a_failed_sample(problems):
    # sqrt(x - 79.6) exists for the samples whose slider lies beyond 79.6 mm (the nominal is
    # 79.616, sigma 0.034): the others are failures, counted, and no NaN reaches the statistics
    text = (problems / "slider_crank.toml").read_text().replace(
        'theta3 = { expr = "theta3", unit = "deg" }', 'root = "sqrt(x - 79.6)"', 1)
    sol = mechtol.solve(mechtol.loads(text))
    mc = mechtol.monte_carlo(sol, samples=4000, seed=3)
    failed = sum(mc.failed.values())
    # the share that fails is P(x < 79.6) = Phi((79.6 - x0) / sigma_x), x nearly linear over its
    # tolerances (the DLM's sigma_x): within 4 binomial standard errors, and 0.01 for the curvature
    s = mechtol.sensitivity(sol)
    k = s.output_names.index("x")
    p = float(special.ndtr((79.6 - sol.outputs["x"]) / s.rss[k]))
    assert 0.25 < p < 0.4
    assert abs(failed / mc.samples - p) < 4 * math.sqrt(p * (1 - p) / mc.samples) + 0.01, (failed, p)
    assert mc.solved + failed == mc.samples
    assert np.all(np.isfinite(mc.mean)) and np.all(np.isfinite(mc.std))


def test_a_sweep_that_cannot_fit_is_refused_with_the_estimate(problems):
    text = (problems / "fourbar_fig41.toml").read_text().replace("sweep = [0, 360, 100]", "sweep = [0, 360, 1000000000000]")
    with pytest.raises(ResourceError, match=r"would need about [\d,.]+ GiB.*at most about [\d,]+"):
        mechtol.sweep(mechtol.loads(text))


def test_a_long_monte_carlo_is_refused_unless_asked(problems, capfd, monkeypatch):
    # the limits made tiny so that a pilot of the real code path decides, in a second
    monkeypatch.setattr(_common, "PILOT_FROM", 1000)
    monkeypatch.setattr(_common, "MAX_SECONDS", 1e-6)
    path = str(problems / "slider_crank.toml")
    err = _one_clear_line(capfd, main(["analyze", path, "--samples", "2000"]))
    assert "2,000 Monte Carlo samples would take about" in err and "--yes" in err
    assert main(["analyze", path, "--samples", "2000", "--yes"]) == 0


def test_the_time_left_reads_as_a_duration():
    # each unit from its own threshold up, the number in that unit (600 s is 10 minutes, not 600)
    cases = {59: "59 s", 60: "1.0 minutes", 600: "10.0 minutes", 5400: "1.5 hours", 7200: "2.0 hours",
             3 * 86400: "3.0 days", 1e7: "115.7 days"}
    assert {s: _common._duration(s) for s in cases} == cases


SINGULAR_AT_NOMINAL = """
[problem]
name = "dh/dU = 2x = 0 exactly at the nominal"

[parameters]
p = { nominal = 0.0, tol = 0.1 }

[unknowns]
x = { guess = 0 }

[equations]
c = "x**2 - p"

[outputs]
x = { expr = "x" }
"""


def test_a_batch_about_an_exact_toggle_is_a_singular_error():
    # x**2 = p solved at p = 0 from x = 0: the residual is 0, dh/dU exactly 0; numpy's solve
    # raised a raw LinAlgError from the batch's linear prediction
    model = mechtol.loads(SINGULAR_AT_NOMINAL)
    reference = mechtol.solve(model)
    with pytest.raises(mechtol.SingularError, match="singular at the reference.*unknowns involved: x"):
        mechtol.solver.batch.solve_many(reference, np.zeros((1, 3)))


@pytest.mark.parametrize("argv, fragment", [
    (["sweep", "slider_crank_motion.toml", "--output", "v", "--sigma", "inf"], "--sigma inf: the sigma level must be a finite"),
    (["sweep", "slider_crank_motion.toml", "--output", "v", "--sigma", "nan"], "--sigma nan"),
    (["sweep", "slider_crank_motion.toml", "--output", "v", "--sigma", "0"], "--sigma 0"),
    (["fit", "data/fig41_links.csv", "--limits", "zz=1,2"], "--limits zz: "),
], ids=["sigma-inf", "sigma-nan", "sigma-0", "limits-of-no-column"])
def test_an_option_out_of_its_range_is_one_line_naming_it(problems, capfd, argv, fragment):
    # issue 38: --sigma inf was an internal error (min() of an empty sequence); --limits for a column
    # the file lacks was ignored with exit 0
    argv = [str(problems / a) if a.endswith((".toml", ".csv")) else a for a in argv]
    err = _one_clear_line(capfd, main(argv))
    assert fragment in err, err


def test_an_import_name_that_is_not_utf8_is_one_line(tmp_path, capfd):
    # issue 38: a --name of bytes that are not UTF-8 (the shell passes them as surrogates) was an
    # internal UnicodeEncodeError when the file was written
    source = tmp_path / "fourbar.pyslvs"
    source.write_text("M[J[R, P[0.0, 0.0], L[ground, L1]], J[R, P[10, 0], L[L1, L2]], J[R, P[35, 30], L[L2, L3]], "
                      "J[R, P[50, 0], L[ground, L3]]]", encoding="utf-8")
    err = _one_clear_line(capfd, main(["import", "pyslvs", str(source), "--input", "0,1", "--name", "a\udcffb",
                                       "--out", str(tmp_path / "f.toml")]))
    assert "--name: not UTF-8 text" in err and not (tmp_path / "f.toml").exists()
