"""Generate fig41_links.csv: synthetic CMM readings of the four links r1..r4 (cm) of the thesis'
Figure 4.1 four-bar, 80 parts, seed 2026 (issue 29). The shop's processes, as the data should show:

- r1, the ground link: drilled on a jig, normal, its mean 0.004 cm above the drawing's 2.2735;
- r2, the crank: ground down from oversize stock, a one-sided process: skewed (lognormal-like);
- r3 and r4, coupler and rocker: cut on the same fixture, so their errors correlate (0.6);
- r4 besides has heavier tails than a normal (a worn fixture now and then).

Readings are rounded to 1e-5 cm (0.1 um, the machine's resolution); a non-numeric part number
comes first. Run ``python problems/data/fig41_links.py`` to write the file again (the tests check
that the shipped one is this script's).
"""

import csv
import sys
from pathlib import Path

import numpy as np

SEED = 2026
PARTS = 80


def rows(seed: int = SEED, parts: int = PARTS) -> list[list[str]]:
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((parts, 4))
    z[:, 3] = 0.6 * z[:, 2] + 0.8 * z[:, 3]
    r1 = 2.2735 + 0.004 + 0.010 * z[:, 0]
    r2 = 4.0 - 0.012 + 0.012 * np.exp(0.6 * z[:, 1])
    r3 = 8.0 + 0.009 * z[:, 2]
    r4 = 8.7614 + 0.002 + 0.008 * 1.3 * np.sinh(z[:, 3] / 1.3)
    out = [["part", "r1", "r2", "r3", "r4"]]
    for k in range(parts):
        out.append([f"P-{k + 1:03d}"] + [f"{v:.5f}" for v in (r1[k], r2[k], r3[k], r4[k])])
    return out


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_suffix(".csv")
    with open(target, "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows())
    print(f"wrote {target}")
