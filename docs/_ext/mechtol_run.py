"""What the site's executed pages run their commands with (issue 42): the page's cells call ``sh`` and
``figure``, and what they print and draw is what the page shows.

An executed page (MyST-NB) starts with a hidden cell::

    import sys; sys.path.insert(0, "<docs>/_ext")
    from mechtol_run import sh, figure, workdir
    workdir()

``workdir()`` moves the kernel into a fresh folder with ``problems/`` linked in, as a user's clone
of the repository has it, so commands run as the page writes them (``mechtol solve
problems/fourbar_fig41.toml ...``) and what they write (``band.png``, ``report/``) stays out of the
sources. ``sh("mechtol ...")`` prints the command after a ``$ `` prompt and then its output, run
through the interpreter that builds the site (``sys.executable -m mechtol``: nothing needs to be on
PATH or activated); a command that fails raises, and the build with it.
"""

import atexit
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def workdir() -> Path:
    """A fresh working folder with ``problems/`` linked in; the kernel moves there."""
    here = Path(tempfile.mkdtemp(prefix="mechtol-docs-"))
    (here / "problems").symlink_to(ROOT / "problems", target_is_directory=True)
    os.chdir(here)
    atexit.register(shutil.rmtree, here, ignore_errors=True)   # gone with the page's kernel
    return here


def sh(command: str, *, show: int | tuple[int, int] | None = None, status: int = 0) -> None:
    """Print ``$ command`` and run it (``mechtol ...`` through this interpreter); its output follows.
    ``show``: print only the first ``show`` lines of the output, or (first, last) of them, and say how
    many were left out. ``status``: the exit status the page expects (2 for a refusal it shows); any
    other fails the build."""
    argv = shlex.split(command)
    if argv[0] != "mechtol":
        raise ValueError(f"the pages run mechtol's commands only, not {argv[0]!r}")
    env = {**os.environ, "COLUMNS": "100"}
    run = subprocess.run([sys.executable, "-m", "mechtol", *argv[1:]], capture_output=True, text=True, env=env)
    print(f"$ {command}")
    lines = (run.stdout + run.stderr).rstrip("\n").splitlines()
    head, tail = (show, 0) if isinstance(show, int) else (show or (None, 0))
    if head is not None and len(lines) > head + tail:
        cut = len(lines) - head - tail
        lines = lines[:head] + [f"... ({cut} more lines)"] + (lines[-tail:] if tail else [])
    print("\n".join(lines))
    if run.returncode != status:
        raise RuntimeError(f"{command!r} exited with status {run.returncode}, not {status}")
    if status:
        print(f"(exit status {status})")


def figure(path: str, width: int = 720):
    """The figure a command drew, for the page (an IPython image)."""
    from IPython.display import Image
    return Image(filename=str(Path(path).resolve()), width=width)
