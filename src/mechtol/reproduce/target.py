"""A reproduction target: the numbers it computes and the files it writes.

A :class:`Target` computes a result (a dict of numbers; keys starting with ``_``
hold arrays for its figures only) and writes ``DIR/TARGET/``: ``summary.json``
(the result without the ``_`` keys), its figures as PNG and a ``README.md`` that
sets the numbers beside the thesis' own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import MechtolError
from ..model.problem import load
from ..present.files import save_figure, staged, write_json, write_text

__all__ = ["Target", "drawing", "public", "problem_file", "load_problem"]

_HERE = Path(__file__).resolve().parent


def _no_figures(result: dict) -> dict:
    return {}


@dataclass(frozen=True)
class Target:
    """A reproduction.

    ``compute()`` returns the result; ``figures(result)`` the figures drawn from it,
    {file name: matplotlib figure}; ``readme(result, pngs)`` the README text, ``pngs``
    the figures' file names in order.
    """

    name: str
    title: str
    compute: Callable[[], dict]
    readme: Callable[[dict, list[str]], str]
    figures: Callable[[dict], dict] = _no_figures

    def write(self, result: dict, folder) -> list[Path]:
        """Write ``summary.json``, the figures and ``README.md`` into ``folder``; return the files.

        All of them or none: they are drawn into a staging folder and moved in together
        (:func:`mechtol.present.files.staged`), so an interrupted or failed run leaves no summary
        without its README."""
        folder = Path(folder)
        with staged(folder) as stage:
            names = [write_json(stage / "summary.json", public(result)).name]
            pngs = []
            for png, figure in self.figures(result).items():
                names.append(save_figure(figure, stage / png).name)
                pngs.append(png)
            names.append(write_text(stage / "README.md", self.readme(result, pngs)).name)
        return [folder / name for name in names]


def drawing(stem: str, draw: Callable[[dict], object]) -> Callable[[dict], dict]:
    """The ``figures`` of a target with one figure, ``STEM.png``, drawn by ``draw(result)``."""
    return lambda result: {f"{stem}.png": draw(result)}


def public(result):
    """The summary of a result: every key but those starting with ``_`` (arrays kept for a figure),
    in nested dicts and lists too."""
    if isinstance(result, dict):
        return {k: public(v) for k, v in result.items() if not (isinstance(k, str) and k.startswith("_"))}
    if isinstance(result, list):
        return [public(v) for v in result]
    return result


def problem_file(name: str) -> Path:
    """The path of one of the project's problem files (installed copy or source tree)."""
    for folder in (_HERE.parent / "problems", _HERE.parents[2] / "problems"):
        path = folder / name
        if path.is_file():
            return path
    raise MechtolError(f"the bundled problem file {name} is missing from this installation")


def load_problem(name: str):
    """One of the project's problem files, loaded."""
    return load(problem_file(name))
