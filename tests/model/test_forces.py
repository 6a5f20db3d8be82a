"""Forces (issue 39): the driving effort and the pin forces of mechanisms as drawn, against an
independent Newton-Euler solution written here in numpy (closed-form kinematics, the links' free
bodies assembled by hand), not through mechtol's graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mechtol
from mechtol.errors import ProblemError

ANGLES = range(0, 360, 30)
MM = 1e-3


def cross(r, f):
    return r[0] * f[1] - r[1] * f[0]


# -- the slider-crank: O2 at the origin, the block's pin B on the line y = e, to the right -------------

def slider_crank(theta_deg, *, r=40.0, l=120.0, e=10.0, omega=0.0, masses=None, load=(-500.0, 0.0),
                 gravity=(0.0, 0.0), g2=20.0, g3=60.0):
    """The slider-crank's pin forces and driving torque at crank angle theta (steady omega, rad/s).
    masses: (m2, I2, m3, I3, m4) or None; the crank's centre of mass g2 mm from O2 along it, the
    coupler's g3 mm from A along A->B (fixed in the links, as a drawing's centres of mass are).
    Returns a dict of mechtol's output names (N, N*m)."""
    t = math.radians(theta_deg)
    s3 = (e - r * math.sin(t)) / l
    p3 = math.asin(s3)                          # B to the right of A: cos(phi3) > 0
    c3 = math.cos(p3)
    w3 = -r * math.cos(t) * omega / (l * c3)
    a3 = (r * math.sin(t) * omega**2 + l * s3 * w3**2) / (l * c3)
    A = np.array([r * math.cos(t), r * math.sin(t)]) * MM
    B = np.array([r * math.cos(t) + l * c3, e]) * MM
    G2 = g2 / r * A
    G3 = A + g3 * MM * np.array([c3, s3])
    aA = -(r * MM) * omega**2 * np.array([math.cos(t), math.sin(t)])
    aG2 = g2 / r * aA
    aG3 = aA + g3 * MM * (-w3**2 * np.array([c3, s3]) + a3 * np.array([-s3, c3]))
    aB = np.array([(-r * math.cos(t) * omega**2 - l * c3 * w3**2 - l * s3 * a3) * MM, 0.0])
    m2, I2, m3, I3, m4 = masses or (0.0,) * 5
    g = np.array(gravity)
    P = np.array(load)
    # unknowns: F12 (ground on crank, at O2), F23 (crank on coupler, at A), F34 (coupler on block, at B),
    # N (ground on block, +y), M (on block), T (on crank)
    K = np.zeros((9, 9))
    b = np.zeros(9)
    # crank: F12 - F23 + m2 g = m2 aG2; (O2 - G2) x F12 - (A - G2) x F23 + T = I2 * 0
    K[0, [0, 2]] = 1, -1
    K[1, [1, 3]] = 1, -1
    b[0:2] = m2 * (aG2 - g)
    rO, rA = -G2, A - G2
    K[2, 0], K[2, 1] = -rO[1], rO[0]
    K[2, 2], K[2, 3] = rA[1], -rA[0]
    K[2, 8] = 1
    # coupler: F23 - F34 + m3 g = m3 aG3; (A - G3) x F23 - (B - G3) x F34 = I3 a3
    K[3, [2, 4]] = 1, -1
    K[4, [3, 5]] = 1, -1
    b[3:5] = m3 * (aG3 - g)
    rA, rB = A - G3, B - G3
    K[5, 2], K[5, 3] = -rA[1], rA[0]
    K[5, 4], K[5, 5] = rB[1], -rB[0]
    b[5] = I3 * a3
    # block: F34 + N (0, 1) + P + m4 g = m4 aB; about B: M = 0 (every force passes through B, no rotation)
    K[6, 4] = 1
    K[7, [5, 6]] = 1, 1
    b[6:8] = m4 * (aB - g) - P
    K[8, 7] = 1
    x = np.linalg.solve(K, b)
    out = {"O2.Fx": x[0], "O2.Fy": x[1], "A.Fx": x[2], "A.Fy": x[3], "B.Fx": x[4], "B.Fy": x[5],
           "S.N": x[6], "S.M": x[7], "effort_theta2": x[8]}
    for j in ("O2", "A", "B"):
        out[f"{j}.F"] = math.hypot(out[f"{j}.Fx"], out[f"{j}.Fy"])
    # what the mechanism exerts on the ground, from the whole mechanism's balance (not the joints'):
    # loads + weights - sum m a_G, and their moments about the origin less sum I alpha
    parts = [(m2, G2, aG2), (m3, G3, aG3), (m4, B, aB)]
    force = P + sum(m * (g - a) for m, _, a in parts)
    out["shaking.F"] = float(np.hypot(*force))
    out["shaking.M"] = cross(B, P) + sum(cross(G, m * (g - a)) for m, G, a in parts) - I3 * a3
    return out


DYNAMICS = {"omega": 100.0, "masses": (0.5, 1e-4, 1.2, 2e-3, 0.8), "gravity": (0.0, -9.81)}


# -- the four-bar: O2 (0, 0), O4 (100, 0), crank 30, coupler 90, rocker 70, B above the ground line ----

def fourbar(theta_deg, *, r2=30.0, r3=90.0, r4=70.0, d=100.0, px=40.0, py=20.0, load=(0.0, -100.0),
            sense=None):
    """The crank-rocker's pin forces and torque, quasi-static, with the load at P (px along A->B,
    py to its left); ``sense`` the sign of (O4 - A) x (B - A) on the branch (None: B above O2-O4 at
    the drawn 60 deg, whose sign every other angle keeps)."""
    t = math.radians(theta_deg)
    A = np.array([r2 * math.cos(t), r2 * math.sin(t)])
    O4 = np.array([d, 0.0])
    u = O4 - A
    D = np.linalg.norm(u)
    a = (r3**2 - r4**2 + D**2) / (2 * D)
    h = math.sqrt(r3**2 - a**2)
    ex = u / D
    cands = [A + a * ex + h * np.array([-ex[1], ex[0]]), A + a * ex - h * np.array([-ex[1], ex[0]])]
    if sense is None:
        sense = np.sign(cross(O4 - A, max(cands, key=lambda p: p[1]) - A))
    B = next(p for p in cands if np.sign(cross(O4 - A, p - A)) == sense)
    e = (B - A) / r3
    P = A + px * e + py * np.array([-e[1], e[0]])
    A, B, P, O4 = A * MM, B * MM, P * MM, O4 * MM
    L = np.array(load)
    # unknowns: F_O2 (on crank from ground), F_A (on coupler from crank), F_B (on rocker from coupler),
    # F_O4 (on rocker from ground), T
    K = np.zeros((9, 9))
    b = np.zeros(9)
    K[0, [0, 2]] = 1, -1                        # crank: F_O2 - F_A = 0, about O2: A x (-F_A) + T = 0
    K[1, [1, 3]] = 1, -1
    K[2, 2], K[2, 3], K[2, 8] = A[1], -A[0], 1
    K[3, [2, 4]] = 1, -1                        # coupler: F_A - F_B + L = 0, about A: (B - A) x (-F_B) + (P - A) x L = 0
    K[4, [3, 5]] = 1, -1
    b[3:5] = -L
    K[5, 4], K[5, 5] = (B - A)[1], -(B - A)[0]
    b[5] = -cross(P - A, L)
    K[6, [4, 6]] = 1, 1                         # rocker: F_B + F_O4 = 0, about O4: (B - O4) x F_B = 0
    K[7, [5, 7]] = 1, 1
    K[8, 4], K[8, 5] = -(B - O4)[1], (B - O4)[0]
    x = np.linalg.solve(K, b)
    out = {"O2.Fx": x[0], "O2.Fy": x[1], "A.Fx": x[2], "A.Fy": x[3], "B.Fx": x[4], "B.Fy": x[5],
           "O4.Fx": x[6], "O4.Fy": x[7], "effort_theta2": x[8]}
    for j in ("O2", "A", "B", "O4"):
        out[f"{j}.F"] = math.hypot(out[f"{j}.Fx"], out[f"{j}.Fy"])
    return out


CASES = {
    "slider_crank_forces": lambda th, **kw: slider_crank(th, **kw),
    "slider_crank_dynamics": lambda th, **kw: slider_crank(th, **DYNAMICS, **kw),
    "fourbar_load": lambda th, **kw: fourbar(th, **kw),
}


@pytest.fixture(scope="module")
def force_models(problems):
    return {name: mechtol.load(problems / f"{name}.toml") for name in CASES}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_efforts_and_pin_forces_are_newton_eulers_over_the_cycle(force_models, name):
    # issue 39 Done means: at every 30 deg of the crank, each output equals the independent solution to
    # 1e-9 of the largest value it takes over the cycle (round-off of a 9x9 solve: ~1e-15)
    model = force_models[name]
    ours = {th: mechtol.solve(model, at={"theta2": th}).outputs for th in ANGLES}
    theirs = {th: CASES[name](th) for th in ANGLES}
    for key in (k for k in theirs[0] if not k.startswith("shaking")):
        scale = max(abs(theirs[th][key]) for th in ANGLES) or 1.0
        for th in ANGLES:
            assert ours[th][key] == pytest.approx(theirs[th][key], abs=1e-9 * scale), (key, th)


def test_the_static_torque_is_virtual_works_closed_form(force_models):
    # issue 39: effort = -F . dx_B/dtheta2, x_B = r cos(theta) + sqrt(l^2 - (r sin(theta) - e)^2)
    r, l, e, F = 40.0, 120.0, 10.0, -500.0
    model = force_models["slider_crank_forces"]
    for th in ANGLES:
        t = math.radians(th)
        dxb = -r * math.sin(t) - (r * math.sin(t) - e) * r * math.cos(t) / math.sqrt(l**2 - (r * math.sin(t) - e)**2)
        expected = -F * dxb * MM
        assert mechtol.solve(model, at={"theta2": th}).outputs["effort_theta2"] == pytest.approx(expected, abs=1e-9 * 25)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_power_balance_gives_the_same_effort(force_models, name):
    # the second way (virtual work, d'Alembert's where dynamic: the graph's position derivatives, not its
    # equilibrium), to 1e-9 of the largest |effort| over the cycle
    model = force_models[name]
    c = model.compiled
    sols = [mechtol.solve(model, at={"theta2": th}) for th in ANGLES]
    efforts = [s.outputs["effort_theta2"] for s in sols]
    scale = max(abs(v) for v in efforts)
    for s, effort in zip(sols, efforts):
        assert float(c.virtual_work(s.X, s.U, s.q)) == pytest.approx(effort, abs=1e-9 * scale)


DIMENSIONS = {"slider_crank_forces": {"crank_O2_A": "r", "coupler_A_B": "l", "ground_S_offset": "e"},
              "slider_crank_dynamics": {"crank_O2_A": "r", "coupler_A_B": "l", "ground_S_offset": "e"},
              "fourbar_load": {"crank_O2_A": "r2", "coupler_A_B": "r3", "rocker_B_O4": "r4", "ground_O2_O4": "d",
                               "coupler_P_x": "px", "coupler_P_y": "py"}}
NOMINAL = {"r": 40.0, "l": 120.0, "e": 10.0, "r2": 30.0, "r3": 90.0, "r4": 70.0, "d": 100.0, "px": 40.0, "py": 20.0}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_dlm_sensitivities_of_the_torque_are_central_differences_of_newton_euler(force_models, name):
    # h = 1e-5 mm: truncation ~h^2 * T''' ~1e-10, round-off ~1e-16 * |T| / h ~1e-10 N*m/mm: 1e-6 relative
    # to the largest sensitivity is far above both
    model = force_models[name]
    h = 1e-5
    for th in (30, 120, 240):
        s = mechtol.sensitivity(mechtol.solve(model, at={"theta2": th}))
        ours = {p: s.of("effort_theta2")[p] for p in DIMENSIONS[name]}
        theirs = {}
        for p, arg in DIMENSIONS[name].items():
            # (the drawing's centres of mass stay where they are in their links, as in the independent model)
            kw_up, kw_down = {arg: NOMINAL[arg] + h}, {arg: NOMINAL[arg] - h}
            theirs[p] = (CASES[name](th, **kw_up)["effort_theta2"] - CASES[name](th, **kw_down)["effort_theta2"]) / (2 * h)
        scale = max(abs(v) for v in theirs.values())
        for p in ours:
            assert ours[p] == pytest.approx(theirs[p], abs=1e-6 * scale), (th, p)


def test_loads_belong_to_mechanisms_as_drawn(tmp_path):
    # a loop-written file's vectors are not links: nothing to put a load on, said so
    text = ('[parameters]\na = 1.0\n[unknowns]\nx = 1.0\n[equations]\ne = "x = a"\n[outputs]\nx = "x"\n'
            '[loads]\np = { force = [1, 0], at = "A", on = "crank" }\n')
    with pytest.raises(ProblemError, match=r"\[loads\]: forces are found for a mechanism as drawn"):
        mechtol.loads(text)


@pytest.mark.parametrize("entry, message", [
    ('[loads]\np = { force = [1, 0], at = "A" }', r"on = the link the force acts on \(A joins crank, coupler\)"),
    ('[loads]\np = { force = [1, 0], at = "Q", on = "crank" }', r"at = 'Q' is no joint or point"),
    ('[loads]\np = { force = [1, 0], at = "B", on = "crank" }', r"B is not on link crank"),
    ('[loads]\np = { moment = 1 }', r"on = the link the moment acts on"),
    ('[loads]\np = { spring = ["A"], k = 1, free_length = 2 }', r"spring = \[\"P1\", \"P2\"\]"),
    ('[loads]\np = { along = "A", force = 1 }', r"along = 'A': the name of a P or RP joint"),
    ('[loads]\np = { force = [1, 0], moment = 2, on = "crank" }', r"a moment load takes moment, on, not force"),
    ('[loads]\np = { pull = 1 }', r"unknown key 'pull'"),
    ('[mass]\ncrank = { m = 1 }', r"missing G, I"),
    ('[mass]\nground = { m = 1, G = [0, 0], I = 0 }', r"'ground' is not a moving link \(the ground does not move\)"),
    ('[mass]\ncrank = { m = -1, G = [0, 0], I = 0 }', r"m"),
    ('[mass]\ncrank = { density = 7800 }', r"a uniform bar is"),
])
def test_a_bad_load_or_mass_is_refused_where_it_is(problems, entry, message):
    text = (problems / "slider_crank_forces.toml").read_text().split("[loads]")[0]
    text += "\n" + entry + '\n[inputs]\ntheta2 = { drives = ["O2", "A"], value = 60, unit = "deg" }\n'
    with pytest.raises(ProblemError, match=message):
        mechtol.loads(text)


def test_a_torque_limit_over_the_cycle_agrees_with_monte_carlo(force_models):
    # sweep --limit effort_theta2=0.05: the share of builds whose torque leaves +-0.05 N*m of nominal
    # anywhere in the cycle. A force has no rate in the graph: its first-order process is differentiated
    # along the grid (its rate had been taken as 0, which made the first-order answer 1e4 times too small).
    # Tolerance: 3 Monte Carlo standard errors (sqrt(p (1 - p) / 4000) ~ 0.0025) plus the first-order
    # answer's own (its 100,000 directions) and a tenth for the nonlinearity at these tolerances
    model = force_models["slider_crank_dynamics"]
    r = mechtol.cycle_reliability(mechtol.sweep(model, "theta2"), "effort_theta2", limit=0.05, samples=4000, seed=3)
    se = math.sqrt(r.monte_carlo * (1 - r.monte_carlo) / 4000)
    assert 0.01 < r.monte_carlo < 0.05
    assert r.normal == pytest.approx(r.monte_carlo, abs=3 * se + 3 * r.normal_standard_error + 0.1 * r.monte_carlo)
    assert r.pointwise_max <= r.normal <= r.upcrossing_bound


@pytest.mark.parametrize("name", sorted(CASES))
def test_at_a_tenth_of_the_tolerances_monte_carlo_of_the_peak_torque_is_the_rss(force_models, name):
    # issue 39 Done means: at tolerances a tenth of the declared ones, the Monte Carlo standard
    # deviation of the torque at its peak (20,000 samples) within 5 % of the RSS: the standard error of
    # a standard deviation from 20,000 normal samples is 0.5 %, and the model is linear to ~1e-3 there
    model = force_models[name]
    peak = max(range(0, 360, 5), key=lambda th: abs(CASES[name](th)["effort_theta2"]))
    tenth = model.with_tolerances({p: 0.1 * model.parameters[p].tol for p in model.parameters if model.parameters[p].tol})
    sol = mechtol.solve(tenth, at={"theta2": peak})
    rss = mechtol.sensitivity(sol).rss[tenth.compiled.index("outputs", "effort_theta2")]
    mc = mechtol.monte_carlo(sol, samples=20_000, seed=11)
    assert mc.solved == 20_000 and not any(mc.failed.values())
    assert mc.std[mc.output_names.index("effort_theta2")] == pytest.approx(rss, rel=0.05)


def test_a_slider_driver_pushes_with_the_force_virtual_work_gives(problems):
    # the block driven along its slot against a 5 N*m moment on the crank: F ds + M dtheta = 0, so the
    # effort (N, along +travel) is -M / (dx_B/dtheta) (closed form above, per metre); to 1e-9 relative
    text = (problems / "slider_crank_forces.toml").read_text().split("[links]")[0]
    text += '[loads]\nbrake = { moment = 5, on = "crank" }\n[inputs]\ns = { drives = "S", unit = "mm" }\n'
    model = mechtol.loads(text)
    r, l, e = 40.0, 120.0, 10.0
    for th in (40, 60, 100, 140):           # the drawing's assembly (the crank above the slider's line)
        t = math.radians(th)
        x_b = r * math.cos(t) + math.sqrt(l**2 - (r * math.sin(t) - e)**2)
        dxb = -r * math.sin(t) - (r * math.sin(t) - e) * r * math.cos(t) / math.sqrt(l**2 - (r * math.sin(t) - e)**2)
        sol = mechtol.solve(model, at={"s": x_b})
        assert sol.unknowns["phi_crank"] == pytest.approx(th, abs=1e-7)
        expected = -5.0 / (dxb * MM)
        assert sol.outputs["effort_s"] == pytest.approx(expected, rel=1e-9)
        assert float(model.compiled.virtual_work(sol.X, sol.U, sol.q)) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_cycles_peaks_rms_and_shaking_are_the_independent_ones(force_models, name):
    # cycle_forces over the problem's sweep (0..360 by 5 deg): the effort's peak, where it is and its RMS
    # (trapezoid rule) from the independent solution at the same positions; the shaking force and moment
    # on the ground by the whole mechanism's balance (loads + weights - sum m a_G; their moments about
    # the origin, less the actuator's reaction): for the quasi-static problems, the load itself
    model = force_models[name]
    sw = mechtol.sweep(model, "theta2")
    got = mechtol.cycle_forces(sw)
    theirs = np.array([CASES[name](th)["effort_theta2"] for th in sw.values])
    e = got.efforts["effort_theta2"]
    k = int(np.argmax(np.abs(theirs)))
    assert e["peak"] == pytest.approx(abs(theirs[k]), rel=1e-9) and e["at"] == sw.values[k]
    assert e["rms"] == pytest.approx(math.sqrt(np.trapezoid(theirs**2, sw.values) / 360.0), rel=1e-9)
    assert e["virtual_work_difference"] <= 1e-9 * e["peak"]
    for j in ("O2", "A", "B"):
        peak = max(CASES[name](th)[f"{j}.F"] for th in sw.values)
        assert got.joints[f"{j}.F"]["peak"] == pytest.approx(peak, rel=1e-9)
    if name == "fourbar_load":                  # the 100 N load at P, and its moment about the origin
        moment = sw.output("P.x") * MM * -100.0
        assert got.shaking["force_peak"] == pytest.approx(100.0, rel=1e-9) and got.shaking["force_rms"] == pytest.approx(100.0)
        assert got.shaking["moment_peak"] == pytest.approx(np.max(np.abs(moment)), rel=1e-9)
    else:
        force = np.array([CASES[name](th)["shaking.F"] for th in sw.values])
        moment = np.array([CASES[name](th)["shaking.M"] for th in sw.values])
        assert got.shaking["force_peak"] == pytest.approx(force.max(), rel=1e-9)
        assert got.shaking["force_rms"] == pytest.approx(math.sqrt(np.trapezoid(force**2, sw.values) / 360.0), rel=1e-9)
        assert got.shaking["moment_peak"] == pytest.approx(np.abs(moment).max(), rel=1e-9)
        if name == "slider_crank_forces":      # (-500, 0) N at B on the line y = 10 mm: 5 N*m throughout
            assert got.shaking["force_peak"] == pytest.approx(500.0) and got.shaking["moment_rms"] == pytest.approx(5.0)


def test_the_report_page_shows_the_forces(problems, tmp_path):
    # the report's Forces section: the efforts two ways at the position and the cycle's peaks, the
    # same numbers cycle_forces gives (6 significant digits, the page's rounding)
    from mechtol.cli import main

    problem = problems / "slider_crank_dynamics.toml"
    assert main(["report", str(problem), "--format", "html", "--out", str(tmp_path / "r"), "--samples", "2000",
                 "--quiet"]) == 0
    page = (tmp_path / "r" / "report.html").read_text()
    section = page[page.index("<h2>Forces</h2>"):]
    section = section[:section.index("<h2>", 5)]
    model = mechtol.load(problem)
    forces = mechtol.cycle_forces(mechtol.sweep(model, "theta2"))
    assert "two ways" in section and "<img" in section
    assert f"{forces.efforts['effort_theta2']['signed']:.6g}" in section
    assert f"{forces.joints['O2.F']['peak']:.6g}" in section


def test_tolerances_allocated_against_the_torque_and_a_bearing_load(force_models):
    # slider_crank_dynamics' [specs]: the torque's 3-sigma <= 0.05 N*m and the crank bearing's worst
    # case <= 1 N over the turn, a cycle stall share <= 0.1 %. The allocation's claims checked on the
    # allocated model by the DLM along an independent sweep (to 1e-6: IPOPT's constraint tolerance)
    model = force_models["slider_crank_dynamics"]
    a = mechtol.allocate(model)
    assert all(s.met for s in a.specs.values())
    allocated = model.with_tolerances(a.tolerances)
    c = allocated.compiled
    sens = mechtol.sensitivity_along(mechtol.sweep(allocated, "theta2"))
    torque = max(3 * s.rss[c.index("outputs", "effort_theta2")] for s in sens)
    bearing = max(s.worst_case[c.index("outputs", "O2.F")] for s in sens)
    assert torque <= 0.05 * (1 + 1e-6) and bearing <= 1.0 * (1 + 1e-6)
    assert max(torque / 0.05, bearing / 1.0) == pytest.approx(1.0, abs=1e-6)     # one of them binds
    assert all(b.cost >= a.cost for b in a.baselines.values() if b.feasible)


def test_an_imported_mechanism_takes_loads(tmp_path):
    # a PMKS import (an inclined slider-crank) with a force along its slot and a weight at a coupler
    # point: effort_input1 against virtual work by central differences of the solved positions alone,
    # -(F ds/dq + W . dP/dq) (h = 1e-4 deg: truncation ~1e-9 relative)
    from pathlib import Path

    from mechtol.cli import main

    source = Path(__file__).parent / "data" / "pmks" / "slider_crank_inclined.txt"
    out = tmp_path / "imported.toml"
    assert main(["import", "pmks", str(source), "--out", str(out), "--quiet"]) == 0
    out.write_text(out.read_text() + '\n[loads]\npush = { along = "J3", force = -100 }\n'
                   'weight = { force = [0, -20], at = "J4" }\n')
    model = mechtol.load(out)
    q0 = model.inputs["input1"].value
    h = 1e-4
    for dq in (0.0, 60.0, 200.0):
        sol = mechtol.solve(model, at={"input1": q0 + dq})
        up, down = (mechtol.solve(model, at={"input1": q0 + dq + s}).outputs for s in (h, -h))
        ds = (up["travel_J3"] - down["travel_J3"]) / math.radians(2 * h) * MM
        dy = (up["J4.y"] - down["J4.y"]) / math.radians(2 * h) * MM
        expected = -(-100.0 * ds + -20.0 * dy)
        assert sol.outputs["effort_input1"] == pytest.approx(expected, rel=1e-7, abs=1e-9)
        assert mechtol.effort_check(sol)[0].agrees


def test_a_force_output_takes_a_rating(problems):
    # [outputs] may set the limits of a force the loads give (a motor's rating), nothing else of it; the
    # share of builds whose torque passes 31 N*m anywhere: the true peak, 30.978 N*m at 262.5 deg between
    # the 5-deg grid's positions, is one sigma (0.022 N*m) below it. Monte Carlo (refined between the
    # positions) and first order agree within 3 standard errors and the first order's own
    text = (problems / "slider_crank_dynamics.toml").read_text()
    model = mechtol.loads(text + '\n[outputs]\neffort_theta2 = { lsl = -31, usl = 31 }\n"O2.F" = { usl = 1300 }\n')
    assert (model.outputs["effort_theta2"].lsl, model.outputs["effort_theta2"].usl) == (-31.0, 31.0)
    assert model.outputs["O2.F"].usl == 1300.0
    r = mechtol.cycle_reliability(mechtol.sweep(model, "theta2"), "effort_theta2", samples=4000, seed=2)
    se = math.sqrt(r.monte_carlo * (1 - r.monte_carlo) / 4000)
    assert 0.1 < r.monte_carlo < 0.25
    assert r.normal == pytest.approx(r.monte_carlo, abs=3 * se + 3 * r.normal_standard_error)
    for bad, message in (('effort_theta2 = { expr = "1" }', "only its specification limits"),
                         ('effort_theta2 = { lsl = 5, usl = 1 }', "must be below")):
        with pytest.raises(ProblemError, match=message):
            mechtol.loads(text + "\n[outputs]\n" + bad + "\n")


def test_a_uniform_bar_is_its_density_times_its_volume(problems):
    # the coupler as a steel bar (7800 kg/m^3, 20 mm^2) between A and B: m = rho A l, G at its middle,
    # I = m l^2 / 12, against the independent Newton-Euler with those values at 100 rad/s
    text = (problems / "slider_crank_forces.toml").read_text().split("[loads]")[0]
    text += ('[mass]\ncoupler = { density = 7800, area = 20 }\n[loads]\npress = { force = [-500, 0], at = "B", '
             'on = "block" }\n[inputs]\ntheta2 = { drives = ["O2", "A"], value = 60, unit = "deg", speed = 100, '
             'speed_unit = "rad/s" }\n')
    model = mechtol.loads(text)
    m3 = 7800 * 20e-6 * 0.120
    for th in (30, 150, 260):
        ours = mechtol.solve(model, at={"theta2": th}).outputs
        theirs = slider_crank(th, omega=100.0, masses=(0.0, 0.0, m3, m3 * 0.120**2 / 12, 0.0))
        for key in ("effort_theta2", "A.Fx", "A.Fy", "B.F", "S.N"):
            assert ours[key] == pytest.approx(theirs[key], rel=1e-9, abs=1e-9), (th, key)


def test_a_spring_does_the_work_of_its_tension(problems):
    # a spring (2000 N/m, free 50 mm) from a ground point to the coupler's pin B: quasi-static, the
    # torque's work balances the spring's, effort dtheta - T dl = 0, so effort = T dl/dtheta (tension
    # T = k (l - l0), l its length), dl/dtheta by central differences of the solved positions alone
    # (h = 1e-4 deg: truncation ~1e-9 relative)
    text = (problems / "slider_crank_forces.toml").read_text().split("[loads]")[0]
    text = text.replace("[links]", 'H  = { at = [60.0, 60.0], links = ["ground"] }\n\n[links]')
    text += ('[loads]\nspring = { spring = ["H", "B"], k = 2000, free_length = 50, on = ["ground", "block"] }\n'
             '[inputs]\ntheta2 = { drives = ["O2", "A"], value = 60, unit = "deg" }\n')
    model = mechtol.loads(text)
    h = 1e-4
    for th in (40, 100, 170):
        def length(t):
            o = mechtol.solve(model, at={"theta2": t}).outputs
            return math.hypot(o["B.x"] - 60.0, o["B.y"] - 60.0) * MM
        L = length(th)
        dl = (length(th + h) - length(th - h)) / math.radians(2 * h)
        expected = 2000.0 * (L - 0.050) * dl
        assert mechtol.solve(model, at={"theta2": th}).outputs["effort_theta2"] == pytest.approx(expected, rel=1e-7)
