"""Restart and resume: a killed run goes on from its latest restart file.

While a run goes, the engine writes its dumps to ``*.part`` files, its log to
``log.lammps.part<step>`` (one per segment) and a restart file
``restart.<step>.bin`` every 10 % of the run. None of these is a declared
Snakemake output, so a killed job leaves them in place. When the job runs
again with the same deck, the runner truncates the partial dumps to the frames
before the newest restart and resumes from it; when it ends well the parts are
renamed to their final names, the log segments joined into ``log.lammps`` and
the restart files removed. The ring-torque table (``ring_torque.dat``, which
LIGGGHTS's fix ave/time cannot append to) goes to a separate file in a resumed
segment, ``ring_torque.dat.resumed.part``, joined to the first at the next
resume or at the end. A different deck (any parameter changed) discards the
old parts and starts over.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from . import atomic, layout

#: The dumps the engine writes as parts (names from :mod:`shearcell.layout`).
DUMPS = layout.DUMPS
PART = ".part"
#: Ring torques, one row per snapshot interval (fix ave/time).
TORQUE_FILE = layout.TORQUE
#: Suffix (before PART) of the torque file a resumed segment writes.
RESUMED = ".resumed"
DIGEST_FILE = "restart.deck.sha256"
_RESTART = re.compile(r"^restart\.(\d+)\.bin$")
_SEGMENT = re.compile(rf"^{re.escape(layout.ENGINE_LOG)}\.part(\d+)$")


def deck_digest(run_dir: Path, deck: str) -> str:
    """SHA-256 of the deck and its data file: what a restart file belongs to."""
    h = hashlib.sha256()
    for name in (deck, layout.DATA):
        path = Path(run_dir) / name
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()


def restart_files(run_dir: Path) -> list[tuple[int, Path]]:
    """Restart files of a run directory, newest (highest step) first."""
    found = [(int(m.group(1)), p) for p in Path(run_dir).iterdir() if (m := _RESTART.match(p.name))]
    return sorted(found, reverse=True)


def _segments(run_dir: Path) -> list[tuple[int, Path]]:
    return sorted((int(m.group(1)), p) for p in Path(run_dir).iterdir() if (m := _SEGMENT.match(p.name)))


def clear(run_dir: Path) -> None:
    """Remove the parts, log segments and restart files of an earlier attempt."""
    run_dir = Path(run_dir)
    for _, p in restart_files(run_dir) + _segments(run_dir):
        p.unlink()
    for name in DUMPS + (TORQUE_FILE, TORQUE_FILE + RESUMED):
        (run_dir / (name + PART)).unlink(missing_ok=True)
    (run_dir / DIGEST_FILE).unlink(missing_ok=True)


def candidates(run_dir: Path, deck: str) -> list[tuple[int, Path]]:
    """Restart files a run may resume from (newest first); [] means start over.

    A run directory whose restart files belong to another deck is cleared.
    """
    run_dir = Path(run_dir)
    digest = deck_digest(run_dir, deck)
    stamp = run_dir / DIGEST_FILE
    if stamp.exists() and stamp.read_text().strip() == digest:
        found = restart_files(run_dir)
        if found:
            return found
    clear(run_dir)
    atomic.write_text(stamp, digest + "\n")
    return []


def truncate_dump(path: Path, step: int) -> None:
    """Keep the frames of a dump with a time step below ``step`` (the engine writes it again)."""
    path = Path(path)
    if not path.exists():
        return
    chunks = path.read_text().split("ITEM: TIMESTEP\n")
    keep = [c for c in chunks[1:] if c.split("\n", 1)[0].strip().isdigit() and int(c.split("\n", 1)[0]) < step]
    atomic.write_text(path, "".join("ITEM: TIMESTEP\n" + c for c in keep))


def _join_torques(run_dir: Path) -> None:
    """Append the rows of a resumed segment's torque file to the run's, and remove it."""
    resumed = run_dir / (TORQUE_FILE + RESUMED + PART)
    if not resumed.exists():
        return
    part = run_dir / (TORQUE_FILE + PART)
    rows = [line for line in resumed.read_text().splitlines(keepends=True) if not line.startswith("#")]
    atomic.write_text(part, (part.read_text() if part.exists() else "") + "".join(rows))
    resumed.unlink()


def truncate_table(path: Path, step: int) -> None:
    """Keep the comment lines of a fix ave/time table and its rows up to ``step``.

    A row at step s averages the steps before it, which the restart file of step
    s has seen; the resumed run writes the next row at s + n_sample.
    """
    path = Path(path)
    if not path.exists():
        return
    keep = [line for line in path.read_text().splitlines(keepends=True)
            if line.startswith("#") or (line.split() and line.split()[0].isdigit() and int(line.split()[0]) <= step)]
    atomic.write_text(path, "".join(keep))


def prepare_resume(run_dir: Path, step: int) -> None:
    """Cut the partial dumps, the torque table and log segments back to ``step`` before resuming from it."""
    run_dir = Path(run_dir)
    for name in DUMPS:
        truncate_dump(run_dir / (name + PART), step)
    _join_torques(run_dir)
    truncate_table(run_dir / (TORQUE_FILE + PART), step)
    for start, p in _segments(run_dir):
        if start >= step:
            p.unlink()


def finish(run_dir: Path) -> None:
    """Rename the parts to their final names, join the log segments, drop the restart files."""
    run_dir = Path(run_dir)
    _join_torques(run_dir)
    for name in DUMPS + (TORQUE_FILE,):
        part = run_dir / (name + PART)
        if part.exists():
            part.replace(run_dir / name)
    segments = _segments(run_dir)
    if segments:
        atomic.write_text(run_dir / layout.ENGINE_LOG, "".join(p.read_text() for _, p in segments))
        for _, p in segments:
            p.unlink()
    for _, p in restart_files(run_dir):
        p.unlink()
    (run_dir / DIGEST_FILE).unlink(missing_ok=True)
