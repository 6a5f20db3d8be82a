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
from .analysis.allocation import Allocation, allocate, verify
from .analysis.bands import Band, BandCheck, check_band, error_band
from .analysis.comparison import Comparison, compare
from .analysis.cycle import CycleReliability, cycle_reliability
from .analysis.dlm import Sensitivity, sensitivity, sensitivity_along
from .analysis.ellipse import Ellipse
from .analysis.lockup import Lockup, lockup
from .analysis.moments import SecondOrder, second_order
from .analysis.montecarlo import MonteCarlo, monte_carlo
from .analysis.form import DesignPoints, MostProbablePoint, design_points, form
from .analysis.reliability import Exceedance, Rejects, importance_sampling, probability_below, rejects
from .analysis.worstcase import Optimum, Vertices, optimize, vertices
from .errors import (AllocationError, ArgumentError, AssemblyError, ConvergenceError, MechtolError, ProblemError,
                     SingularError, SolveError)
from .model.model import Model
from .model.problem import load, loads
from .solver.assembly import Solution, Sweep, solve, sweep


__all__ = [
    # describe and solve
    "Model", "load", "loads", "solve", "sweep", "Solution", "Sweep",
    # analyses: each takes a Solution (error_band, cycle_reliability, lockup: a Sweep)
    "sensitivity", "sensitivity_along", "vertices", "optimize", "monte_carlo", "second_order",
    "probability_below", "form", "design_points", "importance_sampling", "rejects", "compare", "error_band", "check_band",
    "cycle_reliability", "lockup", "allocate", "verify",
    # their results
    "Sensitivity", "Ellipse", "Vertices", "Optimum", "MonteCarlo", "SecondOrder", "Exceedance",
    "MostProbablePoint", "DesignPoints", "Rejects", "Comparison", "Band", "BandCheck", "CycleReliability",
    "Lockup", "Allocation",
    # errors
    "MechtolError", "ProblemError", "ArgumentError", "AllocationError", "SolveError", "ConvergenceError",
    "AssemblyError", "SingularError", "__version__",
]
