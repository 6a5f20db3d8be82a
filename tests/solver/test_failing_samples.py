"""Samples that fail to assemble, classified in the batch; positions stacked in the same calls.

The reference is the one-way clutch of problems/clutch.toml, whose assembly boundary and
pressure angle are known in closed form: it assembles exactly where a + 2 e < c, and then
phi = acos((a + e) / (c - e)). Along the straight line from the nominal design to a sample,
the margin c - a - 2 e is linear in s, so the boundary lies at s* = m0 / (m0 - m1).
"""

import numpy as np
import pytest

import mechtol
from mechtol.analysis.montecarlo import monte_carlo_along, sample
from mechtol.present.records import monte_carlo_record
from mechtol.solver.batch import BRACKET, NO_ASSEMBLY, Reference, batch_solver, solve_many, solve_stacked
from mechtol.solver.kernels import compiler
from mechtol.solver.newton import RTOL


@pytest.fixture(scope="module")
def clutch(problems):
    return mechtol.load(problems / "clutch.toml")


@pytest.fixture(scope="module")
def clutch_batch(clutch):
    sol = mechtol.solve(clutch)
    X = sample(clutch, 60_000, seed=1)
    return sol, X, solve_many(sol, X)


def _closed_form(model, X):
    a, e, c = (X[model.compiled.parameter_names.index(n)] for n in ("a", "e", "c"))
    margin = c - a - 2 * e
    m0 = 50.8 - 27.906 - 2 * 11.43
    with np.errstate(invalid="ignore"):
        phi = np.degrees(np.arccos((a + e) / (c - e)))
    return margin, m0 / (m0 - margin), phi


def test_every_sample_is_classified_as_the_closed_form_says(clutch, clutch_batch):
    _, X, r = clutch_batch
    margin, _, _ = _closed_form(clutch, X)
    counts = r.counts()
    assert sum(counts.values()) == X.shape[1]                   # every sample has a status
    assert counts["not_converged"] == counts["branch_jump"] == 0  # all classified, none left over
    # the clutch assembles exactly where its margin is positive: about 16 % do not (Phi(-0.99))
    cannot = margin <= 0
    assert 0.15 < cannot.mean() < 0.17
    assert np.array_equal(r.status == NO_ASSEMBLY, cannot)
    assert np.all(np.isnan(r.y[:, ~r.ok])) and np.all(np.isfinite(r.y[:, r.ok]))


def test_where_the_failed_samples_stopped(clutch, clutch_batch):
    _, X, r = clutch_batch
    _, s_star, _ = _closed_form(clutch, X)
    stuck = r.status == NO_ASSEMBLY
    # continuation closes a bracket [s_ok, s_bad] of width BRACKET about the boundary: it stops
    # before s*, mostly within BRACKET of it; the last trial can fail from close by just short of
    # the fold (where Newton's basin shrinks to nothing), so at most twice that
    gap = s_star[stuck] - r.reached[stuck]
    assert np.all(gap >= -1e-9) and np.all(gap <= 2 * BRACKET) and np.mean(gap <= BRACKET) > 0.9
    assert np.all(np.isnan(r.reached[~stuck]))


def test_assembled_samples_have_the_closed_form_angle(clutch, clutch_batch):
    _, X, r = clutch_batch
    _, _, phi = _closed_form(clutch, X)
    got = np.degrees(np.pi / 2 - r.U[clutch.compiled.unknown_names.index("theta")])
    ok = r.ok
    # solved to the scaled residual RTOL = 1e-9: the y loop equation's residual is at most RTOL
    # times its terms' size a + 2e + c (+ the theta term), and theta moves it at the rate
    # dh/dtheta = (c - e) cos(theta) = (c - e) sin(phi): the angle is known to RTOL size / that
    # (10 % for the sizes at the reference, which judge every column), large only at the edge
    a, e, c = (X[clutch.compiled.parameter_names.index(n)][ok] for n in ("a", "e", "c"))
    sin_phi, theta = np.sin(np.radians(phi[ok])), np.pi / 2 - np.radians(phi[ok])
    bound = 1.1 * np.degrees(RTOL * (a + 2 * e + c + (c - e) * sin_phi * theta) / ((c - e) * sin_phi))
    assert np.all(np.abs(got[ok] - phi[ok]) <= bound)


def test_monte_carlo_says_which_parameters_push_it_out(clutch):
    mc = mechtol.monte_carlo(mechtol.solve(clutch), samples=20_000, seed=3)
    summary = mc.no_assembly
    assert summary["samples"] == mc.failed["no_assembly"] > 0
    z = {name: p["mean_z"] for name, p in summary["parameters"].items()}
    # the margin c - a - 2e: a long hub flat and a large roller push it out, a large bore keeps it in;
    # a's tolerance dominates the margin's variance (0.0333 of 0.0342 mm), so it moves the most
    assert z["a"] > 1.0 and z["e"] > 0 and z["c"] < 0 and abs(z["a"]) > abs(z["e"]) + abs(z["c"])
    assert 0 < summary["reached"]["min"] <= summary["reached"]["mean"] <= summary["reached"]["max"] < 1
    # where they stopped lies between the nominal design (z = 0) and the sample
    for p in summary["parameters"].values():
        assert abs(p["mean_z_reached"]) < abs(p["mean_z"])
    record = monte_carlo_record(mc)
    assert record["no_assembly"]["samples"] == summary["samples"]


def test_batch_solutions_agree_with_single_solves(fig41):
    # the first pass starts from the DLM prediction and stops at RTOL: the numbers of a tight
    # single solve, to the solver tolerance (the four-bar is well conditioned: 1e-9 relative)
    model = fig41
    ref = mechtol.solve(model, at={"theta6": 120})
    X = sample(model, 200, seed=4)
    r = solve_many(ref, X)
    for k in range(0, 200, 17):
        single = mechtol.solve(model, at={"theta6": 120},
                               parameters=dict(zip(model.compiled.parameter_names, X[:, k])))
        assert r.y[:, k] == pytest.approx(single.y, rel=1e-9)


def test_stacked_positions_are_the_separate_ones(fig41):
    model = fig41
    cycle = mechtol.sweep(model, "theta6", [0, 90, 200, 300])
    X = sample(model, 3000, seed=2)
    parts = [(Reference.of(cycle.solution(k)), X) for k in range(4)]
    stacked = solve_stacked(model.compiled, parts)
    for k in range(4):
        alone = solve_many(cycle.solution(k), X)
        assert np.array_equal(stacked[k].y, alone.y) and np.array_equal(stacked[k].status, alone.status)
    # the parts' columns already side by side (Monte Carlo draws each block into its columns of the
    # batch): read in place, the same numbers as the parts copied together
    side = np.asfortranarray(np.hstack([X] * 4))
    views = [(ref, side[:, k * 3000:(k + 1) * 3000]) for k, (ref, _) in enumerate(parts)]
    in_place = solve_stacked(model.compiled, views, stacked=side)
    for a, b in zip(in_place, stacked):
        assert np.array_equal(a.y, b.y, equal_nan=True) and np.array_equal(a.status, b.status)
    with pytest.raises(mechtol.ArgumentError, match="stacked: a column-major float array"):
        solve_stacked(model.compiled, views, stacked=np.ascontiguousarray(side))


def test_monte_carlo_along_a_sweep_is_the_positions_own(fig41):
    model = fig41
    cycle = mechtol.sweep(model, "theta6", [10, 130, 250])
    runs = monte_carlo_along(cycle, samples=9000, seed=7)
    for j, run in enumerate(runs):
        # every position solves the same samples (common random numbers): the position's own run, seed 7
        alone = mechtol.monte_carlo(cycle.solution(j), samples=9000, seed=7)
        assert np.array_equal(run.mean, alone.mean) and np.array_equal(run.covariance, alone.covariance)
        assert run.inside == alone.inside


def _short_coupler():
    """A slider-crank whose coupler (29.9 +-0.3) barely reaches its slider line at 262 deg: about 17 % of
    its builds cannot assemble there (the lock-up docstring's example), none at 200 deg."""
    m = mechtol.Model("short coupler")
    m.parameter("r2", 20.0, tol=0.1)
    m.parameter("r3", 29.9, tol=0.3)
    m.parameter("e", 10.0)
    m.input("theta2", 200, unit="deg")
    m.unknown("theta3", 40, unit="deg")
    m.unknown("x", 5)
    m.loop(["r2 @ theta2", "r3 @ theta3", "-x @ 0", "-e @ 90deg"])
    m.output("x", expr="x")
    return m


def test_the_lockup_s_grid_gives_the_check_s_monte_carlo_to_the_bit():
    # the sweep command's one pass: the lock-up solves every sample at every position, and keeps the
    # statistics at the check's positions; they are monte_carlo's at each position (a separate code path:
    # its own draw, its own stacked solves), failures and retries included
    cycle = mechtol.sweep(_short_coupler(), "theta2", [200, 230, 250, 262])
    locked = mechtol.lockup(cycle, samples=12_000, seed=4, monte_carlo_at=[0, 3, 2])
    assert locked.locked > 1000                        # the check's last position fails many samples
    for k, run in zip([0, 3, 2], locked.runs):
        alone = mechtol.monte_carlo(cycle.solution(k), samples=12_000, seed=4)
        assert run.failed == alone.failed and run.recovered == alone.recovered and run.solved == alone.solved
        assert np.array_equal(run.mean, alone.mean) and np.array_equal(run.covariance, alone.covariance)
        assert run.inside == alone.inside
    assert sum(locked.runs[1].failed.values()) > 1000
    band = mechtol.error_band(cycle, outputs=["x"])
    a = mechtol.check_band(band, [0, 3, 2], samples=12_000, seed=4)
    b = mechtol.check_band(band, [0, 3, 2], samples=12_000, seed=4, runs=locked.runs)
    assert np.array_equal(a.normal_error, b.normal_error) and a.failed == b.failed
    with pytest.raises(mechtol.ArgumentError, match="runs must be the Monte Carlo at the 3 positions"):
        mechtol.check_band(band, [0, 3, 2], samples=12_000, seed=5, runs=locked.runs)
    with pytest.raises(mechtol.ArgumentError, match="monte_carlo_at"):
        mechtol.lockup(cycle, samples=100, seed=4, monte_carlo_at=[4])


def _compiled_walk(c):
    """The vectorised step of c's batch solver, which must carry the compiled walk (skipped without a compiler)."""
    if compiler() is None:
        pytest.skip("no C compiler: the numpy walk is the only one")
    vector = batch_solver(c)._vector()
    assert vector is not None and vector.walker is not None
    return vector


def _same(a, b):
    return (np.array_equal(a.U, b.U, equal_nan=True) and np.array_equal(a.y, b.y, equal_nan=True)
            and np.array_equal(a.status, b.status) and np.array_equal(a.reached, b.reached, equal_nan=True)
            and a.retried == b.retried)


def test_the_compiled_walk_is_the_numpy_walk_to_the_bit(clutch, monkeypatch):
    # the failing columns' continuation in C (each column's bisection in a lane of the vector code) does
    # the numpy walk's arithmetic in the same order, and Newton's passes in C (block by block) numpy's
    # tests: the same bits, recovered and stuck columns alike (the clutch takes two or more passes in 3 of 4).
    # The clutch: every column shares its reference (stride 0); the short coupler at two positions, stacked:
    # q, U_ref, sense one column each; its 230 deg part fails none, its 262 deg part some 17 %
    cycle = mechtol.sweep(_short_coupler(), "theta2", [230, 262])
    cases = [(clutch.compiled, [(Reference.of(mechtol.solve(clutch)), sample(clutch, 5000, seed=3))]),
             (cycle.model.compiled, [(Reference.of(cycle.solution(k)), sample(cycle.model, 3000, seed=6))
                                     for k in (0, 1)])]
    compiled = []
    for c, parts in cases:
        _compiled_walk(c)
        compiled.append(solve_stacked(c, parts))
    assert compiled[0][0].counts()["no_assembly"] > 600 and sum(compiled[0][0].retried.values()) > 100
    assert compiled[1][0].counts()["ok"] == 3000 and compiled[1][1].counts()["no_assembly"] > 300
    for (c, parts), got in zip(cases, compiled):
        vector = _compiled_walk(c)
        monkeypatch.setattr(vector, "walker", None)       # the numpy walk (Newton's passes still compiled)
        for a, b in zip(got, solve_stacked(c, parts)):
            assert _same(a, b)
        monkeypatch.setattr(vector, "newton", None)       # and Newton's passes by numpy, pass after pass
        for a, b in zip(got, solve_stacked(c, parts)):
            assert _same(a, b)
        monkeypatch.undo()


def test_a_columns_walk_is_its_own(clutch):
    # a column's walk keeps to its lane: walked among others, in another order, alone, on one thread or
    # two (the columns split in parts), its numbers are the same
    vector = _compiled_walk(clutch.compiled)
    ref = Reference.of(mechtol.solve(clutch))
    X = sample(clutch, 4000, seed=8)
    whole = solve_stacked(clutch.compiled, [(ref, X)])[0]
    order = np.random.default_rng(2).permutation(4000)
    shuffled = solve_stacked(clutch.compiled, [(ref, X[:, order])])[0]
    assert np.array_equal(shuffled.reached, whole.reached[order], equal_nan=True)
    assert np.array_equal(shuffled.y, whole.y[:, order], equal_nan=True)
    stuck = np.flatnonzero(whole.status == NO_ASSEMBLY)[:3]
    for k in stuck:
        alone = solve_stacked(clutch.compiled, [(ref, X[:, [k]])])[0]
        assert alone.reached[0] == whole.reached[k]
    threads, vector._pool = vector._pool, None                    # one thread: one part
    try:
        one = solve_stacked(clutch.compiled, [(ref, X)])[0]
    finally:
        vector._pool = threads
    assert _same(one, whole)


def test_monte_carlo_along_on_dask_is_the_local_run(fig41):
    pytest.importorskip("dask.distributed")
    model = fig41
    cycle = mechtol.sweep(model, "theta6", [10, 250])
    local = monte_carlo_along(cycle, samples=20_000, seed=5)
    dask = monte_carlo_along(cycle, samples=20_000, seed=5, backend="dask")
    for a, b in zip(local, dask):
        assert np.array_equal(a.mean, b.mean) and np.array_equal(a.covariance, b.covariance)
