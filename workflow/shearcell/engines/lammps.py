"""LAMMPS (from PyPI, ``lammps[mpi]``): the ring bands, its MPICH, its dumps.

Facts measured on this engine are in docs/engines.md.
"""

from __future__ import annotations

import math
import re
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

#: Width of the ring bands in particle diameters (:meth:`Lammps.band_width`).
BAND_DIAMETERS = 2.0
#: Speed an atom outside a ring band may reach, in impact speeds, before the
#: bands are regrouped (:meth:`Lammps.band_every`); particles rebound from the
#: ring at up to twice its speed.
BAND_SPEED_FACTOR = 4.0
#: The deck's fix halt on an atom that strayed towards a ring from outside its band.
BAND_HALT = "Fix halt condition for fix-id bands"
#: The deck's fix halt on the servo wall (pressure control) grown to the box's largest radius.
WALL_HALT = "Fix halt condition for fix-id wall_limit"
#: Wall fixes of the deck whose contact arrays older dumps hold, and their codes.
WALL_FIXES = (("f_wall_in", Wall.INNER), ("f_wall_out", Wall.OUTER), ("f_wall_base", Wall.BASE))


class Lammps(Engine):
    """The LAMMPS adapter."""

    name = "lammps"
    executable_name = "lmp"
    install_hint = "pip install 'lammps[mpi]'"
    template = "lammps.in.j2"
    version_line = re.compile(r"^LAMMPS \((.+?)(?:,.*)?\)")
    setup_line = "Setting up Verlet run"

    def native_executable(self) -> list[str]:
        """The ``lmp`` binary inside the ``lammps`` package (the console script is a Python wrapper)."""
        import lammps

        return [str(Path(lammps.__file__).parent / "lmp")]

    def launcher(self, mpi: str) -> list[str]:
        """The launcher, preferring the venv's own.

        LAMMPS from PyPI is linked against the MPICH that lammps[mpi] brings: its
        mpiexec, beside the venv's python, comes before any other on PATH
        (Debian's OpenMPI, pulled in by LIGGGHTS, cannot launch it).
        """
        launcher = super().launcher(mpi)
        name = mpi.split()[0]
        launcher[0] = shutil.which(name, path=str(Path(sys.executable).parent)) or launcher[0]
        return launcher

    def atom_types(self, scene: "Scene") -> int:
        """Particles 1; under pressure control the servo wall's atom 2 (the deck creates it)."""
        return 2 if scene.pressure_controlled else 1

    def restitution(self, damping: float) -> float:
        """``damping tsuji`` maps e back with Tsuji's fit: the e whose alpha is ``damping``."""
        return contact.restitution_from_tsuji_alpha(damping)

    # ---- the ring bands ---------------------------------------------------------
    @staticmethod
    def band_width(scene: "Scene") -> float:
        """Width of the band of atoms handed to each ring's wall fix [m]: :data:`BAND_DIAMETERS` d.

        LAMMPS's ``fix wall/gran/region`` visits every atom of its group at every
        step (and rotates the position of each for the inner ring): the deck
        hands it only the atoms whose centre lies within this distance of the
        ring, regrouped every :meth:`band_every` steps (docs/engines.md).
        """
        return BAND_DIAMETERS * scene.diameter

    @classmethod
    def band_every(cls, scene: "Scene") -> int:
        """Steps between regroupings of the ring bands, a divisor of ``scene.sample_every``.

        An atom outside a band must not reach its ring before the next
        regrouping: moving at :data:`BAND_SPEED_FACTOR` times the impact speed
        it covers at most w - d/2 (w the :meth:`band_width`, d/2 the largest
        radius) in this many steps. The largest divisor of the snapshot
        interval that keeps to this is taken, so that snapshots and restarts
        fall on regroupings; the deck stops the run as unstable if an atom
        outside a band comes within half that margin of its ring.
        """
        speed = scene.impact_speed
        if scene.monolayer:  # a particle falling from the lid
            speed = max(speed, math.sqrt(2.0 * scene.gravity * scene.lid))
        n = scene.sample_every
        if speed <= 0.0:
            return n
        limit = int((cls.band_width(scene) - 0.5 * scene.diameter) / (BAND_SPEED_FACTOR * speed * scene.timestep))
        divisors = {d for k in range(1, math.isqrt(n) + 1) if n % k == 0 for d in (k, n // k)}
        return max([d for d in divisors if d <= limit], default=1)

    def run_segment(self, scene: "Scene") -> int:
        """The deck runs in segments of one band regrouping."""
        return self.band_every(scene)

    def derived(self, scene: "Scene") -> dict[str, float | int]:
        """The ring bands, recorded in scene.json."""
        return {"band_width": self.band_width(scene), "band_every": self.band_every(scene)}

    def deck_values(self, scene: "Scene", monolayer: bool) -> dict[str, Any]:
        """The ring bands, and the floor-and-lid wall whose contact arrays the atom dump lists.

        Atoms within band_width of a ring are regrouped every band_every steps; an
        atom outside a band found within the alarm radius has come half way to
        touching its ring in one regrouping. The rings' forces are dumped from
        ``fix store/force``, not from the wall fixes' arrays.
        """
        w = self.band_width(scene)
        alarm = 0.5 * (w + scene.radius)  # the alarm radius's distance from its ring
        bands = {"band_every": self.band_every(scene),
                 "band_inner": scene.inner_radius + w, "band_outer": scene.outer_radius - w,
                 "alarm_inner": scene.inner_radius + alarm, "alarm_outer": scene.outer_radius - alarm}
        if scene.pressure_controlled:  # the outer band and alarm follow the servo wall, at these depths
            bands.update(band_outer_depth=w, alarm_outer_depth=alarm)
        values: dict[str, Any] = {k: number(v, k) for k, v in bands.items()}
        values["walls"] = ["wall_base"] if monolayer else []
        return values

    def numerical_reason(self, errors: list[str]) -> str | None:
        """Numerical errors, and the deck's band alarm explained."""
        for line in errors:
            if line.startswith("ERROR") and BAND_HALT in line:
                return ("an atom outside a ring band came half way to its ring between regroupings "
                        f"(faster than {BAND_SPEED_FACTOR / 2:g} x the impact speed): {line}")
            if line.startswith("ERROR") and WALL_HALT in line:
                return alarms.servo_reason(line)
            if alarms.engine_reason([line]):
                return line
        return None

    # ---- dumps ---------------------------------------------------------------
    def read_frames(self, run_dir: str | Path, timestep: float,
                    ring_radii: tuple[float, float], outer_moves: bool = False) -> Iterator[Frame]:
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
            Inner and outer ring radius [m] (under pressure control the outer's time mean).
        outer_moves : bool
            The outer ring is the servo wall (pressure control): its contacts lie
            on the particles' surfaces, at ``(|x| + r) x / |x|`` (to the overlap,
            about 1e-5 d), not on the mean radius.
        """
        return read(run_dir, timestep, _walls_reader(ring_radii, outer_moves), _contacts, (8, 11))


def _walls_reader(ring_radii: tuple[float, float], outer_moves: bool = False):
    """The ring and base contacts of one LAMMPS atom frame."""
    middle = 0.5 * (ring_radii[0] + ring_radii[1])
    rings = (ring_radii[0], None if outer_moves else ring_radii[1])

    def walls_of(columns: list[str], values: np.ndarray, atoms: pd.DataFrame, path: Path) -> list[pd.DataFrame]:
        walls = []
        stored = "v_fx_ring" in columns
        if stored:
            force = values[:, [column(columns, c, path) for c in ("v_fx_ring", "v_fy_ring")]]
            inner = np.hypot(atoms["x"].to_numpy(), atoms["y"].to_numpy()) < middle
            for code, (side, ring) in zip((Wall.INNER, Wall.OUTER), zip((inner, ~inner), rings)):
                walls.append(ring_contacts(atoms[side], force[side], int(code), ring))
        for prefix, code in WALL_FIXES:
            if f"{prefix}[1]" not in columns or (stored and code != Wall.BASE):  # rings: read above already
                continue
            touch = values[:, column(columns, f"{prefix}[1]", path)] > 0
            w = values[touch][:, [column(columns, f"{prefix}[{k}]", path) for k in (2, 3, 5, 6)]]
            fz = values[touch, columns.index(f"{prefix}[4]")] if f"{prefix}[4]" in columns else 0.0
            walls.append(pd.DataFrame({"id": atoms["id"].to_numpy()[touch], "wall": int(code),
                                       "fx": w[:, 0], "fy": w[:, 1], "fz": fz, "cx": w[:, 2], "cy": w[:, 3]}))
        return walls

    return walls_of


def _contacts(cv: np.ndarray) -> pd.DataFrame:
    """Pair contacts of a LAMMPS contact frame.

    ids, normal force on i, tangential force on i, x_i - x_j: (x, y) in 2D
    (8 columns), (x, y, z) in the monolayer mode (11 columns).
    """
    if cv.shape[1] == 11:
        return pd.DataFrame({"i": cv[:, 0].astype(np.int64), "j": cv[:, 1].astype(np.int64),
                             "fx": cv[:, 2] + cv[:, 5], "fy": cv[:, 3] + cv[:, 6],
                             "bx": cv[:, 8], "by": cv[:, 9], "bz": cv[:, 10]})
    return pd.DataFrame({"i": cv[:, 0].astype(np.int64), "j": cv[:, 1].astype(np.int64),
                         "fx": cv[:, 2] + cv[:, 4], "fy": cv[:, 3] + cv[:, 5],
                         "bx": cv[:, 6], "by": cv[:, 7]})
