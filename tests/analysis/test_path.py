"""The path through a snap (mechtol.analysis.path) on the bistable chevron of issue 41, checked against an
independent corotational model written here in numpy (not through mechtol's frame or its graph).

The independent model: the same corotational Euler-Bernoulli elements (Crisfield, vol. 1, ch. 7: the chord
stretches and turns, in its frame N = EA (L - L0)/L0 and the end moments (EI/L0)(4, 2; 2, 4)(theta1, theta2)),
its tangent stiffness by complex-step differentiation of the internal forces (exact to round-off), its
critical points found another way than mechtol's: the critical eigenvalue on the stable side of each
bifurcation, at four inputs, extrapolated to its zero by a cubic (mechtol: Newton on the eigenvalue with
its exact derivative along the path), the second stable position by Brent's method on the force. Its
sensitivities are central differences of the whole computation.

Tolerances: values 1e-6 relative (issue 41; the independent model's extrapolation and mechtol's
location agree to about 1e-8); sensitivities 1e-4 relative (issue 41; the central differences' own
truncation at a relative step of 1e-3 is about 1e-6, and their round-off about 1e-5: the extrapolated
critical points carry about 2e-8 of their value as noise, amplified by 1/(2h)).
"""

import json
import math

import numpy as np
import pytest

import mechtol
from mechtol.analysis import path as P
from mechtol.analysis.path_yield import snap_yield
from mechtol.analysis.stability import stability
from mechtol.errors import ArgumentError, ProblemError, UnstableError

PROBLEM = "problems/bistable_chevron.toml"
N_EL = 40


# -- the independent model ----------------------------------------------------------------------------

class Chevron:
    """Two inclined clamped beams meeting at a guided shuttle driven down by d (units um, uN, MPa)."""

    def __init__(self, L=1000.0, theta0=2.0, w=4.0, t=25.0, E=169000.0, b=0.0, n=N_EL):
        th = math.radians(theta0)
        w = w - 2 * b                                   # the over-etch narrows each beam by 2b
        self.EA, self.EI = E * w * t, E * t * w ** 3 / 12
        A1, S, A2 = np.array([-L * math.cos(th), 0.0]), np.array([0.0, L * math.sin(th)]), np.array([L * math.cos(th), 0.0])
        # nodes: A1, left interior (n-1), S, right interior (n-1), A2
        left = [A1 + (S - A1) * k / n for k in range(n + 1)]
        right = [S + (A2 - S) * k / n for k in range(1, n + 1)]
        self.xy = np.array(left + right)
        self.elements = np.array([(k, k + 1) for k in range(2 * n)])
        self.S = n
        self.fixed = {0, 2 * n}
        self.free = [k for k in range(2 * n + 1) if k not in self.fixed and k != self.S]

    def displacements(self, u, d):
        """Nodal (..., nodes, 3) from the free DOFs u (..., 3 * free)."""
        shape = u.shape[:-1]
        D = np.zeros(shape + (len(self.xy), 3), dtype=u.dtype)
        D[..., self.free, :] = u.reshape(shape + (len(self.free), 3))
        D[..., self.S, 1] = -d
        return D

    def internal(self, u, d):
        """Internal nodal forces (..., nodes, 3)."""
        D = self.displacements(u, d)
        a, b = self.elements[:, 0], self.elements[:, 1]
        dx0, dy0 = self.xy[b, 0] - self.xy[a, 0], self.xy[b, 1] - self.xy[a, 1]
        L0 = np.hypot(dx0, dy0)
        du, dv = D[..., b, 0] - D[..., a, 0], D[..., b, 1] - D[..., a, 1]
        dx, dy = dx0 + du, dy0 + dv
        L = np.sqrt(dx * dx + dy * dy)
        alpha = np.arctan(dy / dx) - np.arctan(dy0 / dx0)          # every chord points along +x
        t1, t2 = D[..., a, 2] - alpha, D[..., b, 2] - alpha
        N = self.EA * (L - L0) / L0
        k = self.EI / L0
        M1, M2 = k * (4 * t1 + 2 * t2), k * (2 * t1 + 4 * t2)
        c, s = dx / L, dy / L
        V = (M1 + M2) / L
        out = np.zeros(D.shape, dtype=D.dtype)
        fa = np.stack([-(N * c + V * s), -(N * s - V * c), M1], -1)       # (..., elements, 3) on each a end
        fb = np.stack([-fa[..., 0], -fa[..., 1], M2], -1)
        out[..., a, :] += fa             # no node is the a end of two elements, nor the b end: no clashes
        out[..., b, :] += fb
        return out

    def residual(self, u, d):
        f = self.internal(u[None, :] if u.ndim == 1 else u, d)
        return f[..., self.free, :].reshape(f.shape[:-2] + (-1,))

    def stiffness(self, u, d):
        """dh/du by complex steps (every column at once)."""
        n = u.size
        h = 1e-30
        U = u[None, :] + 1j * h * np.eye(n)
        return (self.residual(U, d).imag / h).T

    def force(self, u, d):
        """F = -S.Ry, the actuator's force along +d."""
        return -float(self.internal(u[None, :], d)[0, self.S, 1].real)

    def newton(self, u, d):
        for _ in range(60):
            r = self.residual(u, d)[0]
            K = self.stiffness(u, d)
            step = np.linalg.solve(K, -r)
            u = u + step
            if np.abs(step).max() < 1e-13 * (1 + np.abs(u).max()):
                break
        assert np.abs(self.residual(u, d)[0]).max() < 1e-9 * self.EI / 1e6
        return u

    def eigenvalues(self, u, d):
        K = self.stiffness(u, d)
        return np.linalg.eigvalsh(0.5 * (K + K.T))

    def principal(self, ds):
        """Principal states at the inputs ds, each from the last (the straight, symmetric state)."""
        u = np.zeros(3 * len(self.free))
        out = []
        for d in ds:
            u = self.newton(u, d)
            out.append(u)
        return out

    def symmetric(self, ds):
        """The principal states at ``ds`` another way: Newton restricted to states point-symmetric about each
        beam's middle (node j of a beam and node n - j: D_j + D_(n-j) = D_A + D_B = (0, -d), equal rotations;
        the bow that buckles the beams breaks that symmetry, so no step can leave the principal path)."""
        n, free = self.S, self.free
        slot = {g: i for i, g in enumerate(free)}
        beams = [list(range(0, n + 1)), list(range(n, 2 * n + 1))]
        cols = sum((n // 2 - 1) * 3 + 1 for _ in beams)
        P = np.zeros((3 * len(free), cols))
        c1 = np.zeros(3 * len(free))                   # the offset per unit d
        col = 0
        for g in beams:
            for j in range(1, n // 2):
                a, b = slot[g[j]], slot[g[n - j]]
                for k in range(3):
                    P[3 * a + k, col + k] = 1.0
                    P[3 * b + k, col + k] = 1.0 if k == 2 else -1.0
                c1[3 * b + 1] = -1.0
                col += 3
            m = slot[g[n // 2]]
            P[3 * m + 2, col] = 1.0
            c1[3 * m + 1] = -0.5
            col += 1
        z, out = np.zeros(cols), []
        for d in ds:
            for _ in range(60):
                u = d * c1 + P @ z
                r = self.residual(u, d)[0]
                step = np.linalg.solve(P.T @ self.stiffness(u, d) @ P, -P.T @ r)
                z = z + step
                if np.abs(step).max() < 1e-13 * (1 + np.abs(z).max()):
                    break
            u = d * c1 + P @ z
            assert np.abs(self.residual(u, d)[0]).max() < 1e-9 * self.EI / 1e6
            out.append(u)
        return out

    def critical(self, ds):
        """The input where the smallest eigenvalue reaches zero, from the four stable states at ``ds``
        (approaching it), by a cubic through (d, mu); with the force there and the state nearest."""
        states = self.principal(ds)
        mu = [self.eigenvalues(u, d)[0] for u, d in zip(states, ds)]
        coef = np.polyfit(ds[-4:], mu[-4:], 3)
        roots = np.roots(coef)
        real = roots[np.abs(roots.imag) < 1e-9].real
        d_star = real[np.argmin(np.abs(real - ds[-1]))]
        F = [self.force(u, d) for u, d in zip(states[-4:], ds[-4:])]
        return float(d_star), float(np.polyval(np.polyfit(ds[-4:], F, 3), d_star)), states[-1]

    def quantities(self):
        """d_bif, F_bif (the snap: the followed path's kink), the rejoining bifurcation (F_min's place and
        value), and the zero of the force past it (the second stable position)."""
        d1, F1, _ = self.critical(np.r_[np.linspace(0.0, 1.5, 4), 1.52, 1.54, 1.55])
        # the rejoining point from its stable side: the principal path walked down from d = 60
        d2, F2, u = self.critical(np.r_[np.linspace(60.0, 45.5, 8), 45.3, 45.2, 45.1])
        ds = np.linspace(50.0, 56.0, 4)
        states = self.principal(np.r_[60.0, np.linspace(56.0, 50.0, 4)])[1:][::-1]
        F = np.array([self.force(s, d) for s, d in zip(states, ds)])
        k = int(np.flatnonzero((F[:-1] < 0) & (F[1:] >= 0))[0])
        from scipy.optimize import brentq
        cache = {"u": states[k]}

        def f(d):
            cache["u"] = self.newton(cache["u"], d)
            return self.force(cache["u"], d)
        d3 = brentq(f, ds[k], ds[k + 1], xtol=1e-13, rtol=1e-15)
        return {"d_bif": d1, "F_bif": F1, "F_snap": F1, "d_snap": d1, "d_min": d2, "F_min": F2, "d_stable2": d3}


@pytest.fixture(scope="module")
def model():
    return mechtol.load(PROBLEM)


@pytest.fixture(scope="module")
def path(model):
    return P.snap_path(model)


@pytest.fixture(scope="module")
def independent():
    return Chevron().quantities()


def test_independent_model_matches_the_frame_residual(model):
    # the two implementations agree state by state before anything is compared along the path
    ch = Chevron()
    s = mechtol.solve(model, at={"d": 1.0})
    u = ch.newton(np.zeros(3 * len(ch.free)), 1.0)
    assert abs(ch.force(u, 1.0) / s.outputs["F"] - 1) < 1e-9


def test_principal_and_followed_paths_with_stability(path):
    # issue 41 item 1-2: the principal path loses its stability at the bifurcation (both beams at once: two
    # eigenvalues) and regains it where the bowed branch rejoins; the followed path switches there and back
    bif = path.bifurcations
    assert [(e.before, e.after, e.multiplicity) for e in bif] == [(0, 2, 2), (2, 0, 2)]
    assert [e.kind for e in path.transitions] == ["bifurcation", "bifurcation"]
    d, F, stable = path.followed_curve()
    assert stable[1:-1].all() or stable[np.isfinite(F)].sum() >= len(F) - 2
    assert np.all(np.diff(d) > 0)                       # displacement control: the followed path moves on
    bowed = path.followed[1]
    assert bowed.negative.max() == 0                    # the bowed branch is stable under displacement control
    principal = path.principal
    mid = (principal.values > bif[0].value + 0.1) & (principal.values < bif[1].value - 0.1)
    assert (principal.negative[mid] == 2).all()         # the straight beams between: unstable twice


@pytest.mark.parametrize("name", ["d_bif", "F_bif", "F_snap", "d_snap", "F_min", "d_min", "d_stable2"])
def test_path_quantities_match_the_independent_model(path, independent, name):
    # issue 41 Done means: values within 1e-6 relative
    q = path.quantities[name]
    assert q.value == pytest.approx(independent[name], rel=1e-6)
    assert path.bistable


def bowed_states(ch, ds):
    """The independent model's bowed states at ``ds`` (rising): its straight state at 1.5 um pushed along its
    two critical modes (both beams) until it is stable, then each continued from the last."""
    u = ch.principal(np.r_[np.linspace(0, 1.5, 16)])[-1]
    K = ch.stiffness(u, 1.5)
    w, v = np.linalg.eigh(0.5 * (K + K.T))
    push = v[:, 0] + v[:, 1]
    ub, out = None, []
    for d in ds:
        if ub is None:          # the first bowed state: pushed off the straight one until it is stable
            for a in (1.0, -1.0, 3.0, -3.0):
                ub = ch.newton(u + a * push / np.abs(push).max(), d)
                if ch.eigenvalues(ub, d)[0] > 0:
                    break
        else:                   # the next ones continued from it
            ub = ch.newton(ub, d)
        assert ch.eigenvalues(ub, d)[0] > 0
        out.append(ub)
    return out


def test_followed_branch_matches_independent_bowed_states(model, path):
    # the bowed branch between the kinks, state by state
    ch = Chevron()
    tr = P._Tracer(P._Graph(model, "d", "F"), path.X, mechtol.solve(model, at={"d": 0.0}).q, 0.0, 80.0, P.DEFAULTS)
    bowed = path.followed[1]
    for d, ub in zip((5.0, 20.0, 40.0), bowed_states(ch, (5.0, 20.0, 40.0))):
        U = tr.natural(P._interpolate(bowed, d), d)
        mine = tr.evaluate(U, d)[3] / tr.g.ys
        assert mine == pytest.approx(ch.force(ub, d), rel=1e-6)


def test_solve_stays_on_the_principal_path_and_refuses_its_unstable_states(model, independent):
    # one assembly everywhere: a frame's equilibrium is continued from rest with its stability counted on
    # the way (no step across a change of it longer than CRITICAL_STEP of the walk). mechtol's sweep (the
    # solver's walk, grid steps of 5 to 10 um) against the independent model's principal path (steps of
    # 0.25 um): Newton from rest straight to d = 30 um, or a long step past the bifurcation, lands on other
    # equilibria (6 negative eigenvalues at 30 um; the independent model's own unrestricted Newton in steps
    # of 0.25 um falls onto the bowed branch); values 1e-6 relative (issue 41's)
    ch = Chevron()
    ds = np.linspace(0.0, 30.0, 31)
    states = ch.symmetric(ds)
    grid = [0.0, 5.0, 10.0, 20.0, 30.0]
    sw = mechtol.sweep(model, "d", grid)
    for d, F in zip(grid, sw.output("F")):
        k = int(np.argmin(np.abs(ds - d)))
        assert F == pytest.approx(ch.force(states[k], d), rel=1e-6, abs=1e-9)
    assert (np.linalg.eigvalsh(0.5 * (ch.stiffness(states[-1], 30.0) + ch.stiffness(states[-1], 30.0).T)) < 0).sum() == 2
    # solve answers on no unstable state: it says where the device left the path (within one critical step
    # of the walk, 30/1024 um, of the independent model's bifurcation)
    with pytest.raises(UnstableError, match=r"unstable \(2 negative eigenvalues") as err:
        mechtol.solve(model, at={"d": 30.0})
    assert err.value.negative == 2
    assert err.value.lost == pytest.approx(independent["d_bif"], abs=30.0 / 1024)
    assert mechtol.solve(model, at={"d": 1.5}).outputs["F"] == pytest.approx(
        ch.force(ch.principal(np.linspace(0.0, 1.5, 7))[-1], 1.5), rel=1e-6)


def test_solution_on_the_followed_path(path):
    # the state a device rests in at d: on the followed path (the bowed branch at 30 um), against the
    # independent model's bowed state there; stable; outside the path refused
    ch = Chevron()
    ub = bowed_states(ch, (5.0, 20.0, 30.0))[-1]
    sol = path.solution(30.0)
    assert sol.outputs["F"] == pytest.approx(ch.force(ub, 30.0), rel=1e-6)
    assert stability(sol).negative == 0
    assert path.solution(45.0).outputs["F"] == pytest.approx(path.quantities["F_min"].value, abs=1e-2)  # 8e-4 um past it
    with pytest.raises(ArgumentError, match="no stable stretch"):
        path.solution(100.0)


def test_cli_answers_a_path_problem_on_the_followed_path(capsys, caplog, path):
    # mechtol solve --at d=30 on the chevron: the device's state, said in a warning (stderr), not the unstable one
    from mechtol.cli import main
    assert main(["solve", PROBLEM, "--at", "d=30", "--json"]) == 0
    out, _ = capsys.readouterr()
    assert json.loads(out)["outputs"]["F"] == pytest.approx(path.solution(30.0).outputs["F"], rel=1e-9)
    assert "answering on the followed path" in caplog.text


def test_sensitivities_match_central_differences(path):
    # issue 41 Done means: sensitivities to w, t, E and b within 1e-4 of central differences of the
    # independent model (b enters as w - 2b: its own differences, not the chain rule)
    nominal = dict(w=4.0, t=25.0, E=169000.0, b=0.0)
    steps = dict(w=4e-3, t=2.5e-2, E=169.0, b=4e-3)     # a relative step of 1e-3
    names = ["F_snap", "d_snap", "F_min", "d_min", "d_stable2"]
    for p, h in steps.items():
        plus = Chevron(**{**nominal, p: nominal[p] + h}).quantities()
        minus = Chevron(**{**nominal, p: nominal[p] - h}).quantities()
        for name in names:
            cd = (plus[name] - minus[name]) / (2 * h)
            mine = path.quantities[name].sensitivity[p]
            # a sensitivity that vanishes (d_bif does not move with t or E: EA and EI scale with both alike)
            # is compared within the differences' own noise: the extrapolated critical points carry about
            # 2e-8 of their value (states to a Newton step of 1e-13, eigenvalues to 1e-16 of the stiffness's
            # largest, a cubic's extrapolation), over the differences' 2h
            floor = 2e-8 * abs(path.quantities[name].value) / (2 * h)
            assert abs(mine - cd) <= 1e-4 * abs(cd) + floor, (name, p, mine, cd)


def test_methods_are_named(path):
    q = path.quantities
    assert q["F_snap"].method == "extended system (bifurcation)"
    assert q["d_stable2"].method == "implicit function"


def test_yield_two_ways(path):
    # issue 41 item 4: Monte Carlo through the nonlinear path (every build traced) beside first order;
    # 30 builds: the snap force's yield's binomial standard error is about 0.055 at 0.9
    y = snap_yield(path, samples=30, seed=3)
    assert y.traced + y.untraced == 30 and y.untraced <= 1
    assert y.bistable == 1.0 and y.first_order["bistable"] > 0.999
    assert abs(y.in_spec - y.first_order["in_spec"]) <= 4 * math.sqrt(0.1 * 0.9 / y.traced)
    # the builds' snap forces: their spread agrees with the first-order one within its sampling error
    s = np.array([path.quantities["F_snap"].sensitivity[n] for n in ("w", "t", "E", "b")])
    c = path.model.compiled
    idx = [c.parameter_names.index(n) for n in ("w", "t", "E", "b")]
    cov = c.parameter_covariance[np.ix_(idx, idx)] / np.outer(c.x_scale[idx], c.x_scale[idx])
    sd = math.sqrt(s @ cov @ s)
    assert np.std(y.F_snap) == pytest.approx(sd, rel=4 / math.sqrt(2 * y.traced))


def test_refused_where_there_is_no_frame():
    m = mechtol.load("problems/fourbar_fig41.toml")
    with pytest.raises(ArgumentError, match="beam frame"):
        P.snap_path(m)


def test_path_table_is_checked(tmp_path):
    text = open(PROBLEM).read().replace('force = "F"', 'force = "G"')
    with pytest.raises(ProblemError, match="not a scalar output"):
        mechtol.loads(text)
    text = open(PROBLEM).read().replace("lsl = 56.0", "lsl = 99.0")
    with pytest.raises(ProblemError, match="below usl"):
        mechtol.loads(text)
