"""``mechtol reproduce``: the thesis' tables and figures, into results/."""

from __future__ import annotations

import argparse
import sys

from ..reproduce import TARGETS, run as run_targets


def add_parser(sub):
    lines = "\n".join(f"  {name:<12} {t.title}" for name, t in TARGETS.items())
    p = sub.add_parser(
        "reproduce", help="reproduce thesis tables and figures into results/",
        description="Compute the thesis' tables and figures and write, for each TARGET,\n"
                    "DIR/TARGET/summary.json, its figures (PNG) and a README.md setting the numbers\n"
                    "beside the thesis' own; and DIR/environment.json, the platform that computed them\n"
                    "(library versions, CPU kernels). On the same platform the files come out the same\n"
                    "byte for byte. On Linux on an x86-64 with AVX2 the command computes as the platform\n"
                    "the committed results/ were written on (x86-64-v3: numpy's X86_V3 loops, OpenBLAS's\n"
                    "Haswell kernels); MECHTOL_REPRODUCE_PLATFORM=native uses this machine's own.",
        epilog=f"targets:\n{lines}\n  all          every target", formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("targets", nargs="+", metavar="TARGET", help="a target name, or 'all'")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results/)")
    p.set_defaults(run=run)


def run(args) -> int:
    files = run_targets(args.targets, args.out)
    if not args.quiet:
        for path in files:
            print(f"wrote {path}", file=sys.stderr)
    return 0

