"""Plant each bug of tests/mutants/plant.py in turn and run the tests aimed at it: each must fail.

    python tests/mutants/run.py              # every planted bug
    python tests/mutants/run.py band_at_zero # one

Prints, for each planted bug, the tests that caught it; exits 1 if any bug went unnoticed (its tests
all passed) or if the tests fail without any bug planted. Takes a few minutes (issue 37).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
from plant import PLANTS  # noqa: E402


def run(name: str | None, tests: list[str]) -> tuple[int, list[str]]:
    """pytest on ``tests`` with bug ``name`` planted (None: none): its exit code and the failed tests."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE / "site"), os.environ.get("PYTHONPATH", "")])}
    env.pop("MECHTOL_PLANT", None)
    if name:
        env["MECHTOL_PLANT"] = name
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not slow",
                           "-o", "addopts=-ra", *tests], cwd=ROOT, env=env, capture_output=True, text=True)
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    return proc.returncode, failed


def main(argv=None) -> int:
    names = list(argv if argv is not None else sys.argv[1:]) or list(PLANTS)
    unknown = [n for n in names if n not in PLANTS]
    if unknown:
        print(f"no such planted bug: {', '.join(unknown)} (known: {', '.join(PLANTS)})", file=sys.stderr)
        return 2
    missed = []
    for name in names:
        tests = PLANTS[name][1]
        rc, failed = run(None, tests)
        if rc != 0:
            print(f"{name}: its tests fail with nothing planted: {', '.join(failed) or f'exit {rc}'}")
            return 1
        rc, failed = run(name, tests)
        if rc == 1 and failed:
            print(f"{name}: caught by {len(failed)} test{'s' * (len(failed) != 1)}:")
            for t in failed:
                print(f"    {t}")
        else:
            print(f"{name}: NOT CAUGHT (pytest exit {rc})")
            missed.append(name)
    if missed:
        print(f"\n{len(missed)} planted bug{'s' * (len(missed) != 1)} went unnoticed: {', '.join(missed)}")
        return 1
    print(f"\nevery planted bug ({len(names)}) fails a test")
    return 0


if __name__ == "__main__":
    sys.exit(main())
