"""Velocity and acceleration variation (issue 27): rates of the solution in the graph, and every method.

References apart from the code path: the offset slider-crank's closed form (values, and its
sensitivities by central differences of the closed form), and the Fig. 4.1 point's position solve
differenced in time.
"""

import json
import math

import numpy as np
import pytest

import mechtol
from references import hessian_diagonal
from mechtol.cli import main
from mechtol.errors import ProblemError
from mechtol.solver.batch import solve_many

W = 10.0          # problems/slider_crank_motion.toml: the crank's steady speed, rad/s


def closed_form(r2, r3, e, theta2_deg, w=W):
    """(v, a, omega3, alpha3) of the offset slider-crank at a steady crank speed w:
    sin(theta3) = (e - r2 sin theta2)/r3, the loop differentiated by hand."""
    t = math.radians(theta2_deg)
    s3 = (e - r2 * math.sin(t)) / r3
    t3 = math.asin(s3)
    c3 = math.cos(t3)
    o3 = -r2 * w * math.cos(t) / (r3 * c3)
    v = -r2 * w * math.sin(t) - r3 * o3 * s3
    a3 = (r2 * w * w * math.sin(t) + r3 * o3**2 * s3) / (r3 * c3)
    a = -r2 * w * w * math.cos(t) - r3 * a3 * s3 - r3 * o3**2 * c3
    return np.array([v, a, o3, a3])


NOMINAL = {"r2": 20.0, "r3": 70.0, "e": 10.0}
RATES = ("v", "a", "omega3", "alpha3")


@pytest.fixture(scope="module")
def motion(problems):
    return mechtol.load(problems / "slider_crank_motion.toml")


@pytest.mark.parametrize("theta2", [0.0, 60.0, 145.0, 250.0, 330.0])
def test_rates_and_their_sensitivities_against_the_closed_form(motion, theta2):
    sol = mechtol.solve(motion, at={"theta2": theta2})
    exact = closed_form(**NOMINAL, theta2_deg=theta2)
    # the solve's rates are the closed form's to round-off
    assert [sol.outputs[o] for o in RATES] == pytest.approx(exact, rel=1e-10, abs=1e-9)
    s = mechtol.sensitivity(sol)
    for name in NOMINAL:
        h = 1e-5 * NOMINAL[name]
        up = closed_form(**{**NOMINAL, name: NOMINAL[name] + h}, theta2_deg=theta2)
        down = closed_form(**{**NOMINAL, name: NOMINAL[name] - h}, theta2_deg=theta2)
        fd = (up - down) / (2 * h)
        # central differences of step 1e-5 relative: truncation ~1e-10, round-off ~1e-16 |a| / h ~ 1e-9
        assert [s.of(o)[name] for o in RATES] == pytest.approx(fd, rel=1e-6, abs=1e-7), name


def test_rates_over_the_cycle(motion):
    cycle = mechtol.sweep(motion, "theta2")
    for k, t in enumerate(cycle.values):
        exact = closed_form(**NOMINAL, theta2_deg=t)
        assert [cycle.output(o)[k] for o in RATES] == pytest.approx(exact, rel=1e-9, abs=1e-8)


def test_analyze_gives_every_method_of_the_rates(problems, capsys):
    # Done means: analyze --at theta2=60 --method all --json gives v, a, omega3, alpha3 with their
    # sensitivities, worst case, RSS and Monte Carlo, agreeing with the closed form
    assert main(["analyze", str(problems / "slider_crank_motion.toml"), "--at", "theta2=60", "--method", "all",
                 "--samples", "40000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    tol = np.array([0.05, 0.10, 0.05])
    S = []
    for name in NOMINAL:
        h = 1e-5 * NOMINAL[name]
        S.append((closed_form(**{**NOMINAL, name: NOMINAL[name] + h}, theta2_deg=60)
                  - closed_form(**{**NOMINAL, name: NOMINAL[name] - h}, theta2_deg=60)) / (2 * h))
    S = np.array(S).T                                   # (rates, parameters)
    for i, o in enumerate(RATES):
        assert [r["sensitivity"][o][n] for n in NOMINAL] == pytest.approx(S[i], rel=1e-6, abs=1e-7)
        assert r["worst_case"][o] == pytest.approx(np.abs(S[i]) @ tol, rel=1e-6)
        rss = math.sqrt(np.sum((S[i] * tol / 3) ** 2))
        assert r["rss"][o] == pytest.approx(rss, rel=1e-6)
        # vertex enumeration through the nonlinear equations: within 1 % of the linear worst case
        assert max(-r["vertex"][o][0], r["vertex"][o][1]) == pytest.approx(np.abs(S[i]) @ tol, rel=0.01)
        # Monte Carlo's sigma within 4 of its standard errors, sigma/sqrt(2n)
        assert abs(r["mc"]["std"][o] / rss - 1) < 4 / math.sqrt(2 * 40000) + 0.002
        assert r["mc"]["mean"][o] == pytest.approx(closed_form(**NOMINAL, theta2_deg=60)[i],
                                                    abs=4 * rss / math.sqrt(40000) + abs(1e-3 * rss))


def test_the_fig41_point_against_its_position_differenced_in_time(problems):
    # VP and AP against central differences in time of the position solve: theta6(t) = 120 deg + w t
    model = mechtol.load(problems / "fourbar_fig41_motion.toml")
    w = 60 * 2 * math.pi / 60                          # 60 rpm, rad/s
    sol = mechtol.solve(model)
    dt = 1e-4
    P = {}
    for k in (-1, 0, 1):
        s = mechtol.solve(model, at={"theta6": 120 + math.degrees(w * k * dt)})
        P[k] = np.array([s.outputs["P.x"], s.outputs["P.y"]])
    v = (P[1] - P[-1]) / (2 * dt)
    a = (P[1] - 2 * P[0] + P[-1]) / dt**2
    # truncation dt^2 |P'''| / 6 ~ 1e-7; the second difference's round-off 1e-9 / dt^2 ~ 1e-1 of 40 cm/s^2
    assert (sol.outputs["VP.x"], sol.outputs["VP.y"]) == pytest.approx(tuple(v), rel=1e-6)
    assert (sol.outputs["AP.x"], sol.outputs["AP.y"]) == pytest.approx(tuple(a), rel=5e-3)
    assert sol.outputs["speed"] == pytest.approx(np.linalg.norm(v), rel=1e-6)
    assert sol.outputs["accel"] == pytest.approx(np.linalg.norm(a), rel=5e-3)


def test_the_fig41_speed_sensitivities_against_differences_in_time_and_length(problems):
    # d|VP|/dr_i at theta6 = 100 deg against central differences in r_i of |P'| differenced in time:
    # no rate equation on the reference's path. Positions to ~1e-14 cm (Newton to round-off): round-off
    # 1e-14 / dt / h ~ 1e-5 cm/s per cm on sensitivities of 1.4-3.9 cm/s per cm; truncation (h^2, dt^2) below
    model = mechtol.load(problems / "fourbar_fig41_motion.toml")
    w, dt, h = 2 * math.pi, 1e-5, 1e-4                # rad/s (60 rpm), s, cm

    def speed(**lengths):
        P = [mechtol.solve(model, at={"theta6": 100 + math.degrees(w * k * dt)}, parameters=lengths).outputs
             for k in (-1, 1)]
        return math.hypot(P[1]["P.x"] - P[0]["P.x"], P[1]["P.y"] - P[0]["P.y"]) / (2 * dt)

    s = mechtol.sensitivity(mechtol.solve(model, at={"theta6": 100}))
    for r in ("r1", "r2", "r3", "r4"):
        nominal = model.parameters[r].nominal
        reference = (speed(**{r: nominal + h}) - speed(**{r: nominal - h})) / (2 * h)
        assert s.of("speed")[r] == pytest.approx(reference, rel=0, abs=2e-5), r


def test_the_speed_band_checked_by_monte_carlo(problems):
    model = mechtol.load(problems / "fourbar_fig41_motion.toml")
    cycle = mechtol.sweep(model, "theta6", np.linspace(0, 360, 25))
    for output in ("speed", "accel"):
        band = mechtol.error_band(cycle, outputs=(output,))
        n = 10_000
        check = mechtol.check_band(band, [3, 9, 15], samples=n, seed=5)
        se = band.normal_error[[3, 9, 15]] / math.sqrt(2 * (n - 1))
        # 4 standard errors of an estimated sigma (from the band, not from the check)
        assert np.all(np.abs(check.normal_error - band.normal_error[[3, 9, 15]]) < 4 * se), output


def test_sweep_draws_a_rates_band(problems, tmp_path, capsys, figures):
    png = tmp_path / "a.png"
    assert main(["sweep", str(problems / "slider_crank_motion.toml"), "--output", "a", "--plot", str(png),
                 "--quiet", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert png.stat().st_size > 10_000
    # the figure draws the acceleration's 3-sigma band of the record (read back from its line)
    ((fig, path),) = figures
    line = fig.axes[0].lines[0]
    assert path == png and np.array_equal(line.get_xdata(), record["values"])
    assert np.allclose(line.get_ydata(), record["max_normal_error"], rtol=1e-12, atol=0)
    assert max(record["max_normal_error"]) > 0


def test_second_order_sobol_and_allocation_take_rates(motion):
    sol = mechtol.solve(motion)
    so = mechtol.second_order(sol)
    k = so.output_names.index("a")
    assert so.std[k] == pytest.approx(mechtol.sensitivity(sol).rss[k], rel=0.01)
    # the acceleration's second-order mean shift, 1/2 sum_i d2a/dx_i^2 sigma_i^2 (independent normal
    # inputs), against second differences of the nonlinear solve (step 0.01 mm: the truncation, h^2/12
    # of the fourth derivative, and the round-off, 4 eps |a| / h^2, both far below 1e-4 of the shift);
    # its sign is the point
    names = list(motion.parameters)
    assert not motion.correlations and all(motion.parameters[n].distribution == "normal" for n in names)
    x0 = np.array([motion.parameters[n].nominal for n in names])
    sigma = np.array([motion.parameters[n].sigma for n in names])
    curvature = hessian_diagonal(lambda x: mechtol.solve(motion, parameters=dict(zip(names, x))).outputs["a"],
                                 x0, 0.01)
    expected = 0.5 * float(np.sum(curvature * sigma**2))
    assert abs(expected) > 1e-5 and so.mean_shift[k] == pytest.approx(expected, rel=1e-4)
    from mechtol.analysis.sobol import sobol
    si = sobol(sol, samples=512, seed=1, outputs=["v"])
    assert si.first.shape == (1, 3) and abs(si.first.sum() - 1) < 0.05      # nearly additive at +-0.1 mm
    m = motion.copy()
    for name, t in (("r2", 0.1), ("r3", 0.1), ("e", 0.1)):
        m.cost(name, "reciprocal", a=0.0, b=t, t_min=0.001, t_max=0.5)
    m.spec("speed", "statistical", output="v", limit=0.4, sigma_level=3)
    r = mechtol.allocate(m)
    assert r.specs["speed"].achieved <= 0.4 * (1 + 1e-9)


def test_rate_units_convert_and_an_unknown_one_is_refused(problems):
    text = (problems / "slider_crank_motion.toml").read_text()
    rpm = text.replace('speed = 10, speed_unit = "rad/s"', f'speed = {10 * 60 / (2 * math.pi)!r}, speed_unit = "rpm"')
    metres = rpm.replace('v      = { expr = "dt(x)", unit = "mm/s" }', 'v      = { expr = "dt(x)", unit = "m/s" }')
    base = mechtol.solve(mechtol.loads(text)).outputs
    other = mechtol.solve(mechtol.loads(metres)).outputs
    assert other["v"] == pytest.approx(base["v"] / 1000, rel=1e-12)
    assert other["a"] == pytest.approx(base["a"], rel=1e-12)
    with pytest.raises(ProblemError, match=r"\[outputs\] v: unknown rate unit 'mm/fortnight'"):
        mechtol.loads(text.replace('unit = "mm/s" }', 'unit = "mm/fortnight" }'))
    with pytest.raises(ProblemError, match="is of order 1, this rate of order 2"):
        mechtol.loads(text.replace('unit = "mm/s^2"', 'unit = "mm/s"'))
    with pytest.raises(ProblemError, match=r"\[inputs\] theta2: an output is a rate, and this input moves it"):
        mechtol.loads(text.replace(', speed = 10, speed_unit = "rad/s"', "")).compiled


def test_a_parameter_named_dt_still_loads():
    # format v1 unbroken: dt is a derivative only where it is called
    m = mechtol.loads('[parameters]\ndt = { nominal = 2.0, tol = 0.1 }\n[unknowns]\nx = 1\n'
                      '[equations]\ne = "x = 3*dt"\n[outputs]\nx = "x"\n')
    assert mechtol.solve(m).outputs["x"] == pytest.approx(6.0)


def test_a_toleranced_motor_speed(problems):
    # the speed may be a parameter: a motor's speed variation enters the rates' stack-up
    text = (problems / "slider_crank_motion.toml").read_text().replace(
        'speed = 10, speed_unit = "rad/s"', 'speed = "w", speed_unit = "rad/s"').replace(
        "[inputs]", "[parameters.w]\nnominal = 10.0\ntol = 0.3\n\n[inputs]")
    m = mechtol.loads(text)
    sol = mechtol.solve(m)
    s = mechtol.sensitivity(sol)
    # v is proportional to w, a (at a steady speed) to w^2: dv/dw = v / w, da/dw = 2 a / w
    assert s.of("v")["w"] == pytest.approx(sol.outputs["v"] / 10.0, rel=1e-12)
    assert s.of("a")["w"] == pytest.approx(2 * sol.outputs["a"] / 10.0, rel=1e-12)


def _with_rates(text, input_line, speed, outputs_after, rate_outputs):
    return text.replace(input_line, input_line[:-2] + f", {speed} }}").replace(
        outputs_after, outputs_after + "\n" + rate_outputs)


def test_a_spatial_loop_moves_as_its_position_differenced_in_time(problems):
    # the RSSR (spatial loop): M's velocity against central differences in time of M's position
    text = _with_rates((problems / "rssr.toml").read_text(),
                       'theta = { value = 60, unit = "deg", sweep = [0, 360, 73] }', 'speed = 10, speed_unit = "rad/s"',
                       "# the coupler's midpoint", 'VM = { rate = 1, of = "M", unit = "mm/s" }')
    model = mechtol.loads(text)
    dt = 1e-5                                           # s; truncation dt^2 |M'''| ~ 1e-8, round-off 1e-14 / dt
    M = [mechtol.solve(model, at={"theta": 60 + math.degrees(10 * k * dt)}).outputs for k in (-1, 1)]
    v = mechtol.solve(model).outputs
    for axis in "xyz":
        assert v[f"VM.{axis}"] == pytest.approx((M[1][f"M.{axis}"] - M[0][f"M.{axis}"]) / (2 * dt), abs=1e-6)


def test_a_compliant_model_is_quasi_static(problems):
    # the Chapter 5 mechanism driven at 5 um/s: dFx/dt = dFx/ddx * 5 um/s, the force's slope by central
    # differences of the equilibrium (step 1e-3 um: truncation ~1e-9, round-off 1e-12 / 1e-3)
    text = _with_rates((problems / "parallel_compliant.toml").read_text(), 'dx = { value = 10, unit = "um" }',
                       'speed = 5, speed_unit = "um/s"', 'Fx = { expr = "X3", unit = "uN" }',
                       'dFx = { expr = "dt(X3)" }')
    model = mechtol.loads(text)
    h = 1e-3
    F = [mechtol.solve(model, at={"dx": 10 + k * h}).outputs["Fx"] for k in (-1, 1)]
    assert mechtol.solve(model).outputs["dFx"] == pytest.approx(5 * (F[1] - F[0]) / (2 * h), rel=1e-6)


def test_a_clearance_is_frozen_in_the_motion(problems):
    # a random clearance is a fixed vector while the mechanism moves: the rates of the clearance
    # model at a given clearance vector are those of a slider-crank with that offset
    text = (problems / "slider_crank_clearance.toml").read_text().replace(
        'theta2 = { value = 60, unit = "deg", sweep = [0, 360, 73] }',
        'theta2 = { value = 60, unit = "deg", sweep = [0, 360, 73], speed = 10, speed_unit = "rad/s" }').replace(
        'x      = { expr = "x", unit = "mm" }',
        'x      = { expr = "x", unit = "mm" }\nv = { expr = "dt(x)", unit = "mm/s" }')
    m = mechtol.loads(text)
    sol = mechtol.solve(m)
    assert sol.outputs["v"] == pytest.approx(closed_form(20.0, 70.0, 10.0, 60.0)[0], rel=1e-9)
    # at a clearance vector that is not zero, (0.01, 0.02) mm: the loop r2 - v + r3 - x - e = 0 with v
    # fixed is a slider-crank of offset e + v_y, whose slider is shifted by -v_x (which moves no speed)
    c = m.compiled
    X = sol.X.copy()
    X[c.parameter_names.index("crank_pin.x")], X[c.parameter_names.index("crank_pin.y")] = 0.01, 0.02
    res = solve_many(sol, X[:, None])
    assert res.ok[0]
    k = c.index("outputs", "v")
    v = res.y[k, 0] / c.y_scale[k]
    assert v == pytest.approx(closed_form(20.0, 70.0, 10.02, 60.0)[0], rel=1e-9)
    assert abs(v - sol.outputs["v"]) > 1e-4 * abs(v)          # the clearance moves the speed
