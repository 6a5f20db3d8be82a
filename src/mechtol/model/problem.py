"""Problem files (TOML, format v1) into a :class:`~mechtol.model.model.Model`.

The format is a contract: files that load today keep loading. It is described
in full in ``docs/problem-format.md``; in short::

    [problem]      name, length_unit, description
    [parameters]   X: r1 = 2.2735 (exact) or r1 = { nominal, tol, sigma, distribution, unit }
    [inputs]       q: theta6 = { value, unit, sweep = [start, stop, count] }
    [unknowns]     U: theta2 = { guess, unit } (or a bare guess)
    [derived]      name = "expression"
    [[loop]]       name, vectors = ["r2 @ theta2", ..., "-r1 @ 0"]   (2 equations; 3 if spatial:
                   "L @ rz(a) ry(b)", "[x, y, z]"), rotations = ["rz(a)", ...] (3 more)
    [equations]    name = "expr" (= 0) or "lhs = rhs"
    [outputs]      y = "expr" | { expr, unit } | { vector = ["MAG @ ANGLE", ...] }
                   or w = { nominal, data = "measured.csv", column = "w", tol, family }  (fitted to data)
    [correlation]  pairs = [["r1", "r2", 0.3], ...]
    [process]      overetch = { sigma | levels = { wafer, die, within }, unit, applies = { h = -2, L = 2 } }
    [allocation]   r1 = { cost = "reciprocal", a, b, t_min, t_max }  (tolerance allocation)
    [specs]        name = { type = "worst_case" | "statistical" | "normal" | "cycle", output | point, limit, ... }
    [clearances]   J = { pin = "d_pin", hole = "d_hole" (or radial = c), model = "random" | "free" | "force",
                         reaction = ["Fx", "Fy"] (force) }     a loop or vector output names "J" or "-J"
    [features]     P = { position = t | flatness = t | profile = t, distribution, normal = "angle" }
    [model_form]   gamma = [lo, hi]   an exact model constant's bounds, reported apart from the fab
    [design]       variables = { r1 = [lo, hi] }, objective, point, over, within, at, margin (mechtol design)
    [path]         force = "F", input, snap_force = { lsl, usl }   the path through a snap (mechtol.analysis.path)

Every error is a :class:`~mechtol.errors.ProblemError` naming the file, the
table and the key, with a hint where one is obvious.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..errors import ProblemError, checked_number, did_you_mean, located
from . import fits, frames, joints
from .declarations import DesignSpec, PathSpec
from .model import Model

__all__ = ["load", "loads", "problem_text", "TABLES"]

#: table -> allowed keys of its entries (None: entries are free names)
TABLES = {
    "problem": ("name", "length_unit", "description"),
    "parameters": None,
    "inputs": None,
    "unknowns": None,
    "derived": None,
    "loop": ("name", "vectors", "rotations"),
    "equations": None,
    "outputs": None,
    "allocation": None,
    "specs": None,
    "correlation": ("pairs",),
    "process": None,
    "clearances": None,
    "features": None,
    "model_form": None,
    "design": ("variables", "objective", "point", "over", "sigma_level", "within", "at", "margin"),
    # the path through a snap of a beam frame (mechtol.analysis.path)
    "path": ("force", "input", "snap_force"),
    # a compliant frame of beams (mechtol.model.frames): its own sub-tables, read there
    "frame": None,
}
#: the tables of a mechanism described by its joints (:mod:`mechtol.model.joints`), turned into the
#: others before the model is built; with them [problem] also takes ``tolerance`` and ``point``, and
#: an input ``drives``
JOINT_TABLES = ("joints", "links", "mass", "loads")
_ENTRY_KEYS = {
    "parameters": ("nominal", "tol", "sigma", "distribution", "unit", "shift", "tol_minus", "tol_plus",
                   "cp", "cpk", "data", "column", "family"),
    "process": ("sigma", "levels", "unit", "applies"),
    "inputs": ("value", "unit", "sweep", "speed", "speed_unit", "acceleration", "acceleration_unit"),
    "unknowns": ("guess", "unit"),
    "outputs": ("expr", "vector", "unit", "lsl", "usl", "rate", "of", "norm"),
    "allocation": ("cost", "a", "b", "k", "m", "t_min", "t_max", "ratio"),
    "specs": ("type", "output", "point", "limit", "sigma_level", "over", "probability"),
    "clearances": ("pin", "hole", "radial", "model", "reaction"),
    "features": ("position", "flatness", "profile", "distribution", "normal"),
}


def load(path: str | os.PathLike, *, compile: bool = True) -> Model:
    r"""Load a problem file into a checked :class:`~mechtol.model.model.Model`.

    Reads the file as UTF-8 TOML (format v1, ``docs/problem-format.md``) and builds the model
    with :func:`loads`: the file's path is its ``source`` (named in every error message), the
    file's name without its suffix the model's name unless ``[problem]`` gives one, and the
    measurement files it names are found relative to its folder. The model is compiled before
    it is returned, so that every error in the description surfaces here.

    Parameters
    ----------
    path : str or os.PathLike
        The problem file (``.toml``).
    compile : bool, default True
        False: the declarations only, not compiled (``mechtol loops``, which shows what a drawing
        derives however large it is); the first analysis compiles it and raises what it finds.

    Returns
    -------
    model : Model
        The checked, compiled model; values in the units the file declares.

    Raises
    ------
    ProblemError
        The file cannot be read or is not UTF-8, or anything :func:`loads` refuses; the message
        names the file, the table and the key, with a hint where one is obvious.

    Examples
    --------
    >>> import pathlib, tempfile, mechtol
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = pathlib.Path(folder) / "stack.toml"
    ...     _ = path.write_text('[parameters]\na = { nominal = 10.0, tol = 0.3 }\nb = { nominal = 4.0, tol = 0.3 }\n'
    ...                         '[unknowns]\ngap = 6.0\n[equations]\nclosure = "gap = a - b"\n[outputs]\ngap = "gap"')
    ...     model = mechtol.load(path)
    >>> model.name, model.source == str(path), mechtol.solve(model).outputs
    ('stack', True, {'gap': 6.0})

    From the repository's root, the mechanism of the thesis' Figure 4.1:

    >>> from mechtol import load
    >>> model = load("problems/fourbar_fig41.toml")          # doctest: +SKIP
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise ProblemError(f"cannot read the problem file: {err.strerror}", source=str(path)) from None
    except UnicodeDecodeError as err:
        raise ProblemError(f"not UTF-8 text: {err.reason} at byte {err.start}", source=str(path)) from None
    return loads(text, source=str(path), default_name=path.stem, base=path.parent, compile=compile)


def loads(text: str, *, source: str = "<string>", default_name: str = "unnamed",
          base: str | os.PathLike | None = None, compile: bool = True) -> Model:
    r"""Load a problem from TOML text; see :func:`load`.

    Parses the text (TOML, format v1, ``docs/problem-format.md``), checks every table and key,
    declares everything on a new :class:`~mechtol.model.model.Model` and compiles it. A ``[joints]`` table (a
    mechanism described by its joints) is first turned into the vector-loop tables. The first
    fault found is raised, naming the source, the table and the key.

    Parameters
    ----------
    text : str
        The problem, TOML.
    source : str, optional
        Where the text came from, named in error messages and kept as the model's ``source``
        (default ``"<string>"``).
    default_name : str, optional
        The model's name if ``[problem]`` gives none (default ``"unnamed"``).
    base : str or os.PathLike, optional
        The folder the files a problem names (its measurements) are relative to
        (default: the current one).
    compile : bool, default True
        As :func:`load`'s.

    Returns
    -------
    model : Model
        The checked, compiled model; values in the units the text declares.

    Raises
    ------
    ProblemError
        The text is not valid TOML, or names an unknown table or key, misses a required value,
        gives a value out of its range, uses an undeclared name in an expression, or describes
        a system that is not square.

    Examples
    --------
    >>> import mechtol
    >>> m = mechtol.loads('''
    ... [problem]
    ... name = "stack"
    ... [parameters]
    ... a = { nominal = 10.0, tol = 0.3 }
    ... b = { nominal = 4.0, tol = 0.3 }
    ... [unknowns]
    ... gap = 6.0
    ... [equations]
    ... closure = "gap = a - b"
    ... [outputs]
    ... gap = "gap"
    ... ''')
    >>> m
    Model('stack': 2 parameters, 0 inputs, 1 unknowns, 1 outputs)
    >>> round(float(mechtol.sensitivity(mechtol.solve(m)).rss[0]), 12) == round(2 ** 0.5 * 0.1, 12)
    True

    A fault is a :class:`~mechtol.ProblemError` that names where it is:

    >>> try:
    ...     mechtol.loads("[parameters]\na = { nominal = 10.0, tl = 0.3 }", source="stack.toml")
    ... except mechtol.ProblemError as err:
    ...     print(err)
    stack.toml: [parameters] a.tl: unknown key 'tl' (allowed: ...) (did you mean 'tol'?)
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ProblemError(f"not valid TOML: {err}", source=source) from None
    try:
        drawn = None
        if "joints" in data:              # a mechanism as drawn: its vector-loop tables derived
            _known_tables(data)
            drawn = joints.derivation(data)
            data = drawn.tables
        model = _build(data, source, default_name, Path(base) if base is not None else Path.cwd(),
                       statics=drawn.statics if drawn is not None else None)
        if drawn is not None:
            model.derivation = drawn
        if compile:
            model.check()
            if drawn is not None:
                joints.check(model)
        return model
    except ProblemError as err:
        raise err.locate(source=source)


def _table(data: Mapping, name: str):
    value = data.get(name, [] if name == "loop" else {})
    if name == "loop":
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ProblemError("loops are written as [[loop]] tables", table="loop")
        return value
    if not isinstance(value, dict):
        raise ProblemError(f"[{name}] must be a table, got {type(value).__name__}", table=name)
    return value


def _entry(table: str, name: str, value, scalar_key: str):
    """An entry is a bare value (meaning ``{scalar_key = value}``) or a table of known keys."""
    if not isinstance(value, dict):
        return {scalar_key: value}
    _check_keys(value, _ENTRY_KEYS[table], table, f"{name}.")
    return value


def _check_keys(mapping, allowed, table: str, prefix: str = ""):
    """Every key of ``mapping`` is one of ``allowed``; else a ProblemError at table.prefix+key."""
    for key in mapping:
        if key not in allowed:
            raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(allowed)})",
                               table=table, key=f"{prefix}{key}", hint=did_you_mean(key, allowed))


def _known_tables(data: Mapping):
    for name in data:
        if name not in TABLES and name not in JOINT_TABLES:
            raise ProblemError(f"unknown table [{name}] (known: {', '.join((*TABLES, *JOINT_TABLES))})",
                               hint=did_you_mean(name, (*TABLES, *JOINT_TABLES)))


def _build(data: Mapping, source: str, default_name: str, base: Path, statics=None) -> Model:
    _known_tables(data)
    for name in JOINT_TABLES:
        if name in data:
            if name in ("mass", "loads"):
                raise ProblemError(f"[{name}]: forces are found for a mechanism as drawn, its links joined at [joints]; "
                                   "a file written as vector loops has no links to put a mass or a load on (its "
                                   "vectors are not bodies): describe it by its joints", table=name)
            raise ProblemError(f"[{name}] describes a mechanism by its joints: it needs a [joints] table", table=name)
    head = _table(data, "problem")
    _check_keys(head, TABLES["problem"], "problem")
    for key in head:
        if not isinstance(head[key], str):
            raise ProblemError("must be a string", table="problem", key=key)
    model = Model(head.get("name", default_name), length_unit=head.get("length_unit"),
                  description=head.get("description"), source=source)

    measured, columns = [], {}           # parameters fitted to measurements; each file's columns, read once
    for name, value in _table(data, "parameters").items():
        if isinstance(value, str):
            raise ProblemError("a parameter is a number or a table {nominal, tol, sigma, ...}; "
                               "put expressions in [derived]", table="parameters", key=name)
        e = _entry("parameters", name, value, "nominal")
        if "nominal" not in e:
            raise ProblemError("missing 'nominal'", table="parameters", key=name)
        if "data" in e:
            measured.append(_measured(model, name, e, base, columns))
            continue
        if "column" in e or "family" in e:
            raise ProblemError("'column' and 'family' belong to a parameter fitted to measurements (data = ...)",
                               table="parameters", key=name)
        model.parameter(name, e["nominal"], tol=e.get("tol"), sigma=e.get("sigma"),
                        distribution=e.get("distribution", "normal"), unit=e.get("unit"), shift=e.get("shift"),
                        tol_minus=e.get("tol_minus"), tol_plus=e.get("tol_plus"), cp=e.get("cp"),
                        cpk=e.get("cpk"))
        if e.get("distribution") is not None and not any(k in e for k in ("tol", "sigma", "tol_minus")):
            raise ProblemError("a distribution needs 'tol' or 'sigma'", table="parameters", key=name)

    _joint_correlation(model, measured)

    for name, value in _table(data, "process").items():
        if not isinstance(value, dict):
            raise ProblemError("a process offset is a table {sigma or levels, unit, applies}", table="process",
                               key=name)
        e = _entry("process", name, value, "sigma")
        model.process(name, sigma=e.get("sigma"), levels=e.get("levels"), unit=e.get("unit"), applies=e.get("applies"))

    for name, value in _table(data, "inputs").items():
        e = _entry("inputs", name, value, "value")
        model.input(name, e.get("value"), unit=e.get("unit"), sweep=e.get("sweep"), speed=e.get("speed"),
                    speed_unit=e.get("speed_unit"), acceleration=e.get("acceleration"),
                    acceleration_unit=e.get("acceleration_unit"))

    for name, value in _table(data, "unknowns").items():
        e = _entry("unknowns", name, value, "guess")
        if "guess" not in e:
            raise ProblemError("missing 'guess' (the starting value of the nominal solve)",
                               table="unknowns", key=name)
        model.unknown(name, e["guess"], unit=e.get("unit"))

    for name, value in _table(data, "derived").items():
        _expression(value, "derived", name)
        model.derived(name, value)

    for name, value in _table(data, "model_form").items():
        if not (isinstance(value, list) and len(value) == 2):
            raise ProblemError("a model-form constant's bounds are [lo, hi]", table="model_form", key=name)
        model.model_form(name, value[0], value[1])

    for name, value in _table(data, "clearances").items():
        if not isinstance(value, dict):
            raise ProblemError('a clearance is a table {pin = "d_pin", hole = "d_hole", model = "random"} '
                               "(or {radial = c, ...})", table="clearances", key=name)
        e = _entry("clearances", name, value, "model")
        model.clearance(name, pin=e.get("pin"), hole=e.get("hole"), radial=e.get("radial"),
                        model=e.get("model", "random"), reaction=e.get("reaction"))

    for name, value in _table(data, "features").items():
        if not isinstance(value, dict):
            raise ProblemError("a feature is a table {position = t} (or flatness, profile = t, normal = angle)",
                               table="features", key=name)
        e = _entry("features", name, value, "position")
        kinds = [k for k in ("position", "flatness", "profile") if k in e]
        if len(kinds) != 1:
            raise ProblemError("give one zone: position = t, flatness = t or profile = t (t its width)",
                               table="features", key=name)
        model.feature(name, kinds[0], e[kinds[0]], distribution=e.get("distribution", "uniform"),
                      normal=e.get("normal"))

    for k, lp in enumerate(_table(data, "loop")):
        label = str(lp.get("name", f"loop{k + 1}"))
        _check_keys(lp, TABLES["loop"], "loop", f"{label}.")
        if "vectors" not in lp and "rotations" not in lp:
            raise ProblemError("missing 'vectors'", table="loop", key=label)
        model.loop(lp.get("vectors", []), name=lp.get("name", f"loop{k + 1}"), rotations=lp.get("rotations"))

    for name, value in _table(data, "equations").items():
        _expression(value, "equations", name)
        model.equation(value, name=name)

    stiffness = {}
    for name, value in _table(data, "outputs").items():
        if "frame" in data and isinstance(value, dict) and ("stiffness" in value or "." in str(value.get("expr", ""))):
            stiffness[name] = value         # the frame's outputs are not declared yet: after it
            continue
        if not isinstance(value, dict):
            _expression(value, "outputs", name)
        e = _entry("outputs", name, value, "expr")
        model.output(name, e.get("expr"), vector=e.get("vector"), unit=e.get("unit"), lsl=e.get("lsl"),
                     usl=e.get("usl"), rate=e.get("rate", 0), of=e.get("of"), norm=e.get("norm", False))
    if statics is not None:             # the efforts and joint forces: outputs the specs may name
        model.attach_statics(statics)
    if "frame" in data:                 # the beams' displacements, reactions and stresses: outputs too
        frames.attach(model, data["frame"], stiffness)

    corr = _table(data, "correlation")
    _check_keys(corr, ["pairs"], "correlation")
    pairs = corr.get("pairs", [])
    if not isinstance(pairs, list):
        raise ProblemError("pairs = [[\"a\", \"b\", rho], ...]", table="correlation", key="pairs")
    for k, pair in enumerate(pairs):
        if not (isinstance(pair, list) and len(pair) == 3 and all(isinstance(x, str) for x in pair[:2])):
            raise ProblemError(f"pair {k + 1}: write [\"a\", \"b\", rho], got {pair!r}", table="correlation",
                               key="pairs")
        model.correlate(pair[0], pair[1], pair[2])

    for name, value in _table(data, "allocation").items():
        if not isinstance(value, dict):
            raise ProblemError("an allocation entry is a table {cost, a, b, ..., t_min, t_max}",
                               table="allocation", key=name)
        e = _entry("allocation", name, value, "cost")
        for key in ("t_min", "t_max"):
            if key not in e:
                raise ProblemError(f"missing '{key}' (the process limits of the tolerance)",
                                   table="allocation", key=name)
        model.cost(name, e.get("cost", "reciprocal"), a=e.get("a", 0.0), b=e.get("b", 1.0), k=e.get("k"),
                   m=e.get("m"), t_min=e["t_min"], t_max=e["t_max"], ratio=e.get("ratio"))

    for name, value in _table(data, "specs").items():
        if not isinstance(value, dict):
            raise ProblemError("a spec is a table {type, output or point, limit, ...}", table="specs", key=name)
        e = _entry("specs", name, value, "type")
        for key in ("type", "limit"):
            if key not in e:
                raise ProblemError(f"missing '{key}'", table="specs", key=name)
        model.spec(name, e["type"], limit=e["limit"], output=e.get("output"), point=e.get("point"),
                   sigma_level=e.get("sigma_level", 3.0), over=e.get("over"), probability=e.get("probability"))

    if "design" in data:       # last: it names parameters, inputs and outputs
        spec = _design(_table(data, "design"))
        model.check_design(spec)
        model.design_spec = spec
    if "path" in data:
        model.path_spec = _path(model, _table(data, "path"))
    return model


def _path(model, table: Mapping) -> PathSpec:
    """A :class:`PathSpec` from a problem file's ``[path]`` table (checked against the model)."""
    _check_keys(table, TABLES["path"], "path")
    force = table.get("force")
    if not isinstance(force, str):
        raise ProblemError('path needs force = "OUTPUT" (the force followed along the path)', table="path", key="force")
    if force not in model.outputs or model.outputs[force].is_vector:
        raise ProblemError(f"'{force}' is not a scalar output of the problem", table="path", key="force",
                           hint=did_you_mean(force, model.outputs))
    if model.frame is None:
        raise ProblemError("a path through a snap follows a beam frame's equilibrium ([frame]): this problem has none",
                           table="path")
    inp = table.get("input")
    if inp is not None and inp not in model.inputs:
        raise ProblemError(f"'{inp}' is not an input of the problem", table="path", key="input",
                           hint=did_you_mean(str(inp), model.inputs))
    limits = table.get("snap_force", {})
    if not isinstance(limits, dict) or set(limits) - {"lsl", "usl"}:
        raise ProblemError("snap_force is a table { lsl = ..., usl = ... } (the force's unit)", table="path",
                           key="snap_force")
    lsl, usl = (None if limits.get(k) is None else checked_number(limits[k], f"snap_force.{k}") for k in ("lsl", "usl"))
    if lsl is not None and usl is not None and not lsl < usl:
        raise ProblemError(f"snap_force: lsl {lsl:g} must be below usl {usl:g}", table="path", key="snap_force")
    return PathSpec(force, inp, lsl, usl)


def _measured(model, name, e, base: Path, columns: dict) -> tuple:
    """A parameter fitted to a column of measurements (its file relative to ``base``): declared on
    ``model``; (its file, its column's values) for the joint correlation."""
    with located("parameters", name):
        data, column = e["data"], e.get("column", name)
        if not isinstance(data, str) or not isinstance(column, str):
            raise ProblemError("data names a CSV file and column one of its columns (strings)")
        path = (base / data).resolve()
        if path not in columns:
            columns[path] = fits.read_columns(path)
        header, cells = columns[path]
        if column not in cells:
            raise ProblemError(f"{data} has no column '{column}' (its columns: {', '.join(header)})",
                               hint=did_you_mean(column, header))
        values = fits.numeric_column(cells[column], f"{data}, column {column}")
        fitted = fits.fit_cached(values, f"{data}:{column}", family=e.get("family"))
    model.parameter(name, e["nominal"], tol=e.get("tol"), unit=e.get("unit"), fit=fitted,
                    **{k: e[k] for k in ("sigma", "distribution", "shift", "tol_minus", "tol_plus", "cp", "cpk")
                       if k in e})
    return path, name, values


def _joint_correlation(model, measured) -> None:
    """Parameters fitted to columns of one file carry the data's rank correlation into the copula."""
    by_file: dict = {}
    for path, name, values in measured:
        by_file.setdefault(path, {})[name] = values
    for columns in by_file.values():
        for (a, b), rho in fits.copula_correlation(columns).items():
            if abs(rho) > 1e-12:
                model.correlate(a, b, rho)


def _expression(value, table: str, key: str):
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise ProblemError(f"expected an expression (a string), got {value!r}", table=table, key=key)
    if isinstance(value, float) and not math.isfinite(value):
        raise ProblemError(f"expected a finite number, got {value}", table=table, key=key)


def _design(table: Mapping) -> DesignSpec:
    """A :class:`DesignSpec` from a problem file's ``[design]`` table (checked)."""
    allowed = ("variables", "objective", "point", "over", "sigma_level", "within", "at", "margin")
    for key in table:
        if key not in allowed:
            raise ProblemError(f"unknown key '{key}' (allowed: {', '.join(allowed)})", table="design", key=key)
    variables = table.get("variables")
    if not isinstance(variables, Mapping) or not variables:
        raise ProblemError("design needs variables = { name = [lo, hi], ... }", table="design", key="variables")
    out = {}
    for name, b in variables.items():
        if not (isinstance(b, Sequence) and not isinstance(b, str) and len(b) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in b)
                and b[0] < b[1]):
            raise ProblemError(f"write [lo, hi], lo < hi, got {b!r}", table="design", key=f"variables.{name}")
        out[name] = (float(b[0]), float(b[1]))
    at = table.get("at", [])
    if not isinstance(at, Sequence) or isinstance(at, str):
        raise ProblemError("at = [input values, ...]", table="design", key="at")
    with located("design", "at"):
        at = tuple(checked_number(v, "each of at") for v in at)
    within = table.get("within")
    if within is not None:
        with located("design", "within"):
            within = checked_number(within, "within", positive=True)
        if not at:
            raise ProblemError("within needs the positions it holds at: at = [...]", table="design", key="at")
    with located("design", "sigma_level"):
        sigma_level = checked_number(table.get("sigma_level", 3.0), "sigma_level", positive=True)
    with located("design", "margin"):
        margin = checked_number(table.get("margin", 0.25), "margin")
        if not 0 <= margin < 1:
            raise ProblemError(f"margin is the fraction of today's det(dh/dU) kept at every position, "
                               f"0 <= margin < 1, got {margin:g}")
    return DesignSpec(out, str(table.get("objective", "max_normal_error")), table.get("point"), table.get("over"),
                      sigma_level, within, at, margin)


def problem_text(tables: Mapping) -> str:
    """Tables (a parsed problem) written back as a problem file, TOML in the order of
    docs/problem-format.md: what ``mechtol loops --write`` and ``mechtol import`` write."""
    order = ("problem", "joints", "links", "parameters", "correlation", "process", "inputs", "unknowns", "derived",
             "loop",
             "equations",
             "outputs", "clearances", "features", "model_form", "allocation", "specs", "design")
    lines = []
    for key in order + tuple(k for k in tables if k not in order):
        value = tables.get(key)
        if not value:
            continue
        if key == "loop":
            for lp in value:
                lines += ["[[loop]]", *(f"{k} = {_toml(v)}" for k, v in lp.items()), ""]
            continue
        lines.append(f"[{key}]")
        for k, v in value.items():
            lines.append(f"{_key(k)} = {_toml(v)}")
        lines.append("")
    return "\n".join(lines)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _toml(k)


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_toml(x)}" for k, x in v.items()) + " }"
    return "[" + ", ".join(_toml(x) for x in v) + "]"
