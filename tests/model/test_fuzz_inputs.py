"""A fuzz of the formats this round added (issue 38, item 6): Pyslvs and PMKS texts through
`mechtol import`, the [joints]/[links] and [process] tables, and measured CSVs through `mechtol fit`
and a problem that names them. Each mutation ends in a result that passes the checks or in
mechtol's own error in one line, never an internal one. Hypothesis, seeded and derandomised
(conftest.py): the same cases on every run."""

import re
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mechtol
from conftest import PROBLEMS
from mechtol.cli import main
from mechtol.errors import MechtolError, ProblemError

sys.path.insert(0, str(Path(__file__).resolve().parent / "data"))
from pyslvs_examples import EXAMPLES  # noqa: E402

PMKS = {p.stem: p.read_text() for p in sorted((Path(__file__).resolve().parent / "data" / "pmks").glob("*.txt"))}
PYSLVS = {name: expr for name, (expr, _) in sorted(EXAMPLES.items())}
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")
VALUES = ["0", "-1", "1e308", "nan", "inf", "1e-320", "1e17", "x", "", "[", "]", ",", "-0"]
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                          HealthCheck.function_scoped_fixture])


def _mutate_text(text: str, kind: str, k: int, value: str) -> str:
    """A number replaced, a span cut out, the text truncated, or a character doubled."""
    if kind == "number":
        spans = [m.span() for m in NUMBER.finditer(text)]
        a, b = spans[k % len(spans)]
        return text[:a] + value + text[b:]
    i = k % max(len(text), 1)
    if kind == "cut":
        return text[:i] + text[i + 1 + k % 7:]
    if kind == "truncate":
        return text[:i]
    return text[:i] + text[i:i + 1] * 2 + text[i + 1:]


def _one_line_or_done(code: int, capsys) -> bool:
    """The command ended as the CLI contract says: 0 done, or 2 with exactly one line of mechtol's own."""
    err = capsys.readouterr().err
    assert code in (0, 2), err                      # 1 would be an internal error
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("mechtol: error: ") and "Traceback" not in err, err
    return code == 0


def _solved(path: Path) -> None:
    """A file that was written loads and solves to finite numbers, or refuses in mechtol's words."""
    try:
        sol = mechtol.solve(mechtol.load(path))
        assert np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.U))
    except MechtolError as err:
        assert str(err).strip() and "Traceback" not in str(err)


MUTATION = st.tuples(st.sampled_from(["number", "cut", "truncate", "double"]), st.integers(0, 100_000),
                     st.sampled_from(VALUES))


@SETTINGS
@given(st.sampled_from(sorted(PYSLVS)), MUTATION)
def test_mutated_pyslvs_expressions(tmp_path_factory, capsys, name, mutation):
    out = tmp_path_factory.mktemp("pyslvs") / "imported.toml"
    text = _mutate_text(PYSLVS[name], *mutation)
    if _one_line_or_done(main(["import", "pyslvs", text, "--input", "0,1", "--out", str(out), "--quiet"]), capsys):
        _solved(out)


@SETTINGS
@given(st.sampled_from(sorted(PMKS)), MUTATION)
def test_mutated_pmks_texts(tmp_path_factory, capsys, name, mutation):
    folder = tmp_path_factory.mktemp("pmks")
    source, out = folder / f"{name}.txt", folder / "imported.toml"
    source.write_text(_mutate_text(PMKS[name], *mutation), encoding="utf-8")
    if _one_line_or_done(main(["import", "pmks", str(source), "--out", str(out), "--quiet"]), capsys):
        _solved(out)


def _section_mutation(text: str, tables: tuple, kind: str, k: int, value: str) -> str:
    """A line of one of ``tables`` deleted or doubled, or a number in them replaced."""
    bounds = [m.span(1) for t in tables for m in re.finditer(r"^\[" + re.escape(t) + r"\]\n(.*?)(?=^\[|\Z)",
                                                              text, re.S | re.M)]
    a, b = bounds[k % len(bounds)]
    section = text[a:b]
    lines = [line for line in section.splitlines(keepends=True) if line.strip() and not line.startswith("#")]
    line = lines[k % len(lines)]
    if kind == "delete":
        new = section.replace(line, "", 1)
    elif kind == "double":
        new = section.replace(line, line * 2, 1)
    else:
        spans = [m.span() for m in NUMBER.finditer(line)] or [(0, 0)]
        s, e = spans[k % len(spans)]
        new = section.replace(line, line[:s] + value + line[e:], 1)
    return text[:a] + new + text[b:]


def _check_problem(text: str) -> None:
    try:
        sol = mechtol.solve(mechtol.loads(text, source="mutated.toml"))
        assert np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.U))
        sens = mechtol.sensitivity(sol)
        assert np.all(np.isfinite(sens.S)) and np.all(np.isfinite(sens.rss))
    except ProblemError as err:
        assert str(err).startswith("mutated.toml: "), str(err)
    except MechtolError as err:
        assert str(err).strip() and "Traceback" not in str(err), repr(err)


JOINTS = {name: (PROBLEMS / name).read_text() for name in ("fourbar_fig41_joints.toml", "slider_crank_joints.toml",
                                                           "jansen.toml", "fourbar_grashof_edge.toml")}
SECTION = st.tuples(st.sampled_from(["delete", "double", "number"]), st.integers(0, 100_000),
                    st.sampled_from(["0", "-1", "1e308", "nan", "inf", "1e17", '"x"', "true", "[1, 2]"]))


@SETTINGS
@given(st.sampled_from(sorted(JOINTS)), SECTION)
def test_mutated_joints_and_links(name, mutation):
    _check_problem(_section_mutation(JOINTS[name], ("joints", "links"), *mutation))


@SETTINGS
@given(SECTION)
def test_mutated_process_offsets(mutation):
    _check_problem(_section_mutation((PROBLEMS / "force_gauge_process.toml").read_text(), ("process",), *mutation))


CSV = (PROBLEMS / "data" / "fig41_links.csv").read_text()


# fewer cases: each fits the four columns afresh (a mutated column is no cached fit), a second or more
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["cell", "delete", "double", "ragged"]), st.integers(0, 100_000),
       st.sampled_from(["nan", "", "1e308", "abc", "-1", "1e300", "0", " ", '"2.3"']))
def test_mutated_measurements(tmp_path_factory, capsys, kind, k, value):
    # through `mechtol fit` and through the problem that names the file
    folder = tmp_path_factory.mktemp("csv")
    rows = CSV.splitlines()
    i = 1 + k % (len(rows) - 1)
    cells = rows[i].split(",")
    if kind == "cell":
        cells[1 + k % (len(cells) - 1)] = value
        rows[i] = ",".join(cells)
    elif kind == "delete":
        del rows[i]
    elif kind == "double":
        rows.insert(i, rows[i])
    else:
        rows[i] = ",".join(cells[:-1])
    (folder / "data").mkdir()
    (folder / "data" / "fig41_links.csv").write_text("\n".join(rows) + "\n")
    _one_line_or_done(main(["fit", str(folder / "data" / "fig41_links.csv")]), capsys)
    problem = folder / "measured.toml"
    problem.write_text((PROBLEMS / "fourbar_fig41_measured.toml").read_text())
    _solved(problem)


# -- this round's tables too (issues 39, 40): loads and masses, and frames --------------------------------

FORCES = {name: (PROBLEMS / name).read_text() for name in ("slider_crank_dynamics.toml", "fourbar_load.toml")}


@SETTINGS
@given(st.sampled_from(sorted(FORCES)), SECTION)
def test_mutated_loads_and_masses(name, mutation):
    tables = ("mass", "loads") if "[mass]" in FORCES[name] else ("loads",)
    _check_problem(_section_mutation(FORCES[name], tables, *mutation))


FRAMES = {name: (PROBLEMS / name).read_text() for name in ("fixed_guided.toml", "lever_amplifier.toml")}


@SETTINGS
@given(st.sampled_from(sorted(FRAMES)), SECTION)
def test_mutated_frames(name, mutation):
    _check_problem(_section_mutation(FRAMES[name], ("frame.nodes", "frame.beams", "frame.supports"), *mutation))
