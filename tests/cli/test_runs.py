"""Interrupted and concurrent runs, and determinism across processes (real subprocesses)."""

import json
import signal
import subprocess
import sys
import time

import pytest

MECHTOL = [sys.executable, "-m", "mechtol"]


def test_two_runs_into_one_results_folder(tmp_path):
    out = tmp_path / "results"
    runs = [subprocess.Popen([*MECHTOL, "reproduce", *targets, "--out", str(out), "--quiet"])
            for targets in (["appendix-a", "table3.3"], ["fig3.1", "table5.1"])]
    assert [r.wait(timeout=300) for r in runs] == [0, 0]
    for target in ("appendix-a", "table3.3", "fig3.1", "table5.1"):
        json.loads((out / target / "summary.json").read_text())       # complete
        assert (out / target / "README.md").stat().st_size > 0
    assert not list(out.rglob("*.tmp"))


def test_an_interrupted_run_leaves_complete_files_or_none(tmp_path):
    out = tmp_path / "results"
    run = subprocess.Popen([*MECHTOL, "reproduce", "all", "--out", str(out), "--quiet"], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(out.glob("*/summary.json")):
        time.sleep(0.05)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode in (130, 0)          # 0 only if it happened to finish first
    for summary in out.glob("*/summary.json"):
        json.loads(summary.read_text())        # every summary present is complete
    assert not list(out.rglob("*.tmp")) and not list(out.rglob(".*.tmp"))
    if run.returncode == 130:
        assert b"interrupted" in err and b"Traceback" not in err


@pytest.mark.parametrize("problem", ["fourbar_fig41.toml", "force_gauge.toml"])
def test_the_same_seed_gives_identical_summaries_across_processes(problems, problem):
    def mc():
        out = subprocess.run([*MECHTOL, "analyze", str(problems / problem), "--method", "mc", "--samples", "30000",
                              "--seed", "17", "--json"], capture_output=True, text=True, check=True).stdout
        return json.loads(out)["mc"]
    assert json.dumps(mc(), sort_keys=True) == json.dumps(mc(), sort_keys=True)
