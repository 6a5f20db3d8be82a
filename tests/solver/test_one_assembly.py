"""One assembly everywhere (issue 35, item 1): a position reached from the declared value is on the
drawn branch, whatever the distance to it; where only a dead point leads there, it is refused.

References apart from the code under test: Jansen's linkage solved here by circle intersections,
continued from Pyslvs' drawing in 1 deg steps (and Pyslvs' own solver, whose 270 deg value issue 35
quotes); the dead points of a slider-crank and of a four-bar in closed form.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mechtol
from mechtol.cli import main
from mechtol.errors import AssemblyError
from mechtol.model.imports import parse_pyslvs
from mechtol.solver.newton import MAX_MOTION, orientation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model" / "data"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from pyslvs_examples import EXAMPLES  # noqa: E402
from reference_kinematics import circle_intersection, rigid_point  # noqa: E402

JANSEN = EXAMPLES["Jansen's linkage (Single)"][0]




def _jansen_foot(targets):
    """Jansen's joints by circle intersections, continued from the drawing in 1 deg steps to each target
    (deg, the absolute angle of J0 -> J1); returns {target: {joint: (x, y)}}."""
    P = {f"J{k}": np.array(e.at) for k, e in enumerate(parse_pyslvs(JANSEN))}
    L = {k: np.linalg.norm(P[a] - P[b]) for k, (a, b) in {"crank": ("J0", "J1"), "2": ("J1", "J3"),
         "3": ("J2", "J3"), "4": ("J1", "J5"), "5": ("J2", "J5"), "6": ("J4", "J6"), "7": ("J5", "J6")}.items()}
    drawn = math.degrees(math.atan2(*(P["J1"] - P["J0"])[::-1]))
    out = {}
    for target in targets:
        near = dict(P)
        for v in np.append(np.arange(drawn, target, 1.0 if target > drawn else -1.0), target):
            t = math.radians(v)
            j1 = P["J0"] + L["crank"] * np.array([math.cos(t), math.sin(t)])
            j3 = circle_intersection(j1, L["2"], P["J2"], L["3"], near["J3"])
            j4 = rigid_point(P["J2"], j3, P["J2"], P["J3"], P["J4"])
            j5 = circle_intersection(j1, L["4"], P["J2"], L["5"], near["J5"])
            j6 = circle_intersection(j4, L["6"], j5, L["7"], near["J6"])
            j7 = rigid_point(j5, j6, P["J5"], P["J6"], P["J7"])
            near.update(J1=j1, J3=j3, J4=j4, J5=j5, J6=j6, J7=j7)
        out[target] = near
    return out


@pytest.fixture(scope="module")
def jansen(tmp_path_factory):
    path = tmp_path_factory.mktemp("jansen") / "j.toml"
    source = path.with_suffix(".pyslvs")
    source.write_text(JANSEN)
    assert main(["import", "pyslvs", str(source), "--input", "0,1", "--out", str(path), "--quiet"]) == 0
    return path


def test_jansen_at_270_is_the_walking_foot(jansen, capsys):
    # issue 35: solve --at input1=270 gave the mirror assembly (-58.887450, -14.220894); the drawn branch,
    # by the sweep, an independent circle-intersection solution and Pyslvs' own solver, is below
    assert main(["solve", str(jansen), "--at", "input1=270", "--json"]) == 0
    foot = json.loads(capsys.readouterr().out)["outputs"]
    assert (foot["J7.x"], foot["J7.y"]) == pytest.approx((-70.68482, -89.635772), abs=1e-6)   # the digits


@pytest.mark.parametrize("target", [262, 266, 268, 270, 272, 275, 280, 300, 400, -100])
def test_jansen_positions_on_the_drawn_branch(jansen, target):
    # the range the issue found wrong (268-280), beyond a full turn (400: walked 50 -> 400, not reduced
    # mod 360) and backwards (-100); every joint against the circle intersections, to 1e-8 (Newton to a
    # scaled residual of 1e-9 on links of about 50)
    model = mechtol.load(jansen)
    s = mechtol.solve(model, at={"input1": target}).outputs
    reference = _jansen_foot([target])[target]
    for joint in ("J1", "J3", "J4", "J5", "J6", "J7"):
        assert (s[f"{joint}.x"], s[f"{joint}.y"]) == pytest.approx(tuple(reference[joint]), abs=1e-8), joint


def test_solve_at_agrees_with_the_sweep(problems, jansen):
    # the same position by either way of reaching it, to solver tolerance, on every mechanism tried
    cases = [(jansen, "input1"), (problems / "fourbar_fig41_joints.toml", "theta6"),
             (problems / "slider_crank_joints.toml", "theta2"), (problems / "fourbar_grashof_edge.toml", "theta2"),
             (problems / "fourbar_fig41.toml", "theta6"), (problems / "jansen.toml", None)]
    for path, name in cases:
        model = mechtol.load(path)
        name = name or model.driving_input(None, swept=True)
        cycle = mechtol.sweep(model, name)
        for k in np.linspace(0, len(cycle) - 1, 7).round().astype(int):
            v = float(cycle.values[k])
            alone = mechtol.solve(model, at={name: v})
            assert alone.y == pytest.approx(cycle.y[k], abs=1e-7), (path, v)


def _fourbar(name, *, g, r, p, q, theta, phi, psi=100):
    """A four-bar by its loop: ground g, crank r at theta (deg), coupler p at phi, rocker q at psi."""
    m = mechtol.Model(name)
    for key, value in (("g", g), ("r", r), ("p", p), ("q", q)):
        m.parameter(key, value)
    m.input("theta", theta, unit="deg")
    m.unknown("phi", phi, unit="deg")
    m.unknown("psi", psi, unit="deg")
    m.loop(["r @ theta", "p @ phi", "-q @ psi", "-g @ 0"])
    return m


def test_a_dead_point_between_is_named_not_crossed():
    # a four-bar that is not Grashof (ground 4, crank 3, coupler 2, rocker 2.5: s + l = 6 > p + q = 4.5):
    # its crank swings between dead points where coupler and rocker line up, |A - O4| = p + q, i.e.
    # 16 + 9 - 24 cos(theta) = 4.5^2: theta = +-78.58 deg. Asked for 120 deg from the drawing at 30 deg,
    # it stops at the dead point instead of answering on the other assembly
    m = _fourbar("triple rocker", g=4.0, r=3.0, p=2.0, q=2.5, theta=30, phi=60)
    m.output("psi", expr="psi", unit="deg")
    dead = math.degrees(math.acos((16 + 9 - 4.5**2) / 24))
    with pytest.raises(AssemblyError) as err:
        mechtol.solve(m, at={"theta": 120})
    # found to within 0.01 deg (the walk halves its step down to 2^-20 of the way)
    assert err.value.value == pytest.approx(dead, abs=0.01)
    assert "cannot be assembled beyond theta = 78.5" in str(err.value)
    assert mechtol.solve(m, at={"theta": 78.5}).unknowns["psi"] > 0   # short of it: answered


def test_a_partial_driver_is_not_taken_round_modulo_a_turn(tmp_path):
    # PMKS' slider_crank1 (issue 35): its crank swings between 34.3 and 145.7 deg. 90 + 360 is the same
    # angle, but the crank cannot get there: refused, not reduced mod 360
    out = tmp_path / "sc.toml"
    data = Path(__file__).resolve().parents[1] / "model" / "data" / "pmks" / "slider_crank1.txt"
    assert main(["import", "pmks", str(data), "--out", str(out), "--quiet"]) == 0
    model = mechtol.load(out)
    mechtol.solve(model, at={"input1": 100})
    with pytest.raises(AssemblyError) as err:
        mechtol.solve(model, at={"input1": 450})
    dead = 180 - math.degrees(math.asin((370 - math.hypot(120, 320)) / 50))       # 145.61 deg
    assert err.value.value == pytest.approx(dead, abs=0.01)


def test_each_closure_has_its_assembly_sense():
    # the four-bar's dyad (coupler, rocker): its determinant changes sign between the two assemblies
    m = _fourbar("four-bar", g=4.0, r=1.0, p=3.0, q=2.5, theta=60, phi=30)
    up = mechtol.solve(m)
    down = mechtol.solve(m, guess={"phi": -30, "psi": -100})
    c = m.compiled
    B = [np.array(c.linearization(s.X, s.U, s.q)[3]) for s in (up, down)]
    assert len(c.closures) == 1 and orientation(c, B[0]) == -orientation(c, B[1])
    assert abs(orientation(c, B[0])[0]) == 1


def test_steps_are_bounded_by_the_motion_of_the_unknowns(problems, monkeypatch):
    # a walk over a whole turn takes steps of at most MAX_MOTION rad of any angle, not the interval
    import mechtol.solver.newton as newton

    calls = []
    real = newton.newton

    def counting(c, U0, X, q, corrector=False):
        calls.append(q.copy())
        return real(c, U0, X, q, corrector)

    monkeypatch.setattr(newton, "newton", counting)
    model = mechtol.load(problems / "fourbar_fig41_joints.toml")
    mechtol.solve(model, at={"theta6": 120 + 350})
    steps = np.abs(np.diff([q[0] for q in calls[1:]]))
    assert len(calls) > 350 / math.degrees(MAX_MOTION) and steps.max() <= MAX_MOTION + 1e-12


def test_a_drawing_at_zero_degrees_imports(tmp_path, capsys):
    # issue 35: a crank drawn at exactly 0 deg: every term of the drive equation phi = q vanishes there,
    # and its residual was scaled by zero. Its yardstick now has a floor
    expr = "M[J[R, P[0, 0], L[ground, L1]], J[R, P[10, 0], L[L1, L2]], J[R, P[35, 30], L[L2, L3]], J[R, P[50, 0], L[ground, L3]]]"
    out = tmp_path / "f.toml"
    assert main(["import", "pyslvs", expr, "--input", "0,1", "--out", str(out), "--quiet"]) == 0
    model = mechtol.load(out)
    assert model.inputs["input1"].value == 0.0
    for v in (0.0, 1e-9, -30.0, 30.0):
        s = mechtol.solve(model, at={"input1": v})
        assert s.residual <= mechtol.solver.newton.RTOL
        assert (s.outputs["J1.x"], s.outputs["J1.y"]) == pytest.approx(
            (10 * math.cos(math.radians(v)), 10 * math.sin(math.radians(v))), abs=1e-9)


@pytest.mark.parametrize("problem, limit", [("slider_crank_joints.toml", "B=0.2"), ("fourbar_fig41_joints.toml", "P=0.05")])
def test_limit_on_a_mechanism_as_drawn_loses_no_sample(problems, capsys, problem, limit):
    # issue 35: the rate equations of the drive, dt2(drive) = 0 with every term 0, failed every sample
    assert main(["sweep", str(problems / problem), "--samples", "500", "--seed", "1", "--limit", limit,
                 "--check-positions", "2", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    (cycle,) = record["cycle"].values()
    assert cycle["rejects"]["no_assembly"] == cycle["rejects"]["not_converged"] == 0
    assert cycle["monte_carlo"] < 0.05 and record["lockup"]["locked"] == 0


def test_the_joints_guides_import_works_as_printed(tmp_path, monkeypatch):
    # issue 35: the guide's inline Pyslvs command ended in "OSError: File name too long" (an expression of
    # over 255 bytes taken for a path); run as printed, in a folder of its own
    import shlex

    guide = Path(__file__).resolve().parents[2] / "docs" / "guides" / "joints.md"
    line = next(ln for ln in guide.read_text().splitlines() if ln.startswith("mechtol import pyslvs"))
    assert len(line) > 255
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(line)[1:] + ["--quiet"]) == 0
    model = mechtol.load(tmp_path / "jansen.toml")
    foot = mechtol.solve(model, at={"input1": 0.0}).outputs
    assert (foot["J7.x"], foot["J7.y"]) == pytest.approx((-43.170055, -91.753226), abs=5e-7)   # Pyslvs' test_core.py


def test_import_messages_name_what_exists(tmp_path, capsys):
    # a refused import names its source, not the --out file it never wrote, and says what is wrong
    jansen = EXAMPLES["Jansen's linkage (Single)"][0]
    out = tmp_path / "never.toml"
    assert main(["import", "pyslvs", jansen, "--input", "0,1", "--input", "2,3", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("mechtol: error: cannot import the Pyslvs expression: over-driven")
    assert "declare 1 input that drives it" in err and "never.toml" not in err and not out.exists()
    singular = "M[J[R, P[0, 0], L[ground, L1]], J[R, P[10, 0], L[L1, L2]], J[R, P[20, 0], L[L2, L3]], J[R, P[30, 0], L[ground, L3]]]"
    assert main(["import", "pyslvs", singular, "--input", "0,1", "--out", str(out)]) == 2
    assert "singular at the drawn configuration" in capsys.readouterr().err
    assert main(["import", "pyslvs", "M[J[R", "--input", "0,1", "--out", str(out)]) == 2        # cut short
    assert "not a Pyslvs expression" in capsys.readouterr().err
    assert main(["import", "pmks", "nosuch.txt", "--out", str(out)]) == 2
    assert "is no file, and not PMKS text" in capsys.readouterr().err
    moving = tmp_path / "moving.txt"          # a driver between two moving links
    moving.write_text("ground,a,R,0,0\na,b,R,0,10,tfft\nb,c,R,20,15\nc,ground,R,30,0\n")
    assert main(["import", "pmks", str(moving), "--out", str(out)]) == 2
    assert "a driver between two moving links" in capsys.readouterr().err


def test_pmks_reads_its_driver_in_either_order(tmp_path):
    # PMKS orders the driver's links itself: the ground is the base whichever the line lists first
    lines = ["ground,input,R,0,0,tfft", "input,coupler,R,0,10,tfff", "coupler,output,R,40,25,tfff",
             "output,ground,R,45,0,tfff"]
    swapped = ["input,ground,R,0,0,tfft"] + lines[1:]
    models = []
    for k, text in enumerate(("\n".join(lines), "|".join(swapped))):       # a file, and inline text
        out = tmp_path / f"m{k}.toml"
        source = text
        if k == 0:
            (tmp_path / "m.txt").write_text(text)
            source = str(tmp_path / "m.txt")
        assert main(["import", "pmks", source, "--out", str(out), "--quiet"]) == 0
        models.append(mechtol.load(out))
    for m in models:
        assert m.inputs["input1"].value == pytest.approx(90.0, abs=1e-8)       # the drawn angle of J0 -> J1
    for v in (90.0, 150.0, 300.0):
        a, b = (mechtol.solve(m, at={"input1": v}).outputs for m in models)
        assert (a["J2.x"], a["J2.y"]) == pytest.approx((b["J2.x"], b["J2.y"]), abs=1e-9)
