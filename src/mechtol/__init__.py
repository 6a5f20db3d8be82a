"""mechtol: tolerance analysis of mechanisms and compliant mechanisms.

A mechanism is an implicit system h(X, U; q) = 0 with outputs y = g(X, U; q),
described once (a problem file or the :class:`Model` builder), compiled once
into CasADi Functions, solved and differentiated exactly. Every analysis takes
the position it analyses: a :class:`Solution` (or, over a motion cycle, a :class:`Sweep`).

>>> import mechtol
>>> model = mechtol.load("problems/fourbar_fig41.toml")        # doctest: +SKIP
>>> sol = mechtol.solve(model, at={"theta6": 120})             # doctest: +SKIP
>>> mechtol.sensitivity(sol).of("P.x")["r1"]                   # doctest: +SKIP
-0.6407...
>>> mechtol.vertices(sol).high                                 # doctest: +SKIP
>>> mechtol.monte_carlo(sol, samples=100_000, seed=1).inside[3.0]   # doctest: +SKIP
"""

from ._version import __version__

# The analyses are imported when first used (PEP 562), not with the package: ``import mechtol`` and
# the command line's first instants stay light, so that a Ctrl-C at any moment of a command is its
# own (mechtol.cli) and not a traceback from inside an import (the errors too: they import numpy,
# which python -m mechtol would otherwise import before its handling starts). Each name -> the module
# that holds it.
_LAZY = {
    **{name: "errors" for name in ("AllocationError", "ArgumentError", "AssemblyError", "ConvergenceError",
                                   "MechtolError", "ProblemError", "SingularError", "SolveError")},
    "Allocation": "analysis.allocation",
    "allocate": "analysis.allocation",
    "verify": "analysis.allocation",
    "Band": "analysis.bands",
    "BandCheck": "analysis.bands",
    "check_band": "analysis.bands",
    "error_band": "analysis.bands",
    "Comparison": "analysis.comparison",
    "compare": "analysis.comparison",
    "CycleForces": "analysis.forces",
    "EffortCheck": "analysis.forces",
    "cycle_forces": "analysis.forces",
    "effort_check": "analysis.forces",
    "Stability": "analysis.stability",
    "StabilityChange": "analysis.stability",
    "stability": "analysis.stability",
    "stability_changes": "analysis.stability",
    "SnapPath": "analysis.path",
    "SnapYield": "analysis.path_yield",
    "snap_path": "analysis.path",
    "snap_yield": "analysis.path_yield",
    "CycleReliability": "analysis.cycle",
    "cycle_reliability": "analysis.cycle",
    "Sensitivity": "analysis.dlm",
    "sensitivity": "analysis.dlm",
    "sensitivity_along": "analysis.dlm",
    "Ellipse": "analysis.ellipse",
    "Lockup": "analysis.lockup",
    "lockup": "analysis.lockup",
    "SecondOrder": "analysis.moments",
    "second_order": "analysis.moments",
    "MonteCarlo": "analysis.montecarlo",
    "monte_carlo": "analysis.montecarlo",
    "DesignPoints": "analysis.form",
    "MostProbablePoint": "analysis.form",
    "design_points": "analysis.form",
    "form": "analysis.form",
    "Exceedance": "analysis.reliability",
    "Rejects": "analysis.reliability",
    "importance_sampling": "analysis.reliability",
    "probability_below": "analysis.reliability",
    "rejects": "analysis.reliability",
    "Optimum": "analysis.worstcase",
    "Vertices": "analysis.worstcase",
    "optimize": "analysis.worstcase",
    "vertices": "analysis.worstcase",
    "Model": "model.model",
    "load": "model.problem",
    "loads": "model.problem",
    "Solution": "solver.assembly",
    "Sweep": "solver.assembly",
    "solve": "solver.assembly",
    "sweep": "solver.assembly",
}


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'mechtol' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value          # once: later lookups do not come here
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    # describe and solve
    "Model", "load", "loads", "solve", "sweep", "Solution", "Sweep",
    # analyses: each takes a Solution (error_band, cycle_reliability, lockup: a Sweep)
    "sensitivity", "sensitivity_along", "vertices", "optimize", "monte_carlo", "second_order",
    "probability_below", "form", "design_points", "importance_sampling", "rejects", "compare", "error_band", "check_band",
    "cycle_reliability", "lockup", "allocate", "verify", "effort_check", "cycle_forces",
    "stability", "stability_changes", "snap_path", "snap_yield",
    # their results
    "Sensitivity", "Ellipse", "Vertices", "Optimum", "MonteCarlo", "SecondOrder", "Exceedance",
    "MostProbablePoint", "DesignPoints", "Rejects", "Comparison", "Band", "BandCheck", "CycleReliability",
    "Lockup", "Allocation", "EffortCheck", "CycleForces", "Stability",
    "StabilityChange", "SnapPath", "SnapYield",
    # errors
    "MechtolError", "ProblemError", "ArgumentError", "AllocationError", "SolveError", "ConvergenceError",
    "AssemblyError", "SingularError", "__version__",
]
