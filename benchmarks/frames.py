"""Monte Carlo on a compliant frame in a file (issue 40, item 3): batch speed against a per-sample loop.

    python benchmarks/frames.py [--samples N]

problems/fixed_guided.toml meshed into 120 elements (360 unknowns less the held ones): mechtol's
Monte Carlo (the compiled batch Newton, every sample checked) against a per-sample
``scipy.optimize.root(method="hybr")`` loop on the same equations with their exact Jacobian (the
model's own residual and dh/dU Functions), the baseline a user would write without mechtol. The
two are checked to agree first. Then the cost per sample as the element count grows (the frame's
dh/dU is banded: near linear). Speeds are ratios within the run; seconds depend on the machine
(its CPU is printed above them).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy import optimize

import mechtol
from mechtol.analysis.montecarlo import sample

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "fixed_guided.toml"


def meshed(elements: int) -> mechtol.Model:
    text = PROBLEM.read_text().replace("elements = 40", f"elements = {elements}")
    return mechtol.loads(text, source=f"fixed_guided, {elements} elements")


def scipy_loop(model, sol, X):
    """Each sample solved by scipy's hybr from the nominal solution, with the exact Jacobian; the force."""
    c = model.compiled
    q, U0 = sol.q, sol.U
    k = c.index("outputs", "tip.Ry")
    out = np.empty(len(X))
    for i, x in enumerate(X):
        def f(u):
            return np.array(c.residual(x, u, q), dtype=float).ravel()

        def jac(u):
            return np.array(c.linearization(x, u, q)[3], dtype=float)

        r = optimize.root(f, U0, jac=jac, method="hybr")         # its default xtol, 1.5e-8 relative
        if not r.success:
            raise RuntimeError(f"scipy failed on sample {i}: {r.message}")
        out[i] = float(np.array(c.output(x, r.x, q), dtype=float).ravel()[k])
    return out


def mc_forces(model, sol, X):
    """The force of each parameter set (a row of X) by mechtol's batch solver, the one Monte Carlo uses."""
    from mechtol.solver.batch import solve_many

    c = model.compiled
    r = solve_many(sol, X.T)
    return r.y[c.index("outputs", "tip.Ry")] / c.y_scale[c.index("outputs", "tip.Ry")]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000, help="Monte Carlo samples (default 2000)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).parent))
    from run import cpu_line

    print(f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; {cpu_line()}")
    model = meshed(120)
    sol = mechtol.solve(model, at={"d": 20.0})
    mechtol.monte_carlo(sol, samples=200, seed=1)                      # compile and warm up
    t = time.perf_counter()
    mc = mechtol.monte_carlo(sol, samples=args.samples, seed=1)
    t_mc = time.perf_counter() - t
    X = sample(model, args.samples, seed=1).T                          # the same parameter sets, one per row
    n_loop = min(args.samples, 200)                                    # the loop is slow: a share of the samples
    t = time.perf_counter()
    forces = scipy_loop(model, sol, X[:n_loop])
    t_loop = (time.perf_counter() - t) * args.samples / n_loop
    i = mc.output_names.index("tip.Ry")
    print(f"fixed-guided frame, 120 elements, {len(model.unknowns)} unknowns, d = 20 um, {args.samples:,} samples")
    same = mc_forces(model, sol, X[:n_loop])
    print(f"  scipy root (hybr, exact Jacobian) per sample, {n_loop} timed; its forces against mechtol's batch "
          f"solve of the same samples: largest difference {np.max(np.abs(forces - same)):.2e} uN")
    print(f"  mechtol Monte Carlo: mean force {mc.mean[i]:.6f} uN over all {args.samples:,} samples")
    print(f"  mechtol {t_mc:.3f} s, the loop {t_loop:.1f} s (extrapolated): {t_loop / t_mc:.0f}x faster")
    print("cost per sample as the mesh grows (Monte Carlo of the same samples, after its compile)")
    print(f"{'elements':>9} {'unknowns':>9} {'per sample (us)':>16} {'per sample and unknown (ns)':>28}")
    for n in (20, 40, 80, 160):
        m = meshed(n)
        s = mechtol.solve(m, at={"d": 20.0})
        mechtol.monte_carlo(s, samples=200, seed=1)
        t = time.perf_counter()
        mechtol.monte_carlo(s, samples=args.samples, seed=1)
        per = (time.perf_counter() - t) / args.samples
        print(f"{n:9d} {len(m.unknowns):9d} {per * 1e6:16.1f} {per / len(m.unknowns) * 1e9:28.1f}")


if __name__ == "__main__":
    main()
