"""What several test modules share that is neither a fixture nor a reference (tests/references.py):
the browser the page tests drive, and the package's import graph. Test modules import this, never
each other."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

import mechtol

#: the package's source as installed, read as text (its import graph)
SRC = Path(mechtol.__file__).resolve().parent

#: the names a Chromium goes by; .ci/run installs Debian's `chromium` where it can (README, Tests)
BROWSERS = ("chromium", "chromium-browser", "google-chrome")
#: headless, offline: no sandbox (CI runs as root), no GPU, and none of the background connections a
#: closed network refuses; a fresh profile each run
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync")


def browser(without: str) -> str:
    """The path of a Chromium, or the test skipped, saying what is checked ``without`` it."""
    found = next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
    if found is None:
        pytest.skip("no Chromium here (chromium, chromium-browser or google-chrome; .ci/run installs Debian's "
                    f"chromium as root): {without}")
    return found


def import_graph():
    """module -> the package modules it imports (module level and inside functions alike).

    ``from . import thesis`` is an edge to the submodule ``thesis``; ``from . import Target``
    (a name the package's __init__ defines) an edge to the package itself.
    """
    mods = {}
    for f in SRC.rglob("*.py"):
        parts = f.relative_to(SRC.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    graph = {m: set() for m in mods}
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(f.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rsplit(".", 1)[0] if "." in t else ""
                if t and t != m:
                    graph[m].add(t)
    return graph, mods
