import os
from pathlib import Path

# the tests run on two workers (pytest-xdist, pyproject's addopts): each numpy in its own process takes
# one BLAS thread, not two that spin against the other worker's on a two-core machine (set before any
# test module imports numpy; a test's own subprocesses inherit it)
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
from hypothesis import settings

# every random generator is seeded: hypothesis draws the same examples on every run
# (derandomize), and keeps no example database between runs
settings.register_profile("mechtol", derandomize=True, database=None)
settings.load_profile("mechtol")

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def pytest_addoption(parser):
    parser.addoption("--run-heavy", action="store_true", help="also run the tests marked heavy")


#: modules whose module-scoped fixture is costly (the site's build, the snap study): under pytest-xdist
#: their tests share one worker (--dist loadgroup), so the fixture is built once
ONE_WORKER = ("test_site.py", "test_reproduce_snap.py", "test_snap_benchmark.py", "test_reproduce_frames.py")


def pytest_collection_modifyitems(config, items):
    if config.pluginmanager.hasplugin("xdist"):
        for item in items:
            if item.path.name in ONE_WORKER:
                item.add_marker(pytest.mark.xdist_group(item.path.stem))
    if config.getoption("--run-heavy"):
        return
    skip = pytest.mark.skip(reason="heavy: run with --run-heavy")
    for item in items:
        if "heavy" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def problems():
    """The project's problem files."""
    return PROBLEMS


@pytest.fixture
def figures(monkeypatch):
    """The figures the code under test saves, in order, as (figure, path): tests read back what is drawn
    (the artists' data) instead of a PNG's size. Every module's ``save_figure`` is wrapped."""
    import sys

    from mechtol.present import files

    original, saved = files.save_figure, []

    def capture(fig, path, *args, **kwargs):
        saved.append((fig, Path(path)))
        return original(fig, path, *args, **kwargs)

    for name, module in list(sys.modules.items()):
        if name.startswith("mechtol") and getattr(module, "save_figure", None) is original:
            monkeypatch.setattr(module, "save_figure", capture)
    return saved


@pytest.fixture
def fig41(problems):
    """The thesis' Figure 4.1 four-bar (problems/fourbar_fig41.toml), loaded for this test alone: it
    may change it."""
    import mechtol

    return mechtol.load(problems / "fourbar_fig41.toml")


@pytest.fixture(scope="module")
def fig41_module(problems):
    """The same four-bar, one per test module, for tests that only read it (its graph compiled once)."""
    import mechtol

    return mechtol.load(problems / "fourbar_fig41.toml")
