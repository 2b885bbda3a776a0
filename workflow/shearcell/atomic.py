"""Writing files so that a reader never sees a half-written one."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import pandas as pd


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_csv(path: str | Path, table: pd.DataFrame) -> None:
    """Write a table as CSV atomically, floats to 10 significant digits."""
    write_text(path, table.to_csv(index=False, float_format="%.10g"))


def copy(source: str | Path, path: str | Path) -> None:
    """Copy ``source``'s content to ``path``, replacing it: a temporary file beside ``path``, then renamed.

    A reader sees the old file or the whole new one. The copy gets its own
    modification time (not the source's), as a file just written does.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    shutil.copyfile(source, tmp)
    os.replace(tmp, path)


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
