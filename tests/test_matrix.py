"""Every kind of model with every analysis (issue 36): the cells of tests/matrix/matrix.toml.

(Here, not in a folder of its own: the tests' folders mirror the package's, and the matrix spans them all.)

Each cell computes and agrees with a second way of getting its numbers (the table's ``check``), or
is refused by one clear error listed, with its reason, in the table's ``[refused]``. A cell may
never end in an internal error, a NaN or inf shown as a number, or a probability outside its own
bounds. docs/guides/matrix.md is generated from the same table (docs/_ext/mechtol_matrix.py).
"""

from __future__ import annotations

import fnmatch
import json
import math
import re
import sys
import tomllib
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import mechtol
from mechtol.analysis.capability import capability
from mechtol.analysis.design import DesignSpec, design, with_nominals
from mechtol.analysis.montecarlo import sample
from mechtol.analysis.sobol import sobol
from mechtol.cli import main
from mechtol.model.frame import Frame
from mechtol.errors import MechtolError
from mechtol.solver.batch import OK, solve_many

HERE = Path(__file__).resolve().parent / "matrix"      # the table and its small problem files
ROOT = HERE.parents[1]
TABLE = tomllib.loads((HERE / "matrix.toml").read_text(encoding="utf-8"))
KINDS, ANALYSES = TABLE["kinds"], TABLE["analyses"]
sys.path.insert(0, str(ROOT / "tests" / "model" / "data"))
from pyslvs_examples import EXAMPLES  # noqa: E402


def refusal(kind: str, analysis: str) -> dict | None:
    """The table's refusal of a cell, if it lists one."""
    for pattern, r in TABLE.get("refused", {}).items():
        if fnmatch.fnmatch(f"{kind}.{analysis}", pattern) and kind not in r.get("except", ()):
            return r
    return None


# -- the kinds ------------------------------------------------------------------------------------


def cantilever() -> mechtol.Model:
    """A clamped beam of 6 elements with a tip load P: tip deflection P L^3 / (3 E I) while small."""
    f = Frame("Cantilever, beam FE", length_unit="um")
    m = f.model
    m.parameter("L", 100.0, tol=0.3, unit="um")
    m.parameter("w", 3.0, tol=0.05, unit="um")
    m.parameter("t", 2.0, tol=0.05, unit="um")
    m.parameter("E", 162000.0, tol=6000.0, unit="MPa")
    m.input("P", 0.0, sweep=(1.0, 3.0, 5))     # drawn unloaded: the solve walks to the load
    f.point("A", 0, 0)
    f.point("B", "L", 0)
    f.line("A", "B", 6, E="E", A="w*t", I="t*w^3/12")
    f.support("A", ux=0, uy=0, rz=0)
    f.load("B", fy="P")
    f.displacement("tip", "B", "y", unit="um")
    f.build()
    return m


@lru_cache(maxsize=None)
def problem_file(kind: str, tmp: str) -> Path | None:
    """The kind's problem file (an import written into ``tmp`` first); None for a Python-only kind."""
    spec = KINDS[kind]
    if "problem" in spec:
        return ROOT / spec["problem"]
    if "import" in spec:
        fmt, source = spec["import"].split(":", 1)
        out = Path(tmp) / f"{kind}.toml"
        if fmt == "pyslvs":
            src = Path(tmp) / f"{kind}.pyslvs"
            src.write_text(EXAMPLES[source][0], encoding="utf-8")
            args = ["import", "pyslvs", str(src), "--input", "0,1"]
        else:
            args = ["import", "pmks", str(ROOT / source)]
        args += ["--tolerance", spec.get("tolerance", "m")]      # ISO 2768-m: the sources carry none
        if main(args + ["--out", str(out), "--quiet"]) != 0:
            raise AssertionError(f"the import of {kind} failed")
        return out
    return None


@lru_cache(maxsize=None)
def model_of(kind: str, tmp: str) -> mechtol.Model:
    path = problem_file(kind, tmp)
    return mechtol.load(path) if path is not None else globals()[KINDS[kind]["builder"]]()


def at(kind) -> dict | None:
    """Where the kind's single-position analyses run: the table's ``at``, else the declared inputs."""
    return KINDS[kind].get("at")


def solved(kind, tmp, model=None):
    return mechtol.solve(model_of(kind, tmp) if model is None else model, at=at(kind))


def swept(model):
    """(input, values): the declared sweep on 13 positions (25 for a full turn), else +-50 % of the value."""
    for inp in model.inputs.values():
        if inp.sweep is not None:
            start, stop, _ = inp.sweep
            n = 25 if abs(abs(stop - start) - 360) < 1e-9 else 13
            return inp.name, np.linspace(start, stop, n)
    inp = next(iter(model.inputs.values()))
    return inp.name, np.linspace(0.5 * inp.value, 1.5 * inp.value, 9)


@lru_cache(maxsize=None)
def sweep_of(kind: str, tmp: str):
    model = model_of(kind, tmp)
    name, values = swept(model)
    return mechtol.sweep(model, name, values)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return str(tmp_path_factory.mktemp("matrix"))


def _finite(*arrays):
    for a in arrays:
        a = np.asarray(a, dtype=float)
        assert np.all(np.isfinite(a)), f"a NaN or inf among {a}"


def _index(s, name):
    return s.output_names.index(name)


def _point_components(model, kind):
    point = KINDS[kind].get("point")
    return None if point is None else list(model.outputs[point].components)


# -- the analyses: each computes, then checks against its second way --------------------------------


def check_solve(kind, tmp):
    model = model_of(kind, tmp)
    sw = sweep_of(kind, tmp)
    out = KINDS[kind]["output"]
    for k in (1, len(sw.values) // 2, len(sw.values) - 2):
        sol = mechtol.solve(model, at={sw.input: float(sw.values[k])})
        # the sweep reaches each position by continuation from the drawing; solve --at must agree
        assert sol.outputs[out] == pytest.approx(sw.output(out)[k], rel=1e-7, abs=1e-9)
    path = problem_file(kind, tmp)
    if path is not None:
        text = _cli(["solve", str(path), "--json"])
        assert json.loads(text)["outputs"][out] == pytest.approx(solved(kind, tmp).outputs[out], rel=1e-9)


def check_sensitivity(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp)
    s = mechtol.sensitivity(sol)
    out = KINDS[kind]["output"]
    row = s.S[_index(s, out)]
    _finite(s.S)
    scale = np.abs(row).max() + 1e-300
    for j, name in enumerate(s.parameter_names):
        if name not in model.parameters or model.parameters[name].fit is not None:
            continue        # a block's column (a clearance, a zone, an offset), or a fitted parameter
        p = model.parameters[name]
        h = 1e-4 * max(abs(p.nominal), 1.0)
        up = mechtol.solve(model, at=at(kind), parameters={name: p.nominal + h}).outputs[out]
        down = mechtol.solve(model, at=at(kind), parameters={name: p.nominal - h}).outputs[out]
        # central difference: error h^2 f'''/6, far below 1e-4 of the largest entry at this step
        assert (up - down) / (2 * h) == pytest.approx(row[j], abs=1e-4 * scale), name


def _small(model, factor):
    tol = {n: p.tol * factor for n, p in model.parameters.items() if p.tol is not None and p.tol > 0}
    return model.with_tolerances(tol, keep_ratio=True) if tol else model


def check_worst_case(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp)
    s = mechtol.sensitivity(sol)
    v = mechtol.vertices(sol)
    out = KINDS[kind]["output"]
    i, iv = _index(s, out), v.output_names.index(out)
    _finite(v.deviations)
    assert not any(v.failed.values()), v.failed
    # at full tolerances the vertices' spread is within the DLM's interval widened by its curvature
    half = 0.5 * (v.high[iv] - v.low[iv])
    assert half <= 1.25 * s.worst_case[i] + 1e-12
    small = solved(kind, tmp, _small(model, 0.01))
    s2, v2 = mechtol.sensitivity(small), mechtol.vertices(small)
    half2 = 0.5 * (v2.high[iv] - v2.low[iv])
    if s2.blocks:
        # a clearance or zone keeps its declared size; vertices try 8 directions of each: cos(22.5 deg)
        assert 0.9 * s2.worst_case[i] <= half2 <= 1.01 * s2.worst_case[i]
    else:
        assert half2 == pytest.approx(s2.worst_case[i], rel=0.01)


def check_monte_carlo(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp)
    s = mechtol.sensitivity(sol)
    n, eps = 4000, 1e-3
    X0 = sol.X[:, None] if sol.X.ndim == 1 else sol.X
    X = sample(model, n, 11)
    Xs = X0 + eps * (X - X0)
    res = solve_many(sol, Xs)
    assert np.all(res.status == OK)
    c = model.compiled
    comps = _point_components(model, kind) or [KINDS[kind]["output"]]
    idx = [c.index("outputs", o) for o in comps]
    rows = [_index(s, o) for o in comps]
    d = (res.y[idx] - sol.y[idx][:, None]) / eps / c.y_scale[idx][:, None]   # declared units
    C = s.covariance[np.ix_(rows, rows)]
    for a in range(len(comps)):
        sd = math.sqrt(C[a, a])
        if sd == 0:
            assert np.allclose(d[a], 0, atol=1e-9)
            continue
        # the mean's standard error sd/sqrt(n); the variance's sqrt(var(d^2)/n) (any kurtosis)
        assert abs(d[a].mean()) <= 4 * sd / math.sqrt(n) + 1e-3 * sd
        se_var = np.std(d[a] ** 2) / math.sqrt(n)
        assert abs(np.var(d[a]) - C[a, a]) <= 4 * se_var + 1e-3 * C[a, a]
    if len(comps) >= 2 and C[0, 0] > 0 and C[1, 1] > 0:
        rho = C[0, 1] / math.sqrt(C[0, 0] * C[1, 1])
        assert abs(np.corrcoef(d[0], d[1])[0, 1] - rho) <= 4 * (1 - rho * rho) / math.sqrt(n) + 1e-3
    mc = mechtol.monte_carlo(sol, samples=2000, seed=1)
    # every sample is accounted for: solved, or counted by the kind of its failure
    assert mc.solved + sum(mc.failed.values()) == mc.samples == 2000
    _finite(mc.mean, mc.std)


def check_second_order(kind, tmp):
    sol = solved(kind, tmp)
    so = mechtol.second_order(sol)
    out = KINDS[kind]["output"]
    i = so.output_names.index(out)
    _finite(so.mean, so.std)
    n = 20_000
    mc = mechtol.monte_carlo(sol, samples=n, seed=2)
    j = mc.output_names.index(out)
    se = mc.std[j] / math.sqrt(n)
    # the second-order mean omits third- and higher-order terms: a quarter of the shift allows them
    assert abs(mc.mean[j] - so.mean[i]) <= 4 * se + 0.25 * abs(so.mean_shift[i]) + 1e-12 * abs(so.mean[i])


def check_sobol(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp, _small(model, 0.01))
    out = KINDS[kind]["output"]
    r = sobol(sol, samples=1024, seed=3, outputs=[out])
    _finite(r.first, r.total)
    first, dlm = r.first[0], r.dlm[0]
    lo, hi = r.first_ci[0][:, 0], r.first_ci[0][:, 1]
    for k, name in enumerate(r.sources):
        # nearly linear (a hundredth of the tolerances): S_i is the DLM's variance share
        assert lo[k] - 0.05 <= dlm[k] <= hi[k] + 0.05, (name, first[k], dlm[k])


def check_form(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp)
    s = mechtol.sensitivity(sol)
    out = KINDS[kind]["output"]
    sd = math.sqrt(s.covariance[_index(s, out), _index(s, out)])
    limit = sol.outputs[out] + 2 * sd
    mpp = mechtol.form(sol, out, limit)
    p_form = 0.5 * math.erfc(mpp.beta / math.sqrt(2))
    n = 20_000
    c = model.compiled
    res = solve_many(sol, sample(model, n, 7))
    assert np.all(res.status == OK)
    y = res.y[c.index("outputs", out)] / c.y_scale[c.index("outputs", out)]
    p_mc = float(np.mean(y > limit))
    se = math.sqrt(p_mc * (1 - p_mc) / n)
    # FORM linearises the limit surface at its design point in the standard normal space: exact for a
    # surface flat there; a fifth of the probability allows the curvature of these models at 2 sigma
    assert abs(p_form - p_mc) <= 4 * se + 0.2 * p_mc, (p_form, p_mc)


def check_band(kind, tmp):
    model = model_of(kind, tmp)
    sw = sweep_of(kind, tmp)
    comps = _point_components(model, kind)
    band = mechtol.error_band(sw) if comps else mechtol.error_band(sw, outputs=[KINDS[kind]["output"]])
    _finite(band.normal_error)
    for k in (0, len(sw.values) // 2):
        s = mechtol.sensitivity(mechtol.solve(model, at={sw.input: float(sw.values[k])}))
        rows = [_index(s, o) for o in band.outputs]
        C = s.covariance[np.ix_(rows, rows)]
        u = band.normal[k] if comps else np.ones(1)
        assert band.normal_error[k] == pytest.approx(band.n * math.sqrt(u @ C @ u), rel=1e-6, abs=1e-12)


def _limit(model, kind, sw):
    name = KINDS[kind].get("point") or KINDS[kind]["output"]
    s = mechtol.sensitivity(sw.solution(len(sw.values) // 2))
    comps = _point_components(model, kind) or [KINDS[kind]["output"]]
    sd = max(math.sqrt(s.covariance[_index(s, o), _index(s, o)]) for o in comps)
    return name, 2.5 * sd


def _brute(model, sw, X, failed_only=False, limit=None, comps=None, normal=None):
    """Which samples fail (or leave |deviation along the normal| <= limit) at a grid position."""
    c = model.compiled
    out = np.zeros(X.shape[1], dtype=bool)
    for k in range(len(sw.values)):
        sol = sw.solution(k)
        res = solve_many(sol, X)
        bad = res.status != OK
        if not failed_only:
            idx = [c.index("outputs", o) for o in comps]
            dev = (res.y[idx] - sol.y[idx][:, None]) / c.y_scale[idx][:, None]
            x = normal[k] @ dev if normal is not None else dev[0]
            bad |= np.abs(x) > limit
        out |= bad
    return out


def check_limit(kind, tmp):
    model = model_of(kind, tmp)
    sw = sweep_of(kind, tmp)
    name, eps = _limit(model, kind, sw)
    r = mechtol.cycle_reliability(sw, name, limit=eps, samples=1000, seed=4, directions=20_000)
    assert r.pointwise_max <= r.normal <= max(r.upcrossing_bound, r.pointwise_max) or not \
        mechtol.analysis.cycle.rice_converged(r)
    assert r.pointwise_max <= r.normal
    lo, hi = r.monte_carlo_ci
    assert 0 <= lo <= r.monte_carlo <= hi <= 1
    comps = _point_components(model, kind) or [KINDS[kind]["output"]]
    normal = None
    if len(comps) == 2:
        normal = mechtol.error_band(sw).normal
    brute = _brute(model, sw, sample(model, 1000, 4), limit=eps, comps=comps, normal=normal)
    # the refinement between grid positions only adds samples the grid missed
    assert int(brute.sum()) == round(r.monte_carlo * r.samples) - r.refinement["added"]


def check_lockup(kind, tmp):
    model = model_of(kind, tmp)
    sw = sweep_of(kind, tmp)
    last = len(sw.values) - 1
    r = mechtol.lockup(sw, samples=500, seed=5, monte_carlo_at=[last, 0])
    lo, hi = r.monte_carlo_ci
    assert 0 <= lo <= r.monte_carlo <= hi <= 1
    # the statistics it keeps at chosen positions (the sweep command's check, from the same solves) are
    # monte_carlo's there, a separate draw and solve, to the bit
    for k, run in zip([last, 0], r.runs):
        alone = mechtol.monte_carlo(sw.solution(k), samples=500, seed=5)
        assert run.failed == alone.failed and np.array_equal(run.mean, alone.mean, equal_nan=True)
        assert np.array_equal(run.covariance, alone.covariance, equal_nan=True)
    brute = _brute(model, sw, sample(model, 500, 5), failed_only=True)
    # lockup solves the grid and positions refined between: at least the grid's failures
    assert r.locked >= int(brute.sum())
    if r.refined == 0:
        assert r.locked == int(brute.sum())


def check_allocation(kind, tmp):
    model = model_of(kind, tmp)
    # a kind may need the re-allocation that mends a first-order answer the nonlinear check refutes
    # (matrix.toml says why, per kind); its own check at the second way's size (4,000 samples at 3
    # positions): at its default 20,000 at 10 the dynamic slider-crank's cell took 25 s of the suite
    a = mechtol.allocate(model, iterations=KINDS[kind].get("allocation_iterations"), samples=4000, positions=3)
    for name, spec in a.specs.items():
        assert spec.met, name
    # the second way: Monte Carlo through the nonlinear equations at the allocated tolerances
    checks = mechtol.verify(model, a, samples=4000, seed=6, positions=3)
    assert all(ch.passed for ch in checks.values()), checks


def _cli(args):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(args)
    assert rc == 0, f"mechtol {' '.join(args)} exited {rc}"
    return buf.getvalue()


def _edited(path: Path, name: str, factor: float, tmp: str) -> Path | None:
    """A copy of the problem file with NAME's stated spread times ``factor``: the ``tol`` and ``sigma``
    of its inline table, or a link's ``tols`` entry (joints); None where the file states none."""
    text = path.read_text(encoding="utf-8")
    number = r"([0-9][0-9.eE+-]*)"
    line = re.compile(rf"^\s*{re.escape(name)}\s*=\s*\{{[^}}\n]*\}}", re.M)
    start = text.find("[parameters]")
    section = text[start:text.find("\n[", start + 1) if text.find("\n[", start + 1) > 0 else None] if start >= 0 else ""
    found = line.findall(section)
    if len(found) == 1 and re.search(r"\b(tol|sigma)\s*=", found[0]):
        new = re.sub(rf"\b(tol|sigma)(\s*=\s*){number}",
                     lambda m: f"{m.group(1)}{m.group(2)}{float(m.group(3)) * factor!r}", found[0])
        edited = text.replace(found[0], new)
    else:
        edited, count = re.subn(rf"(\btols\s*=\s*\{{[^}}\n]*?\b{re.escape(name)}\s*=\s*){number}",
                                lambda m: m.group(1) + repr(float(m.group(2)) * factor), text, flags=re.M)
        if count != 1:
            edited = _with_link_tolerance(text, name, factor, tmp)
            if edited is None:
                return None
    out = Path(tmp) / f"edited_{path.name}"
    out.write_text(edited, encoding="utf-8")
    return out


def _with_link_tolerance(text: str, name: str, factor: float, tmp: str) -> str | None:
    """A drawing with only a general tolerance (an import: ``tolerance = "m"``) and no [links] table,
    with one added that states dimension NAME's own tolerance, ``factor`` times what the general one
    gives it: ``[links] LINK = { tols = { NAME = t } }``, LINK the link whose name the dimension's starts
    with (mechtol names a derived dimension LINK_...)."""
    data = tomllib.loads(text)
    if "joints" not in data or "links" in data or "tolerance" not in data.get("problem", {}):
        return None
    links = {link for j in data["joints"].values() for link in j.get("links", ())}
    owner = max((link for link in links if name.startswith(f"{link}_")), key=len, default=None)
    if owner is None:
        return None
    model = mechtol.loads(text)
    t = model.parameters[name].tol * factor
    return text.rstrip("\n") + f"\n\n[links]\n{owner} = {{ tols = {{ {name} = {t!r} }} }}\n"


def _check_fitted_tol(path, model, name):
    """--tol on an input fitted to measurements scales its fitted spread about the mean (the shape and
    its copula correlation kept): no file states that, so the second way is the linear algebra, the
    output covariance S D Sigma D S^T with D doubling NAME's row of the unedited parameter covariance."""
    new = 2 * model.parameters[name].tol
    a = json.loads(_cli(["analyze", str(path), "--method", "dlm", "--json", "--tol", f"{name}={new!r}"]))
    c = json.loads(_cli(["analyze", str(path), "--method", "dlm", "--json"]))
    comp = model.compiled
    params = list(model.parameters)
    n = len(params)
    Sigma = comp.parameter_covariance[:n, :n] / np.outer(comp.x_scale[:n], comp.x_scale[:n])   # declared units
    D = np.diag([2.0 if p == name else 1.0 for p in params])
    outs = c["covariance"]["names"]
    S = np.array([[c["sensitivity"][o][p] for p in params] for o in outs])
    expected = S @ D @ Sigma @ D @ S.T
    got = np.array(a["covariance"]["matrix"])
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-15 * np.abs(expected).max())
    assert not np.allclose(got, np.array(c["covariance"]["matrix"]), rtol=1e-6)
    # the sensitivities do not move (the fitted mean stays where it was)
    assert _flat(a["sensitivity"]) == pytest.approx(_flat(c["sensitivity"]), rel=1e-12)


def check_tol(kind, tmp):
    path = problem_file(kind, tmp)
    model = model_of(kind, tmp)
    fitted = next((n for n, p in model.parameters.items() if p.tol and p.fit is not None), None)
    if fitted is not None and not any(p.tol and p.fit is None for p in model.parameters.values()):
        return _check_fitted_tol(path, model, fitted)
    name = next((n for n, p in model.parameters.items() if p.tol and p.fit is None
                 and _edited(path, n, 2.0, tmp) is not None), None)
    if name is None:
        raise AssertionError(f"{path.name} states no tolerance of its own to edit")
    new = 2 * model.parameters[name].tol
    edited = _edited(path, name, 2.0, tmp)
    # --tol keeps the parameter's own tol/sigma ratio: the edited file doubles both
    a = json.loads(_cli(["analyze", str(path), "--method", "dlm", "--json", "--tol", f"{name}={new!r}"]))
    b = json.loads(_cli(["analyze", str(edited), "--method", "dlm", "--json"]))
    for key in ("sensitivity", "worst_case", "rss", "covariance"):
        fa, fb = _flat(a[key]), _flat(b[key])
        assert fa.keys() == fb.keys(), key
        for k in fa:
            if isinstance(fa[k], (int, float)) and not isinstance(fa[k], bool):
                assert fa[k] == pytest.approx(fb[k], rel=1e-12, abs=1e-300), (key, k)
            else:
                assert fa[k] == fb[k], (key, k)
    # and the edit took: the doubled tolerance widens the worst case over the unedited file's
    c = json.loads(_cli(["analyze", str(path), "--method", "dlm", "--json"]))
    assert _flat(a["worst_case"]) != _flat(c["worst_case"])
    assert mechtol.load(edited).parameters[name].tol == pytest.approx(new, rel=1e-12)


def _flat(tree, prefix=""):
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items() for k, v in _flat(sub, f"{prefix}{key}/").items()}
    if isinstance(tree, list):
        return {k: v for i, sub in enumerate(tree) for k, v in _flat(sub, f"{prefix}{i}/").items()}
    return {prefix: tree}


def check_draw(kind, tmp):
    import numpy as np

    from mechtol.present import plots
    from mechtol.present.drawing import mechanism

    sol = solved(kind, tmp)
    fig = mechanism(sol)
    try:
        lines = [np.column_stack(line.get_data()) for ax in fig.axes for line in ax.get_lines()]
        drawn = np.concatenate(lines)

        def on_drawing(points):
            points = np.atleast_2d(np.asarray(points, dtype=float))
            size = max(float(np.ptp(drawn, axis=0).max()), 1.0)
            return np.min(np.linalg.norm(drawn[None] - points[:, None], axis=2), axis=1).max() <= 1e-9 * size

        model = sol.model
        if getattr(model, "derivation", None) is not None:     # every joint where the solution puts it
            joints = [(sol.outputs[f"{j}.x"], sol.outputs[f"{j}.y"]) for j in model.derivation.joints
                      if f"{j}.x" in sol.outputs]
            assert joints and on_drawing(joints)
        elif model.frame is not None:                          # the deformed nodes
            assert on_drawing(model.frame.nodes_xy(sol)[1])
        else:                                                  # each loop's vectors end to end come back
            panels = [ax for ax in fig.axes if ax.get_visible()]
            for ax in panels:
                chain = np.column_stack(ax.get_lines()[0].get_data())
                assert np.allclose(chain[-1], chain[0], atol=1e-9 * max(np.ptp(chain, axis=0).max(), 1.0))
    finally:
        plots.close(fig)


def check_report(kind, tmp):
    path = problem_file(kind, tmp)
    out = Path(tmp) / f"report_{kind}"
    _cli(["report", str(path), "--out", str(out), "--samples", "2000", "--format", "html", "--quiet"])
    page = (out / "report.html").read_text(encoding="utf-8")
    record = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert "Traceback" not in page and "internal error" not in page
    assert not re.search(r">\s*(nan|inf|-inf)\s*<", page, re.I)
    # the page shows the record's numbers: the DLM worst case of the first output, as the page rounds it
    wc = record["worst_case"]
    first = next(iter(wc.values()))
    first = first if isinstance(first, (int, float)) else next(iter(first.values()))
    assert f"{first:.5g}" in page or f"{first:.4g}" in page


def check_capability(kind, tmp):
    model = model_of(kind, tmp)
    sol = solved(kind, tmp, _small(model, 0.01))
    out = KINDS[kind]["output"]
    s = mechtol.sensitivity(sol)
    i = _index(s, out)
    y0, sd = sol.outputs[out], float(s.rss[i])
    if not sd > 0:
        raise AssertionError(f"{out} does not vary")
    # limits 3 and 4.5 first-order sigmas out: Cp = 7.5 / 6 = 1.25, Cpk = 1
    limits = SimpleNamespace(name=out, lsl=y0 - 3 * sd, usl=y0 + 4.5 * sd)
    n = 4000
    mc = mechtol.monte_carlo(sol, samples=n, seed=8, keep_samples=True)
    cap = capability(sol, [limits], sensitivity=s, mc=mc)[out]
    assert cap.cp == pytest.approx(1.25, rel=1e-9) and cap.cpk == pytest.approx(1.0, rel=1e-9)
    m = cap.methods["monte_carlo"]
    _finite(m["cp"], m["cpk"])
    # nearly linear (a hundredth of the tolerances): Monte Carlo's indices are the first-order ones within
    # their sampling error (Bissell: se(Cpk) ~ sqrt(1/(9n) + Cpk^2/(2(n-1)))); the mean's offset counts too
    se_cpk = math.sqrt(1 / (9 * n) + 1.0 / (2 * (n - 1)))
    assert abs(m["cpk"] - 1.0) <= 4 * se_cpk + 0.02, m
    assert abs(m["cp"] - 1.25) <= 4 * 1.25 / math.sqrt(2 * (n - 1)) + 0.02, m


def check_stability(kind, tmp):
    from scipy import linalg

    from mechtol.analysis.stability import _stiffness, stability

    sol = solved(kind, tmp)
    st = stability(sol)
    # the second way: the inertia of the same stiffness by a symmetric indefinite LDL^T factorisation
    # (scipy, Bunch-Kaufman), not an eigendecomposition; its rigid bodies' constraints taken out as there
    K, m = _stiffness(sol)
    _, d, _ = linalg.ldl(0.5 * (K + K.T))
    eig = np.linalg.eigvalsh(d)
    assert st.negative == max(int(np.sum(eig < -1e-12 * np.abs(eig).max())) - m, 0)
    assert st.stable                                  # each frame kind is drawn at a stable state


def check_path(kind, tmp):
    model = model_of(kind, tmp)
    output = KINDS[kind]["output"]
    p = mechtol.snap_path(model, force=output)
    pr = p.principal
    assert pr.ended == "end" and (pr.negative == 0).all() and not p.bifurcations
    # the second way: mechtol's own solve (natural continuation from the declared input) at the same inputs
    for k in (len(pr.values) // 2, len(pr.values) - 1):
        sol = mechtol.solve(model, at={p.input: float(pr.values[k])})
        assert pr.force[k] == pytest.approx(sol.outputs[output], rel=1e-8, abs=1e-12)


def check_dask(kind, tmp):
    sol = solved(kind, tmp)
    local = mechtol.monte_carlo(sol, samples=600, seed=9)
    remote = mechtol.monte_carlo(sol, samples=600, seed=9, backend="dask")
    # the workers rebuild the model from its declarations and take the same seeds: the same numbers
    assert remote.solved == local.solved and remote.failed == local.failed
    assert np.array_equal(remote.mean, local.mean) and np.array_equal(remote.std, local.std)


def _design_spec(model, kind):
    point = KINDS[kind].get("point")
    over = next((i.name for i in model.inputs.values() if i.sweep is not None), None)
    lengths = [n for n, p in model.parameters.items() if p.tol and p.fit is None and p.unit != "deg"
               and abs(p.nominal) > 0][:3]
    return DesignSpec(variables={n: (0.97 * model.parameters[n].nominal, 1.03 * model.parameters[n].nominal)
                                 if model.parameters[n].nominal > 0 else
                                 (1.03 * model.parameters[n].nominal, 0.97 * model.parameters[n].nominal)
                                 for n in lengths},
                      point=point, over=over, margin=0.25)


def check_design(kind, tmp):
    model = model_of(kind, tmp)
    spec = _design_spec(model, kind)
    d = design(model, spec, starts=2, samples=2000, check_positions=3)
    assert d.status == "Solve_Succeeded"
    # no worse than today's design (IPOPT meets its constraints to ~1e-8: a start already optimal may
    # come back a hair above itself)
    assert d.objective["after"] <= d.objective["before"] * (1 + 1e-6)
    # the second way: the new design swept by continuation and its band computed afresh
    new = with_nominals(model, {n: v["after"] for n, v in d.variables.items()})
    band = mechtol.error_band(mechtol.sweep(new, spec.over), n=spec.sigma_level)
    assert band.normal_error.max() == pytest.approx(d.objective["after"], rel=1e-6)
    assert d.constraints["toggle"]["met"]
    z = np.array(d.verification["mc_check"]["z"])
    assert np.all(np.abs(z) <= 4), z


CHECKS = {name: globals()[f"check_{name}"] for name in ANALYSES}


def _cells():
    for kind in KINDS:
        for analysis, spec in ANALYSES.items():
            marks = [pytest.mark.slow] if spec.get("slow") else []
            found = TABLE.get("open", {}).get(f"{kind}.{analysis}")
            if found is not None:
                # a cell the matrix found failing and that is not mended yet: strict, so that mending
                # it fails here until the table says so
                marks.append(pytest.mark.xfail(strict=True, reason=found["found"]))
            yield pytest.param(kind, analysis, id=f"{kind}-{analysis}", marks=marks)


@pytest.mark.parametrize("kind, analysis", list(_cells()))
def test_cell(kind, analysis, tmp):
    absent = TABLE.get("not_applicable", {}).get(f"{kind}.{analysis}")
    if absent is not None:
        # a command-line cell of a kind that has no file form: true until it has one (then the
        # table must give the cell a check)
        assert problem_file(kind, tmp) is None
        return
    refused = refusal(kind, analysis)
    if refused is not None:
        with pytest.raises(MechtolError, match=refused["match"]) as err:
            CHECKS[analysis](kind, tmp)
        assert "Traceback" not in str(err.value)
        return
    CHECKS[analysis](kind, tmp)


def test_every_refusal_names_a_cell():
    for pattern in [*TABLE.get("refused", {}), *TABLE.get("open", {}), *TABLE.get("not_applicable", {})]:
        assert any(fnmatch.fnmatch(f"{k}.{a}", pattern) for k in KINDS for a in ANALYSES), pattern
