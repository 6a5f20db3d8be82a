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
from ..tables import html_table, summarized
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


@summarized
@dataclass(frozen=True)
class Comparison:
    """The methods' results at one position (None where a method was not run or was skipped).

    The record :func:`compare` returns: the worst case three ways (DLM, vertices,
    optimisation) and the statistics three ways (RSS, the bivariate normal ellipse, Monte
    Carlo), side by side, with the time each took and why any could not run. Every result
    is in declared units (see each result's own class). With force-closed joint clearances
    the nominal is the mechanism as built (mean clearance): ``ideal`` is the same position
    with every clearance closed, for the shift.

    Parameters
    ----------
    solution : Solution
        The position compared (the nominal design at its inputs).
    sensitivity : Sensitivity
        The DLM there: its worst case (eq. (4.17)) and RSS (eq. (4.18)).
    point : tuple of str or None
        The model's point (the components of its first vector output), or None.
    ellipse : Ellipse or None
        The bivariate normal model of a planar point (None without one).
    vertices : Vertices, optional
        The vertex enumeration ("vertex").
    optimum : Optimum, optional
        The optimisation worst case ("optimize").
    mc : MonteCarlo, optional
        Monte Carlo through the nonlinear equations ("mc").
    rejects : dict of str to Rejects, optional
        The predicted rejects (ppm) of each output with spec limits.
    timing_s : dict of str to float
        Seconds each method took ("dlm", "vertex", "optimize", "mc", "sobol", and
        "ideal", "rejects" where they ran).
    skipped : dict of str to str
        The reason of each method that could not run (too many vertices, nothing
        toleranced ...), by its name; also "second_order" when the rejects' second-order
        moments could not be had.
    levels : tuple of float, default (3.0,)
        The sigma levels Monte Carlo counted the ellipse's contours at.
    ideal : Solution, optional
        The same position with every clearance closed (force-closed clearances only).
    ellipsoid : Ellipsoid, optional
        A spatial point's trivariate normal model (``ellipse`` is then None).
    capability : dict, optional
        The capability of each output with spec limits (:mod:`mechtol.analysis.capability`).
    sobol : SobolIndices, optional
        Sobol indices through the nonlinear model, when asked for ("sobol").
    model_form : ModelForm, optional
        The declared model constants' effect, apart from the fab's
        (:mod:`mechtol.analysis.model_form`).

    Attributes
    ----------
    model : Model
        The solution's model.
    shift : dict of str to float or None
        The outputs as built minus the ideal (zero-clearance) mechanism's, declared units.
    best_vertex_magnitude : float or None
        The largest ``|deviation|`` of the point over the vertices (declared length unit).

    Notes
    -----
    The comparison of Wittwer 2001, Chapter 4: Section 4.3.3 (DLM, vertices, optimisation),
    Sections 4.4.2-4.4.3 (RSS, the bivariate normal model, Monte Carlo).

    Examples
    --------
    A method that cannot run is skipped with its reason (17 tolerances, 2^17 vertices):

    >>> import mechtol
    >>> m = mechtol.Model("sum")
    >>> _ = [m.parameter(k, 1.0, tol=0.1) for k in "abcdefghijklmnopq"]
    >>> _ = m.output("s", " + ".join("abcdefghijklmnopq"))
    >>> r = mechtol.compare(mechtol.solve(m), methods=["vertex", "optimize"])
    >>> r.skipped
    {'vertex': '17 toleranced parameters make 2^17 = 131,072 vertices, more than the limit of 65,536; ...'}
    >>> r.vertices is None, round(r.optimum.magnitude, 9), round(float(r.sensitivity.worst_case[0]), 9)
    (True, 1.7, 1.7)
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
        """The largest ``|deviation|`` of the point over the vertices (None without both)."""
        if self.vertices is None or self.point is None:
            return None
        return float(self.vertices.magnitude(self.point).max())


def compare(solution: Solution | Model, at: Mapping[str, float] | None = None, *,
            methods: Sequence[str] = METHODS, samples: int = 100_000, seed: int = 0,
            levels: Sequence[float] = (3.0,), mc_options: Mapping | None = None,
            sobol_options: Mapping | None = None) -> Comparison:
    """Run the chosen methods at ``solution`` (or, as the first API had it, a model at ``at``).

    Computes the DLM sensitivities (worst case and RSS) and, for the model's point, its
    bivariate normal ellipse (or a spatial point's ellipsoid), then runs each chosen
    method, timing each. A method that cannot run on the problem (a
    :class:`~mechtol.errors.MechtolError`: too many vertices, nothing toleranced ...) is
    skipped with its reason, and the others still run; a caller's mistake
    (:class:`~mechtol.errors.ArgumentError`) is raised. Outputs with spec limits also get
    their predicted rejects and capability (from the same Monte Carlo samples, when "mc" runs).

    Parameters
    ----------
    solution : Solution or Model
        The position (from :func:`mechtol.solve`); a Model is solved at ``at``.
    at : mapping of str to float, optional
        With a Model only: the input values, in each input's declared unit.
    methods : sequence of str, default METHODS
        Any of "dlm", "rss", "vertex", "optimize", "mc" (METHODS, the default: all five),
        and "sobol" (not in the default: it costs N (k + 2) solves); "all" stands for the
        five, a single string for one method. "dlm" and "rss" are always computed: everything
        else builds on them.
    samples : int, default 100_000
        Monte Carlo's number of parameter sets.
    seed : int, default 0
        Monte Carlo's seed: the same seed gives the same numbers.
    levels : sequence of float, default (3.0,)
        Sigma levels of the ellipse contours counted by Monte Carlo.
    mc_options : mapping, optional
        More keyword arguments of :func:`mechtol.analysis.montecarlo.monte_carlo` (backend, progress ...);
        not ``samples``, ``seed`` or ``levels``, which are compare's own.
    sobol_options : mapping, optional
        Keyword arguments of :func:`mechtol.analysis.sobol.sobol` (samples, seed ...), for "sobol".

    Returns
    -------
    comparison : Comparison
        Every method's result (None where not run or skipped), ``timing_s`` in seconds and
        ``skipped`` with the reasons; results in declared units.

    Raises
    ------
    ArgumentError
        An unknown method, an argument a method refuses (``samples=0`` ...), or ``at`` with
        a Solution.
    SingularError
        dh/dU is singular at the position (a toggle): there are no sensitivities.
    SolveError
        A Model that does not assemble at ``at``.

    Notes
    -----
    Wittwer 2001, Chapter 4 compares these methods at one crank position (Sections 4.3.3,
    4.4.2, 4.4.3).

    Examples
    --------
    gap = a - b, tolerances 0.3 and 0.1: the DLM, the vertices and the optimisation agree on
    the worst case 0.4 (the equation is linear), and Monte Carlo on the RSS sigma:

    >>> import mechtol
    >>> m = mechtol.Model("stack")
    >>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.parameter("b", 4.0, tol=0.1)
    >>> _ = m.unknown("gap", 6.0); _ = m.equation("gap = a - b"); _ = m.output("gap", "gap")
    >>> r = mechtol.compare(mechtol.solve(m), samples=20000, seed=1)
    >>> r.sensitivity.worst_case.round(9).tolist(), r.vertices.high.round(9).tolist(), round(r.optimum.magnitude, 9)
    ([0.4], [0.4], 0.4)
    >>> bool(abs(r.mc.std[0] - r.sensitivity.rss[0]) < 0.003), r.skipped, sorted(r.timing_s)
    (True, {}, ['dlm', 'mc', 'optimize', 'vertex'])
    """
    methods = (methods,) if isinstance(methods, str) else tuple(methods)    # "mc" is one method, not two letters
    if "all" in methods:                                                     # as the CLI's --method all
        methods = tuple(dict.fromkeys(METHODS + tuple(m for m in methods if m != "all")))
    unknown = [m for m in methods if m not in METHODS + EXTRA_METHODS]
    if unknown:
        raise ArgumentError(f"unknown method {', '.join(unknown)} (one of {', '.join(METHODS + EXTRA_METHODS)}, all)")
    taken = sorted({"samples", "seed", "levels"} & set(mc_options or {}))
    if taken:
        raise ArgumentError(f"give {', '.join(taken)} as compare's own argument, not in mc_options")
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
