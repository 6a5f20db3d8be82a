"""How `mechtol loops` and `mechtol fit` grow with their input (issue 38, item 4): whole commands,
each timed in a fresh process, a small input against one ten times larger in the same run.

    python benchmarks/inputs_scale.py

`loops` on a chain of dyads (3 joints each) of 1,000 and 10,000 joints, and `fit` on a normal
column of 10^5 and 10^6 rows: the seconds of each (machine-dependent: the CPU is printed above
them), their ratio (10 for a command linear in its input), and the larger run's peak memory
(the issue asks under 30 s for loops on 10^4 joints and under 15 s and 1 GiB for fit on 10^6 rows).
"""

from __future__ import annotations

import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

MECHTOL = [sys.executable, "-m", "mechtol"]


def chain(path: Path, joints: int) -> Path:
    """A chain of dyads, each a link and a rocker to the ground: mobility 1 whatever its length."""
    n = max(1, (joints - 1) // 3)
    lines = ['[problem]', f'name = "a chain of {n} dyads"', 'length_unit = "mm"', 'tolerance = 0.1', '[joints]',
             'G0 = { at = [0, 0], links = ["ground", "R0"] }']
    for i in range(1, n + 1):
        lines += [f'A{i} = {{ at = [{10.0 * i - 5}, 5.0], links = ["R{i - 1}", "L{i}"] }}',
                  f'B{i} = {{ at = [{10.0 * i + 2}, 8.0], links = ["L{i}", "R{i}"] }}',
                  f'G{i} = {{ at = [{10.0 * i}, 0.0], links = ["R{i}", "ground"] }}']
    lines += ['[inputs]', 'theta = { drives = ["G0", "A1"] }']
    path.write_text("\n".join(lines) + "\n")
    return path


def column(path: Path, rows: int) -> Path:
    x = np.random.default_rng(1).normal(10.0, 0.1, rows)
    np.savetxt(path, x, header="r1", comments="", fmt="%.17g")
    return path


def timed(argv) -> tuple[float, float]:
    """(seconds, peak resident GiB) of one command in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t = time.perf_counter()
    subprocess.run([*MECHTOL, *argv, "--quiet"], check=True, stdout=subprocess.DEVNULL)
    seconds = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return seconds, max(peak, before) / 2**20


def main() -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from run import cpu_line          # the CPU line every benchmark prints

    print(f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; {cpu_line()}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        small, large = (timed(["loops", str(chain(tmp / f"chain{n}.toml", n))]) for n in (1_000, 10_000))
        rows.append(("loops, 1,000 -> 10,000 joints", small[0], large[0], large[1]))
        small, large = (timed(["fit", str(column(tmp / f"rows{n}.csv", n))]) for n in (100_000, 1_000_000))
        rows.append(("fit, 10^5 -> 10^6 rows", small[0], large[0], large[1]))
    print(f"{'command':32} {'small (s)':>10} {'large (s)':>10} {'ratio':>7} {'peak (GiB)':>11}")
    for name, a, b, peak in rows:
        print(f"{name:32} {a:10.2f} {b:10.2f} {b / a:7.2f} {peak:11.2f}")


if __name__ == "__main__":
    main()
