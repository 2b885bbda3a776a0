"""What differs per engine: finding and running it, its version, and reading its dumps.

Each engine's dumps are read into one frame format, :class:`Frame`, so that
everything downstream (force moments, bins, tables) has one code path.
"""

from __future__ import annotations

import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import time as _time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd

from . import __version__, atomic, resume, stability
from .dumps import DumpError, read_frames

INSTALL_HINT = {"lammps": "pip install 'lammps[mpi]'", "liggghts": "apt-get install liggghts"}
EXECUTABLE = {"lammps": "lmp", "liggghts": "liggghts"}
_ERROR_LINE = re.compile(r"^(ERROR|Last command).*")
_VERSION = re.compile(r"^(?:LAMMPS|LIGGGHTS) \((?:Version )?(.+?)(?:,.*)?\)")


class EngineError(RuntimeError):
    """The engine is missing, or a run ended with an error."""


@dataclass(frozen=True)
class Frame:
    """One snapshot in the engine-independent format.

    Attributes
    ----------
    time : float
        Simulated time [s].
    atoms : pandas.DataFrame
        One row per particle: ``id, type, radius [m], mass [kg], x, y [m],
        vx, vy [m/s], omega [rad/s]`` and, where the engine dumps them, its
        pair-force stress x area ``sxx, syy, sxy [N m]`` (``sxy`` = sum of l_x f_y)
        and the total z torque ``tqz [N m]``; in the monolayer mode also
        ``z [m], vz [m/s], omega_x, omega_y [rad/s]``.
    contacts : pandas.DataFrame
        One row per touching pair: ``i, j`` (ids), ``fx, fy`` total contact
        force on i [N], ``bx, by`` = x_i - x_j [m] (and ``bz`` in the monolayer mode).
    walls : pandas.DataFrame
        One row per particle-wall contact: ``id``, ``wall`` (0 inner ring,
        1 outer ring, 2 floor or lid), ``fx, fy, fz`` force of the wall on the
        particle [N] (fz 0 where not dumped: the LAMMPS deck dumps the rings'
        x and y only), ``cx, cy`` contact point [m].
    """

    time: float
    atoms: pd.DataFrame
    contacts: pd.DataFrame
    walls: pd.DataFrame


def executable(engine: str) -> str:
    """Path of the engine's executable; :class:`EngineError` with the install command if missing."""
    name = EXECUTABLE[engine]
    found = shutil.which(name) or shutil.which(name, path=str(Path(sys.executable).parent))
    if not found:
        raise EngineError(f"{engine} executable '{name}' not found; install it with: {INSTALL_HINT[engine]}")
    return found


def command(engine: str, deck: str, mpi: str = "", tasks: int = 1, log: str = "log.lammps",
            variables: dict[str, str] | None = None) -> list[str]:
    """The command line that runs ``deck`` (serial, or ``mpi -n tasks`` when mpi is set).

    ``variables`` become ``-var NAME VALUE`` (names and values chosen by the
    runner, never taken from a config).
    """
    cmd = [executable(engine), "-in", deck, "-log", log]
    for name, value in (variables or {}).items():
        cmd += ["-var", name, value]
    if mpi and tasks > 1:
        launcher = shlex.split(mpi)
        # LAMMPS from PyPI is linked against the MPICH that lammps[mpi] brings:
        # its mpiexec, beside the venv's python, comes before any other on PATH
        # (Debian's OpenMPI, pulled in by LIGGGHTS, cannot launch it)
        if engine == "lammps":
            launcher[0] = shutil.which(launcher[0], path=str(Path(sys.executable).parent)) or launcher[0]
        launcher[0] = shutil.which(launcher[0]) or launcher[0]
        cmd = launcher + ["-n", str(int(tasks))] + cmd
    return cmd


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@dataclass
class _Progress:
    """What the progress lines have shown (the last percentage), and the wall time and step of the engine's first line."""

    shown: int = -10
    t0: float = field(default_factory=_time.perf_counter)
    first_step: int | None = None


def _progress(line: str, n_steps: int, label: str, state: _Progress, err: TextIO) -> None:
    """Every 10 % of the steps, a line with the simulated time, kinetic energy and wall time left.

    The time left is extrapolated from the pace since the engine's first
    progress line (a resumed run starts at its restart step); the engine's own
    ``cpuremain`` covers only one ``run ... every`` segment of the LAMMPS deck.
    """
    parts = line.split()
    if len(parts) != 4 or not parts[0].isdigit():
        return
    step = int(parts[0])
    if state.first_step is None:
        state.first_step, state.t0 = step, _time.perf_counter()
    pct = int(100 * step / max(n_steps, 1))
    if pct >= state.shown + 10 or (step == n_steps and state.shown < 100):
        state.shown = pct - pct % 10
        done = step - state.first_step
        left = (f"  ~{(_time.perf_counter() - state.t0) * (n_steps - step) / done:.0f} s left"
                if done > 0 else "")
        err.write(f"[{label}] {pct:3d}%  t = {float(parts[1]):.4g} s  KE = {float(parts[2]):.3g} J{left}\n")
        err.flush()


@dataclass
class _Segment:
    rc: int
    errors: list[str]
    version: str | None
    started: bool  # the engine reached its time loop


def engine_environment() -> dict[str, str]:
    """The environment the engines run in: this one, with the venv's ``lib/`` on ``LD_LIBRARY_PATH``.

    That folder holds the MPI and LAMMPS shared libraries of ``lammps[mpi]``,
    which the bundled binary needs when it is called without the ``lmp``
    console script.
    """
    env = dict(os.environ)
    lib = Path(sys.executable).parent.parent / "lib"
    env["LD_LIBRARY_PATH"] = f"{lib}:{env['LD_LIBRARY_PATH']}" if env.get("LD_LIBRARY_PATH") else str(lib)
    return env


def _stream(cmd: list[str], run_dir: Path, log_path: str | Path, n_steps: int, label: str) -> _Segment:
    env = engine_environment()
    version, errors, progress, started = None, [], _Progress(), False
    with open(log_path, "a") as log:
        log.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
        log.flush()
        proc = subprocess.Popen(cmd, cwd=run_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, errors="replace", env=env, stdin=subprocess.DEVNULL)
        assert proc.stdout is not None
        for line in proc.stdout:
            log.write(line)
            if version is None and (m := _VERSION.match(line)):
                version = m.group(1)
            if line.startswith("Setting up Verlet run"):
                started = True
            if _ERROR_LINE.match(line):
                errors.append(line.strip())
            _progress(line, n_steps, label, progress, sys.stderr)
        rc = proc.wait()
    return _Segment(rc, errors, version, started)


def _failed(seg: _Segment) -> bool:
    return seg.rc != 0 or any(e.startswith("ERROR") for e in seg.errors)


def run(engine: str, run_dir: str | Path, deck: str, log_path: str | Path, *, n_steps: int,
        n_atoms: int, label: str = "", mpi: str = "", tasks: int = 1,
        meta_path: str | Path | None = None, resume_deck: str | None = None) -> dict[str, Any]:
    """Run a rendered deck in ``run_dir``; stream the engine's output to ``log_path``.

    Progress (percentage, simulated time, kinetic energy, time left) is written
    to stderr every 10 %. With ``resume_deck``, a run that was killed resumes
    from its newest restart file (see :mod:`shearcell.resume`); a restart file
    the engine cannot read is skipped for the one before it. On success the
    run's metadata (engine version, command, wall time, atom-steps/s, resumed
    segments, package version, git commit) is written to ``meta_path`` and returned.

    A run that stops on numerical trouble (lost atoms, non-finite output; see
    :mod:`shearcell.stability`) is not an error: its metadata says
    ``status: unstable`` with the engine's line as ``reason``.

    Raises
    ------
    EngineError
        If the engine is missing, or exits non-zero or prints an ERROR line for
        any other reason; the message carries the engine's error line.
    """
    run_dir = Path(run_dir)
    attempts: list[tuple[int, Path] | None] = list(resume.candidates(run_dir, deck)) if resume_deck else []
    if not resume_deck:
        resume.clear(run_dir)
    attempts.append(None)  # finally: from the start
    t0 = _time.time()
    for attempt in attempts:
        if attempt is None:
            start = 0
            resume.prepare_resume(run_dir, 0)
            cmd = command(engine, deck, mpi=mpi, tasks=tasks, log="log.lammps.part0")
        else:
            start, restart_file = attempt
            resume.prepare_resume(run_dir, start)
            cmd = command(engine, resume_deck, mpi=mpi, tasks=tasks, log=f"log.lammps.part{start}",
                          variables={"restart_file": restart_file.name})
        seg = _stream(cmd, run_dir, log_path, n_steps, label)
        if not _failed(seg) or stability.engine_reason(seg.errors):
            break
        if attempt is not None and not seg.started:
            with open(log_path, "a") as log:
                log.write(f"shearcell: cannot resume from {attempt[1].name}; trying an older restart\n")
            attempt[1].unlink()
            continue
        detail = "; ".join(seg.errors) if seg.errors else f"exit status {seg.rc}, no ERROR line (see {log_path})"
        raise EngineError(f"{engine} run in {run_dir} failed: {detail}")
    wall = _time.time() - t0
    resume.finish(run_dir)
    reason = stability.engine_reason(seg.errors) if _failed(seg) else None
    log_file = run_dir / "log.lammps"
    if reason is None and log_file.exists():
        reason = stability.thermo_reason(log_file.read_text())
    if reason is not None:
        # numerical trouble is a result, not a failure: the run is marked and
        # left out of averages, and the rest of the study goes on
        for name in resume.DUMPS + ("log.lammps",):
            (run_dir / name).touch()
        sys.stderr.write(f"[{label}] unstable: {reason}\n")
    meta = {
        "engine": engine,
        "status": "unstable" if reason else "ok",
        "reason": reason,
        "engine_version": seg.version,
        "command": cmd,
        "ranks": tasks if mpi and tasks > 1 else 1,
        "n_atoms": n_atoms,
        "n_steps": n_steps,
        "resumed_from_step": start,
        "wall_time_s": wall,
        "atom_steps_per_s": n_atoms * (n_steps - start) / wall if wall > 0 else None,
        "shearcell_version": __version__,
        "git_commit": _git_commit(),
        "host": platform.node(),
        "python": platform.python_version(),
        "finished": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if meta_path is not None:
        atomic.write_json(meta_path, meta)
    return meta


# ---- readers ---------------------------------------------------------------

_ATOM_COLUMNS = {"id": "id", "type": "type", "radius": "radius", "mass": "mass", "x": "x", "y": "y",
                 "vx": "vx", "vy": "vy", "omegaz": "omega",
                 "c_stress[1]": "sxx", "c_stress[2]": "syy", "c_stress[4]": "sxy", "tqz": "tqz",
                 # monolayer mode only
                 "z": "z", "vz": "vz", "omegax": "omega_x", "omegay": "omega_y"}
#: Wall fixes of the LAMMPS deck and their codes in Frame.walls (2: floor and lid).
_WALLS = (("f_wall_in", 0), ("f_wall_out", 1), ("f_wall_base", 2))


def _col(columns: list[str], name: str, path: Path) -> int:
    try:
        return columns.index(name)
    except ValueError:
        raise DumpError(f"{path}: column {name!r} missing (found {', '.join(columns)})") from None


_WALL_COLUMNS = ("id", "wall", "fx", "fy", "fz", "cx", "cy")
_CONTACT_COLUMNS = ("i", "j", "fx", "fy", "bx", "by")


def _empty(columns: tuple[str, ...]) -> pd.DataFrame:
    return pd.DataFrame({k: pd.Series(dtype=float) for k in columns})


def _read(run_dir: str | Path, timestep: float, walls_of, contacts_of, contact_columns: int) -> Iterator[Frame]:
    """The frame loop both engines share: atoms, then the engine's ring and pair contacts.

    ``walls_of(columns, values, atoms, path)`` returns the ring contacts of an
    atom frame; ``contacts_of(values)`` turns a contact frame into the pair
    contacts; ``contact_columns`` is the width a contact frame must have.
    """
    run_dir = Path(run_dir)
    atoms_path, contacts_path = run_dir / "atoms.dump", run_dir / "contacts.dump"
    contact_frames = read_frames(contacts_path) if contacts_path.exists() and contacts_path.stat().st_size else None
    for step, columns, values in read_frames(atoms_path):
        keep = [c for c in columns if c in _ATOM_COLUMNS]
        atoms = pd.DataFrame(values[:, [columns.index(c) for c in keep]],
                             columns=[_ATOM_COLUMNS[c] for c in keep])
        atoms[["id", "type"]] = atoms[["id", "type"]].astype(np.int64)
        walls = walls_of(columns, values, atoms, atoms_path)
        walls_df = pd.concat(walls, ignore_index=True) if walls else _empty(_WALL_COLUMNS)
        contacts = _empty(_CONTACT_COLUMNS)
        if contact_frames is not None:
            try:
                cstep, _, cv = next(contact_frames)
            except StopIteration:
                raise DumpError(f"{contacts_path}: ends before step {step} of {atoms_path}") from None
            if cstep != step:
                raise DumpError(f"{contacts_path}: step {cstep} where {atoms_path} has step {step}")
            if cv.shape[1] not in contact_columns:
                raise DumpError(f"{contacts_path}: expected {' or '.join(map(str, contact_columns))} "
                                f"columns, found {cv.shape[1]}")
            contacts = contacts_of(cv)
        yield Frame(time=step * timestep, atoms=atoms, contacts=contacts, walls=walls_df)


def _ring_contacts(atoms: pd.DataFrame, force: np.ndarray, code: int, ring: float) -> pd.DataFrame:
    """Ring contacts from each atom's ring force (``force``: n x 2 or n x 3; 0 where none touches).

    On a cylinder of radius ``ring`` about the z axis the contact point lies at
    ``ring x / |x|``, at the particle's height.
    """
    x, y = atoms["x"].to_numpy(), atoms["y"].to_numpy()
    touch = (force != 0).any(axis=1)
    scale = ring / np.hypot(x[touch], y[touch])
    return pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": code,
                         "fx": force[touch, 0], "fy": force[touch, 1],
                         "fz": force[touch, 2] if force.shape[1] > 2 else 0.0,
                         "cx": x[touch] * scale, "cy": y[touch] * scale})


def read_lammps(run_dir: str | Path, timestep: float, ring_radii: tuple[float, float]) -> Iterator[Frame]:
    """Frames of a LAMMPS run written by the shearcell deck.

    The deck dumps each particle's ring force (``v_fx_ring v_fy_ring``, from
    ``fix store/force``): it belongs to the ring the particle is nearer to,
    and its contact point lies on that ring, radially out from the centre.
    Dumps of decks before shearcell 0.4.1 hold the ring walls' contact arrays
    (``f_wall_in[k]``) instead; both are read. A dump that holds both forms
    (a hand-edited deck) has its ring contacts read once, from the stored force.

    Parameters
    ----------
    run_dir : str or Path
        Folder holding ``atoms.dump`` and, when stresses were dumped, ``contacts.dump``.
    timestep : float
        The run's time step [s], to turn steps into simulated time.
    ring_radii : tuple of float
        Inner and outer ring radius [m].
    """
    middle = 0.5 * (ring_radii[0] + ring_radii[1])

    def walls_of(columns, values, atoms, path):
        walls = []
        stored = "v_fx_ring" in columns
        if stored:
            force = values[:, [_col(columns, c, path) for c in ("v_fx_ring", "v_fy_ring")]]
            inner = np.hypot(atoms["x"].to_numpy(), atoms["y"].to_numpy()) < middle
            for code, (side, ring) in enumerate(zip((inner, ~inner), ring_radii)):
                walls.append(_ring_contacts(atoms[side], force[side], code, ring))
        for prefix, code in _WALLS:
            if f"{prefix}[1]" not in columns or (stored and code < 2):  # rings: read above already
                continue
            touch = values[:, _col(columns, f"{prefix}[1]", path)] > 0
            w = values[touch][:, [_col(columns, f"{prefix}[{k}]", path) for k in (2, 3, 5, 6)]]
            fz = values[touch, columns.index(f"{prefix}[4]")] if f"{prefix}[4]" in columns else 0.0
            walls.append(pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": code,
                                       "fx": w[:, 0], "fy": w[:, 1], "fz": fz, "cx": w[:, 2], "cy": w[:, 3]}))
        return walls

    def contacts_of(cv):
        # ids, normal force on i, tangential force on i, x_i - x_j: (x, y) in
        # 2D (8 columns), (x, y, z) in the monolayer mode (11 columns)
        if cv.shape[1] == 11:
            return pd.DataFrame({"i": cv[:, 0].astype(np.int64), "j": cv[:, 1].astype(np.int64),
                                 "fx": cv[:, 2] + cv[:, 5], "fy": cv[:, 3] + cv[:, 6],
                                 "bx": cv[:, 8], "by": cv[:, 9], "bz": cv[:, 10]})
        return pd.DataFrame({"i": cv[:, 0].astype(np.int64), "j": cv[:, 1].astype(np.int64),
                             "fx": cv[:, 2] + cv[:, 4], "fy": cv[:, 3] + cv[:, 5],
                             "bx": cv[:, 6], "by": cv[:, 7]})

    return _read(run_dir, timestep, walls_of, contacts_of, (8, 11))


_LIGGGHTS_WALLS = (("f_force_wall_in", 0), ("f_force_wall_out", 1))
#: Floor and lid of the LIGGGHTS monolayer deck (code 2 in Frame.walls).
_LIGGGHTS_BASE = ("f_force_wall_floor", "f_force_wall_lid")


def read_liggghts(run_dir: str | Path, timestep: float, ring_radii: tuple[float, float]) -> Iterator[Frame]:
    """Frames of a LIGGGHTS run written by the shearcell deck.

    LIGGGHTS's primitive walls report each particle's ring force (``store_force``)
    but no contact point; on a cylinder of radius R it is ``R x / |x|``.

    Parameters
    ----------
    run_dir : str or Path
        Folder holding ``atoms.dump`` and ``contacts.dump``.
    timestep : float
        The run's time step [s].
    ring_radii : tuple of float
        Inner and outer ring radius [m].
    """
    def walls_of(columns, values, atoms, path):
        x, y = atoms["x"].to_numpy(), atoms["y"].to_numpy()
        walls = []
        for (prefix, code), ring in zip(_LIGGGHTS_WALLS, ring_radii):
            if f"{prefix}[1]" not in columns:
                continue
            k = (1, 2, 3) if f"{prefix}[3]" in columns else (1, 2)
            walls.append(_ring_contacts(atoms, values[:, [_col(columns, f"{prefix}[{i}]", path) for i in k]],
                                        code, ring))
        for prefix in _LIGGGHTS_BASE:  # floor and lid: the contact lies on the particle's axis
            if f"{prefix}[1]" not in columns:
                continue
            f = values[:, [_col(columns, f"{prefix}[{k}]", path) for k in (1, 2, 3)]]
            touch = (f != 0).any(axis=1)
            walls.append(pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": 2,
                                       "fx": f[touch, 0], "fy": f[touch, 1], "fz": f[touch, 2],
                                       "cx": x[touch], "cy": y[touch]}))
        return walls

    def contacts_of(cv):
        # pos (x_i y_i z_i x_j y_j z_j), id (i j periodic), force on i (3), ...
        return pd.DataFrame({"i": cv[:, 6].astype(np.int64), "j": cv[:, 7].astype(np.int64),
                             "fx": cv[:, 9], "fy": cv[:, 10],
                             "bx": cv[:, 0] - cv[:, 3], "by": cv[:, 1] - cv[:, 4], "bz": cv[:, 2] - cv[:, 5]})

    # 12 columns (pos id force, the deck's), or 26 from decks before shearcell 0.2.0
    # (also force_normal force_tangential torque history contactArea delta)
    return _read(run_dir, timestep, walls_of, contacts_of, (12, 26))


def read_ring_torques(path: str | Path, timestep: float) -> pd.DataFrame | None:
    """The ring torques a deck with stress output writes (``ring_torque.dat``).

    Both engines write it with ``fix ave/time``: one row per snapshot interval,
    the time step at its end and the mean, over samples every
    ``Scene.torque_every`` steps in it, of the z torque of the inner ring, the
    outer ring and (monolayer mode) floor and lid together on the particles.

    Returns
    -------
    pandas.DataFrame or None
        ``step, time [s], torque_inner, torque_outer, torque_base [N m]``
        (``torque_base`` 0 in 2D); None when the file is missing.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        v = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise DumpError(f"{path}: not a ring-torque table ({exc})") from None
    if v.size == 0:
        v = np.zeros((0, 3))
    if v.shape[1] not in (3, 4):
        raise DumpError(f"{path}: expected 3 or 4 columns (step, inner, outer[, base]), found {v.shape[1]}")
    steps = v[:, 0].astype(np.int64)
    return pd.DataFrame({"step": steps, "time": steps * timestep, "torque_inner": v[:, 1],
                         "torque_outer": v[:, 2], "torque_base": v[:, 3] if v.shape[1] == 4 else 0.0})


def frames(scene, run_dir: str | Path) -> Iterator[Frame]:
    """Frames of a run of ``scene`` in ``run_dir``, read with its engine's reader."""
    if scene.engine == "liggghts":
        return read_liggghts(run_dir, scene.timestep, (scene.inner_radius, scene.outer_radius))
    return read_lammps(run_dir, scene.timestep, (scene.inner_radius, scene.outer_radius))
