"""The parts of dump reading both engines share: the frame loop, ring contacts, the sampled tables.

The engine-specific parts (which columns hold a wall's force, the layout of a
contact row) are the adapters' (:mod:`.lammps`, :mod:`.liggghts`). The sampled
tables (``ring_torque.dat``, ``circle_torque.dat``, ``profiles.dat``, and
LIGGGHTS's per-particle ``profile_atoms.dump``, which :func:`read_atom_profiles`
puts into ``profiles.dat``'s chunks) are read here twice over: strictly, for
a finished run (:func:`read_ring_torques`, :func:`read_circle_sums`,
:func:`read_profiles`, :func:`read_atom_profiles`), and leniently, for the parts
of a running or killed run (:func:`complete_rows`, :func:`complete_blocks`:
the leading complete rows or blocks, what :mod:`.resume` keeps and the strict
readers check the whole file against).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from .. import layout
from ..errors import one_line
from .base import Frame
from .dumps import DumpError, is_step, read_frames

#: Dump column -> Frame.atoms column.
ATOM_COLUMNS = {"id": "id", "type": "type", "radius": "radius", "mass": "mass", "x": "x", "y": "y",
                "vx": "vx", "vy": "vy", "omegaz": "omega",
                "c_stress[1]": "sxx", "c_stress[2]": "syy", "c_stress[4]": "sxy", "tqz": "tqz",
                # monolayer mode only
                "z": "z", "vz": "vz", "omegax": "omega_x", "omegay": "omega_y"}
WALL_COLUMNS = ("id", "wall", "fx", "fy", "fz", "cx", "cy")
CONTACT_COLUMNS = ("i", "j", "fx", "fy", "bx", "by")

#: ``walls_of(columns, values, atoms, path)``: the wall contacts of one atom frame.
WallsOf = Callable[[list[str], np.ndarray, pd.DataFrame, Path], list[pd.DataFrame]]
#: ``contacts_of(values)``: the pair contacts of one contact frame.
ContactsOf = Callable[[np.ndarray], pd.DataFrame]


def column(columns: list[str], name: str, path: Path) -> int:
    """Index of a dump column, or :class:`DumpError` naming the file and what it has."""
    try:
        return columns.index(name)
    except ValueError:
        raise DumpError(f"{path}: column {name!r} missing (found {', '.join(columns)})") from None


def empty(columns: tuple[str, ...]) -> pd.DataFrame:
    """A table with the given float columns and no rows."""
    return pd.DataFrame({k: pd.Series(dtype=float) for k in columns})


def read(run_dir: str | Path, timestep: float, walls_of: WallsOf, contacts_of: ContactsOf,
         contact_columns: tuple[int, ...]) -> Iterator[Frame]:
    """The frame loop both engines share: atoms, then the engine's ring and pair contacts.

    ``contact_columns`` are the widths a contact frame may have. The contact
    dump must hold one frame per atom frame, at the same steps: a stress deck
    always writes it (a run without contacts has frames with no entries), so an
    empty or missing ``contacts.dump`` beside an ``atoms.dump`` with stress
    columns is damage, never "no contacts", and raises :class:`DumpError`.
    Only a ``motion`` deck (no stress columns) has no contact dump.
    """
    run_dir = Path(run_dir)
    atoms_path, contacts_path = run_dir / layout.ATOMS_DUMP, run_dir / layout.CONTACTS_DUMP
    contact_frames = None
    step = None
    for step, columns, values in read_frames(atoms_path):
        if contact_frames is None:
            contact_frames = _contact_frames(contacts_path, atoms_path, columns, step)
        keep = [c for c in columns if c in ATOM_COLUMNS]
        atoms = pd.DataFrame(values[:, [columns.index(c) for c in keep]],
                             columns=[ATOM_COLUMNS[c] for c in keep])
        atoms[["id", "type"]] = atoms[["id", "type"]].astype(np.int64)
        walls = walls_of(columns, values, atoms, atoms_path)
        walls_df = pd.concat(walls, ignore_index=True) if walls else empty(WALL_COLUMNS)
        contacts = empty(CONTACT_COLUMNS)
        if contact_frames:
            try:
                cstep, _, cv = next(contact_frames)
            except StopIteration:
                raise DumpError(f"{contacts_path}: ends before step {step} of {atoms_path}; "
                                "expected one contact frame per atom frame") from None
            if cstep != step:
                raise DumpError(f"{contacts_path}: step {cstep} where {atoms_path} has step {step}; "
                                "expected one contact frame per atom frame, at the same steps")
            if cv.shape[1] not in contact_columns:
                raise DumpError(f"{contacts_path}: frame at step {cstep} has {cv.shape[1]} columns; "
                                f"expected {' or '.join(map(str, contact_columns))}")
            contacts = contacts_of(cv)
        yield Frame(time=step * timestep, atoms=atoms, contacts=contacts, walls=walls_df)
    if contact_frames:
        # frames left over mean the atom dump lost its end (cut by whole frames)
        extra = next(contact_frames, None)
        if extra is not None:
            raise DumpError(f"{atoms_path}: ends at step {step} but {contacts_path} goes on to step {extra[0]}; "
                            "the atom dump lost its last frames")


def _contact_frames(contacts_path: Path, atoms_path: Path, columns: list[str],
                    step: int) -> Iterator[tuple[int, list[str], np.ndarray]] | tuple[()]:
    """The contact frames beside an atom dump whose first frame has ``columns`` (``()``: none expected)."""
    stress = any(c.startswith("c_stress") for c in columns)
    if not contacts_path.exists():
        if stress:
            raise DumpError(f"{contacts_path}: missing beside {atoms_path} (which has stress columns); "
                            "a stress deck always writes the contact dump")
        return ()
    if contacts_path.stat().st_size == 0:
        # an unstable run leaves empty placeholders, but then atoms.dump is empty too
        raise DumpError(f"{contacts_path}: empty while {atoms_path} has frames from step {step}; "
                        "expected one contact frame per atom frame")
    return read_frames(contacts_path)


def ring_contacts(atoms: pd.DataFrame, force: np.ndarray, code: int, ring: float | None) -> pd.DataFrame:
    """Ring contacts from each atom's ring force (``force``: n x 2 or n x 3; 0 where none touches).

    On a cylinder of radius ``ring`` about the z axis the contact point lies at
    ``ring x / |x|``, at the particle's height. ``ring`` None: an outer ring
    whose radius moves (the servo wall), touched at ``(|x| + r) x / |x|``.
    """
    x, y = atoms["x"].to_numpy(), atoms["y"].to_numpy()
    touch = (force != 0).any(axis=1)
    r = np.hypot(x[touch], y[touch])
    scale = (ring if ring is not None else r + atoms["radius"].to_numpy()[touch]) / r
    return pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": code,
                         "fx": force[touch, 0], "fy": force[touch, 1],
                         "fz": force[touch, 2] if force.shape[1] > 2 else 0.0,
                         "cx": x[touch] * scale, "cy": y[touch] * scale})


def read_ring_torques(path: str | Path, timestep: float) -> pd.DataFrame | None:
    """The ring torques a deck with stress output writes (``ring_torque.dat``).

    Both engines write it with ``fix ave/time``: one row per snapshot interval,
    the time step at its end and the mean, over samples every
    ``Scene.torque_every`` steps in it, of the z torque of the inner ring, the
    outer ring and (monolayer mode) floor and lid together on the particles;
    under pressure control (2D only) then the servo wall's mean radius and the
    mean radial stress the particles put on it.

    Returns
    -------
    pandas.DataFrame or None
        ``step, time [s], torque_inner, torque_outer, torque_base [N m]``
        (``torque_base`` 0 in 2D), and with a servo wall ``outer_radius [m],
        wall_pressure [Pa]``; None when the file is missing.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        text = path.read_bytes().decode("ascii")
    except UnicodeDecodeError as exc:
        raise DumpError(f"{path}: not a text file (byte at offset {exc.start}); "
                        "expected a ring-torque table (fix ave/time)") from None
    if text and not text.endswith("\n"):
        raise DumpError(f"{path}: last line cut ({one_line(text.rsplit(chr(10), 1)[-1])[:40]!r}); "
                        "the table was cut while being written")
    try:
        # numpy warns on a table without rows (what an unstable run leaves): no rows is an answer here
        rows = any(line.strip() and not line.lstrip().startswith("#") for line in text.splitlines())
        v = np.loadtxt(io.StringIO(text), comments="#", ndmin=2) if rows else np.zeros((0, 3))
    except ValueError as exc:
        raise DumpError(f"{path}: not a ring-torque table ({one_line(exc)}); "
                        "expected rows of step, inner, outer[, base]") from None
    if v.size == 0:
        v = np.zeros((0, 3))
    if v.shape[1] not in (3, 4, 5):
        raise DumpError(f"{path}: expected 3 to 5 columns (step, inner, outer[, base | radius, pressure]), "
                        f"found {v.shape[1]}")
    if not np.isfinite(v[:, 0]).all() or (v[:, 0] != np.round(v[:, 0])).any():
        raise DumpError(f"{path}: a step is not an integer; expected rows of step, inner, outer[, base]")
    steps = v[:, 0].astype(np.int64)
    if (np.diff(steps) <= 0).any():
        k = int(np.argmax(np.diff(steps) <= 0))
        raise DumpError(f"{path}: step {steps[k + 1]} follows step {steps[k]}; expected increasing steps")
    table = pd.DataFrame({"step": steps, "time": steps * timestep, "torque_inner": v[:, 1],
                          "torque_outer": v[:, 2], "torque_base": v[:, 3] if v.shape[1] == 4 else 0.0})
    if v.shape[1] == 5:  # the servo wall (pressure control, 2D)
        table["outer_radius"], table["wall_pressure"] = v[:, 3], v[:, 4]
    return table


def complete_rows(text: str) -> tuple[str, list[tuple[int, str]]]:
    """The comment lines of a fix ave/time table and its leading complete rows ``(step, line)``.

    A row is complete when it ends in a newline and holds the step and one number
    per column of the header (or of the first row, without a header).
    """
    lines = text.splitlines(keepends=True)
    head = "".join(line for line in lines if line.startswith("#"))
    names = [line for line in lines if line.startswith("# TimeStep")]
    n_fields = len(names[0].split()) - 1 if names else None
    rows: list[tuple[int, str]] = []
    for line in lines:
        if line.startswith("#"):
            continue
        fields = line.split()
        n_fields = n_fields or len(fields)
        if not line.endswith("\n") or len(fields) != n_fields or not is_step(fields[0]):
            break
        try:
            [float(f) for f in fields[1:]]
        except ValueError:
            break
        rows.append((int(fields[0]), line))
    return head, rows


def complete_blocks(text: str) -> tuple[str, list[tuple[int, str]]]:
    """The comment lines of a block table and its leading complete blocks ``(step, text)``.

    A block table is what ``fix ave/time ... mode vector`` (and ``fix
    ave/chunk``) writes: per output step a line ``step n_rows`` (``fix
    ave/chunk``: ``step n_chunks total_count``) and then n_rows rows, each
    ending in a newline and holding one number per column of the last comment
    line (``# Row ...`` or ``# Chunk ...``; without one, of the block's first row).
    """
    lines = text.splitlines(keepends=True)
    head = "".join(line for line in lines if line.startswith("#"))
    names = [line for line in lines if line.split()[:2] in (["#", "Row"], ["#", "Chunk"])]
    n_fields = len(names[-1].split()) - 1 if names else None
    body = [line for line in lines if not line.startswith("#")]
    blocks: list[tuple[int, str]] = []
    k = 0
    while k < len(body):
        top = body[k].split()
        if not body[k].endswith("\n") or len(top) not in (2, 3) or not (is_step(top[0]) and is_step(top[1])):
            break
        n = int(top[1])
        rows = body[k + 1:k + 1 + n]
        width = n_fields or (len(rows[0].split()) if rows else 0)
        try:
            ok = len(rows) == n and all(r.endswith("\n") and len(r.split()) == width for r in rows)
            ok = ok and bool(np.isfinite(np.array("".join(rows).split() + top[2:], dtype=float)).all())
        except ValueError:
            ok = False
        if not ok:
            break
        blocks.append((int(top[0]), "".join(body[k:k + 1 + n])))
        k += 1 + n
    return head, blocks


def interval_means(times: np.ndarray, steps: np.ndarray, values: np.ndarray, timestep: float) -> np.ndarray:
    """Means of a sampled table's rows over the interval up to each analysed snapshot.

    Row k (at ``steps[k]``) belongs to the first snapshot at or after it; rows
    before the first snapshot or after the last are left out. ``values`` is
    ``(n_rows, ...)``; the result ``(n_snapshots, ...)``, NaN where no row
    falls (the first snapshot).
    """
    times = np.asarray(times, float)
    tol = 1e-6 * timestep
    t = np.asarray(steps) * timestep
    slot = np.searchsorted(times + tol, t, side="left")
    keep = (slot > 0) & (slot < times.size)
    total = np.zeros((times.size,) + values.shape[1:])
    np.add.at(total, slot[keep], values[keep])
    count = np.bincount(slot[keep], minlength=times.size).reshape((-1,) + (1,) * (values.ndim - 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


@dataclass(frozen=True)
class ChunkTable:
    """A table the deck writes in blocks of radial chunks, one block per snapshot interval.

    Attributes
    ----------
    steps : numpy.ndarray
        Time step at the end of each snapshot interval, ``(n_rows,)``.
    r_lo, r_hi : numpy.ndarray
        Inner and outer radius of each chunk [m], ``(n_chunks,)``.
    """

    steps: np.ndarray
    r_lo: np.ndarray
    r_hi: np.ndarray


@dataclass(frozen=True)
class CircleSums(ChunkTable):
    """The particles' torques about the axis summed in radial chunks (``circle_torque.dat``).

    Attributes
    ----------
    tz : numpy.ndarray
        Per interval and chunk, the mean over the interval's samples of
        ``sum (x f + tau)_z`` over the particles in the chunk [N m], ``(n_rows, n_chunks)``.
    """

    tz: np.ndarray


def _chunk_table(path: Path, column: str, what: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Steps, column names and values ``(n_blocks, n_chunks, n_columns)`` of a file of chunk blocks.

    Raises
    ------
    DumpError
        If the file is empty or not text, holds anything after its last complete
        block, lacks ``column`` in its ``# Row`` / ``# Chunk`` header, or its steps do not increase.
    """
    try:
        text = path.read_bytes().decode("ascii")
    except UnicodeDecodeError as exc:
        raise DumpError(f"{path}: not a text file (byte at offset {exc.start}); expected {what}") from None
    if not text:
        raise DumpError(f"{path}: empty; expected {what} (a header and one block per snapshot interval)")
    head, blocks = complete_blocks(text)
    kept = sum(block.count("\n") for _, block in blocks) + head.count("\n")
    if kept != text.count("\n") or not text.endswith("\n"):
        raise DumpError(f"{path}: damaged after block {len(blocks)} (a cut or garbled block); "
                        "expected complete blocks of a 'step n_rows' line and n_rows rows")
    names = next((line.split()[1:] for line in reversed(head.splitlines())
                  if line.split()[:2] in (["#", "Row"], ["#", "Chunk"])), None)
    if names is None or column not in names:
        raise DumpError(f"{path}: no '# Row' or '# Chunk' header line naming {column}; "
                        f"expected {what} of a shearcell LAMMPS deck")
    n_rows = {int(block.split(None, 2)[1]) for _, block in blocks}
    if len(n_rows) > 1:
        raise DumpError(f"{path}: blocks of {sorted(n_rows)} chunks; expected one chunk count")
    n = n_rows.pop() if n_rows else 0
    steps = np.array([s for s, _ in blocks], dtype=np.int64)
    if (np.diff(steps) <= 0).any():
        k = int(np.argmax(np.diff(steps) <= 0))
        raise DumpError(f"{path}: step {steps[k + 1]} follows step {steps[k]}; expected increasing steps")
    rows = [np.array(block.split("\n", 1)[1].split(), dtype=float).reshape(n, len(names)) for _, block in blocks]
    return steps, names, (np.stack(rows) if rows else np.zeros((0, n, len(names))))


def read_circle_sums(path: str | Path, chunk_lo: float, chunk_width: float) -> CircleSums:
    """Read the chunk sums a LAMMPS deck writes with ``fix ave/time ... mode vector`` (a block per interval).

    The chunks are equal radial bins of ``chunk_width`` from ``chunk_lo``
    (``compute chunk/atom bin/sphere`` or ``bin/cylinder``); every block must
    hold the same number of them.

    Raises
    ------
    DumpError
        If the file is empty or not text, holds anything after its last complete
        block, lacks the ``v_tz_axis`` column, or its steps do not increase.
    """
    path = Path(path)
    steps, names, v = _chunk_table(path, "v_tz_axis", "chunk sums (fix ave/time, mode vector)")
    edges = chunk_lo + chunk_width * np.arange(v.shape[1] + 1)
    return CircleSums(steps, edges[:-1], edges[1:], v[:, :, names.index("v_tz_axis")])


#: The per-chunk values of ``profiles.dat`` in the deck's order (fix ave/chunk ``norm none``:
#: per interval, the mean over its samples of each chunk's sum over its particles):
#: polar force moments ``M_rr, (M_rt + M_tr)/2, M_tt`` [N m] (pair and ring contacts,
#: tension positive), ``pi a^2`` [m^2], the radius a [m], ``v_theta`` [m/s], and
#: ``m (1, v_r, v_theta, v_r^2, v_r v_theta, v_theta^2)``.
PROFILE_VALUES = {"v_p_mrr": "mrr", "v_p_mrt": "mrt", "v_p_mtt": "mtt", "v_p_area": "area",
                  "f_p_cache[10]": "radius", "f_p_cache[5]": "v_t", "mass": "mass", "v_p_mvr": "m_vr",
                  "v_p_mvt": "m_vt", "v_p_mvr2": "m_vr2", "v_p_mvrvt": "m_vrvt", "v_p_mvt2": "m_vt2"}


@dataclass(frozen=True)
class ChunkProfiles(ChunkTable):
    """Time-averaged radial profiles in the deck's fine chunks (``profiles.dat``).

    Attributes
    ----------
    count : numpy.ndarray
        Mean number of particles per chunk over each interval's samples, ``(n_rows, n_chunks)``.
    values : dict of numpy.ndarray
        Per value of :data:`PROFILE_VALUES` (by its short name), the mean over
        each interval's samples of the chunk's sum, ``(n_rows, n_chunks)``.
    """

    count: np.ndarray
    values: dict[str, np.ndarray]

    def interval_means(self, times: np.ndarray, timestep: float) -> dict[str, np.ndarray]:
        """``count`` and each value averaged over the rows after the previous snapshot up to each one.

        :func:`interval_means` of every column; ``(n_snapshots, n_chunks)`` each, NaN for the first.
        """
        names = ["count", *self.values]
        means = interval_means(times, self.steps, np.stack([self.count, *self.values.values()], axis=1), timestep)
        return {k: means[:, i] for i, k in enumerate(names)}

    @classmethod
    def joined(cls, tables: list["ChunkProfiles"]) -> "ChunkProfiles":
        """The rows of ``tables`` (of the same chunks) one after the other."""
        return cls(np.concatenate([t.steps for t in tables]), tables[0].r_lo, tables[0].r_hi,
                   np.concatenate([t.count for t in tables]),
                   {k: np.concatenate([t.values[k] for t in tables]) for k in tables[0].values})


def read_profiles(path: str | Path, chunk_lo: float, chunk_width: float) -> ChunkProfiles:
    """Read the radial profiles a LAMMPS deck writes with ``fix ave/chunk`` (a block per interval).

    Raises
    ------
    DumpError
        If the file is empty or not text, holds anything after its last complete
        block, lacks a value of :data:`PROFILE_VALUES`, or its steps do not increase.
    """
    path = Path(path)
    what = "time-averaged radial profiles (fix ave/chunk)"
    steps, names, v = _chunk_table(path, "Ncount", what)
    if (lack := [k for k in PROFILE_VALUES if k not in names]):
        raise DumpError(f"{path}: no column {lack[0]}; expected {what} of a shearcell LAMMPS deck")
    edges = chunk_lo + chunk_width * np.arange(v.shape[1] + 1)
    if "Coord1" in names and v.shape[0]:
        # the chunks' middle radii, as the deck wrote them: a deck of another scene's chunks is refused
        off = np.abs(v[:, :, names.index("Coord1")] - 0.5 * (edges[:-1] + edges[1:])).max()
        if off > 1e-6 * chunk_width:
            raise DumpError(f"{path}: chunk radii up to {off:.3g} m off the scene's chunks of {chunk_width:.6g} m "
                            f"from {chunk_lo:.6g} m (circle_chunk_* in scene.json); expected the run's own deck")
    return ChunkProfiles(steps, edges[:-1], edges[1:], v[:, :, names.index("Ncount")],
                         {short: v[:, :, names.index(k)] for k, short in PROFILE_VALUES.items()})


#: The columns of ``profile_atoms.dump`` after ``id radius mass``: each particle's means over the
#: interval's samples (fix ave/atom) of its distance from the axis [m], its polar force moments
#: ``M_rr, (M_rt + M_tr)/2, M_tt`` [N m] and ``v_r, v_theta, v_r^2, v_r v_theta, v_theta^2``.
ATOM_PROFILE_VALUES = ("r", "mrr", "mrt", "mtt", "v_r", "v_t", "v_r2", "v_rvt", "v_t2")


def read_atom_profiles(path: str | Path, chunk_lo: float, chunk_width: float, n_chunks: int) -> ChunkProfiles:
    """The radial profiles of a deck that averages them per particle (LIGGGHTS), put into the chunks.

    Each frame of ``profile_atoms.dump`` holds, per particle, its means over the
    samples of the snapshot interval that ends at the frame's step. Each
    particle counts, whole, in the chunk of its mean distance from the axis,
    so that a row holds what ``fix ave/chunk ... norm none`` would, up to where
    a particle is counted: at its mean radius over the interval, not at each
    sample (a particle moves about 0.02 d radially in an interval, median;
    docs/engines.md). A particle outside the chunks is left out, as LAMMPS's
    ``discard yes`` does. The frame at step 0 (nothing averaged yet) is
    skipped.

    Parameters
    ----------
    path : str or Path
        The dump.
    chunk_lo, chunk_width : float
        Inner edge of the first chunk and the chunks' width [m].
    n_chunks : int
        Number of chunks.

    Raises
    ------
    DumpError
        If the dump is damaged (:func:`~.dumps.read_frames`), lacks a column, or
        a frame after step 0 holds a particle with nothing averaged (mean radius 0).
    """
    path = Path(path)
    names = ["radius", "mass"] + [f"f_p_ave[{k}]" for k in range(1, len(ATOM_PROFILE_VALUES) + 1)]
    steps, rows = [], []
    edges = chunk_lo + chunk_width * np.arange(n_chunks + 1)
    if path.stat().st_size == 0:  # an unstable run's placeholder
        empty_rows = np.zeros((0, n_chunks))
        return ChunkProfiles(np.zeros(0, np.int64), edges[:-1], edges[1:], empty_rows,
                             {short: empty_rows for short in PROFILE_VALUES.values()})
    for step, columns, values in read_frames(path):
        if step == 0:
            continue
        a, m, r, mrr, mrt, mtt, vr, vt, vr2, vrvt, vt2 = (values[:, column(columns, c, path)] for c in names)
        if not (r > 0).all():
            raise DumpError(f"{path}: frame at step {step} holds particles with mean radius 0 (nothing "
                            "averaged); expected each particle's means over the interval ending there")
        k = np.floor((r - chunk_lo) / chunk_width).astype(np.int64)
        keep = (k >= 0) & (k < n_chunks)
        k = k[keep]

        def chunk_sum(v: np.ndarray | None = None) -> np.ndarray:
            return np.bincount(k, None if v is None else v[keep], minlength=n_chunks).astype(float)

        rows.append({"count": chunk_sum(), "mrr": chunk_sum(mrr), "mrt": chunk_sum(mrt), "mtt": chunk_sum(mtt),
                     "area": chunk_sum(np.pi * a * a), "radius": chunk_sum(a), "v_t": chunk_sum(vt),
                     "mass": chunk_sum(m), "m_vr": chunk_sum(m * vr), "m_vt": chunk_sum(m * vt),
                     "m_vr2": chunk_sum(m * vr2), "m_vrvt": chunk_sum(m * vrvt), "m_vt2": chunk_sum(m * vt2)})
        steps.append(step)
    stacked = {key: np.array([row[key] for row in rows]).reshape(len(rows), n_chunks) for key in
               ("count", *PROFILE_VALUES.values())}
    count = stacked.pop("count")
    return ChunkProfiles(np.array(steps, dtype=np.int64), edges[:-1], edges[1:], count, stacked)
