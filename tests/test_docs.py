"""The examples run: docstrings (numpydoc examples double as tests), the README's script; the docs keep up."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import mechtol
from support import import_graph

MODULES = sorted(m.name for m in pkgutil.walk_packages(mechtol.__path__, "mechtol.")
                 if not m.name.endswith("__main__"))
#: the modules with a runnable ``>>>`` example: only these are counted, so a module without one is
#: not a test that passes for nothing (test_how_many_modules_have_examples says how many have one)
WITH_EXAMPLES = [name for name in MODULES
                 if any(not example.options.get(doctest.SKIP)
                        for test in doctest.DocTestFinder().find(importlib.import_module(name))
                        for example in test.examples)]


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


#: the modules without a runnable example: packages, the command line and the reproductions (run by
#: their own tests), and the analyses whose examples would take seconds; the list is exact, so an
#: example deleted (or turned into +SKIP) fails here, and one added asks for its module's line to go
WITHOUT_EXAMPLES = {
    "mechtol._version",
    "mechtol.analysis",
    "mechtol.analysis.capability",
    "mechtol.analysis.design",
    "mechtol.analysis.sobol",
    "mechtol.analysis.specs",
    "mechtol.cli",
    "mechtol.cli._common",
    "mechtol.cli.allocate",
    "mechtol.cli.analyze",
    "mechtol.cli.design",
    "mechtol.cli.fit",
    "mechtol.cli.imports",
    "mechtol.cli.loops",
    "mechtol.cli.report",
    "mechtol.cli.reproduce",
    "mechtol.cli.sensitivity",
    "mechtol.cli.solve",
    "mechtol.cli.sweep",
    "mechtol.compliant",
    "mechtol.model",
    "mechtol.present",
    "mechtol.present.files",
    "mechtol.present.page",
    "mechtol.present.plots",
    "mechtol.present.records",
    "mechtol.reproduce.chapter3",
    "mechtol.reproduce.chapter4",
    "mechtol.reproduce.chapter5",
    "mechtol.reproduce.clearance",
    "mechtol.reproduce.compliance",
    "mechtol.reproduce.cycle",
    "mechtol.reproduce.handout",
    "mechtol.reproduce.measured",
    "mechtol.reproduce.motion",
    "mechtol.reproduce.sensitivity",
    "mechtol.reproduce.spatial",
    "mechtol.reproduce.studies",
    "mechtol.reproduce.synthesis",
    "mechtol.reproduce.target",
    "mechtol.reproduce.thesis",
    "mechtol.solver",
    "mechtol.solver.dask_backend",
    "mechtol.solver.kernels",
    "mechtol.solver_options",
}


def test_how_many_modules_have_examples():
    without = set(MODULES) - set(WITH_EXAMPLES)
    assert without == WITHOUT_EXAMPLES, (sorted(without - WITHOUT_EXAMPLES), sorted(WITHOUT_EXAMPLES - without))
    assert len(WITH_EXAMPLES) >= 44


ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs(monkeypatch):
    # the README's example is a script a user copies: it must run as printed
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert "import mechtol" in block and "from mechtol." not in block   # the analyses come from mechtol
    monkeypatch.chdir(ROOT)
    namespace = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["sol"].at == {"theta6": 120.0}


def _architecture():
    """docs/architecture.md as [(unit, [module, ...]), ...] in its order: the foundations' loose
    modules each a unit of their own, then each folder (``model``, ...) with its modules in order."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    units = []
    for section in re.split(r"^## ", text, flags=re.M)[1:]:
        heading = section.splitlines()[0]
        rows = re.findall(r"^\| `([\w/]+(?:\.py)?)` \|", section, re.M)
        folder = re.match(r"`(\w+)/`", heading)
        if heading.startswith("Foundations"):
            units += [(row.removesuffix(".py"), [row.removesuffix(".py")]) for row in rows]
        elif rows and all(row.endswith("/") for row in rows):       # folders named as a whole
            units += [(row.removesuffix("/"), []) for row in rows]
        elif folder:
            units.append((folder.group(1), [row.removesuffix(".py") for row in rows]))
    return units


def _unit(module):
    """The unit of a dotted module path: its folder below mechtol, or the loose module's name."""
    return module.split(".")[1] if module.count(".") else None


def test_architecture_names_every_module():
    units = dict(_architecture())
    package = Path(mechtol.__file__).resolve().parent
    missing = []
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package).with_suffix("").parts
        if parts[-1] in ("__init__", "__main__"):
            continue
        if not (path.parent / "__init__.py").exists():    # data shipped inside (problems/data)
            continue
        unit, name = parts[0], parts[-1]
        if unit not in units or (units[unit] and name not in units[unit]):
            missing.append("/".join(parts) + ".py")
    assert not missing, f"docs/architecture.md does not say where {', '.join(missing)} stand"


def test_architecture_gives_the_folders_in_import_order():
    # docs/architecture.md: a module imports only its own folder, the folders listed above its own
    # and the foundations; within a folder, only the modules listed above it

    units = _architecture()
    rank = {unit: k for k, (unit, _) in enumerate(units)}
    within = {unit: {m: k for k, m in enumerate(ms)} for unit, ms in units}
    assert [u for u, _ in units][-7:] == ["model", "compliant", "solver", "analysis", "present", "reproduce", "cli"]
    graph, _ = import_graph()
    wrong = []
    for module, targets in graph.items():
        here = _unit(module)
        if here is None or module == "mechtol.__main__":      # the package's face hands everything on
            continue
        for target in targets:
            there = _unit(target)
            if there is None:
                wrong.append(f"{module} imports the package's face")
            elif there != here and rank[there] > rank[here]:
                wrong.append(f"{module} imports {target}, from a folder listed below its own")
            elif there == here and within[here] and module.count(".") == 2 and target.count(".") == 2 \
                    and within[here].get(target.split(".")[2], -1) > within[here].get(module.split(".")[2], -1):
                wrong.append(f"{module} imports {target}, listed below it in its folder")
    assert not wrong, "; ".join(wrong)


def test_at_most_four_modules_lie_loose():
    # the foundations every folder uses; everything else is in a folder of its layer
    package = Path(mechtol.__file__).resolve().parent
    loose = sorted(p.name for p in package.glob("*.py") if p.name not in ("__init__.py", "__main__.py"))
    assert len(loose) <= 4, loose


def test_the_tests_mirror_the_folders():
    # a change to a folder of the package has its tests beside it in the tree: tests/model/, tests/solver/ ...
    package = Path(mechtol.__file__).resolve().parent
    folders = {p.name for p in package.iterdir() if (p / "__init__.py").is_file()}
    tests = Path(__file__).resolve().parent
    kept = {p.name for p in tests.iterdir() if p.is_dir() and any(p.glob("test_*.py"))}
    assert kept == folders, (sorted(kept - folders), sorted(folders - kept))


def _sections(doc: str) -> set:
    """The numpydoc section headings of a docstring (a title underlined by dashes)."""
    return set(re.findall(r"^(\w[\w ]*)\n-{3,}$", doc, re.M))


def _exported():
    import inspect
    return [(name, getattr(mechtol, name)) for name in mechtol.__all__
            if inspect.isclass(getattr(mechtol, name)) or inspect.isfunction(getattr(mechtol, name))]


@pytest.mark.parametrize("name,obj", _exported(), ids=[n for n, _ in _exported()])
def test_every_export_has_numpydoc_sections(name, obj):
    # issue 32: each name mechtol exports documents its parameters (a class: its constructor's or
    # its fields), a function what it returns, and each has an example that runs (not +SKIP)
    import inspect
    doc = inspect.getdoc(obj) or ""
    sections = _sections(doc)
    missing = [s for s in ("Parameters", "Examples") if s not in sections]
    if inspect.isfunction(obj) and "Returns" not in sections:
        missing.append("Returns")
    assert not missing, f"mechtol.{name}'s docstring lacks {', '.join(missing)}"
    examples = [e for t in doctest.DocTestFinder(recurse=False).find(obj, name) for e in t.examples]
    assert any(not e.options.get(doctest.SKIP) for e in examples), f"mechtol.{name} has no runnable example"
    # and the sections say what the signature has: numpydoc's own validator, its errors of content
    # (a parameter not documented, one documented that does not exist or out of order, one without a type
    # or a description, a function's missing Returns, no summary); its style notes (a full stop, See
    # Also) are not asked for
    from numpydoc.validate import validate

    # (issue 42: PR01-PR04, PR06, PR07, RT01 and GL08: every parameter there, in order, typed, described)
    content = {"PR01", "PR02", "PR03", "PR04", "PR06", "PR07", "PR10", "RT01", "GL08", "SS01"}
    errors = [f"{code}: {text}" for code, text in validate(f"mechtol.{name}")["errors"] if code in content]
    assert not errors, f"mechtol.{name}: " + "; ".join(errors)


def test_one_command_convention_on_the_site():
    # issue 42: the site writes `mechtol ...` for an active environment, said once on getting started (which
    # alone names .venv/bin/mechtol: the install line and the convention); a page that mixes the two, or
    # a command that would be "mechtol: command not found" without the activation, breaks it
    pages = [p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts and "generated" not in p.parts]
    mixed = [str(p.relative_to(ROOT)) for p in pages
             if ".venv/bin/mechtol" in p.read_text() and p.name != "getting-started.md"]
    assert not mixed, mixed
    start = (ROOT / "docs" / "getting-started.md").read_text()
    assert ". .venv/bin/activate" in start and "Every page of this site writes" in start


#: the guides that are reference pages (tables of problems, of the matrix, of benchmarks), not studies
def test_every_guide_is_an_executed_worked_study():
    # issue 42: each guide runs when the site is built (MyST-NB), with code whose output is on the page, at
    # least one figure drawn then, and links into the API reference
    missing = []
    for page in sorted((ROOT / "docs" / "guides").glob("*.md")):
        text = page.read_text()
        checks = {"executed": text.startswith("---\nfile_format: mystnb"),
                  "code": "```{code-cell} ipython3" in text,
                  "figure": re.search(r"^\s*(display\()?figure\(|plt\.show\(\)", text, re.M) is not None,
                  "API links": re.search(r"\{(func|class|mod|meth)\}`mechtol\.", text) is not None}
        missing += [f"{page.name}: no {what}" for what, ok in checks.items() if not ok]
    assert not missing, missing
