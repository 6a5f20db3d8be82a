"""docs/tutorial.md, run as its reader would: its file written, its commands run, its outputs checked."""

import re
import shlex
from pathlib import Path

import numpy as np

import mechtol
from mechtol.cli import main

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def _blocks():
    """(language, text) of every fenced block, in order."""
    return [(m.group(1), m.group(2)) for m in re.finditer(r"```(\w+)\n(.*?)```", TUTORIAL.read_text(), re.S)]


def _normal(line: str) -> str:
    return " ".join(line.split())


def _check_excerpt(k, shown, printed):
    """``shown``: runs of lines separated by "..."; each run must be consecutive lines of ``printed``, the
    runs in order; without a leading (trailing) "..." the first (last) run is where the output starts
    (ends)."""
    while printed and printed[-1] == "":
        printed = printed[:-1]
    runs, run = [], []
    for line in shown:
        if line == "...":
            runs.append(run)
            run = []
        else:
            run.append(line)
    runs.append(run)
    at = 0
    for i, run in enumerate(runs):
        if not run:
            continue
        starts = [j for j in range(at, len(printed) - len(run) + 1) if printed[j:j + len(run)] == run]
        assert starts, f"block {k}: not printed by the command in this order: {run}"
        j = starts[0]
        if i == 0:
            assert j == 0, f"block {k}: starts inside the output without a '...' line: {run[0]!r}"
        at = j + len(run)
    if runs[-1]:
        assert at == len(printed), f"block {k}: ends before the output does, without a '...' line"


def test_excerpt_check_can_fail():
    printed = ["a", "b", "c", "d"]
    _check_excerpt(0, ["a", "b", "...", "d"], printed)
    for shown in (["b", "c", "...", "d"], ["a", "c"], ["...", "c", "b"], ["a", "b", "c"]):
        try:
            _check_excerpt(0, shown, printed)
        except AssertionError:
            continue
        raise AssertionError(f"{shown} passed")


def test_tutorial_runs_and_shows_what_mechtol_prints(tmp_path, monkeypatch, capsys, figures):
    monkeypatch.chdir(tmp_path)
    blocks = _blocks()
    ran, last = 0, None
    for k, (lang, text) in enumerate(blocks):
        if lang == "toml":
            name = text.splitlines()[0].lstrip("# ").replace("append to ", "")
            mode = "a" if text.startswith("# append to") else "w"
            with open(tmp_path / name, mode) as fh:
                fh.write(("\n" if mode == "a" else "") + text)
        elif lang == "sh":
            for line in text.strip().splitlines():
                argv = shlex.split(line)
                assert argv[0] == "mechtol"
                code = main(argv[1:] + ["--quiet"] if argv[1] in ("sweep", "report", "analyze") else argv[1:])
                out = capsys.readouterr().out
                assert code == 0, (line, out)
                last = [_normal(v) for v in out.splitlines()]
                ran += 1
        elif lang == "text":
            # what the tutorial shows is what mechtol printed for the command before it, line for line and in
            # order; a line "..." stands for lines left out (the block starts at the output's first line,
            # and ends at its last, unless it starts or ends with "...")
            _check_excerpt(k, [_normal(v) for v in text.strip("\n").splitlines()], last)
        elif lang == "python":
            exec(compile(text, "tutorial", "exec"), {})
    assert ran == 7
    assert (tmp_path / "band.png").stat().st_size > 0 and (tmp_path / "report" / "report.html").exists()
    # the band the tutorial draws is the crank-rocker's error band (read back from the figure)
    (band_figure,) = [fig for fig, path in figures if path.name == "band.png"]
    band = mechtol.error_band(mechtol.sweep(mechtol.load(tmp_path / "crank_rocker.toml")))
    line = band_figure.axes[0].lines[0]
    assert np.allclose(line.get_xdata(), band.values) and np.allclose(line.get_ydata(), band.normal_error, rtol=1e-12)
