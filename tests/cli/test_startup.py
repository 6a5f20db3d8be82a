"""What a command imports before its first sample (issue 43, item 4: start-up)."""

import subprocess
import sys

import pytest

from mechtol.cli import COMMANDS, _wanted

#: each takes a tenth to a third of a second to import, and none is needed by these commands' usual run
HEAVY = ("scipy.optimize", "scipy.integrate", "scipy.stats", "scipy.sparse", "scipy.special", "matplotlib")


def test_the_parser_imports_only_the_command_it_runs():
    # the ten other subcommands' analyses were imported by every run (a third of a second)
    assert _wanted(["sweep", "problems/x.toml", "--samples", "10"]) == ("sweep",)
    assert _wanted(["--quiet", "--debug", "analyze", "p.toml"]) == ("analyze",)
    assert _wanted(["--version"]) == ()
    assert _wanted(["--help"]) == COMMANDS and _wanted([]) == COMMANDS      # the help lists them all
    assert _wanted(["analyse", "p.toml"]) == COMMANDS                       # argparse names the choices
    assert _wanted(None) == COMMANDS


@pytest.mark.parametrize("command", ["solve", "sensitivity", "analyze", "sweep"])
def test_a_command_does_not_import_what_its_run_does_not_use(command):
    # scipy.optimize (brentq, minimize_scalar) and scipy.integrate (FORM's orthant quadrature) are imported
    # where they are called: at the top of five modules they cost every command a quarter of a second
    code = (f"import sys, mechtol.cli\nmechtol.cli._commands(({command!r},))\n"
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == ""


def test_version_answers_without_importing_the_analyses():
    code = ("import sys\nfrom mechtol.cli import main\ntry:\n    main(['--version'])\nexcept SystemExit:\n    pass\n"
            "print(' '.join(m for m in ('casadi', 'numpy', 'scipy') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.startswith("mechtol ") and run.stdout.splitlines()[-1] == ""


@pytest.mark.parametrize("method", ["dlm", "rss", "vertex", "optimize", "mc", "all"])
def test_a_normal_problem_s_analysis_runs_without_scipy_special(problems, tmp_path, method):
    # scipy.special's import is 0.3 s (its array-API layer): a Monte Carlo of normal parameters needs only
    # Phi^-1(0.975) for Wilson's interval and the contour's chi-square at 1 or 2 dof, which mechtol has
    # without it; imported at the top of 17 modules it was every command's largest single cost
    code = ("import sys\nfrom mechtol.cli import main\n"
            f"rc = main(['analyze', {str(problems / 'fourbar_fig41.toml')!r}, '--at', 'theta6=120', '--method', "
            f"{method!r}, '--samples', '2000', '--quiet', '--json'])\n"
            f"print(rc, ' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert run.stdout.splitlines()[-1].strip() == "0"
