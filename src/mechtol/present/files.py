"""Writing results atomically: a temporary file in the same folder, then a rename.

An interrupted run leaves each file either complete or absent, never half
written; two runs writing different files into one folder do not collide.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from ..errors import OutputError

__all__ = ["write_text", "write_json", "save_figure"]


def _atomic(path: Path, write) -> Path:
    path = Path(path)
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
