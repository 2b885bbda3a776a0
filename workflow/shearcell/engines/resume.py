"""Restart and resume: a killed run goes on from its latest restart file.

While a run goes, the engine writes its dumps to ``*.part`` files, its log to
``<log>.part<step>`` (one per segment; ``<log>`` is the engine's, ``log.lammps`` or
``log.liggghts``) and a restart file
``restart.<step>.bin.part`` every 10 % of the run. None of these is a declared
Snakemake output, so a killed job leaves them in place. A restart file gets its
final name, ``restart.<step>.bin``, once it is known whole: when the engine that
wrote it has exited normally, or, after a kill, when the parts show the engine
wrote on past its step (:func:`written_after`); one that a kill may have cut is
removed, never read (LIGGGHTS 3.8 reading a cut restart file can hang, print a
warning without end, or run on from garbage: docs/engines.md). When the job runs
again with the same deck, the runner resumes from the newest restart file whose
step the partial files reach (:func:`usable`: complete, contiguous frames at
exactly the planned snapshot steps before it, and the torque rows up to it),
cuts the partial dumps to those frames and resumes; a restart the parts do not
reach is passed over for an older one, and with none the run starts over. A
run that has ended must hold every planned frame and row (:func:`missing`)
before the parts are renamed to their final names, the log segments joined
into the engine's log and the restart files removed. The sampled tables
(:data:`TABLES`: ``ring_torque.dat``, which LIGGGHTS's fix ave/time cannot
append to, the chunk tables, and LIGGGHTS's dump of per-particle interval
means, whose resumed first frame holds nothing yet) go to separate files in a
resumed segment, ``<table>.resumed.part``, joined to the first at the next
resume or at the end, each step kept from the first file that holds it. A different deck (any parameter changed) discards the
old parts and starts over.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from .. import atomic, layout
from .dumps import FRAME_START, complete_frames, frame_rows, frame_starts_at
from .readers import complete_blocks, complete_rows

PART = ".part"
#: Suffix (before PART) of the sampled tables a resumed segment writes.
RESUMED = ".resumed"
#: The sampled tables: one row (ring torques, fix ave/time), one block of chunk rows
#: (circle sums, fix ave/time mode vector; profiles, fix ave/chunk) or one dump frame (the
#: profiles per particle, fix ave/atom) per snapshot interval.
TABLES = (layout.TORQUE, layout.CIRCLE, layout.PROFILES, layout.PROFILE_ATOMS)
#: The tables written in blocks of chunk rows.
CHUNK_TABLES = (layout.CIRCLE, layout.PROFILES)
#: The tables written as dump frames: a resumed segment writes its first frame with
#: nothing averaged yet (fix ave/atom starts from zero), so the run's own frame of that step is kept.
FRAME_TABLES = (layout.PROFILE_ATOMS,)
DIGEST_FILE = "restart.deck.sha256"
_RESTART = re.compile(r"^restart\.(\d+)\.bin$")
_RESTART_PART = re.compile(r"^restart\.(\d+)\.bin\.part$")
_SEGMENT = re.compile(rf"^({'|'.join(map(re.escape, layout.ENGINE_LOGS.values()))})\.part(\d+)$")


def deck_digest(run_dir: Path, deck: str) -> str:
    """SHA-256 of the deck and its data file: what a restart file belongs to."""
    h = hashlib.sha256()
    for name in (deck, layout.DATA):
        path = Path(run_dir) / name
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()


def restart_name(step: int) -> str:
    """The final name of the restart file of ``step``; the engine writes it as this plus :data:`PART`."""
    return f"restart.{int(step)}.bin"


def restart_files(run_dir: Path, *, parts: bool = False) -> list[tuple[int, Path]]:
    """Restart files of a run directory known whole, newest (highest step) first.

    With ``parts``, also those not (yet) known whole, ``restart.<step>.bin.part``:
    every restart file the engine has begun to write.
    """
    found = [(int(m.group(1)), p) for p in Path(run_dir).iterdir() if (m := _RESTART.match(p.name))]
    return sorted(found + (_restart_parts(run_dir) if parts else []), reverse=True)


def _restart_parts(run_dir: Path) -> list[tuple[int, Path]]:
    """The restart files not known whole (``restart.<step>.bin.part``), newest first."""
    found = [(int(m.group(1)), p) for p in Path(run_dir).iterdir() if (m := _RESTART_PART.match(p.name))]
    return sorted(found, reverse=True)


def seal_restarts(run_dir: Path) -> None:
    """Give every restart part its final name: the engine that wrote them has exited normally (each file closed)."""
    for step, p in _restart_parts(run_dir):
        p.replace(Path(run_dir) / restart_name(step))


def written_after(run_dir: Path, step: int, names: tuple[str, ...]) -> bool:
    """Whether a part of ``names`` holds output the engine wrote after its restart file of ``step``.

    At a step, both engines write their sampled tables (fix ave/time and
    ave/chunk, at the end of the step), then their dumps, then the restart file,
    then the thermo line (``Output::write``), flushing the dumps (``dump_modify
    flush``, on by default) and tables as they go. So a table row at a later
    step, or any byte of a dump after its frame of ``step``, was written after
    the restart file was closed: the file is whole. A kill while it was written
    leaves nothing after it.
    """
    run_dir = Path(run_dir)
    for name in names:
        if name in TABLES:
            if any(s > step for s in table_rows(run_dir, name)):
                return True
            continue
        path = run_dir / (name + PART)
        frames = complete_frames(path)
        if any(s > step for s, _ in frames):
            return True
        if any(s == step and end < path.stat().st_size for s, end in frames):
            return True
    return False


def drop_restarts_after(run_dir: Path, step: int) -> None:
    """Remove the restart files after ``step`` and every restart part.

    The run goes on from ``step`` and writes them again.
    """
    for s, p in restart_files(run_dir):
        if s > step:
            p.unlink()
    for _, p in _restart_parts(run_dir):
        p.unlink()


def _segments(run_dir: Path) -> list[tuple[int, Path]]:
    return sorted((int(m.group(2)), p) for p in Path(run_dir).iterdir() if (m := _SEGMENT.match(p.name)))


def clear(run_dir: Path) -> None:
    """Remove the parts, log segments and restart files of an earlier attempt."""
    run_dir = Path(run_dir)
    for _, p in restart_files(run_dir, parts=True) + _segments(run_dir):
        p.unlink()
    for name in layout.DUMPS + TABLES + tuple(t + RESUMED for t in TABLES):
        (run_dir / (name + PART)).unlink(missing_ok=True)
    (run_dir / DIGEST_FILE).unlink(missing_ok=True)


def candidates(run_dir: Path, deck: str) -> tuple[list[tuple[int, Path]], list[str]]:
    """Restart files a run may resume from, and why a restart part was removed.

    A run directory whose restart files belong to another deck is cleared.
    The restart parts left by a killed engine all come from its process (a
    resume removes any before the engine starts: :func:`drop_restarts_after`),
    which wrote them one after another, so each but the newest is whole; the
    newest is whole where the parts show the engine wrote on past it
    (:func:`written_after`), else a kill may have cut it and it is removed.

    Returns
    -------
    found : list of (int, Path)
        The restart files known whole, newest first; [] means start over.
    dropped : list of str
        A line for the log for the restart part removed, if one was.
    """
    run_dir = Path(run_dir)
    digest = deck_digest(run_dir, deck)
    stamp = run_dir / DIGEST_FILE
    dropped: list[str] = []
    if stamp.exists() and stamp.read_text(encoding="utf-8").strip() == digest:
        parts = _restart_parts(run_dir)
        if parts and not written_after(run_dir, parts[0][0], written_by(run_dir, deck)):
            _, newest = parts.pop(0)
            newest.unlink()
            dropped.append(f"{newest.name} may be cut (the engine wrote nothing after it before it stopped): "
                           "removed, not read")
        for step, p in parts:
            p.replace(run_dir / restart_name(step))
        found = restart_files(run_dir)
        if found:
            return found, dropped
    clear(run_dir)
    atomic.write_text(stamp, digest + "\n")
    return [], dropped


def _rows(name: str, text: str) -> tuple[str, list[tuple[int, str]]]:
    """Comment lines and leading complete rows (blocks, frames) of the sampled table ``name``."""
    if name in FRAME_TABLES:
        return "", frame_rows(text)
    return complete_blocks(text) if name in CHUNK_TABLES else complete_rows(text)


def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8", errors="replace") if path.exists() else ""


def _joined(rows: list[tuple[int, str]], more: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """The run's rows, then a resumed segment's after them: a segment that samples at its first step
    (a dump of interval means always) repeats the row the run has for it, and the run's is kept."""
    last = rows[-1][0] if rows else -1
    return rows + [r for r in more if r[0] > last]


def table_rows(run_dir: Path, name: str = layout.TORQUE) -> list[int]:
    """Steps of the leading complete rows of a sampled table's parts (the run's, then a resumed segment's)."""
    run_dir = Path(run_dir)
    if name in FRAME_TABLES:  # the steps only: a dump of the whole run is not copied frame by frame
        rows, more = ([(s, "") for s, _ in complete_frames(run_dir / (name + suffix))] for suffix in (PART, RESUMED + PART))
    else:
        _, rows = _rows(name, _read(run_dir / (name + PART)))
        _, more = _rows(name, _read(run_dir / (name + RESUMED + PART)))
    return _after_zero([s for s, _ in _joined(rows, more)])


def part_rows(run_dir: Path, name: str = layout.TORQUE) -> np.ndarray | None:
    """The leading complete rows of a table of rows' parts (the run's, then a resumed segment's), as numbers.

    Returns
    -------
    numpy.ndarray or None
        ``(n_rows, n_columns)``, the step first; None where the parts hold no complete row.
    """
    if name in CHUNK_TABLES + FRAME_TABLES:
        raise ValueError(f"{name} is written in blocks or frames, not rows")
    run_dir = Path(run_dir)
    _, rows = _rows(name, _read(run_dir / (name + PART)))
    _, more = _rows(name, _read(run_dir / (name + RESUMED + PART)))
    lines = [line for _, line in _joined(rows, more)]
    return np.loadtxt(lines, ndmin=2) if lines else None


def new_frames(run_dir: Path, offsets: dict[str, int], before: int) -> dict[str, list[tuple[int, int]]]:
    """The complete frames of the partial dumps after what was read, before step ``before``, in both dumps.

    Parameters
    ----------
    run_dir : Path
        The run directory.
    offsets : dict
        Dump name (:data:`shearcell.layout.DUMPS`) -> byte offset in its part where the last read ended.
    before : int
        The first step not to take.

    Returns
    -------
    dict
        Dump name -> ``(step, end offset)`` of each frame after its offset
        (:func:`~shearcell.engines.dumps.complete_frames`), cut to the frames
        both dumps hold complete where the run writes a contact dump (a resumed
        run's parts may end in a cut frame).
    """
    run_dir = Path(run_dir)
    cuts = {name: complete_frames(run_dir / (name + PART), offsets[name], before=before) for name in layout.DUMPS}
    steps = [s for s, _ in cuts[layout.ATOMS_DUMP]]
    if cuts[layout.CONTACTS_DUMP] or (run_dir / (layout.CONTACTS_DUMP + PART)).exists():
        both = [s for s, _ in cuts[layout.CONTACTS_DUMP]]
        last = min(steps[-1] if steps else -1, both[-1] if both else -1)
        cuts = {name: [(s, o) for s, o in frames if s <= last] for name, frames in cuts.items()}
    return cuts


def copy_frames(run_dir: Path, offsets: dict[str, int], ends: dict[str, int], into: Path) -> None:
    """Write the bytes of each partial dump from ``offsets[name]`` to ``ends[name]`` to ``into / name``.

    The new frames of the parts (:func:`new_frames`) as dumps of their own, for
    the engine's reader; a dump without an end in ``ends`` is not written.
    """
    for name, end in ends.items():
        with open(Path(run_dir) / (name + PART), "rb") as fh, open(Path(into) / name, "wb") as out:
            fh.seek(offsets[name])
            out.write(fh.read(end - offsets[name]))


def parts_hold(run_dir: Path, offsets: dict[str, int]) -> bool:
    """Each partial dump still holds what was read up to its offset: a frame (or its end) at the offset."""
    return all(offset == 0 or frame_starts_at(Path(run_dir) / (name + PART), offset)
               for name, offset in offsets.items())


def _after_zero(steps: list[int]) -> list[int]:
    """Table steps without a leading row at step 0 (fix ave/time writes one when it averages one sample,
    a dump of interval means always)."""
    return steps[1:] if steps[:1] == [0] else steps


def written_by(run_dir: Path, deck: str) -> tuple[str, ...]:
    """The files of :data:`shearcell.layout.DUMPS` and :data:`TABLES` that ``deck`` writes (as parts)."""
    text = _read(Path(run_dir) / deck)
    return tuple(name for name in layout.DUMPS + TABLES if name + PART in text)


def _planned(first: int, last: int, every: int) -> list[int]:
    return list(range(first, last + 1, every))


def _lead(have: list[int], want: list[int]) -> int:
    """How many of the planned steps ``want`` ``have`` holds in order from the first."""
    n = 0
    for h, w in zip(have, want):
        if h != w:
            break
        n += 1
    return n


def usable(run_dir: Path, step: int, sample_every: int, names: tuple[str, ...]) -> str | None:
    """Why a run cannot resume from its restart file of ``step`` (None: it can).

    It can when each dump of ``names`` holds complete frames at exactly the
    planned snapshot steps 0, n, 2n, ... before ``step`` (n = ``sample_every``;
    the resumed run writes the frame at ``step`` again) and each sampled table its
    rows at n, 2n, ... up to ``step``. Frames or rows after those are cut.
    """
    run_dir = Path(run_dir)
    if step % sample_every:
        return f"step {step} is not a snapshot step (every {sample_every})"
    for name in names:
        if name in TABLES:
            want, have, what = _planned(sample_every, step, sample_every), table_rows(run_dir, name), "rows"
        else:
            want = _planned(0, step - sample_every, sample_every)
            have, what = [s for s, _ in complete_frames(run_dir / (name + PART))], "frames"
        if (n := _lead(have, want)) < len(want):
            return f"{name + PART} holds {n} of the {len(want)} planned {what} up to step {step}"
    return None


def missing(run_dir: Path, n_steps: int, sample_every: int, names: tuple[str, ...]) -> str | None:
    """What a run that has ended lacks against its plan (None: nothing).

    The plan: frames at 0, n, ..., ``n_steps`` in each dump, table rows at n,
    ..., ``n_steps`` (n = ``sample_every``; and one at 0 where the table
    averages a single sample), complete, in order, and nothing
    else. Reads the parts (or the final files, once renamed).
    """
    run_dir = Path(run_dir)
    for name in names:
        path = run_dir / (name + PART)
        path = path if path.exists() else run_dir / name
        text = "" if name in FRAME_TABLES else _read(path)
        if name in FRAME_TABLES:
            want, what = _planned(sample_every, n_steps, sample_every), "frames"
            frames = complete_frames(path)
            have = _after_zero([s for s, _ in frames])
            rest = (frames[-1][1] if frames else 0) < (path.stat().st_size if path.exists() else 0)
        elif name in TABLES:
            want, what = _planned(sample_every, n_steps, sample_every), "rows"
            _, rows = _rows(name, text)
            have = _after_zero([s for s, _ in rows])
            kept = sum(row.count("\n") for _, row in rows)
            rest = len([line for line in text.splitlines() if line.strip() and not line.startswith("#")]) > kept
        else:
            want, what = _planned(0, n_steps, sample_every), "frames"
            frames = complete_frames(path)
            have = [s for s, _ in frames]
            rest = (frames[-1][1] if frames else 0) < len(text)
        if have != want or rest:
            return (f"{path.name} holds {len(have)} complete {what}{' and a damaged rest' if rest else ''}, "
                    f"planned {len(want)} (steps {want[0]} to {want[-1]} every {sample_every})")
    return None


def truncate_dump(path: Path, step: int) -> None:
    """Keep the leading complete frames of a dump with a time step below ``step`` (the engine writes it again).

    Only leading frames in increasing step order are kept: a damaged, repeated
    or older frame ends what is kept, so nothing after it can be spliced into
    the resumed dump.
    """
    path = Path(path)
    if not path.exists():
        return
    frames = complete_frames(path)
    cut, last = 0, -1
    for s, end in frames:
        if s >= step or s <= last:  # a repeated or older frame ends what is kept, as a damaged one does
            break
        cut, last = end, s
    atomic.write_text(path, path.read_text(encoding="utf-8", errors="replace")[:cut])


def join_tables(run_dir: Path) -> None:
    """Append the complete rows of a resumed segment's sampled tables to the run's, and remove them."""
    for name in TABLES:
        resumed = run_dir / (name + RESUMED + PART)
        if not resumed.exists():
            continue
        part = run_dir / (name + PART)
        _, more = _rows(name, resumed.read_text(encoding="utf-8", errors="replace"))
        if name in FRAME_TABLES:
            _append_frames(part, more)
        else:
            head, rows = _rows(name, _read(part))
            atomic.write_text(part, head + "".join(line for _, line in _joined(rows, more)))
        resumed.unlink()


def _last_frame(path: Path) -> tuple[int, int] | None:
    """``(step, end offset)`` of the last complete frame of a dump, found from its end; None if it holds none.

    A dump of interval means grows by a frame per snapshot interval for the
    whole run: it is read from the end, not scanned, at every segment end.
    Only its last frame can be cut (by a kill), so the frame before a cut one
    is complete.
    """
    if not path.exists():
        return None
    size = path.stat().st_size
    head = FRAME_START.encode()
    starts: list[int] = []
    with open(path, "rb") as fh:
        window = 1 << 20
        while len(starts) < 2:
            lo = max(0, size - window)
            fh.seek(lo)
            tail = fh.read(size - lo)
            starts = [lo + k for k in _starts(tail, head) if lo + k == 0 or k > 0]
            if lo == 0:
                break
            window *= 4
    for at in reversed(starts[-2:]):
        frames = complete_frames(path, at)
        if frames:
            return frames[-1]
    return None


def _starts(text: bytes, head: bytes) -> list[int]:
    """Offsets in ``text`` of each ``ITEM: TIMESTEP`` line (at the start of ``text`` or after a newline)."""
    out, k = [], text.find(head)
    while k >= 0:
        if k == 0 or text[k - 1:k] == b"\n":
            out.append(k)
        k = text.find(head, k + 1)
    return out


def _append_frames(part: Path, more: list[tuple[int, str]]) -> None:
    """Append the frames of ``more`` after the last complete frame of ``part`` (dropping a cut one after it)."""
    last = _last_frame(part)
    keep = "".join(text for step, text in more if last is None or step > last[0])
    with open(part, "ab") as fh:
        fh.truncate(last[1] if last is not None else 0)
        fh.write(keep.encode("ascii", errors="replace"))
        fh.flush()
        os.fsync(fh.fileno())


def truncate_table(path: Path, step: int, name: str = layout.TORQUE) -> None:
    """Keep the comment lines of a sampled table (``name``) and its leading complete rows up to ``step``.

    A row at step s averages the steps before it, which the restart file of step
    s has seen; the resumed run writes the next row at s + n_sample.
    """
    path = Path(path)
    if not path.exists():
        return
    if name in FRAME_TABLES:
        _truncate_frames(path, step)
        return
    head, rows = _rows(name, _read(path))
    keep, last = [], -1
    for s, line in rows:
        if s > step or s <= last:
            break
        keep.append(line)
        last = s
    atomic.write_text(path, head + "".join(keep))


def _truncate_frames(path: Path, step: int) -> None:
    """Keep a dump's leading complete frames in increasing order up to ``step``, cut in place.

    At a segment end the parts already end with the frame of ``step`` (read
    from the end: nothing to scan); after a kill they are scanned.
    """
    last = _last_frame(path)
    if last is not None and last[0] == step and last[1] == path.stat().st_size:
        return
    cut, previous = 0, -1
    for s, end in complete_frames(path):
        if s > step or s <= previous:
            break
        cut, previous = end, s
    with open(path, "ab") as fh:
        fh.truncate(cut)


def prepare_resume(run_dir: Path, step: int) -> None:
    """Cut the partial dumps, the sampled tables and log segments back to ``step`` before resuming from it.

    The restart files after ``step`` (and any part) go too: the resumed run writes them again.
    """
    run_dir = Path(run_dir)
    drop_restarts_after(run_dir, step)
    for name in layout.DUMPS:
        truncate_dump(run_dir / (name + PART), step)
    join_tables(run_dir)
    for name in TABLES:
        truncate_table(run_dir / (name + PART), step, name)
    for start, p in _segments(run_dir):
        if start >= step:
            p.unlink()


def continue_at(run_dir: Path, step: int) -> None:
    """Ready the parts of a segment that has just ended well at ``step`` for the next, resumed from there.

    What :func:`prepare_resume` does, without scanning the dumps: the segment
    ended with the frame of ``step``, which the resumed segment writes again,
    so each dump loses its last frame (found from the end).

    Raises
    ------
    ValueError
        If a dump does not end with the frame of ``step`` (use :func:`prepare_resume`).
    """
    run_dir = Path(run_dir)
    head = f"ITEM: TIMESTEP\n{int(step)}\n".encode()
    for name in layout.DUMPS:
        path = run_dir / (name + PART)
        if not path.exists():
            continue
        with open(path, "r+b") as fh:
            size = fh.seek(0, 2)
            # the last frame is at most a few MB: read back in growing windows until its header shows
            window = 1 << 20
            while True:
                fh.seek(max(0, size - window))
                tail = fh.read()
                at = tail.rfind(head)
                if at >= 0 and (size - len(tail) + at == 0 or tail[at - 1:at] == b"\n" or window >= size):
                    break
                if window >= size:
                    raise ValueError(f"{path}: does not end with the frame of step {step}")
                window *= 4
            if tail.find(b"ITEM: TIMESTEP", at + len(head)) >= 0:
                raise ValueError(f"{path}: frames follow the one of step {step}")
            fh.truncate(size - len(tail) + at)
    join_tables(run_dir)
    for name in TABLES:
        truncate_table(run_dir / (name + PART), step, name)


def engine_log(run_dir: Path) -> str | None:
    """The engine's log of a run: its segments joined (as :func:`finish` will), else the log; None if neither."""
    run_dir = Path(run_dir)
    segments = _segments(run_dir)
    if segments:
        return "".join(p.read_text(encoding="utf-8", errors="replace") for _, p in segments)
    for name in layout.ENGINE_LOGS.values():
        if (log := run_dir / name).exists():
            return log.read_text(encoding="utf-8", errors="replace")
    return None


def finish(run_dir: Path, log_name: str | None = None) -> list[int]:
    """Rename the parts to their final names, join the log segments, drop the restart files.

    Parameters
    ----------
    run_dir : Path
        The run directory.
    log_name : str, optional
        The engine log's name (``Engine.log_name``); by default the segments' own.

    Returns
    -------
    list of int
        The steps the final trajectory was resumed at (the starts of its log
        segments after the first): the frames written there do not reproduce
        an uninterrupted run's ring forces and torques (docs/engines.md).
    """
    run_dir = Path(run_dir)
    join_tables(run_dir)
    for name in layout.DUMPS + TABLES:
        part = run_dir / (name + PART)
        if part.exists():
            part.replace(run_dir / name)
    segments = _segments(run_dir)
    if segments:
        # the engine's log; without its name, the segments' own less ".part<step>" (a segment written
        # under an older name, log.lammps by LIGGGHTS, joins into the name the engine has now)
        log = log_name or _SEGMENT.match(segments[0][1].name).group(1)  # type: ignore[union-attr]
        atomic.write_text(run_dir / log, "".join(p.read_text(encoding="utf-8", errors="replace") for _, p in segments))
        for other in set(layout.ENGINE_LOGS.values()) - {log}:
            # the log of an earlier run of this folder on the other engine describes another simulation
            (run_dir / other).unlink(missing_ok=True)
        for _, p in segments:
            p.unlink()
    for _, p in restart_files(run_dir, parts=True):
        p.unlink()
    (run_dir / DIGEST_FILE).unlink(missing_ok=True)
    return [start for start, _ in segments if start > 0]
