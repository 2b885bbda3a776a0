"""Writing files so that a reader never sees a half-written one."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd


def _file_mode() -> int:
    """The mode a file created now gets (0666 less the umask), as ``open`` would give it."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


@contextmanager
def _replacing(path: Path) -> Iterator[Path]:
    """A temporary file of a name of its own beside ``path``, renamed onto it when the block succeeds.

    Two writers of the same file (an orphaned job beside a new one) each have
    their own temporary file, so neither removes or renames the other's; the
    last rename wins, and a reader sees one whole file. When the block fails
    (a full disk: ``OSError``) the temporary file is removed and ``path`` is
    left as it was.
    """
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    tmp.chmod(_FILE_MODE)  # mkstemp's 0600 would hide results from the user's group
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    with _replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_csv(path: str | Path, table: pd.DataFrame) -> None:
    """Write a table as CSV atomically, floats to 10 significant digits."""
    write_text(path, table.to_csv(index=False, float_format="%.10g"))


def copy(source: str | Path, path: str | Path) -> None:
    """Copy ``source``'s content to ``path``, replacing it: a temporary file beside ``path``, then renamed.

    A reader sees the old file or the whole new one. The copy gets its own
    modification time (not the source's), as a file just written does.
    """
    path = Path(path)
    with _replacing(path) as tmp:
        shutil.copyfile(source, tmp)


def sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex), read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_json(path: str | Path, record: Any) -> None:
    """Write a JSON record atomically (indented, NaN written as null)."""
    write_text(path, json.dumps(_clean(record), indent=2) + "\n")


def _clean(x: Any) -> Any:
    if isinstance(x, float) and x != x:
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x
