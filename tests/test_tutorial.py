"""docs/tutorial.md, run as the site's build runs it: its files written, its commands run, its figure checked.

The page is executed when the site is built (MyST-NB): what it shows is what its cells printed then. Here
its cells run again, in-process (mechtol's main in place of the page's ``sh``, which runs the same
command through the interpreter), so a command that stops working, or a file that no longer loads,
fails the suite even where the site is built without execution.
"""

import re
import shlex
import tomllib
from pathlib import Path

import numpy as np

import mechtol
from mechtol.cli import main

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def _cells():
    """(tags, source) of every code cell, in order."""
    out = []
    for m in re.finditer(r"```\{code-cell\} ipython3\n(.*?)```", TUTORIAL.read_text(), re.S):
        body = m.group(1)
        tags = re.match(r":tags: \[([^\]]*)\]\n\n?", body)
        if tags:
            body = body[tags.end():]
        out.append(({t.strip() for t in tags.group(1).split(",")} if tags else set(), body))
    return out


def test_tutorial_runs_as_the_site_runs_it(tmp_path, monkeypatch, capsys, figures):
    monkeypatch.chdir(tmp_path)
    ran, drawn = [], []

    def sh(command, show=None):
        argv = shlex.split(command)
        assert argv[0] == "mechtol"
        code = main(argv[1:])
        out = capsys.readouterr().out
        assert code == 0, (command, out)
        ran.append(command)

    def figure(path, width=720):
        assert (tmp_path / path).stat().st_size > 0
        drawn.append(path)

    for tags, source in _cells():
        if "remove-cell" in tags:                   # the page's own set-up (its working folder)
            continue
        if source.startswith("%%writefile"):
            first, text = source.split("\n", 1)
            args = first.split()[1:]
            mode = "a" if args[0] == "-a" else "w"
            with open(tmp_path / args[-1], mode) as fh:
                fh.write(text)
            continue
        exec(compile(source, "tutorial", "exec"), {"sh": sh, "figure": figure, "mechtol": mechtol})
    assert len(ran) == 8 and drawn == ["band.png", "crank_rocker.png"]
    assert (tmp_path / "report" / "report.html").exists()
    # the band the tutorial draws is the crank-rocker's error band (read back from the figure)
    (band_figure,) = [fig for fig, path in figures if path.name == "band.png"]
    band = mechtol.error_band(mechtol.sweep(mechtol.load(tmp_path / "crank_rocker.toml")))
    line = band_figure.axes[0].lines[0]
    assert np.allclose(line.get_xdata(), band.values) and np.allclose(line.get_ydata(), band.normal_error, rtol=1e-12)
    # and the mechanism it draws from its joints is the drawing: at theta2 = 45 deg every joint where the
    # file puts it (1e-9 cm: a solve from the drawing's own guesses), every joint and link named
    (mechanism_figure,) = [fig for fig, path in figures if path.name == "crank_rocker.png"]
    from mechtol.present.drawing import joint_positions

    drawn_at = {n: j["at"] for n, j in tomllib.loads((tmp_path / "crank_rocker_joints.toml").read_text())["joints"].items()}
    solved = joint_positions(mechtol.solve(mechtol.load(tmp_path / "crank_rocker_joints.toml")))
    assert all(np.allclose(solved[n], xy, atol=1e-9) for n, xy in drawn_at.items())
    names = {t.get_text() for t in mechanism_figure.axes[0].texts}
    assert set(drawn_at) | {"crank", "coupler", "rocker"} <= names


def test_the_page_shows_every_file_and_command_it_runs():
    # nothing runs that the reader does not see: the only hidden cell is the working folder's set-up, the
    # files are written by visible cells, and each command's cell shows the command (sh prints it)
    cells = _cells()
    hidden = [src for tags, src in cells if "remove-cell" in tags]
    assert len(hidden) == 1 and "workdir()" in hidden[0]
    for tags, source in cells:
        if "remove-input" in tags:
            assert re.fullmatch(r'(sh\("mechtol [^"]+"(, show=(\d+|\(\d+, \d+\)))?\)\n?)+(figure\("[\w.]+"\)\n?)?', source), source
