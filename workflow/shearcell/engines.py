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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd

from . import __version__, atomic
from .dumps import DumpError, read_frames

INSTALL_HINT = {"lammps": "pip install 'lammps[mpi]'"}
EXECUTABLE = {"lammps": "lmp"}
_ERROR_LINE = re.compile(r"^(ERROR|Last command).*")
_VERSION = re.compile(r"^LAMMPS \((.+)\)")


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
        and the total z torque ``tqz [N m]``.
    contacts : pandas.DataFrame
        One row per touching pair: ``i, j`` (ids), ``fx, fy`` total contact
        force on i [N], ``bx, by`` = x_i - x_j [m].
    walls : pandas.DataFrame
        One row per particle-ring contact: ``id``, ``wall`` (0 inner, 1 outer),
        ``fx, fy`` force of the ring on the particle [N], ``cx, cy`` contact
        point on the ring surface [m].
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


def command(engine: str, deck: str, mpi: str = "", tasks: int = 1) -> list[str]:
    """The command line that runs ``deck`` (serial, or ``mpi -n tasks`` when mpi is set)."""
    cmd = [executable(engine), "-in", deck, "-log", "log.lammps"]
    if mpi and tasks > 1:
        cmd = shlex.split(mpi) + ["-n", str(int(tasks))] + cmd
    return cmd


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _progress(line: str, n_steps: int, label: str, shown: list[int], err: TextIO) -> None:
    parts = line.split()
    if len(parts) != 4 or not parts[0].isdigit():
        return
    step = int(parts[0])
    pct = int(100 * step / max(n_steps, 1))
    if pct >= shown[0] + 10 or step == n_steps:
        shown[0] = pct - pct % 10
        try:
            remain = float(parts[3])
        except ValueError:
            remain = float("nan")
        err.write(f"[{label}] {pct:3d}%  t = {float(parts[1]):.4g} s  KE = {float(parts[2]):.3g} J"
                  f"  ~{remain:.0f} s left\n")
        err.flush()


def run(engine: str, run_dir: str | Path, deck: str, log_path: str | Path, *, n_steps: int,
        n_atoms: int, label: str = "", mpi: str = "", tasks: int = 1,
        meta_path: str | Path | None = None) -> dict[str, Any]:
    """Run a rendered deck in ``run_dir``; stream the engine's output to ``log_path``.

    Progress (percentage, simulated time, kinetic energy, time left) is written
    to stderr every 10 %. On success the run's metadata (engine version,
    command, wall time, atom-steps/s, package version, git commit) is written
    to ``meta_path`` and returned.

    Raises
    ------
    EngineError
        If the engine is missing, exits non-zero or prints an ERROR line; the
        message carries the engine's error line.
    """
    run_dir = Path(run_dir)
    cmd = command(engine, deck, mpi=mpi, tasks=tasks)
    env = dict(os.environ)
    # the venv's lib/ holds the MPI and LAMMPS shared libraries
    lib = Path(sys.executable).parent.parent / "lib"
    env["LD_LIBRARY_PATH"] = f"{lib}:{env['LD_LIBRARY_PATH']}" if env.get("LD_LIBRARY_PATH") else str(lib)
    version, errors, shown = None, [], [-10]
    t0 = _time.time()
    with open(log_path, "a") as log:
        log.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
        proc = subprocess.Popen(cmd, cwd=run_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, env=env, stdin=subprocess.DEVNULL)
        assert proc.stdout is not None
        for line in proc.stdout:
            log.write(line)
            if version is None and (m := _VERSION.match(line)):
                version = m.group(1)
            if _ERROR_LINE.match(line):
                errors.append(line.strip())
            _progress(line, n_steps, label, shown, sys.stderr)
        rc = proc.wait()
    wall = _time.time() - t0
    if rc != 0 or any(e.startswith("ERROR") for e in errors):
        detail = "; ".join(errors) if errors else f"exit status {rc}, no ERROR line (see {log_path})"
        raise EngineError(f"{engine} run in {run_dir} failed: {detail}")
    meta = {
        "engine": engine,
        "engine_version": version,
        "command": cmd,
        "ranks": tasks if mpi and tasks > 1 else 1,
        "n_atoms": n_atoms,
        "n_steps": n_steps,
        "wall_time_s": wall,
        "atom_steps_per_s": n_atoms * n_steps / wall if wall > 0 else None,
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
                 "c_stress[1]": "sxx", "c_stress[2]": "syy", "c_stress[4]": "sxy", "tqz": "tqz"}
_WALLS = (("f_wall_in", 0), ("f_wall_out", 1))


def _col(columns: list[str], name: str, path: Path) -> int:
    try:
        return columns.index(name)
    except ValueError:
        raise DumpError(f"{path}: column {name!r} missing (found {', '.join(columns)})") from None


def read_lammps(run_dir: str | Path, timestep: float) -> Iterator[Frame]:
    """Frames of a LAMMPS run written by the shearcell deck.

    Parameters
    ----------
    run_dir : str or Path
        Folder holding ``atoms.dump`` and, when stresses were dumped, ``contacts.dump``.
    timestep : float
        The run's time step [s], to turn steps into simulated time.
    """
    run_dir = Path(run_dir)
    atoms_path, contacts_path = run_dir / "atoms.dump", run_dir / "contacts.dump"
    contact_frames = read_frames(contacts_path) if contacts_path.exists() else None
    for step, columns, values in read_frames(atoms_path):
        keep = [c for c in columns if c in _ATOM_COLUMNS]
        atoms = pd.DataFrame(values[:, [columns.index(c) for c in keep]],
                             columns=[_ATOM_COLUMNS[c] for c in keep])
        atoms[["id", "type"]] = atoms[["id", "type"]].astype(np.int64)
        walls = []
        for prefix, code in _WALLS:
            if f"{prefix}[1]" not in columns:
                continue
            touch = values[:, _col(columns, f"{prefix}[1]", atoms_path)] > 0
            idx = [_col(columns, f"{prefix}[{k}]", atoms_path) for k in (2, 3, 5, 6)]
            w = values[touch][:, idx]
            walls.append(pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": code,
                                       "fx": w[:, 0], "fy": w[:, 1], "cx": w[:, 2], "cy": w[:, 3]}))
        walls_df = (pd.concat(walls, ignore_index=True) if walls else
                    pd.DataFrame({k: pd.Series(dtype=float) for k in ("id", "wall", "fx", "fy", "cx", "cy")}))
        if contact_frames is not None:
            try:
                cstep, _, cv = next(contact_frames)
            except StopIteration:
                raise DumpError(f"{contacts_path}: ends before step {step} of {atoms_path}") from None
            if cstep != step:
                raise DumpError(f"{contacts_path}: step {cstep} where {atoms_path} has step {step}")
            if cv.shape[1] != 8:
                raise DumpError(f"{contacts_path}: expected 8 columns, found {cv.shape[1]}")
            contacts = pd.DataFrame({"i": cv[:, 0].astype(np.int64), "j": cv[:, 1].astype(np.int64),
                                     "fx": cv[:, 2] + cv[:, 4], "fy": cv[:, 3] + cv[:, 5],
                                     "bx": cv[:, 6], "by": cv[:, 7]})
        else:
            contacts = pd.DataFrame({k: pd.Series(dtype=float) for k in ("i", "j", "fx", "fy", "bx", "by")})
        yield Frame(time=step * timestep, atoms=atoms, contacts=contacts, walls=walls_df)


READERS = {"lammps": read_lammps}
