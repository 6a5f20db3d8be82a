"""Compliant frames in problem files (issue 40): the fixed-guided beam against its references."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, optimize

import mechtol
from mechtol.compliant.beams import end_deflected
from mechtol.errors import ProblemError

L, W, T, E = 500.0, 5.0, 25.0, 169000.0           # um, um, um, MPa (uN/um^2): problems/fixed_guided.toml
I, A = T * W**3 / 12, W * T


@pytest.fixture(scope="module")
def guided(problems):
    return mechtol.load(problems / "fixed_guided.toml")


def test_a_small_push_takes_12_ei_d_over_l_cubed(guided):
    # Euler-Bernoulli elements are exact for end loads: at d/L = 1e-3 only the geometric nonlinearity,
    # ~(d/L)^2 = 1e-6, parts the frame from 12 E I d / L^3
    out = mechtol.solve(guided, at={"d": 0.5}).outputs
    assert -out["tip.Ry"] == pytest.approx(12 * E * I * 0.5 / L**3, rel=1e-5)
    assert out["root.Ry"] == pytest.approx(-out["tip.Ry"], rel=1e-9)          # the beam's balance (solve tol.)
    # the root's bending stress M c / I with M = 6 E I d / L^2 (the largest: root and tip alike)
    assert out["flexure.stress"] == pytest.approx(6 * E * I * 0.5 / L**2 * (W / 2) / I, rel=1e-5)
    assert out["flexure.margin"] == pytest.approx(1200.0 - out["flexure.stress"], rel=1e-12)
    assert out["k"] == pytest.approx(-12 * E * I / L**3, rel=1e-5)


def test_a_large_push_is_the_elastica_of_two_half_cantilevers(guided):
    # issue 40: at d/L = 0.3 the guided beam is two cantilevers of L/2 deflected d/2 at the inflection
    # point (no axial force: the guided end is free along the beam), from the project's exact beams,
    # within 0.5 % with 40 elements (the corotational mesh's error is ~1e-4 here)
    d = 0.3 * L
    out = mechtol.solve(guided, at={"d": d}).outputs
    exact = end_deflected(d / 2, L / 2, E * I).load
    assert -out["tip.Ry"] == pytest.approx(exact, rel=5e-3)
    assert "tip.Rx" not in out                 # the guided end is free along the beam: no reaction there


def _held_elastica(d):
    """The fixed-guided beam with its guided end also held along it: the extensible elastica
    (EI theta' = M, x' = (1 + eps) cos theta, y' = (1 + eps) sin theta, eps = N / EA), shot from the
    root for the tip force (Fx, Fy) and moment M_L that put the tip at (L, -d) with theta = 0; solved in
    units of the linear force F0 = 12 EI d / L^3, its moment F0 L / 2 and the stretch's tension."""
    f0, m0 = 12 * E * I * d / L**3, 6 * E * I * d / L**2
    n0 = E * A * 0.6 * (d / L) ** 2          # the tension of the cubic deflection's stretch, (3/5)(d/L)^2

    def rhs(s, z, p):
        x, y, th = z
        fx, fy, ml = p[0] * n0, p[1] * f0, p[2] * m0
        m = ml + (L - x) * fy - (-d - y) * fx
        eps = (fx * np.cos(th) + fy * np.sin(th)) / (E * A)
        return np.vstack([(1 + eps) * np.cos(th), (1 + eps) * np.sin(th), m / (E * I)])

    def bc(za, zb, p):
        return np.array([za[0], za[1], za[2], (zb[0] - L) / d, (zb[1] + d) / d, zb[2] * L / d])

    s = np.linspace(0, L, 201)
    xi = s / L
    start = np.vstack([s, -d * (3 * xi**2 - 2 * xi**3), -d / L * (6 * xi - 6 * xi**2)])
    sol = integrate.solve_bvp(rhs, bc, s, start, p=[1.0, -1.0, 1.0], tol=1e-10, max_nodes=100_000)
    assert sol.success, sol.message
    return sol.p[0] * n0, sol.p[1] * f0, sol.p[2] * m0


def test_a_held_guide_stiffens_as_the_beam_stretches(problems):
    # the same beam with the guided end held along it too: stretching stiffens it (at d = 20 um the force
    # is 1.6 x the free guide's). Against the extensible elastica shot in the test, within 0.2 % (the
    # 40-element mesh and the corotational element's small-strain axial law)
    text = (problems / "fixed_guided.toml").read_text().replace('tip  = { uy = "-d", rz = 0 }',
                                                              'tip  = { ux = 0, uy = "-d", rz = 0 }')
    model = mechtol.loads(text)
    for d in (5.0, 20.0):
        out = mechtol.solve(model, at={"d": d}).outputs
        fx, fy, _ = _held_elastica(d)
        assert out["tip.Ry"] == pytest.approx(fy, rel=2e-3)
        assert out["tip.Rx"] == pytest.approx(fx, rel=2e-3)
    free = mechtol.solve(mechtol.load(problems / "fixed_guided.toml"), at={"d": 20.0}).outputs["tip.Ry"]
    assert out["tip.Ry"] / free > 1.5


def test_the_sensitivities_are_central_differences_of_the_solve(guided):
    # DLM of the force and the stress to w, t and E against central differences of the nonlinear solve
    # (steps 1e-4 of each: truncation ~1e-8 relative)
    sol = mechtol.solve(guided, at={"d": 20.0})
    s = mechtol.sensitivity(sol)
    for p, h in (("w", 5e-4), ("t", 2.5e-3), ("E", 16.9)):
        up = mechtol.solve(_moved(guided, p, h), at={"d": 20.0}).outputs
        down = mechtol.solve(_moved(guided, p, -h), at={"d": 20.0}).outputs
        for out in ("tip.Ry", "flexure.stress"):
            fd = (up[out] - down[out]) / (2 * h)
            # the derivative's own scale, |out| / |p|: the stress does not depend on t (M c / I with M ~ E I)
            scale = abs(sol.outputs[out]) / abs(guided.parameters[p].nominal)
            assert s.of(out)[p] == pytest.approx(fd, rel=1e-6, abs=1e-7 * scale), (p, out)


def _moved(model, name, h):
    from mechtol.analysis.design import with_nominals

    return with_nominals(model, {name: model.parameters[name].nominal + h})


@pytest.mark.parametrize("edit, message", [
    (('flexure = { from = "root"', 'flexure = { from = "nowhere"'), r"from = 'nowhere' is not a node"),
    (('E = "E", w = "w", t = "t"', 'E = "E", w = "w"'), r"a rectangular section is w and t"),
    (('root = "fixed"', 'root = "clamped"'), r"unknown support 'clamped'"),
    (('elements = 40', 'elements = 0'), r"whole number of elements"),
    (('elements = 40', 'elemnts = 40'), r"unknown key 'elemnts'"),
    (('tip  = { uy = "-d", rz = 0 }', 'tip  = { uz = 1 }'), r"unknown component 'uz'"),
    (('k = { stiffness = "tip.Ry", of = "d" }', 'k = { stiffness = "tip.Fy", of = "d" }'), r"not an output of the frame"),
])
def test_a_bad_frame_is_refused_where_it_is(problems, edit, message):
    text = (problems / "fixed_guided.toml").read_text()
    assert edit[0] in text
    with pytest.raises(ProblemError, match=message):
        mechtol.loads(text.replace(*edit))


def test_the_force_gauge_as_a_frame_is_its_closed_form(problems):
    # thesis Section 3.3: the gauge's 12 fixed-guided beams on a rigid shuttle (problems/force_gauge_frame.toml)
    # against problems/force_gauge.toml's closed forms (3.9) and (3.10), which correct the linear beam by
    # the thesis' error functions fitted to the elastica: at d = 20 um within 0.1 % (their fit's accuracy:
    # found 0.02 % and 0.05 %); at d = 1 um the linear 2 Np E w h^3 d / L^3 within 1e-4
    frame = mechtol.load(problems / "force_gauge_frame.toml")
    closed = mechtol.load(problems / "force_gauge.toml")
    got = mechtol.solve(frame, at={"d": 20.0}).outputs
    ref = mechtol.solve(closed, at={"d": 20.0}).outputs
    assert -got["s1.Ry"] == pytest.approx(ref["F"], rel=1e-3)
    assert max(got[f"b{k}.stress"] for k in range(1, 13)) == pytest.approx(ref["S"], rel=1e-3)
    small = mechtol.solve(frame, at={"d": 1.0}).outputs["s1.Ry"]
    assert -small == pytest.approx(2 * 6 * 162000 * 3.5 * 3.0**3 * 1.0 / 150.0**3, rel=1e-4)


def test_the_report_draws_the_frame(problems, tmp_path):
    # the report page's picture of the frame at the operating point, and its force among the results
    from mechtol.cli import main

    assert main(["report", str(problems / "fixed_guided.toml"), "--format", "html", "--out", str(tmp_path / "r"),
                 "--samples", "2000", "--quiet"]) == 0
    page = (tmp_path / "r" / "report.html").read_text()
    section = page[page.index("<h2>The frame</h2>"):]
    section = section[:section.index("<h2>", 5)]
    assert "40 beam elements" in section and "<img" in section and "d = 20 um" in section


def test_a_fine_mesh_the_direct_newton_misses_is_reached_by_stepping_the_load(problems):
    # 120 elements: Newton from the unloaded guesses straight to d = 20 um stalled (a scaled residual of
    # 3e-4); the solve then steps the load up from rest. The force converges with the mesh (40, 120 and
    # 160 elements: 1.1e-6 and 4e-8 apart; 1e-5 allowed)
    text = (problems / "fixed_guided.toml").read_text()
    forces = [mechtol.solve(mechtol.loads(text.replace("elements = 40", f"elements = {n}")), at={"d": 20.0})
              .outputs["tip.Ry"] for n in (40, 120, 160)]
    assert forces[1] == pytest.approx(forces[0], rel=1e-5) and forces[2] == pytest.approx(forces[1], rel=1e-5)


def test_the_parallel_mechanism_as_a_frame_file_is_appendix_bs_model(problems):
    # thesis Appendix B: problems/parallel_compliant_frame.toml against the frame built in Python
    # (mechtol.reproduce.chapter5.appendix_b, results/table5.2): the same mesh, so the same force,
    # coupler rotation and DLM sensitivities to round-off (1e-9)
    import math

    from mechtol.reproduce.chapter5 import LOADED, appendix_b

    ours = mechtol.solve(mechtol.load(problems / "parallel_compliant_frame.toml"), at=LOADED)
    theirs = mechtol.solve(appendix_b().model, at=LOADED)
    assert ours.outputs["K1000.Rx"] == pytest.approx(theirs.outputs["Fx"], rel=1e-9)
    assert ours.outputs["K1000.rz"] == pytest.approx(math.radians(theirs.outputs["theta3"]), rel=1e-9)
    s_ours, s_theirs = mechtol.sensitivity(ours), mechtol.sensitivity(theirs)
    for p in ("r1", "L2", "r3", "L4", "w2", "h2", "w4", "h4", "E"):
        assert s_ours.of("K1000.Rx")[p] == pytest.approx(s_theirs.of("Fx")[p], rel=1e-7, abs=1e-9), p


def test_the_beam_frame_is_a_plane_stress_continuums_stiffness():
    # issue 40: the fixed-guided beam (L/w = 100) as 2-D plane-stress linear elasticity by scikit-fem
    # (biquadratic quads, 200 x 4; E = 169 GPa, nu = 0.22, silicon; both ends' edges held, the guided one
    # moved across by d), its reaction against the frame's at d = 0.5 um. The beam theory leaves out
    # shear (a deflection share ~3 (E/G) (w/L)^2 / 12 ~ 6e-4 here) and the root's Poisson constraint;
    # found 3e-5 apart: within 0.5 %
    skfem = pytest.importorskip("skfem")
    from skfem.helpers import ddot, sym_grad, trace

    nu = 0.22
    lam, mu = E * nu / (1 - nu**2), E / (2 * (1 + nu))      # plane stress

    @skfem.BilinearForm
    def elastic(u, v, _):
        return 2 * mu * ddot(sym_grad(u), sym_grad(v)) + lam * trace(sym_grad(u)) * trace(sym_grad(v))

    mesh = skfem.MeshQuad.init_tensor(np.linspace(0, L, 201), np.linspace(-W / 2, W / 2, 5))
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementQuad2()))
    K = elastic.assemble(basis)
    left = basis.get_dofs(lambda x: np.isclose(x[0], 0.0))
    right = basis.get_dofs(lambda x: np.isclose(x[0], L))
    pushed = right.all("u^2")
    x = np.zeros(K.shape[0])
    x[pushed] = -0.5
    x = skfem.solve(*skfem.condense(K, np.zeros(K.shape[0]), x=x, D=np.concatenate([left.all(), right.all()])))
    continuum = float((K @ x)[pushed].sum()) * T                 # the reaction per thickness, times t
    frame = mechtol.solve(mechtol.load(Path(__file__).parents[2] / "problems" / "fixed_guided.toml"),
                          at={"d": 0.5}).outputs["tip.Ry"]
    assert frame == pytest.approx(continuum, rel=5e-3)


def test_the_lever_amplifier_gains_its_arms_ratio_less_its_flexures(problems):
    # problems/lever_amplifier.toml: a rigid lever (constraints) on a flexure pivot, its arms 300 and 30 um:
    # the gain dO/dd from the graph equals central differences of the solved output in d (h = 1e-4 um:
    # truncation ~1e-9), and lies below the rigid lever's 10 by what the pivot and input flexures give
    model = mechtol.load(problems / "lever_amplifier.toml")
    out = mechtol.solve(model, at={"d": 1.0}).outputs
    up, down = (mechtol.solve(model, at={"d": 1.0 + s}).outputs["lever_out.uy"] for s in (1e-4, -1e-4))
    assert out["gain"] == pytest.approx((up - down) / 2e-4, rel=1e-6)
    assert 9.5 < out["gain"] < 10.0
    assert out["pivot.margin"] > 0 and out["input.margin"] > 0


def test_a_frame_with_a_process_offset_runs_through_every_command(problems, tmp_path):
    # issue 40 Done means: a frame file with supports, loads, outputs and [process] through every command.
    # An over-etch narrowing the width by 2 b: its first-order share of the force's variance is the DLM's
    # (dF/dw * -2)^2 sigma^2 over the total, checked against the sensitivity to w
    from mechtol.cli import main

    text = (problems / "fixed_guided.toml").read_text().replace(
        "[inputs]", '[process]\noveretch = { sigma = 0.005, unit = "um", applies = { w = -2 } }\n\n[inputs]')
    path = tmp_path / "etched.toml"
    path.write_text(text)
    model = mechtol.load(path)
    s = mechtol.sensitivity(mechtol.solve(model))
    assert s.of("tip.Ry")["overetch"] == pytest.approx(-2 * s.of("tip.Ry")["w"], rel=1e-12)
    out = str(tmp_path / "out")
    for argv in (["solve", str(path)], ["sensitivity", str(path)], ["analyze", str(path), "--samples", "2000"],
                 ["sweep", str(path), "--output", "tip.Ry", "--samples", "500", "--limit", "flexure.margin=20"],
                 ["allocate", str(path)], ["report", str(path), "--format", "html", "--out", out, "--samples", "1000"]):
        assert main([*argv, "--quiet"]) == 0, argv
