"""reproduce snap (issue 41) and `mechtol sweep` of a problem with a [path] table."""

from __future__ import annotations

import json

import pytest

from mechtol.cli import main
from mechtol.reproduce.snap import snap_study


@pytest.fixture(scope="module")
def study():
    return snap_study(samples=12, seed=5)


def test_study_reports_paths_quantities_and_yield(study):
    p = study["path"]
    assert p["bistable"] and [e["kind"] for e in p["bifurcations"]] == ["bifurcation", "bifurcation"]
    # the snap at the kink where the beams buckle: the first bifurcation's force (the followed path's maximum)
    assert p["F_snap"] == p["F_bif"] and p["d_snap"] == p["d_bif"]
    assert p["F_min"] < 0 < p["d_stable2"]
    y = study["yield"]
    assert y["traced"] + y["untraced"] == 12
    assert set(y["first_order"]) == {"bistable", "in_spec"}
    # the followed stretches join up in the input (displacement control never goes back)
    ends = [(b["d"][0], b["d"][-1]) for b in study["followed"]]
    assert all(a[1] <= b[0] for a, b in zip(ends, ends[1:]))


def test_readme_and_figure(study, tmp_path):
    from mechtol.reproduce.snap import TARGETS
    files = TARGETS[0].write(study, tmp_path / "snap")
    names = sorted(f.name for f in files)
    assert names == ["README.md", "path.png", "summary.json"]
    text = (tmp_path / "snap" / "README.md").read_text()
    assert f"{study['path']['F_snap']:.7g}" in text


def test_sweep_command_traces_the_path(capsys):
    assert main(["sweep", "problems/bistable_chevron.toml", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert set(record["path"]) >= {"F_snap", "d_snap", "F_min", "d_min", "d_stable2", "bifurcations", "bistable"}
    assert record["units"] == {"input": "um", "force": "uN"}
    assert record["path"]["method"]["d_stable2"] == "implicit function"


def test_sweep_refuses_band_options_on_a_path(capsys):
    assert main(["sweep", "problems/bistable_chevron.toml", "--output", "F"]) != 0
    assert "does not apply" in capsys.readouterr().err
