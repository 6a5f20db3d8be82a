"""The vectorised step's code and its cache (issue 31): safe on a damaged library, keyed by the machine.

Each case runs Monte Carlo in fresh processes on a cache of its own (MECHTOL_CACHE_DIR), as a user's
later runs would find it; the reference is the same run on an undamaged cache.
"""

import json
import os
import platform
import subprocess
import sys

import pytest

from mechtol.solver import kernels

RUN = """
import json, sys, mechtol
m = mechtol.load(sys.argv[1]); mc = mechtol.monte_carlo(mechtol.solve(m), samples=20000, seed=3)
print(json.dumps({"mean": mc.mean.tolist(), "std": mc.std.tolist(), "solved": mc.solved}))
"""

pytestmark = pytest.mark.skipif(kernels.compiler() is None, reason="no C compiler on this machine")


def _run(problem, cache, **env):
    out = subprocess.run([sys.executable, "-c", RUN, str(problem)], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "MECHTOL_CACHE_DIR": str(cache), **env})
    assert out.returncode == 0, out.stderr          # never a bus error (exit 135) on a damaged cache
    return json.loads(out.stdout), out.stderr


def test_a_damaged_library_is_rebuilt(problems, tmp_path):
    problem = problems / "fourbar_fig41.toml"
    first, _ = _run(problem, tmp_path)
    libraries = sorted(tmp_path.glob("*.so"))
    assert libraries and all(p.with_suffix(".sha256").exists() for p in libraries)
    for lib in libraries:                            # cut short, as an interrupted copy leaves it
        lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 3])
    again, err = _run(problem, tmp_path)
    assert again == first                            # the same numbers as from the undamaged cache
    assert "was damaged" in err and len([line for line in err.splitlines() if "was damaged" in line]) >= 1
    for lib in libraries:                            # rebuilt whole, its checksum right again
        assert lib.with_suffix(".sha256").read_text().strip() == kernels._digest(lib)
    assert not list(tmp_path.glob(".*.tmp"))         # written by atomic rename only


def test_a_library_without_its_checksum_is_not_loaded(problems, tmp_path):
    problem = problems / "fourbar_fig41.toml"
    first, _ = _run(problem, tmp_path)
    for checksum in tmp_path.glob("*.sha256"):
        checksum.unlink()
    again, err = _run(problem, tmp_path)
    assert again == first and "was damaged" in err


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="the x86-64 levels")
def test_the_cache_key_covers_the_instruction_set_level(problems, tmp_path):
    # code built for wider vectors never loads on a CPU without them: each level its own library
    problem = problems / "fourbar_fig41.toml"
    v2, _ = _run(problem, tmp_path, MECHTOL_ISA="x86-64-v2")
    simd = set(tmp_path.glob("*_simd_*.so"))
    level = kernels.isa_level()
    assert level in {name for name, _ in kernels.LEVELS}
    if level == "x86-64-v2":
        pytest.skip("this CPU has nothing above x86-64-v2")
    native, _ = _run(problem, tmp_path)
    assert len(set(tmp_path.glob("*_simd_*.so")) - simd) == 1        # another library, beside the first
    # the levels' sin and cos differ by an ULP or so: the answers agree to round-off
    assert native["solved"] == v2["solved"]
    assert native["mean"] == pytest.approx(v2["mean"], rel=1e-12)
    assert native["std"] == pytest.approx(v2["std"], rel=1e-10)


def test_another_models_library_under_this_ones_name_is_rebuilt_not_loaded(problems, tmp_path):
    # issue 38: a whole, valid library of another model (its checksum copied with it) under this
    # model's name was loaded and called: 4000 of 4000 samples failed, or the process aborted. The
    # library carries its model's identity; one that lacks this model's is rebuilt, never called.
    a, b = tmp_path / "a", tmp_path / "b"
    first, _ = _run(problems / "fourbar_fig41.toml", a)
    _run(problems / "slider_crank.toml", b)
    # the model's own libraries (the histogram's is every model's: the slider-crank's is the four-bar's)
    ours = {p.name.split("_")[0]: p for p in a.glob("*.so") if not p.name.startswith("mechtol_histogram")}
    theirs = {p.name.split("_")[0]: p for p in b.glob("*.so") if not p.name.startswith("mechtol_histogram")}
    assert set(ours) == set(theirs) and ours
    assert [p.name for p in a.glob("mechtol_histogram*.so")] == [p.name for p in b.glob("mechtol_histogram*.so")]
    for kind, lib in ours.items():                   # the slider-crank's libraries under the four-bar's names
        lib.write_bytes(theirs[kind].read_bytes())
        lib.with_suffix(".sha256").write_text(theirs[kind].with_suffix(".sha256").read_text())
    again, err = _run(problems / "fourbar_fig41.toml", a)
    assert again == first                            # the four-bar's numbers, from rebuilt libraries
    assert err.count("is another model's library") == len(ours)
    for kind, lib in ours.items():
        assert lib.read_bytes() != theirs[kind].read_bytes()
        assert kernels.IDENTITY in lib.read_bytes()


@pytest.mark.parametrize("where", ["/dev/null", "under a file", "read-only"])
def test_a_cache_that_cannot_be_used_means_a_temporary_one(problems, tmp_path, where):
    # MECHTOL_CACHE_DIR=/dev/null, a path under a file, a folder that cannot be written: the run
    # builds its code in a temporary folder, says so once, and gives the same numbers
    if where == "read-only" and os.geteuid() == 0:
        pytest.skip("root writes to a read-only folder")
    reference, _ = _run(problems / "fourbar_fig41.toml", tmp_path / "good")
    if where == "/dev/null":
        cache = "/dev/null"
    elif where == "under a file":
        (tmp_path / "file").write_text("x")
        cache = tmp_path / "file" / "cache"
    else:
        cache = tmp_path / "ro"
        cache.mkdir()
        cache.chmod(0o555)
    numbers, err = _run(problems / "fourbar_fig41.toml", cache)
    assert numbers == reference
    assert err.count("cannot be used") == 1 and "temporary folder" in err and "Traceback" not in err


def test_a_folder_where_the_library_belongs_is_left_and_the_run_goes_on(problems, tmp_path):
    # a .so replaced by a directory was announced as rebuilt and never was
    first, _ = _run(problems / "fourbar_fig41.toml", tmp_path)
    for lib in tmp_path.glob("*.so"):
        lib.unlink()
        lib.mkdir()
    again, err = _run(problems / "fourbar_fig41.toml", tmp_path)
    assert again == first and "is not a file" in err and "rebuilt" not in err
    assert all(p.is_dir() for p in tmp_path.glob("*.so"))


def test_the_cli_runs_on_an_unusable_cache(problems):
    # issue 38's Done means, as printed
    out = subprocess.run([sys.executable, "-m", "mechtol", "analyze", str(problems / "fourbar_fig41.toml"),
                          "--method", "mc", "--samples", "4000", "--json"], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "MECHTOL_CACHE_DIR": "/dev/null"})
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["mc"]["solved"] == 4000
    assert "cannot be used" in out.stderr and "Traceback" not in out.stderr


def test_a_compile_cut_short_leaves_nothing_running_that_writes(tmp_path):
    # a Ctrl-C during the first compile (the interrupt test at 0.7 s, once start-up got faster) killed the
    # compiler driver alone; its linker ran on and wrote the library's temporary file after it had been
    # removed. A stand-in driver whose child writes 0.4 s after it starts, cut short at 0.3 s (the timeout's way out
    # is the interrupt's): nothing may be written afterwards
    import subprocess
    import sys
    import time

    from mechtol.solver.kernels import _compile

    late = tmp_path / "late.tmp"
    child = f"import time; time.sleep(0.4); open({str(late)!r}, 'w').write('x')"
    driver = f"import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', {child!r}]); time.sleep(30)"
    start = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired):
        _compile([sys.executable, "-c", driver], timeout=0.3)
    assert time.monotonic() - start < 5
    time.sleep(1.0)                                   # well past the child's write
    assert not late.exists()


def test_the_compiled_histogram_counts_as_numpy_does():
    # the Monte Carlo's histograms (kernels.histogram) against numpy's over the same uniform bins: the same
    # counts, values exactly on an edge, an ulp either side of every edge, outside, NaN and inf included
    import numpy as np

    rng = np.random.default_rng(11)
    for trial in range(60):
        centre, sigma = rng.normal(), 10 ** rng.uniform(-9, 2)
        edges = np.linspace(centre - 6 * sigma, centre + 6 * sigma, 121)
        values = centre + sigma * rng.uniform(0.5, 3) * rng.standard_normal(9000)
        near = np.concatenate([edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf)])
        values[:near.size] = near
        values[near.size:near.size + 3] = [np.nan, np.inf, -np.inf]
        got = kernels.histogram(values[rng.permutation(values.size)], edges)
        expected = np.histogram(values, bins=120, range=(edges[0], edges[-1]))[0]
        assert np.array_equal(got, expected), trial
