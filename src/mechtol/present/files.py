"""Writing results atomically: a temporary file in the same folder, then a rename.

An interrupted run leaves each file either complete or absent, never half
written; two runs writing different files into one folder do not collide. A
result of several files (a report, a reproduction's folder) is written into a
staging folder beside it and moved in only when all of it is there
(:func:`staged`): a run that fails or is interrupted leaves the previous
complete result, or none, never a summary without its page.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import OutputError

__all__ = ["write_text", "write_json", "save_figure", "staged"]


@contextlib.contextmanager
def staged(folder):
    """A staging folder (yielded) whose files are moved into ``folder`` when the block ends without an
    error, each by an atomic rename; on an error or an interrupt it is removed and ``folder`` is left as
    it was. Only the files written go in: the folder's other files stay."""
    folder = Path(folder)
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.", suffix=".partial"))
    except OSError as err:
        raise OutputError(f"cannot write into {folder.parent}: {err.strerror or err}") from None
    try:
        yield staging
        written = sorted(p for p in staging.rglob("*") if p.is_file() and not p.name.endswith(".tmp"))
        try:
            folder.mkdir(parents=True, exist_ok=True)
            for path in written:
                target = folder / path.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(path, target)
        except OSError as err:
            raise OutputError(f"cannot write into {folder}: {err.strerror or err}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _atomic(path: Path, write) -> Path:
    path = Path(path)
    if path.exists() and not path.is_file():
        if path.is_dir():
            raise OutputError(f"cannot write {path}: it is a folder")
        # a device or a pipe (/dev/null, /dev/stdout): written into, never replaced by a file
        try:
            with open(path, "wb") as fh:
                write(fh)
        except OSError as err:
            raise OutputError(f"cannot write {path}: {err.strerror or err}") from None
        return path
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException as err:          # an interrupt too: no temporary file is left behind
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise OutputError(f"cannot write {path}: {err.strerror or err}") from None
        raise
    return path


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return _atomic(path, lambda fh: fh.write(text.encode("utf-8")))


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON; NaN and infinity are refused (they are not JSON)."""
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    return write_text(path, text)


def save_figure(fig, path, dpi: int = 150) -> Path:
    """Save a matplotlib figure as PNG atomically."""
    return _atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi, bbox_inches="tight"))
