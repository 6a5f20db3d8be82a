"""Planted bugs (issue 37): each a plausible mistake in mechtol, to prove that the tests notice it.

``python tests/mutants/run.py`` plants each one in turn (``MECHTOL_PLANT=NAME``) and runs the tests
aimed at it, in this process and in every subprocess they start (``tests/mutants/site`` is put on
PYTHONPATH, whose ``sitecustomize`` plants the same bug at start-up): a planted bug that no test
catches fails the script. Nothing here runs in the ordinary suite, and nothing in mechtol knows of it.

Each bug replaces one function by a wrong version of it everywhere it is referenced (the defining
module and every module that imported it by name), after mechtol is imported.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys

import numpy as np


def _replace_everywhere(original, wrong) -> int:
    """Every reference to ``original`` in a loaded mechtol module (or a test module) made ``wrong``."""
    count = 0
    for name, module in list(sys.modules.items()):
        if module is None or not (name.startswith("mechtol") or name.startswith("test")):
            continue
        for attr, value in list(vars(module).items()):
            if value is original:
                setattr(module, attr, wrong)
                count += 1
    return count


def _load_all():
    """Import every module of mechtol, so that each name a bug replaces is bound where it is used."""
    import importlib
    import pkgutil

    import mechtol

    for info in pkgutil.walk_packages(mechtol.__path__, "mechtol."):
        if not info.name.endswith("__main__"):       # which would run the command line
            importlib.import_module(info.name)


def mirror_imports():
    """Pyslvs and PMKS sources read with y mirrored (and each slide angle with it): y -> -y, a -> -a."""
    from mechtol.model import imports

    def mirrored(parse):
        @functools.wraps(parse)
        def wrong(*args, **kwargs):
            out = parse(*args, **kwargs)
            entries, rest = (out, None) if isinstance(out, list) else (out[0], out[1:])

            def flip(e):
                return dataclasses.replace(e, at=(e.at[0], -e.at[1]),
                                           angle=None if e.angle is None else -e.angle)

            flipped = [flip(e) for e in entries]
            return flipped if rest is None else (flipped, *rest)
        return wrong

    return sum(_replace_everywhere(f, mirrored(f)) for f in (imports.parse_pyslvs, imports.parse_pmks))


def swap_pmks_driver():
    """PMKS' driver taken the wrong way round: its input pair (base, driven joint) swapped, so the
    input measures the angle of the vector from the driven joint back to the driver."""
    from mechtol.model import imports
    original = imports.pmks_input

    @functools.wraps(original)
    def wrong(entries, driver):
        entries, (base, driven) = original(entries, driver)
        return entries, ((driven, base) if base != driven else (base, driven))

    return _replace_everywhere(original, wrong)


def widen_sobol_interval():
    """Sobol indices' bootstrap intervals at a confidence of 0.9999, reported as the one asked for."""
    from mechtol.analysis import sobol as module
    original = module.sobol

    @functools.wraps(original)
    def wrong(*args, confidence: float = 0.95, **kwargs):
        r = original(*args, confidence=0.9999, **kwargs)
        return dataclasses.replace(r, confidence=confidence)

    return _replace_everywhere(original, wrong)


def fits_bootstrap_range():
    """A fit's bootstrap 'interval' the whole range of its resamples, whatever the confidence asked."""
    from mechtol.model import fits
    original = fits.bootstrap

    @functools.wraps(original)
    def wrong(f, lsl, usl, *, confidence=0.95, resamples=200, seed=0):
        return original(f, lsl, usl, confidence=1.0, resamples=resamples, seed=seed)

    return _replace_everywhere(original, wrong)


def band_at_zero():
    """The band's figure drawn at zero (the record's numbers right, the picture flat)."""
    from mechtol.present import plots
    original = plots.band

    @functools.wraps(original)
    def wrong(values, error, **kwargs):
        return original(values, np.zeros_like(np.asarray(error, dtype=float)), **kwargs)

    return _replace_everywhere(original, wrong)


def flip_second_order():
    """The second-order mean shift with its sign flipped (mean = nominal - shift)."""
    from mechtol.analysis import moments
    original = moments.second_order

    @functools.wraps(original)
    def wrong(*args, **kwargs):
        r = original(*args, **kwargs)
        return dataclasses.replace(r, mean=r.nominal - r.mean_shift, mean_shift=-r.mean_shift)

    return _replace_everywhere(original, wrong)


def misprint_duration():
    """A duration printed in the next unit up without dividing: 600 s as '600.0 minutes'."""
    from mechtol.cli import _common
    original = _common._duration

    def wrong(seconds: float) -> str:
        for unit, size in (("days", 86400), ("hours", 3600), ("minutes", 60)):
            if seconds >= size:
                return f"{seconds:,.1f} {unit}"
        return f"{seconds:.0f} s"

    return _replace_everywhere(original, wrong)


def drop_inertia():
    """Newton-Euler without d'Alembert's inertia: every mechanism solved quasi-static, at any speed."""
    from mechtol.model import forces
    original = forces.Statics.equations

    @functools.wraps(original)
    def wrong(self, lookup, point, accelerate):
        return original(self, lookup, point, None)

    forces.Statics.equations = wrong
    return 1


def flip_pin_forces():
    """Each revolute joint's force reported on its first link from its second (the sign of J.Fx, J.Fy)."""
    from mechtol.model import model
    original = model.Model.attach_statics

    @functools.wraps(original)
    def wrong(self, statics):
        flipped = tuple((n, f"-({e})" if n.endswith((".Fx", ".Fy")) else e, u) for n, e, u in statics.outputs)
        return original(self, dataclasses.replace(statics, outputs=flipped))

    model.Model.attach_statics = wrong
    return 1


def shift_grid_runs():
    """The check the lock-up's grid keeps (GridRuns) filed under the next position: each position's
    statistics another's, the sweep command's check shifted along the cycle."""
    from mechtol.analysis import montecarlo
    original = montecarlo.GridRuns.add

    @functools.wraps(original)
    def wrong(self, j, X, result):
        return original(self, (j + 1) % len(self.solutions), X, result)

    montecarlo.GridRuns.add = wrong
    return 1


def chi_square_by_subtraction():
    """The contour's 2-dof chi-square as 1 - exp(-n^2 / 2): right to the eye, ulps off near 0."""
    import math

    from mechtol.analysis import ellipse
    original = ellipse.contour_yield

    @functools.wraps(original)
    def wrong(n, dof=2):
        return 1 - math.exp(-0.5 * n * n) if dof == 2 else original(n, dof)

    return _replace_everywhere(original, wrong)


def _source_replaced(generator: str, old: str, new: str) -> int:
    """The C that kernels' ``generator`` writes, with ``old`` written as ``new`` (a planted bug in it)."""
    from mechtol.solver import kernels
    original = getattr(kernels, generator)

    @functools.wraps(original)
    def wrong(*args):
        return original(*args).replace(old, new)

    setattr(kernels, generator, wrong)
    return 1


def walk_bracket_at_end():
    """The compiled walk closing every bracket to BRACKET, the one within NEAR_END of the design too (the
    numpy walk's rule lost in the C): the design's own assembly decided from too far."""
    return _source_replaced("_walk_source", "? bracket_end : bracket", "? bracket : bracket")


def newton_one_pass_more():
    """The compiled Newton passes taking one pass more than asked (an off-by-one in the block's loop): a
    continuation trial that should have failed from too far steps on."""
    return _source_replaced("_newton_source", "pass >= passes", "pass > passes")


def histogram_without_correction():
    """The compiled histogram trusting the offset's index (numpy's step back where a value lies below its
    bin's edge lost): a value an ulp under an edge counted in the bin above."""
    from mechtol.solver import kernels
    kernels.HISTOGRAM_SOURCE = kernels.HISTOGRAM_SOURCE.replace(b"if (a < edges[k]) k--;", b"")
    return 1


#: name -> (what it plants, the tests aimed at it)
PLANTS = {
    "mirror_imports": (mirror_imports, ["tests/model/test_import_positions.py", "tests/model/test_joints.py",
                                        "tests/solver/test_one_assembly.py"]),
    "swap_pmks_driver": (swap_pmks_driver, ["tests/model/test_import_positions.py", "tests/model/test_joints.py"]),
    "widen_sobol_interval": (widen_sobol_interval, ["tests/analysis/test_sobol.py"]),
    "fits_bootstrap_range": (fits_bootstrap_range, ["tests/model/test_fits.py"]),
    "band_at_zero": (band_at_zero, ["tests/cli/test_cli.py", "tests/analysis/test_bands.py",
                                    "tests/analysis/test_cycle.py", "tests/analysis/test_motion.py"]),
    "flip_second_order": (flip_second_order, ["tests/analysis/test_beyond_first_order.py",
                                              "tests/analysis/test_motion.py", "tests/test_matrix.py"]),
    "misprint_duration": (misprint_duration, ["tests/test_robustness.py"]),
    "drop_inertia": (drop_inertia, ["tests/model/test_forces.py", "tests/reproduce/test_reproduce_forces.py"]),
    "flip_pin_forces": (flip_pin_forces, ["tests/model/test_forces.py"]),
    "shift_grid_runs": (shift_grid_runs, ["tests/solver/test_failing_samples.py", "tests/test_matrix.py"]),
    "chi_square_by_subtraction": (chi_square_by_subtraction, ["tests/analysis/test_montecarlo.py"]),
    "walk_bracket_at_end": (walk_bracket_at_end, ["tests/solver/test_failing_samples.py"]),
    "histogram_without_correction": (histogram_without_correction, ["tests/solver/test_kernels.py"]),
    "newton_one_pass_more": (newton_one_pass_more, ["tests/solver/test_failing_samples.py"]),
}


def plant(name: str) -> int:
    """Plant the bug ``name`` (after importing all of mechtol); returns how many references it replaced."""
    if name not in PLANTS:
        raise SystemExit(f"MECHTOL_PLANT={name!r}: no such planted bug ({', '.join(PLANTS)})")
    _load_all()
    count = PLANTS[name][0]()
    if count == 0:
        raise SystemExit(f"planting {name} replaced nothing")
    return count


def from_environment() -> None:
    """Plant the bug $MECHTOL_PLANT names, if any (sitecustomize and the pytest plugin call this)."""
    name = os.environ.get("MECHTOL_PLANT")
    if name:
        plant(name)
