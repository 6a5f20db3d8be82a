"""Results read well in a plain Python prompt (issue 42, item 4): every result record's repr is a summary
(mechtol.tables.summarized: at most 25 lines and 2,500 characters), the full one a call away; estimates carry
their interval as named fields."""

import dataclasses
import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import mechtol
from mechtol import tables as summaries
from mechtol.model.distributions import Estimate, wilson

FOLDERS = ("analysis", "solver", "compliant")


def result_classes():
    """Every public dataclass the analyses, the solver core and the compliant models define."""
    out = []
    for folder in FOLDERS:
        package = importlib.import_module(f"mechtol.{folder}")
        for info in pkgutil.iter_modules(package.__path__):
            if info.name == "dask_backend":
                continue
            module = importlib.import_module(f"mechtol.{folder}.{info.name}")
            for name, obj in vars(module).items():
                if (inspect.isclass(obj) and dataclasses.is_dataclass(obj) and not name.startswith("_")
                        and obj.__module__ == module.__name__):
                    out.append(obj)
    return out


@pytest.mark.parametrize("cls", result_classes(), ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_every_result_record_is_summarized(cls):
    # a record not decorated prints every array it holds (a Monte Carlo run: 148 lines)
    assert cls.__repr__ is summaries.summary, f"{cls.__name__} has the dataclass's full repr: add @summarized"
    assert callable(cls.full_repr)


@pytest.fixture(scope="module")
def results():
    m = mechtol.load("problems/fourbar_fig41.toml")
    sol = mechtol.solve(m, at={"theta6": 120})
    sweep = mechtol.sweep(m, "theta6")
    frame = mechtol.solve(mechtol.load("problems/fixed_guided.toml"))
    return {
        "Solution": sol, "Sensitivity": mechtol.sensitivity(sol),
        "MonteCarlo": mechtol.monte_carlo(sol, samples=2000, seed=1),
        "Comparison": mechtol.compare(sol, methods=["dlm", "rss", "vertex"]),
        "Sweep": sweep, "Band": mechtol.error_band(sweep), "Vertices": mechtol.vertices(sol),
        "Solution of a frame": frame,        # 30 outputs and unknowns: its dicts summarised by their keys
        "Stability": mechtol.stability(frame),
    }


def test_summaries_are_short_and_name_the_key_numbers(results):
    for name, r in results.items():
        text = repr(r)
        lines = text.splitlines()
        assert len(lines) <= 25 and len(text) <= 2500, (name, len(lines), len(text))
        assert lines[0] == type(r).__name__
        assert all(len(line) <= summaries.WIDTH for line in lines)
        assert r.full_repr().startswith(type(r).__name__ + "(")           # the dataclass's own, in full
    sol, s = results["Solution"], results["Sensitivity"]
    assert f"'P.x': {sol.outputs['P.x']:.6g}" in repr(sol)           # the outputs by name, 6 digits
    assert f"'P.y': {s.worst_case[1]:.6g}" in repr(s)                # the worst case by output
    # the estimate with its interval, named (thesis Section 4.4.2: the share inside the 3-sigma ellipse)
    mc = results["MonteCarlo"]
    e = mc.inside[3.0]
    assert isinstance(e, Estimate) and e.low <= e.estimate <= e.high and e.interval == (e.low, e.high)
    assert "3.0: (" in repr(mc)


def test_estimate_is_still_a_triple():
    fraction, low, high = wilson(30, 100)
    assert (fraction, low, high) == tuple(wilson(30, 100)) and fraction == 0.3
    assert wilson(30, 100).scaled(1e6).estimate == pytest.approx(3e5)


def test_summary_of_long_fields():
    @summaries.summarized
    @dataclasses.dataclass
    class Many:
        a: np.ndarray
        names: tuple
        table: dict

    r = Many(np.full((3, 4), np.nan), tuple(f"n{k}" for k in range(40)), {f"k{k}": np.zeros(3) for k in range(9)})
    text = repr(r)
    assert "array (3, 4), none finite" in text and "tuple of 40 str" in text and "9 entries: k0, k1" in text
    fields = {f"f{k}": (float, dataclasses.field(default=1.0)) for k in range(40)}
    Wide = summaries.summarized(dataclasses.make_dataclass("Wide", [(k, t, f) for k, (t, f) in fields.items()]))
    lines = repr(Wide()).splitlines()
    assert len(lines) == 25 and lines[-2].startswith("  ... 18 more fields: f22, f23")
