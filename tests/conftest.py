from pathlib import Path

import pytest
from hypothesis import settings

# every random generator is seeded: hypothesis draws the same examples on every run
# (derandomize), and keeps no example database between runs
settings.register_profile("mechtol", derandomize=True, database=None)
settings.load_profile("mechtol")

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def pytest_addoption(parser):
    parser.addoption("--run-heavy", action="store_true", help="also run the tests marked heavy")


def pytest_collection_modifyitems(config, items):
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
