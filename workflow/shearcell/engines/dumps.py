"""Reading LAMMPS-style text dumps (``dump custom`` and ``dump local``) frame by frame.

LIGGGHTS writes the same format. A frame is returned as the step, the column
names and a float array; a truncated or corrupt file raises :class:`DumpError`
with the file, the step and what is wrong, never a bare numpy error.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np


class DumpError(ValueError):
    """A dump file that cannot be read as complete frames."""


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
    try:
        text = path.read_text()
    except OSError as exc:
        raise DumpError(f"{path}: cannot read dump ({exc.strerror})") from None
    chunks = text.split("ITEM: TIMESTEP\n")
    if chunks[0].strip():
        raise DumpError(f"{path}: does not start with 'ITEM: TIMESTEP'; not a LAMMPS dump")
    if len(chunks) < 2:
        raise DumpError(f"{path}: holds no frame")
    for k, chunk in enumerate(chunks[1:]):
        lines = chunk.split("\n", 8)
        try:
            step = int(lines[0])
            if not lines[1].startswith("ITEM: NUMBER OF"):
                raise ValueError("no 'ITEM: NUMBER OF' line")
            n = int(lines[2])
            header = lines[7]
            if not (header.startswith("ITEM: ATOMS") or header.startswith("ITEM: ENTRIES")):
                raise ValueError("no 'ITEM: ATOMS' or 'ITEM: ENTRIES' line")
        except (ValueError, IndexError) as exc:
            raise DumpError(f"{path}: frame {k} has a corrupt header ({exc})") from None
        columns = header.split()[2:]
        body = lines[8] if len(lines) > 8 else ""
        try:
            values = np.array(body.split(), dtype=float)
        except ValueError:
            raise DumpError(f"{path}: frame at step {step} holds a non-numeric value") from None
        if values.size != n * len(columns):
            raise DumpError(
                f"{path}: frame at step {step} is truncated or corrupt "
                f"(expected {n} rows x {len(columns)} columns, found {values.size} values)")
        yield step, columns, values.reshape(n, len(columns))
