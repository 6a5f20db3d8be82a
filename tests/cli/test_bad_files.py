"""The bad-file corpus (tests/cli/bad_problems/): every fault ends in one clear line and exit status 2."""

from pathlib import Path

import pytest

from mechtol.cli import main

CORPUS = Path(__file__).resolve().parent / "bad_problems"
FILES = sorted(CORPUS.glob("*.toml"))


def expectations(path, key):
    return [line.split(":", 1)[1].strip() for line in path.read_text().splitlines()
            if line.startswith(f"# {key}:")]


@pytest.mark.parametrize("path", [p for p in FILES if expectations(p, "expect")], ids=lambda p: p.stem)
def test_bad_file(capsys, path):
    code = main(["solve", str(path)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1, err                      # one line
    assert "Traceback" not in err
    assert err.startswith(f"mechtol: error: {path}"), err  # it names the file
    for fragment in expectations(path, "expect"):
        assert fragment in err, (fragment, err)


@pytest.mark.parametrize("path", [p for p in FILES if expectations(p, "warn")], ids=lambda p: p.stem)
def test_warning_file(capsys, caplog, path):
    code = main(["solve", str(path)])
    _, err = capsys.readouterr()
    assert code == 0
    for fragment in expectations(path, "warn"):      # stderr, or pytest's capture of the log
        assert fragment in err + caplog.text


def test_debug_shows_the_traceback(capsys):
    code = main(["--debug", "solve", str(CORPUS / "negative_tolerance.toml")])
    assert code == 2 and "Traceback" in capsys.readouterr().err


def test_the_corpus_covers_every_fault():
    assert len(FILES) >= 48
    # issue 20: every table the later rounds added has its faults here
    expected = "\n".join(line for p in FILES for line in p.read_text().splitlines() if line.startswith("# expect:"))
    for table in ("[clearances]", "[features]", "[design]", "[model_form]", "[outputs]", "not finite",
                  "cannot close", "rotations"):
        assert table in expected, table
