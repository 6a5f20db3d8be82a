"""Every method at one position, side by side (thesis Chapter 4).

Worst case three ways (DLM, vertex enumeration, optimisation) and statistics
three ways (RSS, the bivariate normal ellipse, Monte Carlo through the
nonlinear equations), with the time each took. A method that cannot run on a
problem (too many vertices, no point for an ellipse) is skipped with its
reason, and the others still run. Its JSON record is
:func:`mechtol.present.records.comparison_record`; its text, page and figure are drawn
by :mod:`mechtol.present.render`.

Examples
--------
>>> import mechtol
>>> model = mechtol.load("problems/fourbar_fig41.toml")                  # doctest: +SKIP
>>> result = mechtol.compare(mechtol.solve(model, at={"theta6": 120}))   # doctest: +SKIP
>>> result.optimum.magnitude, result.mc.inside[3.0]                      # doctest: +SKIP
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..errors import ArgumentError, MechtolError
from ..model import clearances
from ..model.model import Model
from ..solver.assembly import Solution, solution_of, solve
from ..tables import html_table
from .capability import capability
from .dlm import Sensitivity, sensitivity
from .ellipse import Ellipse, ellipse
from .ellipsoid import Ellipsoid, ellipsoid
from .model_form import ModelForm, model_form
from .moments import second_order
from .montecarlo import MonteCarlo, monte_carlo
from .reliability import Rejects, rejects
from .sobol import SobolIndices, sobol
from .worstcase import Optimum, Vertices, optimize, vertices

__all__ = ["Comparison", "compare", "METHODS", "EXTRA_METHODS"]

METHODS = ("dlm", "rss", "vertex", "optimize", "mc")
#: what compare() can also run when asked by name (not in "all": it costs N (k + 2) solves)
EXTRA_METHODS = ("sobol",)


@dataclass(frozen=True)
class Comparison:
    """The methods' results at one position (None where a method was not run or was skipped).

    ``skipped`` gives the reason of each method that could not run; ``timing_s`` the
    seconds each took; ``levels`` the sigma levels Monte Carlo counted contours at. With
    force-closed joint clearances the nominal is the mechanism as built (mean clearance):
    ``ideal`` is the same position with every clearance closed, for the shift.
    """

    solution: Solution
    sensitivity: Sensitivity
    point: tuple | None
    ellipse: Ellipse | None
    vertices: Vertices | None = None
    optimum: Optimum | None = None
    mc: MonteCarlo | None = None
    rejects: dict[str, Rejects] | None = None
    timing_s: dict = field(default_factory=dict)
    skipped: dict = field(default_factory=dict)
    levels: tuple = (3.0,)
    ideal: Solution | None = None
    #: a spatial point's trivariate normal model (``ellipse`` is then None)
    ellipsoid: Ellipsoid | None = None
    #: the capability of each output with spec limits (:mod:`mechtol.analysis.capability`)
    capability: dict | None = None
    #: Sobol indices through the nonlinear model, when asked for (:mod:`mechtol.analysis.sobol`)
    sobol: SobolIndices | None = None
    #: the declared model constants' effect, apart from the fab's (:mod:`mechtol.analysis.model_form`)
    model_form: ModelForm | None = None

    @property
    def model(self) -> Model:
        return self.solution.model

    @property
    def shift(self) -> dict[str, float] | None:
        """The outputs as built minus the ideal (zero-clearance) mechanism's, declared units."""
        if self.ideal is None:
            return None
        return {k: v - self.ideal.outputs[k] for k, v in self.solution.outputs.items()}

    def _repr_html_(self) -> str:
        sens = self.sensitivity
        rows = []
        for i, o in enumerate(sens.output_names):
            lo = hi = None
            if self.vertices is not None:
                lo, hi = self.vertices.low[i], self.vertices.high[i]
            mc = self.mc.std[i] if self.mc is not None else None
            rows.append([o, self.solution.y[i] / self.solution.compiled.y_scale[i], sens.worst_case[i], lo, hi,
                         sens.rss[i], mc])
        return html_table(["output", "nominal", "DLM worst case +-", "vertex min", "vertex max", "RSS sigma",
                           "Monte Carlo sigma"], rows, caption=f"{self.model.name}: every method", digits=6)

    @property
    def best_vertex_magnitude(self) -> float | None:
        """The largest |deviation| of the point over the vertices (None without both)."""
        if self.vertices is None or self.point is None:
            return None
        return float(self.vertices.magnitude(self.point).max())


def compare(solution: Solution | Model, at: Mapping[str, float] | None = None, *,
            methods: Sequence[str] = METHODS, samples: int = 100_000, seed: int = 0,
            levels: Sequence[float] = (3.0,), mc_options: Mapping | None = None,
            sobol_options: Mapping | None = None) -> Comparison:
    """Run the chosen methods at ``solution`` (or, as the first API had it, a model at ``at``).

    Parameters
    ----------
    methods : sequence of str
        Any of "dlm", "rss", "vertex", "optimize", "mc" ("dlm" and "rss" are
        always computed: everything else builds on them).
    samples, seed : int
        Monte Carlo.
    levels : sequence of float
        Sigma levels of the ellipse contours counted by Monte Carlo.
    mc_options : mapping, optional
        More keyword arguments of :func:`mechtol.analysis.montecarlo.monte_carlo` (backend, progress ...).
    sobol_options : mapping, optional
        Keyword arguments of :func:`mechtol.analysis.sobol.sobol` (samples, seed ...), for "sobol".
    """
    unknown = [m for m in methods if m not in METHODS + EXTRA_METHODS]
    if unknown:
        raise ArgumentError(f"unknown method {', '.join(unknown)} (one of {', '.join(METHODS + EXTRA_METHODS)}, all)")
    levels = tuple(float(n) for n in levels)
    timing, skipped, results = {}, {}, {}
    t = time.perf_counter()
    sol = solution_of(solution, at)
    sens = sensitivity(sol)
    timing["dlm"] = time.perf_counter() - t
    model = sol.model
    form = model_form(sens, model.model_forms) if model.model_forms else None
    ideal = None
    if any(cl.model == "force" for cl in model.clearances.values()):
        t = time.perf_counter()
        ideal = solve(clearances.ideal(model), sol.at, guess=sol.unknowns)
        timing["ideal"] = time.perf_counter() - t
    point = model.point
    ell = ell3 = None
    if point is not None:
        centre = [sol.outputs[o] for o in point]
        if len(point) == 3:
            ell3 = ellipsoid(sens, centre, point)
        else:
            ell = ellipse(sens, centre, point)
    if not sens.varies:
        skipped.update({m: "no parameter is toleranced" for m in ("vertex", "optimize", "mc", "sobol") if m in methods})
        return Comparison(sol, sens, point, ell, timing_s=timing, skipped=skipped, levels=levels, ideal=ideal,
                          ellipsoid=ell3, model_form=form)
    limited = any(o.lsl is not None or o.usl is not None for o in model.outputs.values())
    runs = {
        "vertex": ("vertices", lambda: vertices(sol)),
        "optimize": ("optimum", lambda: optimize(sol)),
        "mc": ("mc", lambda: monte_carlo(sol, samples=samples, seed=seed, levels=levels,
                                         **{**(mc_options or {}),
                                            "keep_samples": limited or bool((mc_options or {}).get("keep_samples"))})),
        "sobol": ("sobol", lambda: sobol(sol, **(sobol_options or {}))),
    }
    for method, (attribute, run) in runs.items():
        if method not in methods:
            continue
        t = time.perf_counter()
        try:
            results[attribute] = run()
        except ArgumentError:        # the caller's mistake (samples=0 ...): not a method that cannot run
            raise
        except MechtolError as err:  # e.g. too many vertices: say why, run the others
            skipped[method] = str(err)
        timing[method] = time.perf_counter() - t
    if limited:
        t = time.perf_counter()
        mc = results.get("mc")
        results["rejects"] = rejects(sol, samples=0, mc_values=None if mc is None else mc.values,
                                     mc_normals=None if mc is None else mc.normals)
        try:
            second = second_order(sol)
        except MechtolError as err:   # said in the record and on the page, not only in rejects' notes
            second, skipped["second_order"] = None, str(err)
        results["capability"] = capability(sol, [o for o in model.outputs.values() if o.lsl is not None
                                                 or o.usl is not None], sensitivity=sens, second=second, mc=mc)
        timing["rejects"] = time.perf_counter() - t
    return Comparison(sol, sens, point, ell, **results, timing_s=timing, skipped=skipped, levels=levels,
                      ideal=ideal, ellipsoid=ell3, model_form=form)
