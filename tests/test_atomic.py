"""Atomic writes: concurrent writers of one file, and a full disk, leave one whole file and no temporary."""

from __future__ import annotations

import errno
import os
import stat
import threading
from pathlib import Path

import pandas as pd
import pytest

from shearcell import atomic


def test_two_writers_of_one_file_never_collide(tmp_path):
    """Each writer has a temporary file of its own: no FileNotFoundError, no torn file, no leftover."""
    path, errors, seen = tmp_path / "status.csv", [], set()

    def write(k: int) -> None:
        for _ in range(200):
            try:
                atomic.write_text(path, f"{k}\n" * 2000)
                seen.add(frozenset(path.read_text(encoding="utf-8").splitlines()))
            except Exception as exc:  # noqa: BLE001 (any failure is the defect)
                errors.append(exc)

    threads = [threading.Thread(target=write, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert all(len(lines) == 1 for lines in seen)  # every read saw one writer's whole file
    assert os.listdir(tmp_path) == ["status.csv"]


def test_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "summary.csv"
    atomic.write_csv(path, pd.DataFrame({"a": [1.0]}))
    before = path.read_bytes()

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError) as info:
        atomic.write_csv(path, pd.DataFrame({"a": [2.0]}))
    assert info.value.errno == errno.ENOSPC
    assert path.read_bytes() == before and os.listdir(tmp_path) == ["summary.csv"]


def test_written_files_get_the_usual_mode_and_utf8(tmp_path):
    path = tmp_path / "x.json"
    atomic.write_json(path, {"σ_T": "± 1"})
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    assert "σ_T" in path.read_bytes().decode("utf-8") or "\\u03c3" in path.read_text(encoding="utf-8")
