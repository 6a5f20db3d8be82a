"""The Stewart-Gough platform (problems/stewart.toml), the largest toleranced rigid model: timed.

    python benchmarks/stewart.py [--samples N]

mechtol's Monte Carlo of the forward kinematics (18 unknowns: the pose and six leg directions,
42 toleranced parameters) against a hand-written vectorised Newton in numpy on the 6 pose
unknowns alone, with the explicit inverse kinematics as its residual and its analytic Jacobian:
the baseline a user would write for this one mechanism. The two are checked to agree first.
Then the DLM, the IPOPT worst case and the command ``mechtol analyze --method all``. Speeds are
ratios within the run; seconds depend on the machine.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import mechtol
from mechtol.analysis.montecarlo import sample

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "stewart.toml"
MECHTOL = str(Path(sys.executable).with_name("mechtol"))


def _rotations(a, b, g):
    """Rz(g) Ry(b) Rx(a) and its derivatives in a, b, g, batched: arrays (3, 3, N)."""
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    one, zero = np.ones_like(a), np.zeros_like(a)
    Rx = np.array([[one, zero, zero], [zero, ca, -sa], [zero, sa, ca]])
    Ry = np.array([[cb, zero, sb], [zero, one, zero], [-sb, zero, cb]])
    Rz = np.array([[cg, -sg, zero], [sg, cg, zero], [zero, zero, one]])
    dRx = np.array([[zero, zero, zero], [zero, -sa, -ca], [zero, ca, -sa]])
    dRy = np.array([[-sb, zero, cb], [zero, zero, zero], [-cb, zero, -sb]])
    dRz = np.array([[-sg, -cg, zero], [cg, -sg, zero], [zero, zero, zero]])
    mul = lambda A, B: np.einsum("ijn,jkn->ikn", A, B)          # noqa: E731
    return (mul(mul(Rz, Ry), Rx), mul(mul(Rz, Ry), dRx), mul(mul(Rz, dRy), Rx), mul(mul(dRz, Ry), Rx))


def numpy_forward(X, names, pose0, iterations=8):
    """The pose of every sample (6 x N) by Newton on L_i = |p + R t_i - b_i| (numpy, batched)."""
    col = {n: k for k, n in enumerate(names)}
    L = np.array([X[col[f"L{i}"]] for i in range(1, 7)])                                  # (6, N)
    B = np.array([[X[col[f"b{i}{a}"]] for a in "xyz"] for i in range(1, 7)])             # (6, 3, N)
    T = np.array([[X[col[f"t{i}{a}"]] for a in "xyz"] for i in range(1, 7)])
    q = np.repeat(pose0[:, None], X.shape[1], axis=1)
    for _ in range(iterations):
        R, dA, dB, dG = _rotations(q[3], q[4], q[5])
        RT = np.einsum("ijn,ljn->lin", R, T)
        d = q[:3][None] + RT - B                                                          # (6, 3, N)
        length = np.linalg.norm(d, axis=1)
        u = d / length[:, None]
        J = np.empty((X.shape[1], 6, 6))
        J[:, :, :3] = u.transpose(2, 0, 1)
        for k, dR in enumerate((dA, dB, dG)):
            J[:, :, 3 + k] = np.einsum("lin,ijn,ljn->nl", u, dR, T)
        q = q - np.linalg.solve(J, (length - L).T[:, :, None])[:, :, 0].T
    return q


def best_of(fn, repeat=3):
    best, out = math.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def measure(N: int = 100_000) -> list[tuple]:
    """The table's rows: (what, size, seconds, note)."""
    model = mechtol.load(PROBLEM)
    sol = mechtol.solve(model)
    c = model.compiled
    X = sample(model, N, seed=0)
    pose0 = np.array([sol.unknowns[k] for k in ("x", "y", "z")]
                     + [math.radians(sol.unknowns[k]) for k in ("alpha", "beta", "gamma")])
    mechtol.monte_carlo(sol, samples=20_000)                      # warm-up: compile (or load) the solver
    t_mc, mc = best_of(lambda: mechtol.monte_carlo(sol, samples=N, seed=0, keep_samples=True))
    t_np, q = best_of(lambda: numpy_forward(X, c.parameter_names, pose0))
    idx = [c.index("outputs", o) for o in ("p.x", "p.y", "p.z")]
    assert mc.solved == N, mc.failed
    # the same parameter sets (seed 0), the same poses: mechtol's Newton to its scaled residual 1e-9
    assert np.abs(mc.values[:, idx].T - q[:3]).max() < 1e-7, np.abs(mc.values[:, idx].T - q[:3]).max()
    t_dlm, _ = best_of(lambda: mechtol.sensitivity(mechtol.solve(model)), repeat=10)
    mechtol.optimize(sol)
    t_opt, _ = best_of(lambda: mechtol.optimize(mechtol.solve(model)))
    cmd = [MECHTOL, "analyze", str(PROBLEM), "--method", "all", "--samples", str(N), "--json", "--quiet"]
    t_cmd, _ = best_of(lambda: subprocess.run(cmd, check=True, capture_output=True), repeat=2)
    rows = [
        ("Monte Carlo, mechtol (18 unknowns, 42 parameters)", f"{N:,} samples", t_mc, f"{N / t_mc:,.0f} samples/s"),
        ("Monte Carlo solve, hand-written numpy Newton (6 pose unknowns)", f"{N:,} samples", t_np,
         f"mechtol {t_mc / t_np:.2f}x its time"),
        ("DLM at the pose (solve + sensitivities)", "", t_dlm, ""),
        ("IPOPT worst case of the platform's position", "", t_opt, ""),
        ("command: mechtol analyze --method all", f"{N:,} samples", t_cmd, "vertices refused: 2^42"),
    ]
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    rows = measure(ap.parse_args(argv).samples)
    w = max(len(r[0]) for r in rows)
    for name, size, secs, note in rows:
        print(f"{name:<{w}}  {size:<15} {secs * 1e3:10.1f} ms  {note}")


if __name__ == "__main__":
    main()
