"""The compiled batch path, streaming Monte Carlo, Dask, progress, interruption."""

import json
import logging

import numpy as np
import pytest

import mechtol
from mechtol.analysis.montecarlo import BLOCK, STACK, monte_carlo, sample
from mechtol.solver import batch as batch_module
from mechtol.solver.batch import BatchSolver, Reference


@pytest.fixture
def fourbar(fig41):
    return fig41


def test_the_vectorised_step_equals_the_interpreted_one(fourbar, tmp_path, monkeypatch):
    # the step vectorised across samples (libmvec's sin and cos, a few ULP from libm's) against CasADi's
    # interpreter: round-off apart, 1e-12 relative (the check row's residuals are round-off themselves)
    monkeypatch.setenv("MECHTOL_CACHE_DIR", str(tmp_path))
    if batch_module.compiler() is None:
        pytest.skip("no C compiler on this machine")
    c, ref = fourbar.compiled, mechtol.solve(fourbar)
    X = sample(fourbar, 3 * BLOCK + 5, seed=1)
    R = Reference.of(ref)
    U0 = np.asfortranarray(R.predict(X))
    vector = BatchSolver(c)
    U1, y1, h1 = vector(X, R.q, U0, U0, R.U, R.scale, R.sense)
    assert vector._vector_step, "the vectorised path was not taken"
    assert len(list(tmp_path.glob("*_simd_*.so"))) == 1 and len(list(tmp_path.glob("*_simd_*.sha256"))) == 1
    monkeypatch.setenv("MECHTOL_COMPILE", "0")
    U2, y2, h2 = BatchSolver(c)(X, R.q, U0, U0, R.U, R.scale, R.sense)
    assert U1 == pytest.approx(U2, rel=1e-12, abs=0) and y1 == pytest.approx(y2, rel=1e-12, abs=0)
    assert np.array_equal(h1[3], h2[3]) and np.isfinite(h1[2]).all()
    monkeypatch.delenv("MECHTOL_COMPILE")
    # a column's numbers do not depend on the other columns of its call, nor on where it sits in it
    part = BatchSolver(c)(X[:, 7:20], R.q, U0[:, 7:20], U0[:, 7:20], R.U, R.scale, R.sense)
    assert np.array_equal(part[0], U1[:, 7:20]) and np.array_equal(part[1], y1[:, 7:20])


def test_the_scalar_compiled_step_is_the_interpreted_one(fourbar, tmp_path, monkeypatch):
    # where no vectorised code can be had, CasADi's own C (one column per call) serves: bit for bit
    # the interpreter's (-ffp-contract=off, libm's functions)
    monkeypatch.setenv("MECHTOL_CACHE_DIR", str(tmp_path))
    if batch_module.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setattr(batch_module.VectorStep, "build", classmethod(lambda cls, step, threads: None))
    c, ref = fourbar.compiled, mechtol.solve(fourbar)
    X = sample(fourbar, 3 * BLOCK, seed=1)
    R = Reference.of(ref)
    U0 = np.asfortranarray(R.predict(X))
    compiled = BatchSolver(c)
    U1, y1, h1 = compiled(X, R.q, U0, U0, R.U, R.scale, R.sense)
    assert compiled._library, "the compiled path was not taken"
    monkeypatch.setenv("MECHTOL_COMPILE", "0")
    U2, y2, h2 = BatchSolver(c)(X, R.q, U0, U0, R.U, R.scale, R.sense)
    assert np.array_equal(U1, U2) and np.array_equal(y1, y2) and np.array_equal(h1, h2)


def test_no_compiler_falls_back_with_one_notice(fourbar, monkeypatch, caplog):
    from mechtol.solver import kernels

    monkeypatch.setenv("MECHTOL_COMPILE", "0")
    monkeypatch.setattr(kernels, "_NOTICE", [])
    with caplog.at_level(logging.WARNING, logger="mechtol.solver.kernels"):
        a = monte_carlo(fourbar, samples=2 * BLOCK, seed=2)
        b = monte_carlo(fourbar, samples=2 * BLOCK, seed=2)
    notices = [r for r in caplog.records if "no C compiler" in r.getMessage()]
    assert len(notices) == 1 and "\n" not in notices[0].getMessage()
    assert np.array_equal(a.mean, b.mean)


def test_same_seed_same_summary(fourbar):
    a = monte_carlo(fourbar, samples=2 * BLOCK + 100, seed=9, levels=(1, 2, 3))
    b = monte_carlo(fourbar, samples=2 * BLOCK + 100, seed=9, levels=(1, 2, 3))
    for field in ("mean", "std", "covariance"):
        assert np.array_equal(getattr(a, field), getattr(b, field))
    assert a.inside == b.inside and a.failed == b.failed
    assert all(np.array_equal(a.histograms[k][1], b.histograms[k][1]) for k in a.histograms)


def test_streaming_statistics_match_the_samples(fourbar):
    mc = monte_carlo(fourbar, samples=3 * BLOCK + 5, seed=4, keep_samples=True)
    assert np.allclose(mc.mean, mc.values.mean(axis=0), rtol=1e-13)
    assert np.allclose(mc.covariance, np.cov(mc.values, rowvar=False), rtol=1e-10)
    for k, name in enumerate(mc.output_names):
        edges, counts = mc.histograms[name]
        assert np.array_equal(counts, np.histogram(mc.values[:, k], bins=edges)[0])


def test_progress_is_reported(fourbar):
    # after each batch of STACK blocks (stacked into the same solver calls)
    calls = []
    total = (STACK + 1) * BLOCK + 7
    monte_carlo(fourbar, samples=total, seed=1, progress=lambda d, t, f: calls.append((d, t, f)))
    assert [d for d, _, _ in calls] == [STACK * BLOCK, total]
    assert all(t == total for _, t, _ in calls)


def test_dask_gives_the_local_numbers(fourbar):
    pytest.importorskip("dask.distributed")
    ref = mechtol.solve(fourbar)
    local = monte_carlo(fourbar, samples=5 * BLOCK, seed=11, reference=ref, levels=(3.0,))
    dask = monte_carlo(fourbar, samples=5 * BLOCK, seed=11, reference=ref, levels=(3.0,), backend="dask")
    # a LocalCluster of 2 worker processes; the blocks are merged in order: identical numbers
    assert np.array_equal(local.mean, dask.mean) and np.array_equal(local.covariance, dask.covariance)
    assert local.inside == dask.inside and local.failed == dask.failed


def test_interrupt_leaves_no_half_written_file(problems, tmp_path, monkeypatch, capsys):
    import mechtol.analysis.comparison as comparison_module
    from mechtol.cli import main

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(comparison_module, "monte_carlo", interrupted)
    code = main(["report", str(problems / "fourbar_fig41.toml"), "--out", str(tmp_path / "r")])
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "r").exists() or not list((tmp_path / "r").iterdir())


def test_analyze_accepts_the_backend_options(capsys, problems):
    from mechtol.cli import main
    args = ["analyze", str(problems / "linear_stack.toml"), "--method", "mc", "--samples", "5000", "--json"]
    assert main([*args, "--backend", "local"]) == 0
    local = json.loads(capsys.readouterr().out)["mc"]
    assert main(args) == 0
    default = json.loads(capsys.readouterr().out)["mc"]
    # --backend local is the default: the same samples, the same numbers, to the bit
    assert local["samples"] == 5000 and local["mean"] == default["mean"] and local["std"] == default["std"]


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="glibc's mallopt")
def test_the_command_keeps_freed_memory_in_its_heap():
    # the pad that spares a Monte Carlo after its pilot ~700,000 page faults (benchmarks/run.py
    # times the sweep command with and without the pilot); glibc accepts the request
    from mechtol import cli

    assert cli._keep_freed_memory() is True


def test_an_unreachable_scheduler_is_an_error_before_any_work(capsys, problems, monkeypatch):
    # it was an internal error (OSError), and with --method all a skipped method after the rest
    pytest.importorskip("dask.distributed")
    from mechtol.cli import main
    from mechtol.solver import dask_backend

    monkeypatch.setattr(dask_backend, "CONNECT_TIMEOUT", 1)
    code = main(["analyze", str(problems / "fourbar_fig41.toml"), "--backend", "dask", "--scheduler",
                 "tcp://127.0.0.1:9", "--samples", "100", "--method", "all"])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and "cannot connect to the Dask scheduler at 'tcp://127.0.0.1:9'" in err
