"""The nonlinear beam FE model: against the exact cantilever, exact against finite-difference sensitivities."""

import pytest

import mechtol
from mechtol.compliant.beams import end_deflected, end_loaded
from mechtol.model.frame import Frame
from mechtol.errors import ProblemError

E, W, H, L = 162000.0, 2.0, 3.0, 200.0
EI = E * W * H**3 / 12


def cantilever(elements=50, load=False):
    f = Frame("cantilever", length_unit="um")
    m = f.model
    m.parameter("L", L, sigma=0.1)
    m.parameter("E", E, sigma=7143)
    m.parameter("h", H, sigma=0.05)
    m.input("delta", 0.0)
    m.input("P", 0.0)
    f.point("root", 0, 0)
    f.point("tip", "L", 0)
    f.line("root", "tip", elements, E="E", A=f"{W}*h", I=f"{W}*h^3/12")
    f.support("root", ux=0, uy=0, rz=0)
    if load:
        f.load("tip", fy="-P")
        f.displacement("delta_tip", "tip", "y")
    else:
        f.support("tip", uy="-delta")
        f.reaction("Fy", "tip", "y")
    f.position("x_tip", "tip", "x")
    return f.build()


def test_deflection_controlled_against_the_exact_cantilever():
    # issue 5: within 0.1 % at delta/L = 0.3 with the thesis' mesh density (50 elements per 200 um)
    sol = mechtol.solve(cantilever(), at={"delta": 0.3 * L})
    exact = end_deflected(0.3 * L, L, EI)
    assert -sol.outputs["Fy"] == pytest.approx(exact.load, rel=1e-3)
    assert sol.outputs["x_tip"] == pytest.approx(exact.horizontal, rel=1e-3)


def test_load_controlled_against_the_exact_cantilever():
    exact = end_deflected(0.3 * L, L, EI)
    sol = mechtol.solve(cantilever(load=True), at={"P": exact.load})
    assert -sol.outputs["delta_tip"] == pytest.approx(0.3 * L, rel=1e-3)
    assert end_loaded(exact.load, L, EI).deflection == pytest.approx(0.3 * L, rel=1e-10)


def test_exact_sensitivities_against_central_differences():
    model = cantilever(elements=20)
    sol = mechtol.solve(model, at={"delta": 40.0})
    s = mechtol.sensitivity(sol)
    for name, step in (("L", 1e-3), ("E", 1.0), ("h", 1e-4)):
        nominal = model.parameters[name].nominal
        y = [mechtol.solve(model, at={"delta": 40.0}, parameters={name: nominal + sg * step}).outputs["Fy"]
             for sg in (1, -1)]
        fd = (y[0] - y[1]) / (2 * step)
        # central differences: truncation O(step^2) and round-off ~1e-12/step are far below 1e-6 here
        assert s.of("Fy")[name] == pytest.approx(fd, rel=1e-6)
    # the force is linear in E at a prescribed deflection: dF/dE = F/E exactly
    assert s.of("Fy")["E"] == pytest.approx(sol.outputs["Fy"] / E, rel=1e-10)


def test_frame_errors():
    f = Frame("bad")
    f.model.parameter("L", 1.0)
    f.point("a", 0, 0)
    with pytest.raises(ProblemError, match="unknown point 'b'"):
        f.line("a", "b", 3, E=1, A=1, I=1)
    f.point("b", "L", 0)
    with pytest.raises(ProblemError, match="whole number of elements"):
        f.line("a", "b", 0, E=1, A=1, I=1)
    with pytest.raises(ProblemError, match="component must be"):
        f.reaction("R", "a", "z")
    f.line("a", "b", 2, E=1, A=1, I=1)
    f.support("a", ux=0, uy=0, rz=0)
    f.reaction("R", "b", "x")            # b is free in x: no reaction
    model = f.build()
    with pytest.raises(ProblemError, match="is free, so there is no reaction"):
        model.check()
