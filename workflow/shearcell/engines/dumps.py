"""Reading LAMMPS-style text dumps (``dump custom`` and ``dump local``) frame by frame.

LIGGGHTS writes the same format. Two readers of one format: :func:`read_frames`,
strict, for a finished run's dumps (a frame is returned as the step, the column
names and a float array; a truncated or corrupt file raises :class:`DumpError`
with the file, the step and what is wrong, never a bare numpy error), and
:func:`complete_frames`, lenient, for the partial dumps of a running or killed
run (its leading complete frames, where a kill may have cut the last one).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import DumpError

__all__ = ["DumpError", "complete_frames", "frame_rows", "frame_starts_at", "is_step", "read_frames"]

#: The line every frame starts with.
FRAME_START = "ITEM: TIMESTEP\n"


def read_frames(path: str | Path) -> Iterator[tuple[int, list[str], np.ndarray]]:
    """Yield ``(step, columns, values)`` for every frame of a dump file.

    Parameters
    ----------
    path : str or Path
        A ``dump custom`` (``ITEM: ATOMS``) or ``dump local`` (``ITEM: ENTRIES``) file.

    Yields
    ------
    step : int
        Time step of the frame.
    columns : list of str
        Column names from the ``ITEM: ATOMS``/``ENTRIES`` line.
    values : numpy.ndarray
        Shape ``(n_rows, n_columns)``.
    """
    path = Path(path)
    chunks, cut = _frame_texts(path)
    previous: int | None = None
    for k, chunk in enumerate(chunks):
        step, columns, values = _frame(path, chunk, k, previous, cut and k == len(chunks) - 1)
        previous = step
        yield step, columns, values


def _frame_texts(path: Path) -> tuple[list[str], bool]:
    """The text of each frame of a dump (after its ``ITEM: TIMESTEP`` line), and whether the file is cut."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DumpError(f"{path}: cannot read dump ({exc.strerror})") from None
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        # the engines write plain ASCII: anything else is a binary or damaged file
        raise DumpError(f"{path}: not a text file (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
                        "expected a LAMMPS text dump") from None
    if not text:
        raise DumpError(f"{path}: empty; expected LAMMPS dump frames")
    chunks = text.split(FRAME_START)
    if chunks[0].strip():
        raise DumpError(f"{path}: does not start with 'ITEM: TIMESTEP'; not a LAMMPS dump")
    if len(chunks) < 2:
        raise DumpError(f"{path}: holds no frame")
    # a file cut inside a number still splits into the right count of values:
    # only the missing final newline shows that the last value is incomplete
    return chunks[1:], not text.endswith("\n")


def _frame(path: Path, chunk: str, k: int, previous: int | None, cut: bool) -> tuple[int, list[str], np.ndarray]:
    """One frame's step, columns and values; ``cut``: the file ends inside it."""
    lines = chunk.split("\n", 8)
    where = f"frame {k}" + ("" if previous is None else f" (after step {previous})")
    try:
        step = int(lines[0])
    except ValueError:
        raise DumpError(f"{path}: {where} has no valid step ({lines[0][:40]!r}); "
                        "expected an integer after 'ITEM: TIMESTEP'") from None
    where = f"frame at step {step}"
    if len(lines) < 9:
        raise DumpError(f"{path}: {where} is cut in its header; expected 9 header lines")
    try:
        if not lines[1].startswith("ITEM: NUMBER OF"):
            raise ValueError("no 'ITEM: NUMBER OF' line")
        n = int(lines[2])
        header = lines[7]
        if not (header.startswith("ITEM: ATOMS") or header.startswith("ITEM: ENTRIES")):
            raise ValueError("no 'ITEM: ATOMS' or 'ITEM: ENTRIES' line")
    except ValueError as exc:
        raise DumpError(f"{path}: {where} has a corrupt header ({exc})") from None
    if previous is not None and step <= previous:
        raise DumpError(f"{path}: {where} follows step {previous}; expected increasing steps")
    columns = header.split()[2:]
    try:
        values = np.array(lines[8].split(), dtype=float)
    except ValueError:
        raise DumpError(f"{path}: {where} holds a non-numeric value") from None
    if values.size != n * len(columns) or cut:
        raise DumpError(
            f"{path}: {where} is truncated or corrupt "
            f"(expected {n} rows x {len(columns)} columns, found {values.size} values"
            f"{'' if values.size != n * len(columns) else ', the last one cut'})")
    return step, columns, values.reshape(n, len(columns))


def is_step(text: str) -> bool:
    """Whether a field of a dump or a sampled table is a time step (ASCII digits only)."""
    return text.isascii() and text.isdigit()


def complete_frames(path: str | Path, start: int = 0, before: int | None = None) -> list[tuple[int, int]]:
    """The leading complete frames of a text dump: ``(step, end offset)`` each, in file order.

    From byte offset ``start`` (a frame's start: where an earlier scan ended)
    on; the offsets are the file's. With ``before``, the scan ends at the
    first frame of that step or later. A missing file has none.

    A frame is complete when its header is whole (``ITEM: TIMESTEP``, the step,
    ``ITEM: NUMBER OF ...`` and its count, the box, ``ITEM: ATOMS`` or
    ``ITEM: ENTRIES``) and it holds exactly that many rows, each ending in a
    newline with one number per column. The scan stops at the first frame that
    is not: a kill lands in the middle of a frame (or of a number) as often as
    between two, and nothing after a damaged frame can be trusted to follow it.
    """
    path = Path(path)
    if not path.exists():
        return []
    with open(path, "rb") as fh:
        fh.seek(start)
        # a dump is ASCII: one byte per character, so offsets into the text are the file's
        text = fh.read().decode("ascii", errors="replace")
    return [(step, start + end) for step, end in _scan(text, before)]


def frame_rows(text: str) -> list[tuple[int, str]]:
    """The leading complete frames of a dump's text, ``(step, frame text)`` each (as :func:`complete_frames`).

    What :mod:`.resume` handles a dump of interval means by: as the rows of a
    sampled table, one per snapshot interval.
    """
    rows, pos = [], 0
    for step, end in _scan(text):
        rows.append((step, text[pos:end]))
        pos = end
    return rows


def _scan(text: str, before: int | None = None) -> Iterator[tuple[int, int]]:
    """``(step, end offset in text)`` of each leading complete frame of a dump's text (see :func:`complete_frames`)."""
    pos, end = 0, len(text)
    while pos < end:
        lines: list[str] = []
        cur = pos
        for _ in range(9):  # the header: 9 lines
            nl = text.find("\n", cur)
            if nl < 0:
                return
            lines.append(text[cur:nl])
            cur = nl + 1
        if (lines[0] != FRAME_START[:-1] or not is_step(lines[1]) or not lines[2].startswith("ITEM: NUMBER OF ")
                or not is_step(lines[3]) or not lines[4].startswith("ITEM: BOX BOUNDS")
                or not lines[8].startswith(("ITEM: ATOMS", "ITEM: ENTRIES"))):
            return
        if before is not None and int(lines[1]) >= before:
            return
        n, n_cols = int(lines[3]), len(lines[8].split()) - 2
        body_start = cur
        for _ in range(n):
            nl = text.find("\n", cur)
            if nl < 0:
                return
            cur = nl + 1
        rows = text[body_start:cur].splitlines()
        if any(len(r.split()) != n_cols for r in rows):
            return
        try:
            np.array(text[body_start:cur].split(), dtype=float)
        except ValueError:
            return
        yield int(lines[1]), cur
        pos = cur


def frame_starts_at(path: str | Path, offset: int) -> bool:
    """Whether a dump still has a frame (or its end) at byte ``offset``: what a reader that stopped there finds.

    False where the file is missing or shorter: it was cut below what was read.
    """
    path = Path(path)
    if not path.exists() or path.stat().st_size < offset:
        return False
    with open(path, "rb") as fh:
        fh.seek(offset)
        head = fh.read(len(FRAME_START))
    return not head or head == FRAME_START.encode()
