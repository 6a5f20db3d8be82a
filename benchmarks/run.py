"""mechtol's speed and scale, measured in one run and printed as one table (not a test).

    python benchmarks/run.py [--quick] [--targets]

First the speed targets of issue 31 (``targets()``; ``--targets`` prints only them), each a
ratio of A against B alternated five times, the median of the pairs, with the CPU's vector
extensions and the instruction-set level mechtol's step is built for printed above them.

For problems/fourbar_fig41.toml at theta6 = 120 deg, over the same parameter samples:
mechtol's Monte Carlo (compiled and interpreted, every sample checked) against a plain loop of
scipy.optimize.fsolve with a numpy residual and against a hand-written vectorised closed-form
solution (circle intersections) in numpy, the solve alone and the whole Monte Carlo; the ways
are checked to agree first. Whole processes against whole processes: ``mechtol analyze
--method mc`` of 5 x 10^6 samples against a numpy script that draws its samples and solves them
in closed form, and the ``mechtol sweep`` command's full cycle (100 positions x 100,000
samples) against the closed form over the same cycle, and against itself without the pilot
that times it (``--yes``); ``mechtol solve`` against importing casadi, numpy and scipy.special. The one-way clutch at the edge of its
assembly range (16 % cannot assemble) against the same clutch at its classic design (none
fails). Then the DLM over 100 crank positions, 1,024 vertices, one IPOPT worst case, the
peak memory of Monte Carlo runs of 10^6 and 10^8 samples (each in a fresh process; --quick:
10^6 and 10^7), Dask against local, and how cost grows with the number of unknowns
(benchmarks/chain.py), and the Stewart platform against a hand-written numpy Newton
(benchmarks/stewart.py). Speeds are ratios within the run, commands against commands timed in
alternation (A B A B A B, the median of the pairs' ratios); seconds depend on the machine.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

import chain
import mechtol
from closed_form import closed_form
import stewart
from mechtol import check_band, error_band, monte_carlo, optimize, sensitivity_along, vertices
from mechtol.analysis.montecarlo import sample
from mechtol.reproduce import run as reproduce
from mechtol.solver.batch import solve_many

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "fourbar_fig41.toml"
CLUTCH = ROOT / "problems" / "clutch.toml"
MECHTOL = str(Path(sys.executable).with_name("mechtol"))


def residual(u, p, theta6):
    """Loop equations (4.3)-(4.6) in numpy: u = (th2, th3, th4, th7)."""
    r1, r2, r3, r4, r5, r6, r7, r8 = p[:8]
    th2, th3, th4, th7 = u
    return np.array([
        r6 * math.cos(theta6) + r7 * math.cos(th7) - r8 * math.cos(th2) - r5,
        r6 * math.sin(theta6) + r7 * math.sin(th7) - r8 * math.sin(th2),
        r2 * math.cos(th2) + r3 * math.cos(th3) - r4 * math.cos(th4) - r1,
        r2 * math.sin(th2) + r3 * math.sin(th3) - r4 * math.sin(th4),
    ])


def coupler(p, u):
    r2, a3, b3 = p[1], p[8], p[9]
    th2, th3 = u[0], u[1]
    return np.array([r2 * np.cos(th2) + a3 * np.cos(th3) - b3 * np.sin(th3),
                     r2 * np.sin(th2) + a3 * np.sin(th3) + b3 * np.cos(th3)])


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


MEMORY = """
import resource, sys, time, mechtol
m = mechtol.load(sys.argv[1]); ref = mechtol.solve(m)
t = time.perf_counter(); mc = mechtol.monte_carlo(ref, samples=int(sys.argv[2]), seed=1)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, time.perf_counter() - t, mc.solved)
"""


def peak_memory(samples):
    """Peak resident memory (MiB) and time of a Monte Carlo run in a fresh process."""
    out = subprocess.run([sys.executable, "-c", MEMORY, str(PROBLEM), str(samples)], capture_output=True,
                         text=True, check=True).stdout.split()
    return float(out[0]), float(out[1]), int(out[2])


def dask_run(samples, environ=None):
    """Time a Monte Carlo run on a local Dask cluster of 2 workers (fresh process, own cluster)."""
    code = f"""
import time, dask, mechtol
{"dask.config.set({'distributed.nanny.pre-spawn-environ': {}})" if environ == "unset" else ""}
if __name__ == "__main__":
    m = mechtol.load({str(PROBLEM)!r}); ref = mechtol.solve(m)
    mechtol.monte_carlo(ref, samples=20000, seed=0, backend="dask")
    t = time.perf_counter(); mechtol.monte_carlo(ref, samples={samples}, seed=1, backend="dask")
    print(time.perf_counter() - t)
"""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "dask_run.py"
        script.write_text(code)
        out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True,
                             env={**os.environ, "DASK_LOGGING__DISTRIBUTED": "error"})
    return float(out.stdout.split()[-1])


#: a numpy script that does what `mechtol analyze --method mc` does for the four-bar, by hand:
#: draws the samples, solves them in closed form (circle intersections), the statistics
CLOSED_FORM_SCRIPT = """
import math, sys, numpy as np
sys.path.insert(0, {here!r})
from closed_form import closed_form
N, theta6, rng = {samples}, math.radians(120), np.random.default_rng(1)
nominal = np.array([2.2735, 4.0, 8.0, 8.7614, 2.6096, 0.5, 3.4168, 1.818, 9.4528, 0.7887])
sides = {sides}
sums, squares, n = np.zeros(2), np.zeros((2, 2)), 0
for start in range(0, N, 1 << 16):
    k = min(1 << 16, N - start)
    X = np.repeat(nominal[:, None], k, axis=1)
    X[:4] += 0.01 * rng.standard_normal((4, k))
    P = closed_form(X, theta6, sides)
    sums += P.sum(axis=1); squares += P @ P.T; n += k
mean = sums / n
print(mean, np.sqrt(np.diag(squares / n - np.outer(mean, mean))))
"""


def alternate(a, b, runs=3):
    """Wall seconds of commands a and b run in turn (A B A B ...): medians and the median ratio a/b."""
    ta, tb = [], []
    for _ in range(runs):
        for cmd, times in ((a, ta), (b, tb)):
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times.append(time.perf_counter() - t)
    return float(np.median(ta)), float(np.median(tb)), float(np.median(np.array(ta) / np.array(tb)))


def clutch_rates(samples=200_000):
    """Monte Carlo samples/s of the clutch at the edge of its assembly range and at its classic design."""
    text = CLUTCH.read_text()
    edge, classic = mechtol.loads(text), mechtol.loads(text.replace("nominal = 27.906", "nominal = 27.645"))
    out = []
    for m in (edge, classic):
        sol = mechtol.solve(m)
        monte_carlo(sol, samples=20_000)        # compile (or load) the solver
        t, mc = best_of(lambda: monte_carlo(sol, samples=samples, seed=1), repeat=3)
        out.append((t, mc))
    return out


def pairs(a, b, n=5):
    """A and B (callables) alternated n times: the median of the ratios a/b, and the median times."""
    ta, tb = [], []
    for _ in range(n):
        for fn, times in ((a, ta), (b, tb)):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
    return float(np.median(np.array(ta) / np.array(tb))), float(np.median(ta)), float(np.median(tb))


#: whole processes run as an installed mechtol does: with Python's bytecode cache (pip writes it as it
#: installs). A machine that sets PYTHONDONTWRITEBYTECODE (this project's does) would otherwise compile
#: mechtol's sources at every start, some 0.4 s that no user's command pays
PROCESS_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _command(cmd):
    """A whole command as a callable, run once first (its bytecode written, its compiled step cached)."""
    subprocess.run(cmd, check=True, capture_output=True, env=PROCESS_ENV)
    return lambda: subprocess.run(cmd, check=True, capture_output=True, env=PROCESS_ENV)


#: the closed form over the sweep's cycle as a process: draws, solves at every position, the std
#: along each position's normal (what `mechtol sweep --check-positions 100` computes)
CYCLE_SCRIPT = """
import math, sys, numpy as np
sys.path.insert(0, {here!r})
from closed_form import closed_form
N, rng = {samples}, np.random.default_rng(3)
nominal = np.array([2.2735, 4.0, 8.0, 8.7614, 2.6096, 0.5, 3.4168, 1.818, 9.4528, 0.7887])
X = np.repeat(nominal[:, None], N, axis=1)
X[:4] += 0.01 * rng.standard_normal((4, N))
for q in np.radians(np.linspace(0, 360, 100)):
    t = (closed_form(nominal[:, None], q + 1e-6, {sides}) - closed_form(nominal[:, None], q - 1e-6, {sides}))[:, 0]
    u = np.array([-t[1], t[0]]) / np.hypot(*t)
    np.std(u @ closed_form(X, q, {sides}), ddof=1)
"""


def cpu_line() -> str:
    """The CPU's vector extensions (numpy's view) and the level mechtol builds its step for."""
    from mechtol.solver.kernels import _cpu_features, isa_level

    f = _cpu_features()
    ext = [x for x in ("SSE42", "AVX", "AVX2", "FMA3", "AVX512F", "AVX512_SKX") if f.get(x)]
    return f"CPU vector extensions: {' '.join(ext) or 'none known'}; mechtol's step built for {isa_level() or 'the default'}"


def targets(n_pairs: int = 5) -> list:
    """The speed targets of issue 31, each a ratio of A against B alternated n_pairs times (median)."""
    N = 200_000
    model = mechtol.load(PROBLEM)
    ref = mechtol.solve(model, at={"theta6": 120})
    theta6 = math.radians(120)
    monte_carlo(ref, samples=20_000)
    sides = min(((a, b) for a in (1, -1) for b in (1, -1)),
                key=lambda s: np.abs(closed_form(ref.X[:, None], theta6, s)[:, 0] - ref.y).max())
    nominal = np.array([2.2735, 4.0, 8.0, 8.7614, 2.6096, 0.5, 3.4168, 1.818, 9.4528, 0.7887])

    def closed_form_mc():
        rng = np.random.default_rng(1)
        X = np.repeat(nominal[:, None], N, axis=1)
        X[:4] += 0.01 * rng.standard_normal((4, N))
        closed_form(X, theta6, sides)
    r_mc, t_mc, t_cf = pairs(lambda: monte_carlo(ref, samples=N, seed=1), closed_form_mc, n_pairs)
    X = sample(model, N, seed=0)
    r_solve, t_solve, t_cfs = pairs(lambda: solve_many(ref, X), lambda: closed_form(X, theta6, sides), n_pairs)
    few = X[:, :2000]

    def fsolve_loop():
        for k in range(few.shape[1]):
            fsolve(residual, ref.U, args=(few[:, k], theta6), xtol=1e-12)
    r_fs, t_fs, t_mc_few = pairs(fsolve_loop, lambda: monte_carlo(ref, samples=N, seed=1), max(3, n_pairs // 2))
    r_fs *= N / few.shape[1]                    # per sample: the loop ran 2,000 of the 200,000
    big = 5 * 10**6
    here = str(Path(__file__).resolve().parent)
    r_an, t_an, t_sc = pairs(_command([MECHTOL, "analyze", str(PROBLEM), "--at", "theta6=120", "--method", "mc",
                                       "--samples", str(big), "--json", "--quiet"]),
                             _command([sys.executable, "-c", CLOSED_FORM_SCRIPT.format(here=here, samples=big,
                                                                                       sides=tuple(sides))]), n_pairs)
    r_sw, t_sw, t_cy = pairs(_command([MECHTOL, "sweep", str(PROBLEM), "--samples", "100000", "--check-positions", "100",
                                       "--json", "--quiet"]),
                             _command([sys.executable, "-c", CYCLE_SCRIPT.format(here=here, samples=100_000,
                                                                                 sides=tuple(sides))]), n_pairs)
    with tempfile.TemporaryDirectory() as tmp:
        classic = Path(tmp) / "clutch_classic.toml"
        classic.write_text(CLUTCH.read_text().replace("nominal = 27.906", "nominal = 27.645"))
        cmd = [MECHTOL, "analyze", "--method", "mc", "--samples", str(10**6), "--json", "--quiet"]
        r_cl, t_edge, t_classic = pairs(_command([*cmd[:2], str(CLUTCH), *cmd[2:]]),
                                        _command([*cmd[:2], str(classic), *cmd[2:]]), n_pairs)
    return [
        ("Monte Carlo in process (draw, solve, statistics) vs the numpy closed form (draw, solve), 2x10^5",
         r_mc, "<= 1.3x", f"{t_mc * 1e3:.0f} ms against {t_cf * 1e3:.0f} ms"),
        ("mechtol analyze --method mc, 5x10^6, whole process, vs the numpy closed-form script", r_an, "<= 1.3x",
         f"{t_an:.2f} s against {t_sc:.2f} s"),
        ("mechtol sweep --samples 100000 --check-positions 100 vs the closed form over the cycle, as processes",
         r_sw, "<= 1.6x", f"{t_sw:.2f} s against {t_cy:.2f} s"),
        ("clutch.toml, 16 % failing, vs the classic clutch, 10^6 samples each, whole process", r_cl, "<= 2x",
         f"{t_edge:.2f} s against {t_classic:.2f} s"),
        ("a loop of fsolve (per sample) vs mechtol's Monte Carlo", r_fs, ">= 400x",
         f"fsolve {t_fs / few.shape[1] * 1e6:.1f} us a sample, mechtol {t_mc_few / N * 1e9:.0f} ns"),
        ("the solve alone vs the closed form's solve, 2x10^5", r_solve, "aim: 1x",
         f"{t_solve * 1e3:.1f} ms against {t_cfs * 1e3:.1f} ms"),
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="10^7 instead of 10^8 samples for the memory row; fewer chain sizes")
    ap.add_argument("--targets", action="store_true", help="only the speed targets (issue 31)")
    args = ap.parse_args(argv)
    print(f"mechtol {mechtol.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print(cpu_line())
    print("targets: each a ratio of A against B, alternated (A B A B ...), the median of the pairs; whole processes "
          "with Python's bytecode cache, as installed, each run once before")
    rows = targets()
    w = max(len(r[0]) for r in rows)
    for name, ratio, target, note in rows:
        print(f"{name:<{w}}  {ratio:8.2f}x  target {target:<9} {note}")
    print()
    if args.targets:
        return
    N = 100_000
    model = mechtol.load(PROBLEM)
    ref = mechtol.solve(model, at={"theta6": 120})
    theta6 = math.radians(120)
    X = sample(model, N, seed=0)
    monte_carlo(ref, samples=20_000)          # warm-up: compile (or load) the solver

    t_mc, mc = best_of(lambda: monte_carlo(ref, samples=N, seed=0, keep_samples=True), repeat=5)
    t_solve, solved = best_of(lambda: solve_many(ref, X), repeat=5)
    P_mc = mc.values[:, :2].T
    os.environ["MECHTOL_COMPILE"] = "0"
    interpreted = mechtol.load(PROBLEM)
    ref_i = mechtol.solve(interpreted, at={"theta6": 120})
    monte_carlo(ref_i, samples=20_000)
    t_interp, _ = best_of(lambda: monte_carlo(ref_i, samples=N, seed=0))
    del os.environ["MECHTOL_COMPILE"]

    sides = min(((a, b) for a in (1, -1) for b in (1, -1)),
                key=lambda s: np.abs(closed_form(ref.X[:, None], theta6, s)[:, 0] - ref.y).max())
    t_cf, P_cf = best_of(lambda: closed_form(X, theta6, sides), repeat=5)

    t = time.perf_counter()
    P_fs = np.empty((2, N))
    for k in range(N):
        p = X[:, k]
        u = fsolve(residual, ref.U, args=(p, theta6), xtol=1e-12)
        P_fs[:, k] = coupler(p, u)
    t_fs = time.perf_counter() - t

    # the ways agree before anything is timed against anything (mechtol solves to the scaled
    # residual 1e-9: its coupler point to about 1e-8 cm)
    assert mc.solved == N, mc.failed
    assert np.abs(P_mc - P_cf).max() < 1e-7, np.abs(P_mc - P_cf).max()
    assert np.abs(P_mc - P_fs).max() < 1e-7, np.abs(P_mc - P_fs).max()
    assert np.array_equal(solved.y[:2], P_mc) or np.abs(solved.y[:2] - P_cf).max() < 1e-7

    # whole processes: analyze --method mc of 5 x 10^6 samples against the numpy script
    big_mc = 5 * 10**6
    script = CLOSED_FORM_SCRIPT.format(here=str(Path(__file__).resolve().parent), samples=big_mc,
                                       sides=tuple(sides))
    t_analyze, t_script, r_analyze = alternate(
        [MECHTOL, "analyze", str(PROBLEM), "--at", "theta6=120", "--method", "mc", "--samples", str(big_mc),
         "--json", "--quiet"], [sys.executable, "-c", script])

    # the full cycle: the sweep command, and the same cycle in process against the closed form
    band = error_band(mechtol.sweep(model, "theta6"))
    cycle = band.sweep
    t_cycle, _ = best_of(lambda: check_band(band, range(len(band.values)), samples=N), repeat=2)
    Xc = sample(model, N, seed=3)

    def cycle_closed_form():
        for k in range(len(cycle)):
            q = cycle.q[k][0]
            s = min(((a, b) for a in (1, -1) for b in (1, -1)),
                    key=lambda s: np.abs(closed_form(cycle.X[:, None], q, s)[:, 0] - cycle.y[k, :2]).max())
            np.std(np.asarray(band.normal[k]) @ closed_form(Xc, q, s), ddof=1)
    t_cycle_cf, _ = best_of(cycle_closed_form, repeat=2)
    # the command times 10^7 samples by a pilot first; --yes skips it: the pilot must cost only its own time
    sweep_cmd = [MECHTOL, "sweep", str(PROBLEM), "--samples", str(N), "--check-positions", "100", "--json", "--quiet"]
    t_sweep_cmd, t_sweep_yes, r_pilot = alternate(sweep_cmd, [*sweep_cmd, "--yes"], runs=3)

    # start-up: the smallest command against importing what it cannot do without
    t_solve_cmd, t_imports, r_startup = alternate([MECHTOL, "solve", str(PROBLEM), "--quiet"],
                                                  [sys.executable, "-c", "import casadi, numpy, scipy.special"],
                                                  runs=5)

    (t_edge, mc_edge), (t_classic, mc_classic) = clutch_rates()

    sensitivity_along(cycle)
    t_dlm, _ = best_of(lambda: sensitivity_along(cycle), repeat=20)
    t_sweep, _ = best_of(lambda: mechtol.sweep(model, "theta6"), repeat=3)
    all10 = mechtol.load(PROBLEM.parent / "fourbar_fig41_all10.toml")
    # the solve is timed with the analysis, as a user's call from the model would be
    vertices(mechtol.solve(all10))
    t_vert, _ = best_of(lambda: vertices(mechtol.solve(all10)), repeat=5)
    optimize(mechtol.solve(model))
    t_opt, _ = best_of(lambda: optimize(mechtol.solve(model)), repeat=5)
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        reproduce(["fig4.2", "fig4.3", "fig4.4", "fig4.5"], out)
        t_rep = time.perf_counter() - t
    big = 10**7 if args.quick else 10**8
    mem_small, t_small, _ = peak_memory(10**6)
    mem_big, t_big, solved_big = peak_memory(big)
    t_dask = dask_run(10**6)
    t_dask_unset = dask_run(10**6, environ="unset")
    t_local_1m, _ = best_of(lambda: monte_carlo(ref, samples=10**6, seed=1), repeat=1)
    growth = chain.scaling(sizes=(1, 5, 20, 50) if args.quick else (1, 2, 5, 10, 20, 50))
    platform_rows = stewart.measure(N)

    rate = N / t_mc
    edge_rate, classic_rate = 200_000 / t_edge, 200_000 / t_classic
    rows = [
        ("Monte Carlo, mechtol compiled", f"{N:,} samples", t_mc, f"{rate:,.0f} samples/s"),
        ("Monte Carlo, mechtol interpreted (no C compiler)", f"{N:,} samples", t_interp,
         f"compiled {t_interp / t_mc:.1f}x faster"),
        ("Monte Carlo, loop of scipy.optimize.fsolve", f"{N:,} samples", t_fs,
         f"mechtol {t_fs / t_mc:.0f}x faster (target >= 150x)"),
        ("solve alone, mechtol (batch)", f"{N:,} samples", t_solve, ""),
        ("solve alone, closed form in numpy (hand-written)", f"{N:,} samples", t_cf,
         f"mechtol {t_solve / t_cf:.1f}x slower (target within 5x)"),
        ("process: mechtol analyze --method mc", f"{big_mc:,} samples", t_analyze,
         f"{r_analyze:.2f}x the numpy script (target within 2x)"),
        ("process: numpy closed-form script", f"{big_mc:,} samples", t_script, "draws, solves, statistics"),
        ("full cycle, in process (check_band)", f"100 x {N:,}", t_cycle,
         f"{t_cycle / t_cycle_cf:.1f}x the closed form (target within 3x)"),
        ("full cycle, closed form in numpy", f"100 x {N:,}", t_cycle_cf, ""),
        ("full cycle, command: mechtol sweep --check-positions 100", f"100 x {N:,}", t_sweep_cmd,
         "target < 3 s"),
        ("  the same with --yes (no pilot)", f"100 x {N:,}", t_sweep_yes,
         f"with its pilot {r_pilot:.2f}x this"),
        ("process: mechtol solve (start-up)", "one position", t_solve_cmd,
         f"{r_startup:.2f}x importing casadi, numpy, scipy.special ({t_imports:.2f} s)"),
        ("clutch, 16 % cannot assemble", "200,000 samples", t_edge,
         f"{edge_rate:,.0f} samples/s, every one classified ({mc_edge.failed['no_assembly']:,} no_assembly)"),
        ("clutch, classic design: none fails", "200,000 samples", t_classic,
         f"{classic_rate:,.0f} samples/s; failing at {edge_rate / classic_rate:.2f}x that (target >= 0.5x)"),
        ("DLM sensitivities, 100 crank positions", "one mapped call", t_dlm, "target < 5 ms"),
        ("sweep: 100 positions by continuation", "", t_sweep, ""),
        ("vertex enumeration, all ten lengths", "1,024 vertices", t_vert, "target < 20 ms"),
        ("IPOPT worst case (magnitude, 4 starts)", "", t_opt, ""),
        ("reproduce fig4.2 fig4.3 fig4.4 fig4.5", "", t_rep, "target < 30 s"),
        ("Monte Carlo, peak memory", "10^6 samples", t_small, f"{mem_small:.0f} MiB"),
        ("Monte Carlo, peak memory", f"10^{int(math.log10(big))} samples", t_big,
         f"{mem_big:.0f} MiB ({solved_big:,} solved)"),
        ("Monte Carlo on Dask, 2 local workers", "10^6 samples", t_dask, f"local: {t_local_1m:.2f} s"),
        ("  the same without MALLOC_TRIM_THRESHOLD_", "10^6 samples", t_dask_unset,
         f"{t_dask_unset / t_dask:.2f}x the default"),
    ]
    print(f"mechtol {mechtol.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    w = max(len(r[0]) for r in rows)
    for name, size, secs, note in rows:
        print(f"{name:<{w}}  {size:<18} {secs * 1e3:12.1f} ms  {note}")
    print()
    print("the Stewart-Gough platform, problems/stewart.toml (benchmarks/stewart.py)")
    w = max(len(r[0]) for r in platform_rows)
    for name, size, secs, note in platform_rows:
        print(f"{name:<{w}}  {size:<18} {secs * 1e3:12.1f} ms  {note}")
    print()
    print("cost growth: a chain of four-bar units (benchmarks/chain.py), 20,000 Monte Carlo samples")
    print(chain.table(growth))


if __name__ == "__main__":
    main()
