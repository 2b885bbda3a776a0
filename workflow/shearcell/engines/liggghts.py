"""LIGGGHTS 3.8 (from Debian, ``apt-get install liggghts``): material types, its 2D conventions, its dumps.

Facts measured on this engine are in docs/engines.md.
"""

from __future__ import annotations

import math
import os
import re
import shlex
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .. import contact
from . import alarms
from ..safe import number
from .base import Engine, Frame, Wall
from .readers import column, read, ring_contacts

if TYPE_CHECKING:
    from ..scene import Scene

#: Ring walls of the deck (``store_force`` arrays) and their codes.
RING_FIXES = (("f_force_wall_in", Wall.INNER), ("f_force_wall_out", Wall.OUTER))
#: Floor and lid of the monolayer deck.
BASE_FIXES = ("f_force_wall_floor", "f_force_wall_lid")
#: Debian's launcher of the OpenMPI its LIGGGHTS is linked against.
OPENMPI = "mpirun.openmpi"
#: Launcher names that stand for "the MPI's own launcher": for LIGGGHTS, Debian's OpenMPI one.
GENERIC_LAUNCHERS = ("mpiexec", "mpirun")
#: OpenMPI's launchers, which refuse to start as root without :data:`AS_ROOT`.
OPENMPI_LAUNCHERS = (OPENMPI, "mpiexec.openmpi", "orterun")
AS_ROOT = "--allow-run-as-root"
#: The line the deck prints (one word: it is quoted three deep) before it quits when the servo wall passed R_max.
SERVO_HALT = "ERROR:servo_wall_past_max_outer_radius"
#: The outer cylinder is made again at the servo wall's radius at least this many times per pressure time t_P.
SERVO_MOVES_PER_PRESSURE_TIME = 50
#: Fewer steps between the cylinder's moves are refused: each move sets the whole run up again.
MIN_SERVO_EVERY = 5


class Liggghts(Engine):
    """The LIGGGHTS adapter."""

    name = "liggghts"
    executable_name = "liggghts"
    install_hint = "apt-get install liggghts"
    template = "liggghts.in.j2"
    version_line = re.compile(r"^LIGGGHTS \((?:Version )?(.+?)(?:,.*)?\)")
    setup_line = "Setting up run"  # 3.8.0: "Setting up run at <date>", no integrator named
    #: Its 2D ``nve/sphere`` integrates discs.
    planar_inertias = ("disc",)
    #: LIGGGHTS 3.8.0 (a fork of LAMMPS from before 2014) has no ``compute chunk/atom``;
    #: its region sums (``reduce/region``, one loop over the atoms per region) cost more
    #: than the run itself at the circles' sampling rate.
    no_circle_sums = "not sampled: LIGGGHTS 3.8.0 has no compute chunk/atom (docs/engines.md)"
    #: Without chunks, each particle's means over a snapshot interval (fix ave/atom), put
    #: into the chunks by shearcell at the particle's mean distance from the axis.
    per_atom_profiles = True

    def program(self) -> list[str]:
        """``stdbuf -oL`` and the executable, where coreutils' stdbuf is found.

        3.8.0 block-buffers its output to a pipe: the progress lines of the
        tiny test run came in two bursts, and an ERROR line printed before an
        MPI abort was lost with the buffer. Line-buffered, they come as printed.
        """
        stdbuf = shutil.which("stdbuf")
        return ([stdbuf, "-oL"] if stdbuf else []) + [self.executable()]

    def refuse(self, scene: "Scene") -> str | None:
        """Its 2D ``nve/sphere`` integrates discs (``inertia: disc``); a servo needs an interval to move its ring in."""
        if scene.inertia not in self.planar_inertias and not scene.monolayer:
            return (f"scene.inertia = {scene.inertia} is not available with engine liggghts (its 2D "
                    f"nve/sphere integrates discs); allowed: {', '.join(self.planar_inertias)}")
        if scene.pressure_controlled and self.servo_every(scene) is None:
            return (f"scene.pressure = {scene.pressure:g} with engine liggghts: the snapshot interval of "
                    f"{scene.sample_every} steps has no divisor from {MIN_SERVO_EVERY} to {_servo_limit(scene)} (t_P/"
                    f"{SERVO_MOVES_PER_PRESSURE_TIME}) prime to the torque samples' {scene.torque_every} steps "
                    "to move the outer ring in (docs/engines.md); allowed: another sample_interval, a lower "
                    "pressure, or engine lammps")
        return None

    def numerical_reason(self, errors: list[str]) -> str | None:
        """Numerical errors, and the deck's servo limit explained (its ERROR line, then exit status 1)."""
        for line in errors:
            if line.startswith(SERVO_HALT):
                return alarms.servo_reason(line)
        return alarms.engine_reason(errors)

    def launcher(self, mpi: str) -> list[str]:
        """The launcher of Debian's OpenMPI for a plain ``mpiexec`` or ``mpirun``; any other as given.

        Debian's LIGGGHTS is linked against OpenMPI. With the venv active, the
        ``mpiexec`` first on PATH is the MPICH of ``lammps[mpi]``, which starts
        N serial copies of it (each ``on 1 procs``, all writing the same
        files), so ``mpiexec`` and ``mpirun`` become ``mpirun.openmpi`` (where
        that is missing: the first of the name on PATH outside the venv). A
        path (``/opt/ompi/bin/mpirun``), ``srun`` and any other launcher are
        taken as given. OpenMPI (a launcher of that name, or one that links to
        Debian's ``orterun``) refuses to start as root without
        ``--allow-run-as-root``, which is added for root only.
        """
        words = shlex.split(mpi)
        name = words[0]
        if name in GENERIC_LAUNCHERS:
            venv_bin = str(Path(sys.executable).parent)
            outside = os.pathsep.join(d for d in os.environ.get("PATH", "").split(os.pathsep)
                                      if d and os.path.abspath(d) != os.path.abspath(venv_bin))
            found = shutil.which(OPENMPI)
            name = OPENMPI if found else name
            words[0] = found or shutil.which(name, path=outside) or name
        else:
            words[0] = shutil.which(name) or name
        openmpi = {Path(name).name, Path(os.path.realpath(words[0])).name} & set(OPENMPI_LAUNCHERS)
        if openmpi and os.geteuid() == 0 and AS_ROOT not in words:
            words.insert(1, AS_ROOT)
        return words

    def restitution(self, damping: float) -> float:
        """Its Hertz dashpot needs another e for the same damping (see :mod:`shearcell.contact`)."""
        return contact.restitution_for_beta_dashpot(damping)

    def atom_types(self, scene: "Scene") -> int:
        """Material types: particles 1, inner ring 2, outer ring 3, floor and lid 4 (monolayer)."""
        return 4 if scene.monolayer else 3

    def data_density(self, scene: "Scene", radius: float) -> float:
        """In 2D it computes the mass as pi r^2 rho, so it gets rho 4 r / 3 (in 3D the sphere's)."""
        if not scene.monolayer:
            return float(contact.sphere_mass(radius, scene.density)) / (np.pi * radius**2)
        return scene.density

    def deck_values(self, scene: "Scene", monolayer: bool) -> dict[str, Any]:
        """The walls whose ``store_force`` arrays the atom dump lists, and the friction per pair of types.

        The friction matrix holds deck variables of fixed names: particles 1,
        inner ring 2, outer ring 3, floor and lid 4 (monolayer only); walls only
        touch particles, so only row and column 1 matter.
        """
        partners = ["${mu}", "${mu_in}", "${mu_out}"] + (["${mu_base}"] if monolayer else [])
        servo = ({"servo_every": number(self.servo_every(scene), "servo_every"), "servo_halt": SERVO_HALT}
                 if scene.pressure_controlled else {})
        return {**servo, "walls": ["wall_in", "wall_out"] + (["wall_floor", "wall_lid"] if monolayer else []),
                "friction_matrix": [partners] + [[p] + ["0"] * (len(partners) - 1) for p in partners[1:]]}

    @staticmethod
    def servo_every(scene: "Scene") -> int | None:
        """Steps between the outer cylinder's moves to the servo wall's radius (None: no such interval).

        LIGGGHTS's primitive cylinder has a fixed radius, so the deck makes it
        again at the wall's radius every this many steps (the wall itself moves
        at every step, as on LAMMPS). Taken: the largest divisor of the
        snapshot interval (so that snapshots, restarts and segment ends fall on
        a move) that is

        * within 1/:data:`SERVO_MOVES_PER_PRESSURE_TIME` of the pressure time
          t_P: between moves the wall is pushed against a cylinder that does
          not follow it, and at t_P/8 the test cell's wall ran away to the
          box's edge;
        * prime to the steps between the torque samples, which also sample
          the wall's push for the servo: each move resets the ring's contacts'
          tangential history, and the torque takes about a collision time to
          build up again, so the samples must fall on every step of the
          interval alike (at 60 steps with samples every 12, the servo read
          its push at five phases only, and the standard cell's wall pumped
          the packing to five times its kinetic energy; docs/engines.md); the
          profiles' samples, fewer, at phases at most half a collision time
          (half the torque samples' steps) apart;
        * at least :data:`MIN_SERVO_EVERY`.
        """
        n, limit = scene.sample_every, _servo_limit(scene)
        divisors = {d for k in range(1, math.isqrt(n) + 1) if n % k == 0 for d in (k, n // k)}
        fit = [d for d in divisors if MIN_SERVO_EVERY <= d <= limit
               and math.gcd(d, scene.torque_every) == 1
               and math.gcd(d, scene.profile_every) <= scene.torque_every // 2]
        return max(fit, default=None)

    def read_frames(self, run_dir: str | Path, timestep: float,
                    ring_radii: tuple[float, float], outer_moves: bool = False) -> Iterator[Frame]:
        """Frames of a LIGGGHTS run written by the shearcell deck.

        Its primitive walls report each particle's ring force (``store_force``)
        but no contact point; on a cylinder of radius R it is ``R x / |x|``.
        Contact dumps have 12 columns (pos id force, the deck's), or 26 from
        decks before shearcell 0.2.0 (also force_normal force_tangential torque
        history contactArea delta).

        Parameters
        ----------
        run_dir : str or Path
            Folder holding ``atoms.dump`` and ``contacts.dump``.
        timestep : float
            The run's time step [s].
        ring_radii : tuple of float
            Inner and outer ring radius [m].
        outer_moves : bool
            The outer ring is the servo wall (pressure control): its contacts lie
            on the particles' surfaces, at ``(|x| + r) x / |x|`` (to the overlap),
            not on the mean radius.
        """
        rings = (ring_radii[0], None if outer_moves else ring_radii[1])
        return read(run_dir, timestep, _walls_reader(rings), _contacts, (12, 26))


def _servo_limit(scene: "Scene") -> int:
    """The most steps between the servo cylinder's moves: t_P / :data:`SERVO_MOVES_PER_PRESSURE_TIME`."""
    return int(scene.pressure_time / (SERVO_MOVES_PER_PRESSURE_TIME * scene.timestep))


def _walls_reader(ring_radii: tuple[float, float | None]):
    """The ring, floor and lid contacts of one LIGGGHTS atom frame (a ring radius None: on the particle's surface)."""

    def walls_of(columns: list[str], values: np.ndarray, atoms: pd.DataFrame, path: Path) -> list[pd.DataFrame]:
        x, y = atoms["x"].to_numpy(), atoms["y"].to_numpy()
        walls = []
        for (prefix, code), ring in zip(RING_FIXES, ring_radii):
            if f"{prefix}[1]" not in columns:
                continue
            k = (1, 2, 3) if f"{prefix}[3]" in columns else (1, 2)
            walls.append(ring_contacts(atoms, values[:, [column(columns, f"{prefix}[{i}]", path) for i in k]],
                                       int(code), ring))
        for prefix in BASE_FIXES:  # floor and lid: the contact lies on the particle's axis
            if f"{prefix}[1]" not in columns:
                continue
            f = values[:, [column(columns, f"{prefix}[{k}]", path) for k in (1, 2, 3)]]
            touch = (f != 0).any(axis=1)
            walls.append(pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": int(Wall.BASE),
                                       "fx": f[touch, 0], "fy": f[touch, 1], "fz": f[touch, 2],
                                       "cx": x[touch], "cy": y[touch]}))
        return walls

    return walls_of


def _contacts(cv: np.ndarray) -> pd.DataFrame:
    """Pair contacts of a LIGGGHTS contact frame: pos (x_i y_i z_i x_j y_j z_j), id (i j periodic), force on i."""
    return pd.DataFrame({"i": cv[:, 6].astype(np.int64), "j": cv[:, 7].astype(np.int64),
                         "fx": cv[:, 9], "fy": cv[:, 10],
                         "bx": cv[:, 0] - cv[:, 3], "by": cv[:, 1] - cv[:, 4], "bz": cv[:, 2] - cv[:, 5]})
