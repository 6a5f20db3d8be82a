"""The command line, in-process (``main(argv)``), against the CLI contract."""

import json
import math
import sys

import numpy as np
import pytest

import mechtol
from mechtol.cli import main
from mechtol.present.render import fmt
from mechtol.reproduce import thesis
from references import slider_crank, slider_crank_x


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_sensitivity_json_schema(capsys, problems):
    # the done-means: the Appendix A matrix in the contract's schema
    code, out, err = run(capsys, "sensitivity", str(problems / "fourbar_fig41.toml"),
                         "--at", "theta6=120", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)            # one JSON object on stdout and nothing else
    assert set(data) == {"problem", "at", "unknowns", "outputs", "sensitivity", "worst_case", "rss",
                         "covariance", "contribution"}
    assert data["at"] == {"theta6": 120.0}     # the declared unit, as given
    assert set(data["outputs"]) == {"P.x", "P.y"}
    for i, row in enumerate(thesis.APPENDIX_A_ROWS):
        for j, col in enumerate(thesis.APPENDIX_A_COLUMNS):
            # thesis Appendix A, published to 3 decimals
            assert abs(data["sensitivity"][row][col] - thesis.APPENDIX_A_S[i][j]) <= 0.0005
    assert data["worst_case"]["P.x"] == pytest.approx(0.1005, abs=5e-5)
    assert data["covariance"]["names"] == ["P.x", "P.y"]
    cov = data["covariance"]["matrix"]
    assert cov[0][0] == pytest.approx(data["rss"]["P.x"] ** 2)
    assert cov[0][1] == cov[1][0]
    assert set(data["contribution"]["P.x"]) == {"r1", "r2", "r3", "r4"}   # only toleranced ones
    assert sum(data["contribution"]["P.y"].values()) == pytest.approx(1.0)


def test_solve_json(capsys, problems):
    code, out, _ = run(capsys, "solve", str(problems / "slider_crank.toml"), "--json")
    data = json.loads(out)
    assert code == 0 and set(data) == {"problem", "at", "unknowns", "outputs"}
    assert data["at"] == {"theta2": 60.0}
    # the offset slider-crank at the declared 60 deg (r2 20, r3 70, e 10 mm), closed form
    x, theta3, _, _ = slider_crank(20.0, 70.0, 10.0, math.radians(60.0))
    assert data["outputs"] == pytest.approx({"x": x, "theta3": theta3}, rel=1e-10)
    assert data["unknowns"] == pytest.approx({"x": x, "theta3": theta3}, rel=1e-10)


def test_at_is_in_declared_units(capsys, problems):
    _, out, _ = run(capsys, "solve", str(problems / "slider_crank.toml"), "--at", "theta2=90", "--json")
    # theta2 = 90 deg: x = sqrt(r3^2 - (e - r2)^2) = sqrt(70^2 - 10^2)
    assert json.loads(out)["outputs"]["x"] == pytest.approx((70**2 - 10**2) ** 0.5, abs=1e-9)


def test_human_tables(capsys, problems):
    code, out, _ = run(capsys, "sensitivity", str(problems / "fourbar_fig41.toml"), "--at", "theta6=120")
    assert code == 0
    for fragment in ("at theta6 = 120 deg", "lengths in cm", "theta2", "81.36445", "worst case",
                     "percent variance contribution", "exact"):
        assert fragment in out


def test_bad_file_one_line_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[parameters]\nr1 = { nominal = 1, tol = -1 }\n')
    code, out, err = run(capsys, "solve", str(bad))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"mechtol: error: {bad}: [parameters] r1: tol must be positive")


def test_debug_shows_the_traceback(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[parameters]\nr1 = { nominal = 1, tol = -1 }\n')
    code, _, err = run(capsys, "--debug", "solve", str(bad))
    assert code == 2 and "Traceback" in err


def test_failed_solve_names_the_file(capsys, problems, tmp_path):
    text = (problems / "slider_crank.toml").read_text().replace("nominal = 70.0", "nominal = 5.0")
    short = tmp_path / "short_coupler.toml"
    short.write_text(text)
    code, out, err = run(capsys, "solve", str(short))
    assert code == 2 and out == ""
    assert err.startswith(f"mechtol: error: {short}: the nominal solve did not converge")


@pytest.mark.parametrize("at, fragment", [
    ("thet2=100", "did you mean 'theta2'"),
    ("theta2", "write NAME=VALUE"),
    ("theta2=abc", "not a number"),
    ("theta2=nan", "finite"),
])
def test_bad_at(capsys, problems, at, fragment):
    code, _, err = run(capsys, "solve", str(problems / "slider_crank.toml"), "--at", at)
    assert code == 2 and fragment in err and err.count("\n") == 1


def test_missing_file(capsys, tmp_path):
    code, _, err = run(capsys, "solve", str(tmp_path / "nope.toml"))
    assert code == 2 and "cannot read the problem file" in err


def test_reproduce_appendix_a(capsys, tmp_path):
    code, out, err = run(capsys, "reproduce", "appendix-a", "--out", str(tmp_path))
    assert code == 0
    folder = tmp_path / "appendix-a"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["rows"] == ["P.x", "P.y"]
    assert summary["columns"] == list(thesis.APPENDIX_A_COLUMNS)
    assert summary["thesis_S"] == [list(r) for r in thesis.APPENDIX_A_S]
    assert summary["max_abs_diff"] <= thesis.APPENDIX_A_ROUNDING    # thesis Appendix A
    assert (folder / "fig_a1.png").stat().st_size > 10_000
    readme = (folder / "README.md").read_text()
    assert "fig_a1.png" in readme and "-0.641" in readme
    assert not list(tmp_path.rglob("*.tmp"))


def test_reproduce_records_its_platform(capsys, tmp_path):
    # the versions are read back independently, from the imported modules themselves
    import casadi
    import matplotlib
    import numpy
    import scipy

    code, _, err = run(capsys, "reproduce", "appendix-a", "--out", str(tmp_path))
    assert code == 0 and "environment.json" in err
    env = json.loads((tmp_path / "environment.json").read_text())
    assert env["versions"] == {"mechtol": mechtol.__version__, "casadi": casadi.__version__,
                               "numpy": numpy.__version__, "scipy": scipy.__version__,
                               "matplotlib": matplotlib.__version__}
    assert env["python"] == "%d.%d.%d" % sys.version_info[:3]
    assert env["blas"]["numpy"] is None or env["blas"]["numpy"]["version"]


def test_reproduce_unknown_target(capsys, tmp_path):
    code, _, err = run(capsys, "reproduce", "fig9.9", "--out", str(tmp_path))
    assert code == 2 and "unknown reproduce target fig9.9" in err and "appendix-a" in err


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for command in ("solve", "sensitivity", "reproduce"):
        assert command in out


@pytest.mark.parametrize("argv", [["--quiet", "reproduce", "appendix-a"], ["reproduce", "appendix-a", "--quiet"]])
def test_global_flags_before_or_after_the_command(capsys, tmp_path, argv):
    code, out, err = run(capsys, *argv, "--out", str(tmp_path))
    assert code == 0 and err == "" and out == ""


def test_analyze_json_schema(capsys, problems):
    code, out, err = run(capsys, "analyze", str(problems / "fourbar_fig41.toml"), "--at", "theta6=120",
                         "--samples", "5000", "--seed", "4", "--json")
    assert code == 0
    data = json.loads(out)
    # issue 3: the foundation's keys plus every method's
    for key in ("sensitivity", "worst_case", "rss", "covariance", "contribution", "vertex", "optimize",
                "ellipse", "mc", "timing_s"):
        assert key in data
    assert set(data["vertex"]) == {"P.x", "P.y"} and len(data["vertex"]["P.x"]) == 2
    assert set(data["optimize"]) >= {"max_magnitude", "deviation", "status"}
    assert data["optimize"]["status"] == "Solve_Succeeded"
    assert set(data["ellipse"]) >= {"sigma1", "sigma2", "theta_R_deg"}
    mc = data["mc"]
    assert mc["samples"] == 5000 and mc["failed"] == {"not_converged": 0, "branch_jump": 0, "no_assembly": 0}
    frac, lo, hi = mc["inside"]["3"]
    # the 3-sigma yield of a bivariate normal, chi2(9, 2 dof) = 1 - exp(-4.5), within the seeded
    # 95 % interval of 5000 samples
    assert lo <= 1 - math.exp(-4.5) <= hi
    assert set(data["timing_s"]) == {"dlm", "vertex", "optimize", "mc"}


def test_analyze_one_method(capsys, problems):
    code, out, _ = run(capsys, "analyze", str(problems / "slider_crank.toml"), "--method", "vertex", "--json")
    data = json.loads(out)
    assert code == 0 and data["mc"] is None and data["optimize"] is None and data["vertex"] is not None
    assert data["ellipse"] is None          # no vector output: no point
    # the vertices' range of x: the 8 corners of r2 +-0.05, r3 +-0.1, e +-0.05 through the closed form
    corners = [slider_crank_x(20.0 + a, 70.0 + b, 10.0 + c, math.radians(60.0))
               for a in (-0.05, 0.05) for b in (-0.1, 0.1) for c in (-0.05, 0.05)]
    x0 = slider_crank_x(20.0, 70.0, 10.0, math.radians(60.0))
    assert data["vertex"]["x"] == pytest.approx([min(corners) - x0, max(corners) - x0], rel=1e-9)


def test_analyze_human(capsys, problems):
    code, out, _ = run(capsys, "analyze", str(problems / "fourbar_fig41.toml"), "--samples", "2000")
    assert code == 0
    for fragment in ("vertex min", "optimisation (IPOPT", "sigma1", "inside the 3-sigma contour", "time:"):
        assert fragment in out


def test_sweep_json_and_plot(capsys, problems, tmp_path, figures):
    png = tmp_path / "band.png"
    code, out, _ = run(capsys, "sweep", str(problems / "fourbar_fig41.toml"), "--samples", "2000",
                       "--check-positions", "2", "--plot", str(png), "--json")
    data = json.loads(out)
    assert code == 0 and len(data["values"]) == 100 and len(data["max_normal_error"]) == 100
    assert len(data["mc_check"]["values"]) == 2 and png.stat().st_size > 10_000
    # the figure draws the record's numbers: the band's line is the 3-sigma normal error at each position
    # and the Monte Carlo points are the check's (read back from the figure's artists, not its file size)
    ((fig, path),) = figures
    assert path == png
    ax = fig.axes[0]
    line = ax.lines[0]
    assert np.array_equal(line.get_xdata(), data["values"])
    assert np.allclose(line.get_ydata(), data["max_normal_error"], rtol=1e-12, atol=0)
    points = [c for c in ax.containers if hasattr(c, "lines") and c.lines[0] is not None]
    x, y = points[0].lines[0].get_data()
    assert np.allclose(x, data["mc_check"]["values"]) and np.allclose(y, data["mc_check"]["max_normal_error"])


def test_sweep_needs_a_point(capsys, problems):
    # said before anything is swept (the stack has no sweep either: the point is the first fault)
    code, _, err = run(capsys, "sweep", str(problems / "linear_stack.toml"))
    assert code == 2 and "no vector output (a point)" in err


def test_report(capsys, problems, tmp_path):
    code, _, _ = run(capsys, "report", str(problems / "fourbar_fig41.toml"), "--out", str(tmp_path),
                     "--samples", "2000")
    assert code == 0
    page = (tmp_path / "report.md").read_text()
    for fragment in ("## Worst case", "## Statistics", "vertex min", "Optimisation (IPOPT", "Monte Carlo",
                     "comparison.png"):
        assert fragment in page
    assert (tmp_path / "comparison.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "summary.json").read_text())["optimize"]["status"] == "Solve_Succeeded"


@pytest.mark.parametrize("argv, pick", [
    (["solve"], lambda d: fmt(d["outputs"]["P.x"], 8)),
    (["sensitivity"], lambda d: fmt(d["worst_case"]["P.x"], 5)),
    (["analyze", "--samples", "1000"], lambda d: fmt(d["rss"]["P.y"], 5)),
    (["sweep", "--samples", "500", "--check-positions", "2"], lambda d: fmt(d["mc_check"]["max_normal_error"][1], 5)),
    (["allocate"], lambda d: fmt(d["cost"], 6)),
])
def test_every_command_prints_the_numbers_of_its_record(capsys, problems, argv, pick):
    # the text of a command is rendered from its JSON record: the same numbers, both ways
    problem = str(problems / "fourbar_fig41.toml")
    code, out, err = run(capsys, argv[0], problem, *argv[1:], "--json")
    assert code == 0, err
    code, text, err = run(capsys, argv[0], problem, *argv[1:])
    assert code == 0, err
    assert pick(json.loads(out)) in text and text.startswith("Four-bar")


# hostile arguments, tried as a user would (each was an internal error or a silent choice)

def test_a_negative_seed_is_a_usage_error(capsys, problems):
    with pytest.raises(SystemExit) as exit_:
        main(["analyze", str(problems / "fourbar_fig41.toml"), "--seed", "-1"])
    assert exit_.value.code == 2 and "a seed is 0 or more, got -1" in capsys.readouterr().err


def test_the_api_refuses_a_negative_seed_in_its_own_words(fig41):
    solution = mechtol.solve(fig41)
    with pytest.raises(mechtol.ArgumentError, match="a seed is an integer 0 or more"):
        mechtol.monte_carlo(solution, samples=100, seed=-1)


def test_an_input_given_twice_is_refused(capsys, problems):
    code, _, err = run(capsys, "solve", str(problems / "fourbar_fig41.toml"), "--at", "theta6=120",
                       "--at", "theta6=130")
    assert code == 2 and "--at theta6 is given twice (120 and 130)" in err


def test_a_problem_with_nothing_to_compute(capsys, tmp_path):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    for command in ("solve", "sensitivity", "analyze"):
        code, _, err = run(capsys, command, str(empty))
        assert code == 2 and "declares no [outputs] and no [unknowns]" in err, err


def test_a_problem_without_outputs_solves_but_is_not_analysed(capsys, tmp_path):
    path = tmp_path / "no_outputs.toml"
    path.write_text('[parameters]\np = { nominal = 4.0, tol = 0.1 }\n[unknowns]\nx = 1.0\n'
                    '[equations]\nc = "x**2 - p"\n')
    code, out, _ = run(capsys, "solve", str(path))
    assert code == 0 and "x" in out
    code, _, err = run(capsys, "sensitivity", str(path))
    assert code == 2 and "no [outputs]: there is nothing to analyse (mechtol solve shows the unknowns)" in err


def test_an_output_that_cannot_be_written_is_a_clear_error(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    code, _, err = run(capsys, "reproduce", "appendix-a", "--out", str(blocker / "results"))
    assert code == 2 and err.startswith("mechtol: error: cannot write ") and "internal error" not in err
    assert not list(tmp_path.rglob("*.tmp"))


def test_allocate_takes_tol_as_the_other_commands(capsys, problems):
    # issue 30 named allocate among the commands with --tol; its parser never added it. The declared
    # tolerances are what the "scaled" baseline scales: r2 at 0.02 moves it, as the library says
    problem = problems / "slider_crank.toml"
    code, out, err = run(capsys, "allocate", str(problem), "--tol", "r2=0.02", "--json")
    assert code == 0, err
    model = mechtol.load(problem).with_tolerances({"r2": 0.02}, keep_ratio=True)
    expected = mechtol.allocate(model).baselines["scaled"]
    got = json.loads(out)["baselines"]["scaled"]
    assert got["factor"] == pytest.approx(expected.factor, rel=1e-12)
    assert got["tolerances"]["r2"] == pytest.approx(0.02 * got["factor"], rel=1e-12)
