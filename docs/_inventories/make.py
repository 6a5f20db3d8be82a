"""Write the intersphinx inventories the site links Python, NumPy, SciPy and matplotlib with, offline.

The projects publish their inventories (``objects.inv``) on their sites; the build must not fetch
them. These list the names mechtol's pages use, each with its address on the project's site (checked
by hand against the live pages when a name is added), in Sphinx's inventory format, version 2.
Run ``python docs/_inventories/make.py`` after adding a name; the .inv files are committed.
"""

import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: project -> (version, [(name, domain:role, uri relative to the site's root, display name or "-")])
ENTRIES = {
    "python": ("3", [
        ("None", "py:data", "library/constants.html#None", "-"),
        ("True", "py:data", "library/constants.html#True", "-"),
        ("False", "py:data", "library/constants.html#False", "-"),
        ("object", "py:class", "library/functions.html#object", "-"),
        ("float", "py:class", "library/functions.html#float", "-"),
        ("int", "py:class", "library/functions.html#int", "-"),
        ("bool", "py:class", "library/functions.html#bool", "-"),
        ("str", "py:class", "library/stdtypes.html#str", "-"),
        ("list", "py:class", "library/stdtypes.html#list", "-"),
        ("tuple", "py:class", "library/stdtypes.html#tuple", "-"),
        ("dict", "py:class", "library/stdtypes.html#dict", "-"),
        ("set", "py:class", "library/stdtypes.html#set", "-"),
        ("callable", "py:function", "library/functions.html#callable", "-"),
        ("Exception", "py:exception", "library/exceptions.html#Exception", "-"),
        ("ValueError", "py:exception", "library/exceptions.html#ValueError", "-"),
        ("RuntimeError", "py:exception", "library/exceptions.html#RuntimeError", "-"),
        ("OSError", "py:exception", "library/exceptions.html#OSError", "-"),
        ("KeyboardInterrupt", "py:exception", "library/exceptions.html#KeyboardInterrupt", "-"),
        ("pathlib.Path", "py:class", "library/pathlib.html#pathlib.Path", "-"),
        ("collections.abc.Mapping", "py:class", "library/collections.abc.html#collections.abc.Mapping", "-"),
        ("collections.abc.Sequence", "py:class", "library/collections.abc.html#collections.abc.Sequence", "-"),
        ("collections.namedtuple", "py:function", "library/collections.html#collections.namedtuple", "-"),
        ("contextlib.contextmanager", "py:function", "library/contextlib.html#contextlib.contextmanager", "-"),
        ("typing.NamedTuple", "py:class", "library/typing.html#typing.NamedTuple", "-"),
        ("ast", "py:module", "library/ast.html#module-ast", "-"),
        ("iterable", "std:term", "glossary.html#term-iterable", "-"),
        ("sequence", "std:term", "glossary.html#term-sequence", "-"),
        ("generator", "std:term", "glossary.html#term-generator", "-"),
        ("bltin-boolean-values", "std:label", "library/stdtypes.html#bltin-boolean-values", "Boolean Values"),
    ]),
    "numpy": ("2", [
        ("numpy", "py:module", "reference/index.html#module-numpy", "-"),
        ("numpy.ndarray", "py:class", "reference/generated/numpy.ndarray.html#numpy.ndarray", "-"),
        ("numpy.inf", "py:data", "reference/constants.html#numpy.inf", "-"),
        ("numpy.nan", "py:data", "reference/constants.html#numpy.nan", "-"),
        ("numpy.random.Generator", "py:class", "reference/random/generator.html#numpy.random.Generator", "-"),
        ("numpy.random.RandomState", "py:class", "reference/random/legacy.html#numpy.random.RandomState", "-"),
        ("numpy.random.SeedSequence", "py:class", "reference/random/bit_generators/generated/numpy.random.SeedSequence.html#numpy.random.SeedSequence", "-"),
        ("array_like", "std:term", "glossary.html#term-array_like", "-"),
        ("arrays.scalars", "std:label", "reference/arrays.scalars.html#arrays-scalars", "Scalars"),
    ]),
    "scipy": ("1", [
        ("scipy.stats.qmc", "py:module", "reference/stats.qmc.html#module-scipy.stats.qmc", "-"),
    ]),
    "matplotlib": ("3", [
        ("matplotlib.figure.Figure", "py:class", "api/_as_gen/matplotlib.figure.Figure.html#matplotlib.figure.Figure", "-"),
        ("matplotlib.axes.Axes", "py:class", "api/_as_gen/matplotlib.axes.Axes.html#matplotlib.axes.Axes", "-"),
    ]),
}


def write(project: str, version: str, entries) -> bytes:
    head = (f"# Sphinx inventory version 2\n# Project: {project}\n# Version: {version}\n"
            "# The remainder of this file is compressed using zlib.\n").encode()
    body = "".join(f"{name} {role} 1 {uri} {shown}\n" for name, role, uri, shown in sorted(entries)).encode()
    return head + zlib.compress(body, 9)


if __name__ == "__main__":
    for project, (version, entries) in ENTRIES.items():
        (HERE / f"{project}.inv").write_bytes(write(project, version, entries))
