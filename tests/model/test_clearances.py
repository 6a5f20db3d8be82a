"""Joint clearances and geometric tolerance zones (issue 14), against closed forms.

The offset slider-crank of problems/slider_crank_clearance*.toml has closed forms for
everything: with the crank pin at P = r2 @ theta2 and the coupler's bore at P - v,

    x = P_x - v_x + sqrt(r3^2 - (e - P_y + v_y)^2),    dx/dv = -(1, tan theta3),

so the clearance's worst case is c_max / cos(theta3), its variance E[c^2]/2 / cos^2(theta3),
and a force-closed pin (v along the compressed coupler) shortens the coupler by c. The
references below are numpy evaluations of these formulas, not mechtol's graph.
"""

import json
import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis.montecarlo import sample
from mechtol.cli import main
from mechtol.errors import MechtolError, ProblemError
from mechtol.model import clearances
from references import slider_crank_x

THETA2 = math.radians(60.0)
R2, R3, E = 20.0, 70.0, 10.0
TOL = {"r2": 0.05, "r3": 0.10, "e": 0.05}
PIN, HOLE, D_TOL = 5.970, 6.020, 0.010        # normal, sigma = tol / 3
C_MEAN, C_MAX = (HOLE - PIN) / 2, (HOLE + D_TOL - PIN + D_TOL) / 2
C2 = C_MEAN**2 + 2 * (D_TOL / 3) ** 2 / 4     # E[c^2] = E[c]^2 + Var(c), Var(c) = (s_h^2 + s_p^2) / 4


def slider_x(r2, r3, e, vx=0.0, vy=0.0, theta2=THETA2):
    """The slider's position, closed form (the coupler starts at the bore, P - v)."""
    return slider_crank_x(r2, r3, e + vy, theta2) - vx


def theta3(r2=R2, r3=R3, e=E, theta2=THETA2):
    return math.asin((e - r2 * math.sin(theta2)) / r3)


@pytest.fixture(scope="module")
def random_model(problems):
    return mechtol.load(problems / "slider_crank_clearance.toml")


@pytest.fixture(scope="module")
def force_model(problems):
    return mechtol.load(problems / "slider_crank_clearance_force.toml")


# -- the block and its statistics ------------------------------------------------------------


def test_block_is_two_columns_with_the_closed_form_covariance(random_model):
    c = random_model.compiled
    (b,) = c.blocks
    assert c.parameter_names[b.columns[0]] == "crank_pin.x" and c.parameter_names[b.columns[1]] == "crank_pin.y"
    assert b.radius == pytest.approx(C_MAX, rel=1e-12)
    # random contact: Cov(v) = E[c^2] / 2 I (the direction is uniform on the circle)
    assert b.sigma**2 == pytest.approx(C2 / 2, rel=1e-12)
    assert c.draws == c.varied.size + 2
    assert not c.involved[c.parameter_names.index("d_pin")]      # a diameter acts through c only


def test_random_contact_draws_lie_on_the_circle_with_the_stated_covariance(random_model):
    c = random_model.compiled
    n = 200_000
    X = sample(random_model, n, seed=7)
    ix, iy = c.blocks[0].columns
    pin, hole = X[c.parameter_names.index("d_pin")], X[c.parameter_names.index("d_hole")]
    # the pin touches its hole: |v| = c = (hole - pin) / 2, sample by sample
    np.testing.assert_allclose(np.hypot(X[ix], X[iy]), (hole - pin) / 2, rtol=1e-12)
    # E[v] = 0, Cov(v) = E[c^2]/2 I. The standard error of a mean of v_x^2 is about
    # E[c^2] sqrt(1/8 n) (v_x = c cos phi: Var(cos^2) = 1/8); 5 of them
    se = C2 / math.sqrt(8 * n)
    assert abs(np.mean(X[ix] ** 2) - C2 / 2) < 5 * se
    assert abs(np.mean(X[iy] ** 2) - C2 / 2) < 5 * se
    assert abs(np.mean(X[ix] * X[iy])) < 5 * se
    assert abs(np.mean(X[ix])) < 5 * math.sqrt(C2 / 2 / n)


def test_dlm_of_the_clearance_is_the_closed_form(random_model):
    sens = mechtol.sensitivity(mechtol.solve(random_model, at={"theta2": 60}))
    t3 = theta3()
    S = sens.of("x")
    assert S["crank_pin.x"] == pytest.approx(-1.0, abs=1e-12)
    assert S["crank_pin.y"] == pytest.approx(-math.tan(t3), rel=1e-10)
    assert S["d_pin"] == 0.0 and S["d_hole"] == 0.0
    k = sens.output_names.index("x")
    dims = sum(abs(S[p]) * t for p, t in TOL.items())
    # worst case (4.17) plus the support function of the disc: c_max ||dx/dv|| = c_max / cos theta3
    assert sens.worst_case[k] == pytest.approx(dims + C_MAX / math.cos(t3), rel=1e-10)
    var = sum((S[p] * t / 3) ** 2 for p, t in TOL.items()) + C2 / 2 / math.cos(t3) ** 2
    assert sens.rss[k] == pytest.approx(math.sqrt(var), rel=1e-10)
    # one contribution per joint: the diameters are counted in it, not beside it
    assert sens.sources == ("r2", "r3", "e", "crank_pin")
    share = dict(zip(sens.sources, sens.source_contribution[k]))
    assert share["crank_pin"] == pytest.approx(C2 / 2 / math.cos(t3) ** 2 / var, rel=1e-10)
    assert sum(share.values()) == pytest.approx(1.0)


def test_monte_carlo_against_a_closed_form_monte_carlo(random_model):
    mc = mechtol.monte_carlo(mechtol.solve(random_model, at={"theta2": 60}), samples=40_000, seed=3)
    assert mc.solved == mc.samples
    rng = np.random.default_rng(12345)            # an independent stream through the formula
    n = 400_000
    r2, r3, e = (v + t / 3 * rng.standard_normal(n) for v, t in ((R2, 0.05), (R3, 0.10), (E, 0.05)))
    c = ((HOLE + D_TOL / 3 * rng.standard_normal(n)) - (PIN + D_TOL / 3 * rng.standard_normal(n))) / 2
    phi = rng.uniform(0, 2 * np.pi, n)
    x = slider_x(r2, r3, e, c * np.cos(phi), c * np.sin(phi))
    k = mc.output_names.index("x")
    sd = x.std()
    # standard errors: of a mean sd/sqrt(n); of a standard deviation about sd/sqrt(2n); 4 of them
    assert abs(mc.mean[k] - x.mean()) < 4 * sd * math.sqrt(1 / mc.samples + 1 / n)
    assert abs(mc.std[k] - sd) < 4 * sd * math.sqrt(1 / (2 * mc.samples) + 1 / (2 * n))


def _scaled(k):
    """The slider-crank with every tolerance and the clearance scaled by k."""
    m = mechtol.Model("scaled")
    for name, nominal in (("r2", R2), ("r3", R3), ("e", E)):
        m.parameter(name, nominal, tol=TOL[name] * k)
    m.parameter("d_pin", PIN, tol=D_TOL * k)
    m.parameter("d_hole", PIN + (HOLE - PIN) * k, tol=D_TOL * k)
    m.clearance("J", pin="d_pin", hole="d_hole")
    m.input("theta2", 60, unit="deg")
    m.unknown("theta3", -6, unit="deg")
    m.unknown("x", 80)
    m.loop(["r2 @ theta2", "-J", "r3 @ theta3", "-x @ 0", "-e @ 90deg"])
    m.output("x", "x")
    return m


def test_nonlinear_worst_case_is_the_closed_form_maximum():
    sol = mechtol.solve(_scaled(1.0))
    opt = mechtol.optimize(sol, outputs=["x"], objective="direction", direction=[1.0])
    # reference: every vertex of (r2, r3, e) with v on its worst-case circle, every 0.01 degree
    phi = np.radians(np.arange(0, 360, 0.01))
    best = max(slider_x(R2 + s2 * 0.05, R3 + s3 * 0.10, E + se * 0.05, C_MAX * np.cos(phi),
                        C_MAX * np.sin(phi)).max()
               for s2 in (-1, 1) for s3 in (-1, 1) for se in (-1, 1))
    # the grid misses the optimum by at most C_MAX (1 - cos 0.005 deg) / cos theta3 ~ 1e-10 mm
    assert opt.deviation[0] == pytest.approx(best - slider_x(R2, R3, E), abs=1e-9)
    assert opt.parameters["d_hole"] == pytest.approx(HOLE + D_TOL) and opt.parameters["d_pin"] == pytest.approx(
        PIN - D_TOL)
    assert math.hypot(opt.parameters["J.x"], opt.parameters["J.y"]) == pytest.approx(C_MAX, rel=1e-8)


def test_linear_and_nonlinear_worst_cases_agree_to_second_order():
    gaps = []
    for k in (1.0, 0.5):
        sol = mechtol.solve(_scaled(k))
        linear = mechtol.sensitivity(sol).worst_case[0]
        nonlinear = mechtol.optimize(sol, outputs=["x"], objective="direction", direction=[1.0]).deviation[0]
        assert nonlinear == pytest.approx(linear, rel=1e-3)
        gaps.append(nonlinear - linear)
    # halving every tolerance and the clearance quarters the gap: it is of second order
    assert gaps[0] / gaps[1] == pytest.approx(4.0, rel=0.05)


def test_vertices_put_each_joint_on_a_grid_of_directions(random_model):
    sol = mechtol.solve(random_model, at={"theta2": 60})
    v = mechtol.vertices(sol, directions=4)
    assert v.parameter_names == ("r2", "r3", "e")            # the diameters have no vertices
    assert v.block_names == ("crank_pin",) and len(v.deviations) == 2**3 * 4
    assert sorted(set(v.angles[:, 0])) == [0.0, 90.0, 180.0, 270.0]
    # each vertex through the closed form
    ref = np.array([slider_x(R2 + s[0] * 0.05, R3 + s[1] * 0.10, E + s[2] * 0.05, C_MAX * math.cos(math.radians(a)),
                             C_MAX * math.sin(math.radians(a))) for s, a in zip(v.signs, v.angles[:, 0])])
    k = v.output_names.index("x")
    np.testing.assert_allclose(v.deviations[:, k], ref - slider_x(R2, R3, E), atol=1e-9)
    with pytest.raises(mechtol.ArgumentError):
        mechtol.vertices(sol, directions=1)
    with pytest.raises(MechtolError, match="directions"):
        mechtol.vertices(sol, max_vertices=32)


# -- force-closed: the contact direction from the equilibrium ---------------------------------


def test_force_closed_pin_shortens_the_two_force_coupler_by_c(force_model):
    sol = mechtol.solve(force_model, at={"theta2": 60})
    # the mechanism as built is the slider-crank with coupler r3 - c (mean clearance)
    assert sol.outputs["x"] == pytest.approx(slider_x(R2, R3 - C_MEAN, E), abs=1e-9)
    t3 = theta3(r3=R3 - C_MEAN)
    assert sol.unknowns["Fc"] == pytest.approx(50.0 / math.cos(t3), rel=1e-10)
    S = mechtol.sensitivity(sol).of("x")
    # dx/dL = 1/cos theta3 for the effective length L = r3 - (hole - pin)/2
    assert S["d_hole"] == pytest.approx(-0.5 / math.cos(t3), rel=1e-9)
    assert S["d_pin"] == pytest.approx(0.5 / math.cos(t3), rel=1e-9)
    assert S["r3"] == pytest.approx(1 / math.cos(t3), rel=1e-9)
    assert force_model.compiled.blocks == ()                  # no random vector: the direction is solved


def test_force_closed_shift_from_the_ideal_mechanism(force_model):
    result = mechtol.compare(mechtol.solve(force_model, at={"theta2": 60}), methods=["dlm"])
    assert result.ideal.outputs["x"] == pytest.approx(slider_x(R2, R3, E), abs=1e-9)
    assert result.shift["x"] == pytest.approx(slider_x(R2, R3 - C_MEAN, E) - slider_x(R2, R3, E), abs=1e-9)
    # the ideal model closes the joint and changes nothing else
    ideal = clearances.ideal(force_model)
    assert ideal.clearances["crank_pin"].radial == 0.0 and force_model.clearances["crank_pin"].pin == "d_pin"
    assert set(ideal.parameters) == set(force_model.parameters)


def test_force_closed_direction_flips_with_the_load():
    # a tension link: the pin bears the other way and lengthens the link by c
    for sign in (1.0, -1.0):
        m = mechtol.Model("link")
        m.parameter("L", 10.0, tol=0.01)
        m.parameter("F", 5.0 * sign)
        m.clearance("J", radial=0.02, model="force", reaction=["F", "0"])
        m.unknown("x", 10.0)
        m.unknown("y", 0.0)
        m.loop(["L @ 0", "J", "-x @ 0", "-y @ 90deg"])
        m.output("x", "x")
        assert mechtol.solve(m).outputs["x"] == pytest.approx(10.0 + 0.02 * sign, abs=1e-12)


# -- geometric zones ---------------------------------------------------------------------------


def _pivot(distribution):
    """A ground pivot in a position zone of diameter 0.1 mm: the output is the pivot itself."""
    m = mechtol.Model("pivot")
    m.parameter("a", 10.0, tol=0.02)
    m.feature("O", "position", 0.1, distribution=distribution)
    m.unknown("x", 10.0)
    m.unknown("y", 0.0)
    m.loop(["a @ 0", "O", "-x @ 0", "-y @ 90deg"])
    m.output("P", vector=["x @ 0", "y @ 90deg"])
    return m


@pytest.mark.parametrize("distribution, sd", [("uniform", 0.05 / 2), ("normal", 0.05 / 3)])
def test_position_zone_statistics(distribution, sd):
    m = _pivot(distribution)
    sol = mechtol.solve(m)
    sens = mechtol.sensitivity(sol)
    # uniform in the disc of radius R = t/2: Var = R^2/4 per axis; normal: 3 sigma at the edge
    assert sens.rss[1] == pytest.approx(sd, rel=1e-12)
    assert sens.worst_case[1] == pytest.approx(0.05, rel=1e-12)          # R ||(0, 1)||
    assert sens.worst_case[0] == pytest.approx(0.02 + 0.05, rel=1e-12)
    X = sample(m, 100_000, seed=11)
    ix, iy = m.compiled.blocks[0].columns
    r = np.hypot(X[ix], X[iy])
    if distribution == "uniform":
        assert r.max() <= 0.05
        # P(r < R/2) = 1/4 for a uniform disc; binomial standard error sqrt(p(1-p)/n), 5 of them
        assert abs(np.mean(r < 0.025) - 0.25) < 5 * math.sqrt(0.25 * 0.75 / 1e5)
    se = sd**2 * math.sqrt(2 / 1e5)            # of a normal's variance; the disc's is smaller
    assert abs(np.var(X[iy]) - sd**2) < 5 * se


def test_flatness_zone_is_an_offset_along_the_normal():
    m = mechtol.Model("guide")
    m.parameter("h", 10.0, tol=0.05)
    m.feature("guide", "flatness", 0.04, normal="90deg")
    m.unknown("x", 0.0)
    m.unknown("y", 10.0)
    m.loop(["h @ 90deg", "guide", "-y @ 90deg", "-x @ 0"])
    m.output("y", "y")
    p = m.parameters["guide"]
    # the zone's offset is an ordinary parameter: nominal 0, within +-t/2, uniform
    assert (p.nominal, p.tol, p.distribution) == (0.0, 0.02, "uniform")
    assert m.compiled.blocks == ()
    sens = mechtol.sensitivity(mechtol.solve(m))
    assert sens.of("y")["guide"] == pytest.approx(1.0, rel=1e-12)          # along its normal, +y
    assert sens.rss[0] == pytest.approx(math.hypot(0.05 / 3, 0.02 / math.sqrt(3)), rel=1e-12)


# -- the problem file and its errors -----------------------------------------------------------

BASE = """
[parameters]
a = 1.0
d_pin = { nominal = 5.97, tol = 0.01 }
d_hole = { nominal = 6.02, tol = 0.01 }
[unknowns]
x = 1.0
y = 0.0
[[loop]]
vectors = ["a @ 0", "J", "-x @ 0", "-y @ 90deg"]
[outputs]
x = "x"
"""


@pytest.mark.parametrize("table, message", [
    ('[clearances]\nJ = { pin = "d_pin", model = "random" }', "both the pin and the hole"),
    ('[clearances]\nJ = { pin = "d_pin", hole = "d_hole", radial = 0.1 }', "one of the two"),
    ('[clearances]\nJ = { pin = "d_pin", hole = "d_hole", model = "rondom" }', "did you mean 'random'"),
    ('[clearances]\nJ = { pin = "d_pin", hole = "d_hole", model = "force" }', "reaction"),
    ('[clearances]\nJ = { pin = "d_pin", hole = "d_hole", reaction = ["1", "0"] }', "force-closed"),
    ('[clearances]\nJ = { pin = "d_hole", hole = "d_pin" }', "pin is larger than its hole"),
    ('[clearances]\nJ = { pin = "dpin", hole = "d_hole" }', "'dpin' is not a declared parameter"),
    ('[clearances]\nJ = { radial = -0.1 }', "not negative"),
    ('[clearances]\nJ = { radial = 0.1, fit = "H7" }', "unknown key 'fit'"),
    ('[clearances]\nJ = 0.1', "a clearance is a table"),
    ('[features]\nJ = { position = 0.1, flatness = 0.1 }', "give one zone"),
    ('[features]\nJ = { flatness = 0.1 }', "normal"),
    ('[features]\nJ = { position = 0.1, normal = "0" }', "no normal"),
    ('[features]\nJ = { position = -0.1 }', "positive"),
    ('[features]\nJ = { position = 0.1, distribution = "triangular" }', "'uniform' or 'normal'"),
    ('[clearances]\nK = { radial = 0.1 }', "not a vector term"),
])
def test_bad_clearances_are_located(table, message):
    with pytest.raises(ProblemError, match=message):
        mechtol.loads(BASE + table)


def test_a_name_is_declared_once():
    with pytest.raises(ProblemError, match="declared twice"):
        mechtol.loads(BASE + '[clearances]\nJ = { radial = 0.1 }\n[features]\nJ = { position = 0.1 }')


def test_analyses_that_cannot_take_a_block_say_so(random_model):
    sol = mechtol.solve(random_model, at={"theta2": 60})
    with pytest.raises(MechtolError, match="clearances"):
        mechtol.second_order(sol)
    with pytest.raises(MechtolError, match="clearances"):
        mechtol.form(sol, "x", 80.0)


# -- the command line (the done-means) -------------------------------------------------


def test_analyze_json_includes_the_clearance(capsys, problems):
    code = main(["analyze", str(problems / "slider_crank_clearance.toml"), "--at", "theta2=60", "--json",
                 "--samples", "4000"])
    out, err = capsys.readouterr()
    assert code == 0
    data = json.loads(out)
    for key in ("worst_case", "rss", "vertex", "optimize", "mc", "contribution", "sensitivity"):
        assert data[key] is not None
    assert set(data["contribution"]["x"]) == {"r2", "r3", "e", "crank_pin"}     # one entry per joint
    assert {"crank_pin.x", "crank_pin.y"} <= set(data["sensitivity"]["x"])     # its 2-column block
    assert data["worst_case"]["x"] == pytest.approx(
        sum(abs(data["sensitivity"]["x"][p]) * t for p, t in TOL.items()) + C_MAX / math.cos(theta3()), rel=1e-9)
    assert data["mc"]["solved"] == 4000
    assert data["optimize"]["status"] == "Solve_Succeeded"
    assert "clearance" not in data              # random contact: the nominal is the ideal mechanism


def test_analyze_json_force_closed_gives_the_shift(capsys, problems):
    code = main(["analyze", str(problems / "slider_crank_clearance_force.toml"), "--at", "theta2=60", "--json",
                 "--samples", "2000"])
    data = json.loads(capsys.readouterr()[0])
    assert code == 0
    assert data["clearance"]["shift"]["x"] == pytest.approx(
        slider_x(R2, R3 - C_MEAN, E) - slider_x(R2, R3, E), abs=1e-9)
    assert data["mc"]["solved"] == 2000 and data["rss"]["x"] > 0


# -- the reproduction (results/clearance) ----------------------------------------------------


@pytest.fixture(scope="module")
def study():
    from mechtol.reproduce.clearance import clearance_study

    return clearance_study()


def test_study_without_pins_is_figure_4_1(study, fig41):
    # closing the pins gives the Figure 4.1 mechanism exactly, and its DLM box is fig4.2's
    assert study["closed_pins_match_plain_model"] < 1e-12
    plain = mechtol.sensitivity(mechtol.solve(fig41, at={"theta6": 120}))
    assert study["point"]["without"]["dlm_box"] == pytest.approx(plain.worst_case[:2].tolist(), rel=1e-12)


def test_study_monte_carlo_confirms_the_pins_statistics(study):
    p = study["point"]
    n = p["mc"]["samples"]
    assert p["mc"]["solved"] == n
    # the directions drawn through the nonlinear equations: sigma within 4 standard errors (sd/sqrt(2n))
    for mc_sd, dlm_sd in zip(p["mc"]["std"], p["with"]["rss_sigma"]):
        assert abs(mc_sd - dlm_sd) < 4 * dlm_sd / math.sqrt(2 * n)
    assert max(abs(z) for z in study["band"]["mc_check"]["z"]) < 4
    # the pins widen every worst case and every band
    for k in range(2):
        assert p["with"]["dlm_box"][k] > p["without"]["dlm_box"][k]
    assert all(a > b for a, b in zip(study["band"]["with"]["worst_case_normal"],
                                      study["band"]["without"]["worst_case_normal"]))
    assert p["with"]["optimize"]["magnitude"] >= p["with"]["vertices"]["max_magnitude"] - 1e-9


def test_study_slider_crank_and_parallel(study, problems):
    s = study["slider_crank"]
    assert s["force"]["shift_x"] == pytest.approx(slider_x(R2, R3 - C_MEAN, E) - slider_x(R2, R3, E), abs=1e-9)
    assert s["random"]["worst_case"] - s["random"]["worst_case_links"] == pytest.approx(
        C_MAX / math.cos(theta3()), rel=1e-9)
    q = study["parallel"]
    assert sum(q["variance_share"].values()) == pytest.approx(1.0, abs=1e-12)
    # the pins closed, the mechanism is the thesis' Chapter 5 model (parallel_compliant.toml)
    plain = mechtol.solve(mechtol.load(problems / "parallel_compliant.toml")).outputs["Fx"]
    assert q["ideal_Fx"] == pytest.approx(plain, rel=1e-10)


def test_allocation_with_the_fit(random_model):
    from mechtol.analysis.dlm import sensitivity_along

    result = mechtol.allocate(random_model)
    assert {"d_pin", "d_hole"} <= set(result.tolerances)
    # the allocated tolerances, put back in the model: its own DLM worst case (the block's
    # c_max ||S_k|| from the new diameters' tolerances) is what the allocation promised
    m = random_model.with_tolerances(result.tolerances)
    k = m.compiled.index("outputs", "x")
    worst = max(s.worst_case[k] for s in sensitivity_along(mechtol.sweep(m, "theta2")))
    assert worst == pytest.approx(result.specs["stroke"].achieved, rel=1e-9)
    assert worst == pytest.approx(0.1, rel=1e-6)
    # through the nonlinear equations (vertices and IPOPT over the pin's direction): within the
    # DLM's second-order error of the limit (the gap above is ~1e-4 of the worst case)
    check = mechtol.verify(random_model, result)["stroke"]
    assert check.nonlinear_worst == pytest.approx(0.1, rel=2e-3)


def test_report_page_shows_the_shift(capsys, problems, tmp_path):
    code = main(["report", str(problems / "slider_crank_clearance_force.toml"), "--out", str(tmp_path),
                 "--samples", "1000", "--quiet"])
    capsys.readouterr()
    assert code == 0
    page = (tmp_path / "report.md").read_text()
    assert "## As built" in page and "crank_pin (force)" in page


def test_sweep_json_gives_the_mobility_band(capsys, problems):
    # thesis Figure 4.4's band with the pins: the worst case along the normal includes c_max ||u^T S_J||
    data = {}
    for name in ("fourbar_fig41.toml", "fourbar_fig41_clearance.toml"):
        assert main(["sweep", str(problems / name), "--json"]) == 0
        data[name] = json.loads(capsys.readouterr()[0])
    plain, pins = data["fourbar_fig41.toml"], data["fourbar_fig41_clearance.toml"]
    assert plain["values"] == pins["values"]
    assert all(b > a for a, b in zip(plain["worst_case_normal_error"], pins["worst_case_normal_error"]))
    assert all(b > a for a, b in zip(plain["max_normal_error"], pins["max_normal_error"]))


def test_a_clearance_no_loop_names_is_reported(caplog):
    m = mechtol.Model("unused")
    m.parameter("a", 1.0, tol=0.1)
    m.clearance("J", radial=0.1)
    m.unknown("x", 1.0)
    m.equation("x = a")
    m.output("x", "x")
    with caplog.at_level("WARNING"):
        m.check()
    assert "[clearances] J appears in no loop" in caplog.text
