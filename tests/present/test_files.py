"""Results are written atomically: complete or absent, never half-written."""

import json

import pytest

from mechtol.errors import OutputError
from mechtol.present.files import write_json, write_text


def test_write_json_roundtrip(tmp_path):
    path = write_json(tmp_path / "a" / "summary.json", {"x": [1.0, 2.0]})
    assert json.loads(path.read_text()) == {"x": [1.0, 2.0]}


def test_nan_is_refused_and_nothing_is_left(tmp_path):
    target = tmp_path / "summary.json"
    write_json(target, {"ok": 1})
    with pytest.raises(ValueError, match="not JSON compliant: nan"):
        write_json(target, {"x": float("nan")})
    assert json.loads(target.read_text()) == {"ok": 1}        # the old file stands
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]   # no temp file left


def test_interrupted_write_leaves_the_old_file(tmp_path, monkeypatch):
    target = write_text(tmp_path / "README.md", "old")

    class Interrupt(BaseException):
        pass

    def boom(*args):
        raise Interrupt

    monkeypatch.setattr("os.replace", boom)
    with pytest.raises(Interrupt):
        write_text(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["README.md"]


def test_a_report_that_fails_half_way_leaves_the_previous_one(tmp_path, problems, monkeypatch):
    # issue 38: a failed or interrupted report left summary.json without its page, which looks like a
    # result. Its files are staged and moved into --out together.
    from mechtol.cli import main, report
    from mechtol.errors import MechtolError

    out = tmp_path / "report"
    (out / "mine.txt").parent.mkdir()
    (out / "mine.txt").write_text("the user's own file")
    args = ["report", str(problems / "slider_crank.toml"), "--out", str(out), "--format", "html", "--samples", "500",
            "--quiet"]
    assert main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"summary.json", "report.html", "mine.txt"} <= set(before)

    def broken(*a, **k):
        raise MechtolError("the page could not be drawn")

    monkeypatch.setattr(report, "_page", broken)
    assert main([*args[:-2], "1000", "--quiet"]) == 2              # a different run, failing after its summary
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "_page", interrupted)
    assert main([*args[:-2], "1000", "--quiet"]) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_a_reproduction_is_written_whole_or_not_at_all(tmp_path):
    from mechtol.reproduce.target import Target

    def figures(result):
        raise KeyboardInterrupt                  # as a Ctrl-C while the figure is drawn

    target = Target("demo", "a demo", lambda: {"x": 1.0}, lambda result, pngs: "# demo\n", figures)
    with pytest.raises(KeyboardInterrupt):
        target.write(target.compute(), tmp_path / "demo")
    assert not (tmp_path / "demo").exists() and not list(tmp_path.iterdir())
    whole = Target("demo", "a demo", lambda: {"x": 1.0}, lambda result, pngs: "# demo\n")
    files = whole.write(whole.compute(), tmp_path / "demo")
    assert sorted(p.name for p in files) == ["README.md", "summary.json"] and all(p.is_file() for p in files)
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]


def test_a_device_is_written_into_never_replaced(tmp_path):
    # issue 38: --out onto a character device said "wrote" and, as root, replaced the device with a
    # regular file. A device of its own in tmp_path (making one needs root), never the system's
    import os
    import stat

    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    null = tmp_path / "null"
    os.mknod(null, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    assert write_text(null, "x" * 1000) == null
    assert stat.S_ISCHR(null.stat().st_mode) and not list(tmp_path.glob(".*.tmp"))
    (tmp_path / "folder").mkdir()
    with pytest.raises(OutputError, match="it is a folder"):
        write_text(tmp_path / "folder", "x")
