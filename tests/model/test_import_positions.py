"""The importers read each mechanism as its source means it: joint positions against an independent solution.

For every Pyslvs example and every PMKS sample shipped, mechtol's position of every joint, at
several values of each input, is compared with a planar rigid-body solution written in
``tests/model/reference_kinematics.py`` from the source's own numbers: that module reads the sources
with its own small readers and solves link poses (x, y, phi) by Newton, continued from the drawing;
it uses nothing of mechtol (no parse results, derivation or loops). mechtol is reached through
``mechtol.solve``, ``mechtol.sweep`` and, for a few, the command line (``mechtol import`` then
``mechtol solve --at ... --json``). Planted bugs (a mirrored import, a PMKS driver on the wrong link,
a slide angle off by 10 deg) must fail the same comparison.

Sources:

- Pyslvs, KmolYuan/pyslvs at ed64bd9 (22.07.0): ``pyslvs/example.py`` (the mechanisms and input
  pairs, verbatim in ``data/pyslvs_examples.py``) and ``test/test_core.py`` (the published
  positions: Jansen's linkage joint 7 at 0 and 45 deg, the RP crank slider's joint 5 at 0 deg);
  Jansen's joint 7 at 90 ... 315 deg from Pyslvs' own triangular solver on the same expression.
  Semantics from ``pyslvs/expression_parser.py``: the slot of P and RP in the first listed link,
  the pin in the later ones; P also locks their relative angle.
- PMKS, DesignEngrLab/PMKS: the files in ``data/pmks`` (their origin in its README: three from
  ``Examples/`` on ``SilverlightFinal`` 8bc6aa5, ``4bar1.txt`` from ``Example Uses/TextImportJsonExport``
  on ``master`` 2a0a6fc; two written here for a 30 deg slide line and a driver listed moving link
  first); semantics from ``PlanarMechanismSimulator.Main.cs`` (``ConvertTextToData``,
  ``CreateLinkAndPositionDetails``, ``RearrangeLinkAndJointLists``).

No randomness is used (the input values are fixed).
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mechtol
import mechtol.cli.imports as cli_imports
import mechtol.model.imports as mi
from mechtol.cli import main
from mechtol.errors import MechtolError
from mechtol.model.problem import problem_text

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "data"))
sys.path.insert(0, str(HERE))
from pyslvs_examples import EXAMPLES  # noqa: E402
from reference_kinematics import Linkage, mirrored, pmks_driver, read_pmks, read_pyslvs  # noqa: E402

PMKS = HERE / "data" / "pmks"
PMKS_FILES = sorted(p.stem for p in PMKS.glob("*.txt"))
CASES = [("pyslvs", n) for n in sorted(EXAMPLES)] + [("pmks", n) for n in PMKS_FILES]

# Positions agree to TOL (absolute, in the drawing's length unit). Both solvers close their
# equations far below it: the reference to a residual of 1e-12 x the mechanism's size (~1e-10 on
# sizes ~100), mechtol to a scaled residual of RTOL = 1e-9 (it polishes to 1e-13 where it can); a
# position error is the residual times the conditioning of the assembly, which the inputs below
# keep moderate (the sweep ranges stop 2 % of their range short of a dead point). 1e-7 on lengths of
# ~10 to ~500 is generous for round-off and convergence, and far below any misreading of the source:
# a mirrored drawing, another driver or a slide line turned by 10 deg move joints by whole units.
# (Observed: at most 9e-9, Ten Fold's levers near its dead point; most cases below 1e-9.)
TOL = 1e-7
# Pyslvs' published positions have six decimals: they are within half a unit of the last, 5e-7
PUBLISHED = 5e-7
# the full-turn input values: the drawing, then around the turn (deg from the drawn angle)
TURN = (0.0, 60.0, 130.0, 200.0, 290.0)


def _id(case):
    return f"{case[0]}:{case[1]}"


def _source(fmt, name):
    return EXAMPLES[name][0] if fmt == "pyslvs" else (PMKS / f"{name}.txt").read_text()


def _reference(fmt, name):
    """The independent model, from the source text and the source's input pairs."""
    if fmt == "pyslvs":
        expr, pairs = EXAMPLES[name]
        return Linkage(read_pyslvs(expr), [tuple(p) for p in pairs])
    joints, driver = read_pmks(_source(fmt, name))
    joints, pair = pmks_driver(joints, driver)
    return Linkage(joints, [pair])


def _cli_args(fmt, name, out):
    if fmt == "pyslvs":
        expr, pairs = EXAMPLES[name]
        args = ["import", "pyslvs", expr]
        for b, d in pairs:
            args += ["--input", f"{b},{d}"]
    else:
        args = ["import", "pmks", str(PMKS / f"{name}.txt")]
    return args + ["--out", str(out), "--quiet"]


def _cli_model(tmp_path, fmt, name):
    """mechtol's model through ``mechtol import`` (which also writes the reachable sweep ranges)."""
    out = tmp_path / "imported.toml"
    assert main(_cli_args(fmt, name, out)) == 0
    return mechtol.load(out), out


def _direct_model(fmt, name):
    """mechtol's model through the library (the module's names, so that a monkeypatch reaches them)."""
    if fmt == "pyslvs":
        expr, pairs = EXAMPLES[name]
        entries = mi.parse_pyslvs(expr)
    else:
        entries, driver, _ = mi.parse_pmks(_source(fmt, name))
        entries, pair = mi.pmks_input(entries, driver)
        pairs = [pair]
    return mechtol.loads(problem_text(mi.problem_tables(entries, list(pairs), name=name)))


def _plan(model, ref, k):
    """Input k's test values (declared units) and a sweep grid holding them: a full turn (the
    written sweep [drawn, drawn + 360]) at the drawing + TURN on a 5 deg grid; a partial range (the
    written sweep between its dead points, or a slider's travel) at its ends, quarters and middle,
    and the drawing, on the written 73-point grid."""
    spec = model.inputs[f"input{k + 1}"]
    start, stop, count = spec.sweep
    travel = ref.inputs[k][0] == ref.inputs[k][1]
    if not travel and start == pytest.approx(spec.value) and stop - start == pytest.approx(360.0):
        values = [float(spec.value + a) for a in TURN]
        grid = spec.value + np.arange(0.0, TURN[-1] + 2.5, 5.0)
        return values, grid
    grid = np.linspace(start, stop, count)
    values = sorted(float(v) for v in {*grid[[0, count // 4, count // 2, 3 * count // 4, count - 1]], spec.value})
    grid = np.array(sorted({*grid, spec.value}))
    return values, grid


def _reference_at(model, ref, k, values):
    """Reference positions at mechtol's input values, the other inputs at their drawn values (the
    reference's own drawn angles): an angle is absolute in both; a travel is the pin's displacement
    from the drawing, i.e. the value less the declared (drawn) travel, which only fixes its zero."""
    travel = ref.inputs[k][0] == ref.inputs[k][1]
    offset = model.inputs[f"input{k + 1}"].value if travel else 0.0
    targets = [v - offset for v in values]
    got = ref.path(k, targets)
    return [got[t] for t in targets]


def _joints(outputs, count):
    return np.array([(outputs[f"J{j}.x"], outputs[f"J{j}.y"]) for j in range(count)])


def _mismatch(model, ref, k, values, reference=None, how="solve", grid=None):
    """The largest distance (any joint, any value) between mechtol's positions of ``model`` with
    input k at ``values`` and the reference's; infinite where mechtol cannot assemble there (an
    import that means another mechanism may not reach the source's input values at all)."""
    reference = reference if reference is not None else _reference_at(model, ref, k, values)
    name = f"input{k + 1}"
    try:
        if how == "solve":
            got = [_joints(mechtol.solve(model, at={name: v}).outputs, len(ref.joints)) for v in values]
        else:
            sweep = mechtol.sweep(model, name, [float(g) for g in grid])
            index = [int(np.argmin(np.abs(grid - v))) for v in values]
            assert all(grid[i] == pytest.approx(v, abs=1e-12) for i, v in zip(index, values))
            got = [_joints(sweep.solution(i).outputs, len(ref.joints)) for i in index]
    except MechtolError:
        return math.inf
    return max(float(np.max(np.linalg.norm(g - r, axis=1))) for g, r in zip(got, reference))


# ---------------------------------------------------------------------------------- the check


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_every_joint_matches_the_independent_solution(tmp_path, case):
    fmt, name = case
    ref = _reference(fmt, name)
    ref.check_determinate()
    model, _ = _cli_model(tmp_path, fmt, name)
    direct = _direct_model(fmt, name)
    assert len(model.inputs) == len(ref.inputs)
    assert {f"J{j}.x" for j in range(len(ref.joints))} <= set(mechtol.solve(model).outputs)
    for k, (b, d) in enumerate(ref.inputs):
        if b != d:
            # an angle input's declared value is the drawn angle of base -> driven (to round-off:
            # problem_tables writes it with 10 decimals)
            assert model.inputs[f"input{k + 1}"].value == pytest.approx(ref.drawn[k], abs=1e-9)
        values, grid = _plan(model, ref, k)
        reference = _reference_at(model, ref, k, values)
        for label, m, how in (("solve", model, "solve"), ("sweep", model, "sweep"), ("library", direct, "solve")):
            err = _mismatch(m, ref, k, values, reference, how=how, grid=grid)
            assert err < TOL, f"{name} input{k + 1} ({label}) at {values}: mechtol is {err:.3g} off"


def _cli_solve(capsys, path, value):
    capsys.readouterr()
    assert main(["solve", str(path), "--at", f"input1={float(value)!r}", "--json"]) == 0
    return json.loads(capsys.readouterr().out)["outputs"]


@pytest.mark.parametrize("case", [("pyslvs", "Jansen's linkage (Single)"), ("pyslvs", "Slider lifter"),
                                  ("pmks", "slider_crank_inclined"), ("pmks", "QuickReturn")], ids=_id)
def test_the_command_line_solve_matches(tmp_path, capsys, case):
    fmt, name = case
    ref = _reference(fmt, name)
    model, path = _cli_model(tmp_path, fmt, name)
    values, _ = _plan(model, ref, 0)
    reference = _reference_at(model, ref, 0, values)
    for v, r in zip(values, reference):
        got = _joints(_cli_solve(capsys, path, v), len(ref.joints))
        # the JSON carries Python's repr of each float: no precision lost on the way
        assert float(np.max(np.linalg.norm(got - r, axis=1))) < TOL, (name, v)


def test_pyslvs_published_positions():
    # test_core.py (ed64bd9): Jansen's joint 7 at 0 and 45 deg, the crank slider (RP) joint 5 at
    # 0 deg; the other angles from Pyslvs' triangular solver. Six decimals: PUBLISHED (5e-7).
    jansen = {0: (-43.170055, -91.753226), 45: (-24.406394, -91.789596), 90: (-7.694643, -90.389849),
              135: (-6.027126, -87.341865), 180: (-33.760498, -73.507639), 225: (-64.587531, -81.477473),
              270: (-70.684820, -89.635772), 315: (-59.523105, -91.756629)}
    for (fmt, name), joint, published in ((("pyslvs", "Jansen's linkage (Single)"), 7, jansen),
                                          (("pyslvs", "Crank slider (RP joint)"), 5,
                                           {0: (103.801126, 78.393173)})):
        ref = _reference(fmt, name)
        model = _direct_model(fmt, name)
        by_ref = ref.path(0, list(published))
        for angle, xy in published.items():
            assert tuple(by_ref[angle][joint]) == pytest.approx(xy, abs=PUBLISHED), ("reference", name, angle)
            out = mechtol.solve(model, at={"input1": angle}).outputs
            assert (out[f"J{joint}.x"], out[f"J{joint}.y"]) == pytest.approx(xy, abs=PUBLISHED), (name, angle)


def test_the_readers_agree_on_the_raw_numbers():
    # a diagnosis aid: mechtol's parsers and the reference's own readers see the same entries
    for fmt, name in CASES:
        ref = _reference(fmt, name)
        if fmt == "pyslvs":
            entries = mi.parse_pyslvs(EXAMPLES[name][0])
            pairs = [tuple(p) for p in EXAMPLES[name][1]]
        else:
            entries, driver, _ = mi.parse_pmks(_source(fmt, name))
            entries, pair = mi.pmks_input(entries, driver)
            pairs = [pair]
        assert pairs == ref.inputs, name
        for e, j in zip(entries, ref.joints, strict=True):
            assert (e.kind, e.at, e.links) == (j.kind, j.at, j.links), name
            assert (e.angle is None) == (j.angle is None) and (e.angle or 0.0) == (j.angle or 0.0), name


# ---------------------------------------------------------------------------------- planted bugs


def _mirrored_pyslvs(expr):
    return [mi.Entry(e.kind, (e.at[0], -e.at[1]), e.links, None if e.angle is None else -e.angle)
            for e in _TRUE["parse_pyslvs"](expr)]


def _mirrored_pmks(text):
    entries, driver, name = _TRUE["parse_pmks"](text)
    return ([mi.Entry(e.kind, (e.at[0], -e.at[1]), e.links, None if e.angle is None else -e.angle)
             for e in entries], driver, name)


def _turned_pyslvs(expr):
    return [mi.Entry(e.kind, e.at, e.links, None if e.angle is None else e.angle + 10.0)
            for e in _TRUE["parse_pyslvs"](expr)]


def _turned_pmks(text):
    entries, driver, name = _TRUE["parse_pmks"](text)
    return ([mi.Entry(e.kind, e.at, e.links, e.angle + 10.0 if e.kind != "R" else None) for e in entries],
            driver, name)


def _wrong_driver_pmks(text):
    # the driver taken on the other ground pivot (as if the flag were ignored): the output link driven
    entries, driver, name = _TRUE["parse_pmks"](text)
    other = next(i for i, e in enumerate(entries)
                 if i != driver and e.kind == "R" and len(e.links) == 2 and "ground" in e.links)
    return entries, other, name


_TRUE = {"parse_pyslvs": mi.parse_pyslvs, "parse_pmks": mi.parse_pmks}


def _planted(monkeypatch, tmp_path, fmt, name, fake, via):
    """mechtol's model of the source with ``fake`` in place of its parser, and the honest one."""
    honest, _ = _cli_model(tmp_path, fmt, name)
    parser = "parse_pyslvs" if fmt == "pyslvs" else "parse_pmks"
    monkeypatch.setattr(mi, parser, fake)
    monkeypatch.setattr(cli_imports, parser, fake)
    if via == "cli":
        out = tmp_path / "planted.toml"
        assert main(_cli_args(fmt, name, out)) == 0
        planted = mechtol.load(out)
    else:
        planted = _direct_model(fmt, name)
    monkeypatch.undo()
    return honest, planted


@pytest.mark.parametrize("fmt, name, fake, via", [
    ("pyslvs", "Jansen's linkage (Single)", _mirrored_pyslvs, "cli"),
    ("pyslvs", "Crank slider (P joint)", _mirrored_pyslvs, "library"),
    ("pmks", "crankNslider", _mirrored_pmks, "cli"),
    ("pmks", "drag_link_input_first", _wrong_driver_pmks, "cli"),
    ("pmks", "4bar1", _wrong_driver_pmks, "library"),
    ("pyslvs", "Crank slider (P joint)", _turned_pyslvs, "cli"),
    ("pyslvs", "Watt II (slider)", _turned_pyslvs, "library"),
    ("pmks", "slider_crank_inclined", _turned_pmks, "cli"),
], ids=["mirrored-jansen", "mirrored-crank-slider-P", "mirrored-crankNslider", "wrong-driver-drag-link",
        "wrong-driver-4bar1", "slide+10-crank-slider-P", "slide+10-watt-II-slider", "slide+10-inclined"])
def test_a_planted_bug_fails_the_check(monkeypatch, tmp_path, fmt, name, fake, via):
    ref = _reference(fmt, name)                      # from the true source numbers
    honest, planted = _planted(monkeypatch, tmp_path, fmt, name, fake, via)
    values, grid = _plan(honest, ref, 0)
    reference = _reference_at(honest, ref, 0, values)
    # the check itself passes on the honest import ...
    assert _mismatch(honest, ref, 0, values, reference) < TOL
    # ... and fails on the planted one, at the same input values
    err = _mismatch(planted, ref, 0, values, reference)
    assert err > TOL, f"{name}: the planted bug went unnoticed ({err:.3g})"
    if fake is not _wrong_driver_pmks or name != "4bar1":
        assert math.isfinite(err) and err > 1e-3       # a real displacement, not only a refusal


# the RP crank slider with its joints listed in another order (the RP first, the input pair renumbered):
# the same mechanism, so the same positions; the order of a Pyslvs expression's joints means nothing
REORDERED_RP = ("M[J[RP, A[0.0], color[Green], P[11.88, 0.0], L[ground, L2, L3]],"
                "J[R, color[Green], P[-67.38, 36.13], L[ground, L1]],J[R, color[Green], P[-68.925, 55.925], L[L1, L2]],"
                "J[R, color[Green], P[50.775, 24.7908], L[L3, L4]],J[R, color[Green], P[74.375, 7.625], L[ground, L4]],"
                "J[R, color[Green], P[95.1972, 52.8805], L[L3]]]")


def test_the_joint_order_carries_no_meaning():
    ref = Linkage(read_pyslvs(REORDERED_RP), [(1, 2)])
    ref.check_determinate()
    model = mechtol.loads(problem_text(mi.problem_tables(mi.parse_pyslvs(REORDERED_RP), [(1, 2)], name="reordered")))
    values = [model.inputs["input1"].value + a for a in TURN]
    err = _mismatch(model, ref, 0, values)
    assert err < TOL, f"the RP crank slider, RP joint first: mechtol is {err:.3g} off"
    # and joint 5 (the point of L3) where test_core.py publishes it, at 0 deg
    out = mechtol.solve(model, at={"input1": 0.0}).outputs
    assert (out["J5.x"], out["J5.y"]) == pytest.approx((103.801126, 78.393173), abs=PUBLISHED)


def test_the_reference_is_not_fooled_by_a_mirror():
    # the reference model itself: Jansen reflected in x is a different motion at the same angles
    expr, pairs = EXAMPLES["Jansen's linkage (Single)"]
    joints = read_pyslvs(expr)
    a, b = Linkage(joints, list(pairs)), Linkage(mirrored(joints), list(pairs))
    target = a.drawn[0] + 60.0
    pa = a.path(0, [target])[target]
    pb = b.path(0, [target])[target]
    assert np.max(np.linalg.norm(pa - pb, axis=1)) > 1.0
