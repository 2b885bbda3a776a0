"""Reading LAMMPS-style text dumps (``dump custom`` and ``dump local``) frame by frame.

LIGGGHTS writes the same format. A frame is returned as the step, the column
names and a float array; a truncated or corrupt file raises :class:`DumpError`
with the file, the step and what is wrong, never a bare numpy error.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import DumpError

__all__ = ["DumpError", "read_frames"]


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
    chunks = text.split("ITEM: TIMESTEP\n")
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
