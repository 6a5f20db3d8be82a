"""Results are written atomically: complete or absent, never half-written."""

import json

import pytest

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
