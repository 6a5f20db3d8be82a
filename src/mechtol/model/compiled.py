"""The compiled form of a model: its CasADi graph and the Functions built from it, once.

:class:`CompiledModel` is made by :attr:`mechtol.Model.compiled` on first use.
It parses every expression of the declarations (:mod:`mechtol.model.declarations`)
into one SX graph h(X, U; q), y = g(X, U; q), checks the system's structure
(square, every equation with an unknown, structurally nonsingular), and builds
the Functions every analysis shares: the residual, the outputs, the
linearization (A, B, C, D, ...) and the Newton rootfinders. Anything an analysis
builds from them (a mapped linearization, an NLP, the batch solver) is kept in
:meth:`CompiledModel.memo`, so that it too is built once per model.

Vectors are in internal units (radians for angles); ``*_scale`` arrays convert:
internal = declared * scale.

Examples
--------
>>> import mechtol
>>> m = mechtol.Model("stack")
>>> _ = m.parameter("a", 10.0, tol=0.3); _ = m.unknown("gap", 1.0)
>>> _ = m.equation("gap = a - 4"); _ = m.output("gap", "gap")
>>> c = m.compiled
>>> c.unknown_names, c.linearization.name_out()[:4]
(('gap',), ['h', 'y', 'A', 'B'])
>>> c.memo("twice", lambda: object()) is c.memo("twice", lambda: object())
True
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field

import casadi
import numpy as np

from .. import solver_options
from ..errors import ProblemError, checked_number, did_you_mean, located
from . import clearances, processes
from .declarations import _ANGLE_UNITS, Unknown, unit_scale
from .rates import LENGTHS, Rates, input_rates, rate_scale
from .expression import parse, parse_equation, parse_vector_term
from .spatial import is_spatial, orientation_closure, term_components

__all__ = ["CompiledModel", "RESIDUAL_FLOOR", "MAX_UNKNOWNS"]

#: the most unknowns a model may have: the solver's linear algebra is dense (see CompiledModel)
MAX_UNKNOWNS = 2000

#: the yardstick of an equation's residual is the size of its terms, sum_j |dh/dz_j z_j|, but at least
#: this fraction of what they are with every variable at its own magnitude (CompiledModel.x_reference,
#: u_reference, q_reference): never zero where the terms all vanish, unchanged where they do not
RESIDUAL_FLOOR = 1e-3

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Names:
    parameters: tuple[str, ...]
    inputs: tuple[str, ...]
    unknowns: tuple[str, ...]
    outputs: tuple[str, ...]
    equations: tuple[str, ...]


class CompiledModel:
    """The CasADi graph of a :class:`~mechtol.Model` and the Functions built from it, once.

    Functions (named inputs X, U, q):

    - ``residual``: h
    - ``output``: y
    - ``linearization``: h, y, A = dh/dX, B = dh/dU, C = dg/dX, D = dg/dU, Hq = dh/dq, Gq = dg/dq,
      size (the terms' size of each equation)
    - ``rootfinder``: CasADi Newton rootfinder, U = rootfinder(U0, [X; q]) (None when there are no
      unknowns)
    - ``corrector``: the same with fewer iterations, for continuation steps
    - ``residual_u``: h as a function of U alone, p = (X, q): what the rootfinders solve
    """

    def __init__(self, model):
        self.model = model
        #: objects built by the analyses from this graph, once per model (key -> object): see memo()
        self.cache: dict = {}
        params, inputs, unknowns = (list(g.values()) for g in (model.parameters, model.inputs, model.unknowns))
        if len(unknowns) > MAX_UNKNOWNS:
            # refused before anything is built: past this the dense Jacobians and their factorisations
            # take minutes and gigabytes (2,000 unknowns: about 30 s and 4 GiB on 2 cores)
            size = f"{len(unknowns):,} unknowns" + (f" (from the drawing's {len(model.derivation.joints):,} joints)"
                                                      if getattr(model, "derivation", None) is not None else "")
            raise ProblemError(f"{size}: mechtol's solver is dense and takes at most {MAX_UNKNOWNS:,} unknowns (this "
                               f"one would need about {4 * (len(unknowns) / 2000) ** 2:.0f} GiB); analyse a part of the "
                               "mechanism, or give the rest as fixed dimensions")
        planar = clearances.planar_names(model)
        #: X: the declared parameters, then the two components of each block (clearances.py)
        block_names = [f"{n}.{axis}" for n in planar for axis in "xy"]
        self.X = casadi.vertcat(_symbols(params), *[casadi.SX.sym(n) for n in block_names])
        self.q, self.U = (_symbols(items) for items in (inputs, unknowns))
        #: the equilibrium's unknowns (forces, moments, efforts: mechtol.model.forces), after the rates in U
        statics = model.statics
        self._force_unknowns = [Unknown(n, 0.0, u) for n, u in statics.unknowns] if statics is not None else []
        F = _symbols(self._force_unknowns)
        angles: list = []        # expressions used as angles: to catch degrees written without unit
        base = {item.name: vec[k] for vec, items in ((self.X, params), (self.q, inputs), (self.U, unknowns),
                                                     (F, self._force_unknowns))
                for k, item in enumerate(items)}
        processes.effective(model, base)        # a dimension a shared process offset moves: its own + the offsets
        lookup = _Scope(base, model.derived_exprs, on_angle=angles.append, parameters=tuple(model.parameters))
        for name in model.derived_exprs:  # every derived expression is checked, used or not
            lookup(name)
        first = len(params)
        vectors = clearances.vector_terms(
            model, lookup, {n: (self.X[first + 2 * k], self.X[first + 2 * k + 1]) for k, n in enumerate(planar)},
            angles.append)
        self._lookup, self._vectors = lookup, vectors      # kept for drawing the loops (loop_points)
        h, eq_names, eq_where, extension_outputs = _equations(model, lookup, angles.append, vectors)
        rates = Rates(self.U, self.q, F)
        y, y_scale = _outputs(model, lookup, angles.append, extension_outputs, vectors, rates)
        #: a mechanism with mass whose input declares its speed is dynamic: Newton-Euler at that speed
        self.dynamic = statics is not None and statics.has_mass and any(i.speed is not None for i in inputs)
        equilibrium = []
        if statics is not None:
            components = [cname for out in model.outputs.values() for cname in out.components]
            where_y = {cname: k for k, cname in enumerate(components)}

            def point(joint):
                return y[where_y[f"{joint}.x"]], y[where_y[f"{joint}.y"]]

            equilibrium, work = statics.equations(lookup, point, rates.d2 if self.dynamic else None)
            h_positions, U_positions = casadi.vertcat(*h), self.U
        h = casadi.vertcat(*h) if h else casadi.SX(0, 1)
        y = casadi.vertcat(*y) if y else casadi.SX(0, 1)
        #: the highest time derivative the outputs take (0: none); the unknowns' rates, dt(u) and
        #: dt2(u), are then unknowns too, solving the equations' own derivatives dt(h) = 0, dt2(h) = 0
        self.rate_order = max(rates.order(y), 2 if self.dynamic else 0)
        #: each output row that depends on the equilibrium's unknowns (a force, an effort): it has no rate in
        #: the graph (Rates refuses one), so along a sweep it is differentiated on the grid
        self.output_forces = tuple(bool(F.shape[0]) and casadi.depends_on(y[i], F) for i in range(y.shape[0]))
        #: each output row's own highest time derivative (0: a position, 1: a velocity, 2: an acceleration)
        self.output_rate_orders = tuple(rates.order(y[i]) for i in range(y.shape[0]))
        #: the position unknowns (before their rates and the forces) and the equations that close them
        self.n_positions = len(unknowns)
        unknown_names, rate_units = [u.name for u in unknowns], []
        if self.rate_order:
            h, added = rates.augment(h, self.rate_order)
            speeds = input_rates(model, lookup, rates, casadi.vertcat(y, h, *[e for _, _, e in equilibrium]))
            for k in range(1, self.rate_order + 1):
                prefix = "dt" if k == 1 else "dt2"
                eq_where += eq_where[:len(eq_names)]
                unknown_names += [f"{prefix}({u.name})" for u in unknowns]
                rate_units += [(f"{u.unit}/s" + ("^2" if k == 2 else "")) if u.unit else None for u in unknowns]
            eq_names = eq_names + [f"{'dt' if k == 1 else 'dt2'}({n})" for k in range(1, self.rate_order + 1)
                                   for n in eq_names]
            self.U = added
        #: the equations and unknowns of the motion (positions and their rates): the forces come after
        self.n_motion = self.U.shape[0]
        if equilibrium:
            h = casadi.vertcat(h, *[e for _, _, e in equilibrium])
            eq_names = eq_names + [n for n, _, _ in equilibrium]
            eq_where = eq_where + [w for _, w, _ in equilibrium]
            self.U = casadi.vertcat(self.U, F)
            unknown_names += [u.name for u in self._force_unknowns]
        efforts = []
        if equilibrium:
            # the efforts a second way (virtual work, forces.Statics.virtual_work): points moved along
            # the mechanism, dU/dq = -B^-1 dh/dq of the position equations
            dU = -casadi.solve(casadi.jacobian(h_positions, U_positions), casadi.jacobian(h_positions, self.q))

            def velocity(e):
                e = casadi.SX(e)
                return casadi.mtimes(casadi.jacobian(e, U_positions), dU) + casadi.jacobian(e, self.q)

            efforts = statics.virtual_work(work, [i.name for i in inputs], velocity)
        if self.rate_order:
            h = casadi.substitute(h, casadi.vertcat(rates.qd, rates.qdd), speeds)
            y = casadi.substitute(y, casadi.vertcat(rates.qd, rates.qdd), speeds)
            efforts = [casadi.substitute(e, casadi.vertcat(rates.qd, rates.qdd), speeds) for e in efforts]
        #: each driver's effort by virtual work (internal units: N*m per rad, N), a Function of (X, U, q)
        #: (None without forces): mechtol.forces' check of the equilibrium's efforts
        self.virtual_work = (casadi.Function("virtual_work", [self.X, self.U, self.q], [casadi.vertcat(*efforts)],
                                             ["X", "U", "q"], ["effort"]) if efforts else None)
        #: the declared unit of each unknown, a rate's its unknown's per second ('' where none)
        self.unknown_units = tuple([u.unit for u in unknowns] + rate_units + [u.unit for u in self._force_unknowns])
        self.names = _Names(
            parameters=tuple(p.name for p in params) + tuple(block_names),
            inputs=tuple(i.name for i in inputs),
            unknowns=tuple(unknown_names),
            outputs=tuple(c for out in model.outputs.values() for c in out.components),
            equations=tuple(eq_names),
        )
        self.h, self.y = h, y
        _warn_unused(model)
        B = casadi.jacobian(self.h, self.U)      # dh/dU: checked for structure, then linearized
        self._check_structure(eq_where, B.sparsity())
        _warn_degrees(model, angles)
        self._values(params, inputs, unknowns, y_scale)
        self._functions(B)

    def _values(self, params, inputs, unknowns, y_scale) -> None:
        """The numbers of the declarations in internal units, and the parameters' statistics.

        Huge declared numbers (1e308) may overflow here to infinities: the analyses check their
        results and refuse non-finite ones, naming them."""
        with np.errstate(over="ignore", invalid="ignore"):
            self._numbers(params, inputs, unknowns, y_scale)

    def _numbers(self, params, inputs, unknowns, y_scale) -> None:
        n_blk = self.X.shape[0] - len(params)         # the blocks' columns: lengths, nominal 0
        self.x_scale = np.array([unit_scale(p.unit) for p in params] + [1.0] * n_blk)
        self.q_scale = np.array([unit_scale(i.unit) for i in inputs])
        #: a rate dt(u) is in u's declared unit per second (deg/s for an angle in degrees)
        n_f = len(self._force_unknowns)
        self.u_scale = np.array([unit_scale(u.unit) for u in unknowns] * (1 + self.rate_order) + [1.0] * n_f)
        self.y_scale = np.array(y_scale)
        #: unknowns declared in degrees: reported wrapped to (-180, 180] (never their rates)
        self.angle_unknowns = np.array([u.unit == "deg" for u in unknowns] + [False] * len(unknowns) * self.rate_order
                                       + [False] * n_f, dtype=bool)

        #: the parameters' means (nominal plus shift): every analysis is centred there
        zeros = [0.0] * n_blk
        self.nominal = np.array([p.mean for p in params] + zeros) * self.x_scale
        self.tol = np.array([p.tol for p in params] + zeros) * self.x_scale
        sigma = np.array([p.sigma for p in params] + zeros) * self.x_scale
        #: the declared parameters that vary (a block's columns are not among them)
        self.toleranced = sigma > 0
        #: the parameters' correlation matrix, and their covariance (internal units)
        self.correlation = np.eye(self.X.shape[0])
        for (a, b), rho in self.model.correlations.items():
            i, j = self.names.parameters.index(a), self.names.parameters.index(b)
            self.correlation[i, j] = self.correlation[j, i] = rho
        declared = slice(0, len(params))
        cov = sigma[:, None] * self.correlation * sigma[None, :]
        #: the random 2-D vectors of X (clearances.Block), with their first-order covariance sigma^2 I
        self.blocks = clearances.blocks(self.model, len(params), self.nominal[declared], self.tol[declared],
                                        cov[declared, declared], [p.unit for p in params])
        for b in self.blocks:
            sigma[list(b.columns)] = b.sigma
        self.sigma = sigma
        self.parameter_covariance = sigma[:, None] * self.correlation * sigma[None, :]
        #: indices of the toleranced parameters, and the lower Cholesky factor L of their
        #: correlation: z = L u correlates independent standard normals u
        self.varied = np.flatnonzero(self.toleranced)
        self.correlation_factor = np.linalg.cholesky(self.correlation[np.ix_(self.varied, self.varied)])
        #: standard normals per Monte Carlo sample: one per toleranced parameter, two per block
        self.draws = self.varied.size + 2 * len(self.blocks)
        #: the parameters the equations or the outputs depend on (structurally)
        self.involved = np.array(casadi.which_depends(casadi.vertcat(self.h, self.y), self.X, 1, False)
                                 if self.X.shape[0] else [], dtype=bool)
        self.input_values = np.array([i.value for i in inputs]) * self.q_scale
        #: the guesses; a rate's is 0 (its equations are linear in it: Newton's first step solves them)
        self.guess = np.array([u.guess for u in unknowns] + [0.0] * (len(unknowns) * self.rate_order + n_f)) * self.u_scale
        # each variable's own magnitude (internal units), the floor of the residual's yardstick (see
        # RESIDUAL_FLOOR): a parameter's mean, an unknown's guess, an input's value or sweep ends, at least
        # a radian for an angle; an unknown's rate takes its unknown's (per second)
        self.x_reference = np.abs(self.nominal)
        spans = [np.abs(np.array([i.value, *(i.sweep[:2] if i.sweep else ())], dtype=float)).max() for i in inputs]
        angle_inputs = np.array([i.unit in _ANGLE_UNITS for i in inputs], dtype=bool)
        self.q_reference = np.where(angle_inputs, np.maximum(np.array(spans, dtype=float) * self.q_scale, 1.0),
                                    np.array(spans, dtype=float) * self.q_scale) if inputs else np.zeros(0)
        angle = np.array([u.unit in _ANGLE_UNITS for u in unknowns], dtype=bool)
        u_ref = np.abs(np.array([u.guess for u in unknowns], dtype=float)) * self.u_scale[:len(unknowns)]
        # an unknown guessed 0 (a displacement from an unloaded drawing) takes the largest parameter of
        # its unit as its magnitude: the solution's terms may all vanish (the unloaded frame, its rates)
        for k, u in enumerate(unknowns):
            if u_ref[k] == 0 and u.unit is not None and u.unit not in _ANGLE_UNITS:
                same = [abs(p.mean) * unit_scale(p.unit) for p in params if p.unit == u.unit]
                u_ref[k] = max(same, default=0.0)
            if u_ref[k] == 0:
                # a last resort, 1 of its own unit: a frame's rigid-body constraint force is 0 where nothing
                # loads the body, and every term of its equations with it; a yardstick of 0 would make
                # their round-off a residual of 1 (only equations whose terms all vanish feel the floor)
                u_ref[k] = unit_scale(u.unit)
        # a force's: the largest declared load (N), at least 1 (unloaded and massless, every force vanishes)
        self.u_reference = np.concatenate([np.tile(np.where(angle, np.maximum(u_ref, 1.0), u_ref), 1 + self.rate_order),
                                           np.full(n_f, self.model.statics.reference if n_f else 1.0)])

    def _functions(self, B) -> None:
        """The Functions every analysis shares (``B`` = dh/dU, already built)."""
        X, U, q = self.X, self.U, self.q
        xuq = ["X", "U", "q"]
        A = casadi.jacobian(self.h, X)
        Hq = casadi.jacobian(self.h, q)
        #: size of the terms of each equation, sum_j |dh_i/dz_j z_j|: the yardstick of its residual.
        #: An angle counts at most a full turn: a Newton run away to 1e8 rad has terms no larger
        #: than at 2 pi, and must not shrink its residual against a yardstick that grew with it.
        turn = [2.0 * math.pi if a else math.inf for a in self.angle_unknowns]
        U_reach = casadi.fmin(casadi.fabs(U), casadi.DM(turn)) if U.shape[0] else U
        q_turn = [2.0 * math.pi if i.unit == "deg" else math.inf for i in self.model.inputs.values()]
        q_reach = casadi.fmin(casadi.fabs(q), casadi.DM(q_turn)) if q.shape[0] else q
        size = (casadi.mtimes(casadi.fabs(A), casadi.fabs(X)) + casadi.mtimes(casadi.fabs(B), U_reach)
                + casadi.mtimes(casadi.fabs(Hq), q_reach))
        #: ... but at least RESIDUAL_FLOOR of the terms at each variable's own magnitude: where every term
        #: vanishes at the solution (a drive phi = q at 0 deg, a lock of two links drawn parallel, its
        #: rates), a yardstick of zero would make round-off a residual of 1
        floor = RESIDUAL_FLOOR * (casadi.mtimes(casadi.fabs(A), casadi.DM(self.x_reference))
                                  + casadi.mtimes(casadi.fabs(B), casadi.DM(self.u_reference))
                                  + casadi.mtimes(casadi.fabs(Hq), casadi.DM(self.q_reference)))
        self.size = casadi.fmax(size, floor)
        #: the closures of dh/dU: the diagonal blocks (rows, columns) of its block triangular form, each
        #: a part of the mechanism that closes on the ones before it (a dyad of a linkage, a drive, a
        #: lock); the sign of each block's determinant is that closure's assembly sense, which
        #: continuation keeps (mechtol.solver.newton.orientation)
        self.closures = _closures(B[:self.n_motion, :self.n_motion].sparsity()) if self.n_motion else ()
        self.residual = casadi.Function("residual", [X, U, q], [self.h], xuq, ["h"])
        self.output = casadi.Function("output", [X, U, q], [self.y], xuq, ["y"])
        self.linearization = casadi.Function(
            "linearization", [X, U, q],
            [self.h, self.y, A, B, casadi.jacobian(self.y, X), casadi.jacobian(self.y, U), Hq,
             casadi.jacobian(self.y, q), self.size],
            xuq, ["h", "y", "A", "B", "C", "D", "Hq", "Gq", "size"])
        if U.shape[0]:
            p = casadi.vertcat(X, q)
            self.residual_u = casadi.Function("h_of_U", [U, p], [self.h], ["U", "p"], ["h"])
            self.rootfinder = casadi.rootfinder("assemble", "newton", self.residual_u, solver_options.NEWTON)
            self.corrector = casadi.rootfinder("correct", "newton", self.residual_u, solver_options.CORRECTOR)
        else:
            self.residual_u = self.rootfinder = self.corrector = None

    def loop_terms(self) -> list[tuple[object, list]]:
        """Each planar loop with its terms as 2-vectors of the graph (SX, in X, U and q), in the order
        written: what :meth:`loop_points` draws and the closure slacks of
        :mod:`mechtol.analysis.lockup` are made of. Built once."""
        def build():
            out = []
            for lp in self.model.loops:
                if lp.spatial or not lp.vectors:
                    continue
                terms = []
                for t in lp.vectors:
                    named = t.strip() if isinstance(t, str) else None
                    sign = 1.0
                    if named and named.startswith("-"):
                        sign, named = -1.0, named[1:].strip()
                    if named in self._vectors:
                        vx, vy = self._vectors[named]
                        terms.append(casadi.vertcat(sign * vx, sign * vy))
                    else:
                        mag, ang = parse_vector_term(t, self._lookup, candidates=self._lookup.names)
                        terms.append(casadi.vertcat(mag * casadi.cos(ang), mag * casadi.sin(ang)))
                out.append((lp, terms))
            return out

        return self.memo("loop terms", build)

    def loop_points(self, X, U, q) -> list[np.ndarray]:
        """Each planar loop's vectors laid end to end from the origin at (X, U, q): an (n + 1) x 2
        array of points per loop (the last one back at the origin), for drawing the mechanism."""
        def build():
            pieces = [casadi.horzcat(*terms) for _, terms in self.loop_terms()]
            return casadi.Function("loop_terms", [self.X, self.U, self.q], pieces)

        f = self.memo("loop points", build)
        out = []
        results = f(X, U, q) if f.n_out() else []
        for terms in ([results] if f.n_out() == 1 else results):
            v = np.array(terms, dtype=float).T
            out.append(np.vstack([np.zeros(2), np.cumsum(v, axis=0)]))
        return out

    @property
    def scope(self):
        """The names of this graph (parameters, inputs, unknowns, derived expressions) as its own
        symbols: a callable ``scope(name)``, for drawing what the equations were built from."""
        return self._lookup

    def memo(self, key: Hashable, build: Callable[[], object]):
        """The object kept under ``key``, built by ``build()`` the first time it is asked for.

        What the analyses build from this graph (a mapped Function, an IPOPT solver, the
        batch solver) lives here: once per model, reused by every later call.
        """
        if key not in self.cache:
            self.cache[key] = build()
        return self.cache[key]

    def _check_structure(self, eq_where, B):
        """A square system, every equation with an unknown and every unknown in an equation,
        and structurally nonsingular; ``B`` is the sparsity of dh/dU."""
        n_eq, n_u = self.h.shape[0], self.U.shape[0]
        names = self.names
        if n_eq != n_u:
            raise ProblemError(
                f"the system is not square: {n_eq} equation{'s' * (n_eq != 1)} "
                f"({', '.join(names.equations) or 'none'}) for {n_u} unknown{'s' * (n_u != 1)} "
                f"({', '.join(names.unknowns) or 'none'}); a planar loop gives two equations (x and y), a spatial "
                f"one three (x, y, z), and three more (rx, ry, rz) with rotations = [...]")
        if n_u == 0:
            return
        involved = set(B.row())
        for k, name in enumerate(names.equations):
            if k not in involved:
                table, key = eq_where[k]
                raise ProblemError(f"equation '{name}' involves no unknown", table=table, key=key)
        absent = [u for k, u in enumerate(names.unknowns) if B.colind()[k + 1] == B.colind()[k]]
        if absent:
            raise ProblemError(f"unknown{'s' * (len(absent) > 1)} {', '.join(absent)} appear"
                               f"{'s' * (len(absent) == 1)} in no equation", table="unknowns",
                               key=absent[0])
        rank = casadi.sprank(B)
        if rank < n_u:
            raise ProblemError(f"the system is structurally singular: its {n_u} equations can "
                               f"determine at most {rank} of the unknowns "
                               f"({', '.join(names.unknowns)})")

    # -- conversions (declared <-> internal) ------------------------------------------

    @property
    def parameter_names(self):
        return self.names.parameters

    @property
    def input_names(self):
        return self.names.inputs

    @property
    def unknown_names(self):
        return self.names.unknowns

    @property
    def output_names(self):
        return self.names.outputs

    def parameter_vector(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """X (internal units): the nominal values, with ``values`` (declared units) replacing some."""
        return self._vector(self.nominal, self.names.parameters, self.x_scale, values, "parameters")

    def input_vector(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """q (internal units): the declared input values, with ``values`` (declared units) replacing some."""
        return self._vector(self.input_values, self.names.inputs, self.q_scale, values, "inputs")

    def _vector(self, default, names, scale, values, table):
        vec = default.copy()
        for name, value in (values or {}).items():
            if name not in names:
                raise ProblemError(f"'{name}' is not one of the {table} ({', '.join(names) or 'none'})",
                                   hint=did_you_mean(name, names))
            vec[names.index(name)] = checked_number(value, f"the value of '{name}'") * scale[names.index(name)]
        return vec

    def index(self, kind: str, name: str) -> int:
        """Position of ``name`` among the parameters/inputs/unknowns/outputs."""
        names = getattr(self.names, kind)
        if name not in names:
            raise ProblemError(f"'{name}' is not one of the {kind} ({', '.join(names) or 'none'})",
                               hint=did_you_mean(name, names))
        return names.index(name)

    def format_at(self, q: np.ndarray) -> str:
        """``"theta6 = 120 deg"``: the input values q (internal units), for messages."""
        parts = []
        for name, value, inp in zip(self.input_names, q / self.q_scale, self.model.inputs.values()):
            parts.append(f"{name} = {value:.6g}" + (f" {inp.unit}" if inp.unit else ""))
        return ", ".join(parts) or "(no inputs)"


def _closures(pattern) -> tuple:
    """The diagonal blocks of a square pattern's block triangular form (Dulmage-Mendelsohn), each as
    (rows, columns) index arrays in a fixed order, so that the sign of its determinant is comparable
    between evaluations."""
    nb, rowperm, colperm, rowblock, colblock, _, _ = pattern.btf()
    return tuple((np.array(rowperm[rowblock[k]:rowblock[k + 1]], dtype=int),
                  np.array(colperm[colblock[k]:colblock[k + 1]], dtype=int)) for k in range(nb))


def _symbols(items):
    """One SX symbol per declaration, stacked (an empty column when there are none)."""
    return casadi.vertcat(*[casadi.SX.sym(item.name) for item in items]) if items else casadi.SX(0, 1)


def _vector_sum(terms, lookup, on_angle, vectors, where=None) -> list:
    """[x, y] of the sum of 'MAG @ ANGLE' terms and named vectors ("J" or "-J", a clearance's or a
    feature's: ``vectors``); every ANGLE is reported to ``on_angle``. With a spatial term
    (:mod:`mechtol.model.spatial`): [x, y, z], the planar terms lying in the x-y plane.

    ``where(k)``, if given, is the (table, key) a ProblemError in term k is located at.
    """
    if any(is_spatial(t) for t in terms):
        return _spatial_sum(terms, lookup, on_angle, vectors, where)
    sx, sy = casadi.SX(0), casadi.SX(0)
    for k, term in enumerate(terms):
        named = term.strip() if isinstance(term, str) else None
        sign = 1.0
        if named and named.startswith("-"):
            sign, named = -1.0, named[1:].strip()
        if named in vectors:
            vx, vy = vectors[named]
            sx, sy = sx + sign * vx, sy + sign * vy
            continue
        if where is not None:
            with located(*where(k)):
                mag, ang = parse_vector_term(term, lookup, candidates=lookup.names, on_angle=on_angle)
        else:
            mag, ang = parse_vector_term(term, lookup, candidates=lookup.names, on_angle=on_angle)
        on_angle(ang)
        sx, sy = sx + mag * casadi.cos(ang), sy + mag * casadi.sin(ang)
    return [sx, sy]


def _spatial_sum(terms, lookup, on_angle, vectors, where) -> list:
    total = [casadi.SX(0)] * 3
    for k, term in enumerate(terms):
        named = term.strip() if isinstance(term, str) else None
        sign = 1.0
        if named and named.startswith("-"):
            sign, named = -1.0, named[1:].strip()
        if named in vectors:
            v = [sign * vectors[named][0], sign * vectors[named][1], casadi.SX(0)]
        else:
            with located(*where(k)) if where is not None else contextlib.nullcontext():
                v = term_components(term, lookup, candidates=lookup.names, on_angle=on_angle)
        total = [a + b for a, b in zip(total, v)]
    return total


def _equations(model, lookup, on_angle, vectors):
    """h: the loops' two equations each, the scalar equations, the extensions' equations.

    Returns (h, equation names, (table, key) of each, the extensions' outputs by (index, name)).
    """
    h, names, where = [], [], []
    for lp in model.loops:
        if lp.vectors:
            h += _vector_sum(lp.vectors, lookup, on_angle, vectors,
                             where=lambda k: ("loop", f"{lp.name}.vectors[{k}]"))
        if lp.rotations:
            with located("loop", f"{lp.name}.rotations"):
                h += orientation_closure(lp.rotations, lookup, candidates=lookup.names, on_angle=on_angle)
        names += list(lp.equation_names)
        where += [("loop", lp.name)] * len(lp.equation_names)
    for eq in model.equations:
        with located("equations", eq.name):
            h.append(parse_equation(eq.expr, lookup, candidates=lookup.names, on_angle=on_angle))
        names.append(eq.name)
        where.append(("equations", eq.name))
    extension_outputs = {}
    for k, builder in enumerate(model.extensions):
        eqs, outs = builder(lookup)
        for name, expr in eqs.items():
            h.append(casadi.SX(expr))
            names.append(name)
            where.append(("equations", name))
        for name, expr in outs.items():
            extension_outputs[(k, name)] = casadi.SX(expr)
    return h, names, where, extension_outputs


def _outputs(model, lookup, on_angle, extension_outputs, vectors, rates):
    """y, one entry per output component, and the scale of each."""
    y, y_scale, parts = [], [], {}
    for out in model.outputs.values():
        start = len(y)
        with located("outputs", out.name):
            if out.of is not None:
                base = parts[out.of]
                derive = rates.d1 if out.rate == 1 else rates.d2
                comps = [derive(c) for c in base]
                if out.norm:
                    comps = [casadi.sqrt(sum(c * c for c in comps))]
                y += comps
                y_scale += [unit_scale(out.unit) if out.along else rate_scale(out.unit, out.rate, model.length_unit)
                            ] * len(comps)
            elif out.extension is not None:
                if (out.extension, out.name) not in extension_outputs:
                    raise ProblemError("declared by an extension that did not build it")
                y.append(extension_outputs[(out.extension, out.name)])
                y_scale.append(unit_scale(out.unit))
            elif out.vector is not None:
                comps = _vector_sum(out.vector, lookup, on_angle, vectors)
                y += comps
                y_scale += [1.0] * len(comps)
            else:
                value = parse(out.expr, lookup, candidates=lookup.names, on_angle=on_angle, functions=rates.functions)
                y.append(value)
                order = rates.order(value)
                y_scale.append(rate_scale(out.unit, order, model.length_unit, _rated_quantity(model, out.expr))
                               if order else unit_scale(out.unit))
        parts[out.name] = y[start:]
    return y, y_scale


def _rated_quantity(model, expr: str) -> str | None:
    """What an output ``dt(NAME)`` or ``dt2(NAME)`` is the rate of, where that is known: ``"angle"`` for a
    name declared in an angle unit, ``"length"`` for one in a length unit or one a loop uses as a
    vector's magnitude; None for anything else (an expression of several quantities)."""
    m = re.fullmatch(r"\s*dt2?\s*\(\s*([A-Za-z_]\w*)\s*\)\s*", expr)
    if m is None:
        return None
    name = m.group(1)
    declared = next((table[name] for table in (model.unknowns, model.inputs, model.parameters) if name in table), None)
    unit = getattr(declared, "unit", None)
    if unit in _ANGLE_UNITS:
        return "angle"
    if unit in LENGTHS:
        return "length"
    magnitude = re.compile(rf"^\s*-?\s*{re.escape(name)}\s*@")
    if any(isinstance(v, str) and magnitude.match(v) for lp in model.loops for v in (lp.vectors or ())):
        return "length"
    return None


def _warn_unused(model) -> None:
    """Warn about a clearance or a feature that no loop or vector output names: it changes nothing."""
    terms = [t for lp in model.loops for t in lp.vectors] + [t for o in model.outputs.values() for t in o.vector or ()]
    named = {t.strip().lstrip("-").strip() for t in terms if isinstance(t, str)}
    for table, group in (("clearances", model.clearances), ("features", model.features)):
        for name in group:
            if name not in named and not (table == "features" and model.features[name].kind != "position"):
                where = f"{model.source}: " if model.source else ""
                logger.warning("%s[%s] %s appears in no loop or vector output: it changes nothing (name it as a "
                               "term, \"%s\" or \"-%s\")", where, table, name, name, name)


def _warn_degrees(model, angles) -> None:
    """Warn about a quantity used as an angle without unit = "deg" whose numbers look like degrees.

    Angles are radians inside mechtol; a parameter, input or unknown in an angle's place
    (the ANGLE of a vector term, the argument of sin, cos or tan) whose declared numbers
    exceed 2 pi in magnitude (90, 120, 360 ...) was almost surely meant in degrees.
    """
    used = {casadi.SX(v).name() for a in angles for v in casadi.symvar(casadi.SX(a))}
    for table, group in (("parameters", model.parameters), ("inputs", model.inputs), ("unknowns", model.unknowns)):
        for name, item in group.items():
            if name not in used or item.unit is not None:
                continue
            numbers = [getattr(item, k) for k in ("nominal", "value", "guess") if hasattr(item, k)]
            if getattr(item, "sweep", None):
                numbers += list(item.sweep[:2])
            big = [v for v in numbers if abs(v) > 2 * math.pi * 1.01]
            if big:
                where = f"{model.source}: " if model.source else ""
                logger.warning("%s[%s] %s is used as an angle and its numbers (%s) look like degrees, but angles "
                               "are radians unless it says unit = \"deg\"", where, table, name,
                               ", ".join(f"{v:g}" for v in big))


@dataclass
class _Scope:
    """Name lookup for expressions: declared symbols and derived expressions, resolved once each."""

    base: dict
    derived: Mapping
    resolved: dict = field(default_factory=dict)
    stack: list = field(default_factory=list)
    on_angle: object = None
    #: the declared parameters' names
    parameters: tuple = ()

    def names(self):
        return list(self.base) + list(self.derived)

    def __call__(self, name):
        if name in self.base:
            return self.base[name]
        if name not in self.derived:
            return None
        if name in self.resolved:
            return self.resolved[name]
        if name in self.stack:
            chain = " -> ".join(self.stack[self.stack.index(name):] + [name])
            raise ProblemError(f"derived expressions depend on themselves: {chain}",
                               table="derived", key=name)
        self.stack.append(name)
        try:
            with located("derived", name):
                value = parse(self.derived[name], self, candidates=self.names, on_angle=self.on_angle)
        finally:
            self.stack.pop()
        self.resolved[name] = value
        return value
