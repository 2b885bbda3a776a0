"""The seam between the engines and everything else: the :class:`Frame`, wall codes and the adapter interface.

Each engine (LAMMPS, LIGGGHTS) has one adapter, a subclass of :class:`Engine`,
that holds all it does differently: its deck template and the values only it
needs, atom types, restitution and density rules, launch quirks, dump readers
and the scenes it refuses. Code outside :mod:`shearcell.engines` asks the
adapter (``engines.get(scene.engine)``) and never branches on the engine name.
"""

from __future__ import annotations

import enum
import re
import shlex
import shutil
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import pandas as pd

from .. import layout
from ..errors import ShearcellError
from . import alarms

if TYPE_CHECKING:  # the scene is only passed through; engines never build one
    from ..scene import Scene


#: The line that ends each time loop in the logs of LAMMPS and LIGGGHTS 3.8.0 (group 1: the MPI ranks), e.g.
#: ``Loop time of 0.0353 on 2 procs for 936 steps with 288 atoms`` (LIGGGHTS adds ``, finish time ...``).
LOOP_LINE = re.compile(r"^Loop time of \S+ on (\d+) procs\b")


class EngineError(ShearcellError, RuntimeError):
    """The engine is missing, or a run ended with an error (one line, quoting the engine's error line)."""


class Wall(enum.IntEnum):
    """What a particle touches in :attr:`Frame.walls` (column ``wall``)."""

    INNER = 0
    OUTER = 1
    #: Floor or lid (monolayer mode); its contact lies on the particle's axis.
    BASE = 2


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
        One row per particle-wall contact: ``id``, ``wall`` (a :class:`Wall`
        code), ``fx, fy, fz`` force of the wall on the particle [N] (fz 0
        where not dumped: the LAMMPS deck dumps the rings' x and y only),
        ``cx, cy`` contact point [m].
    """

    time: float
    atoms: pd.DataFrame
    contacts: pd.DataFrame
    walls: pd.DataFrame


class Engine:
    """What one DEM engine does its own way; subclass per engine, one instance each.

    The class attributes name the executable and template; the methods take a
    validated :class:`~shearcell.scene.Scene`.
    """

    #: The config's ``engine`` value.
    name: ClassVar[str]
    #: Executable on PATH (or beside the venv's python).
    executable_name: ClassVar[str]
    #: How to install the engine, for the start-up error.
    install_hint: ClassVar[str]
    #: Deck template in the package's ``templates`` folder.
    template: ClassVar[str]
    #: The version line the engine prints first (group 1: the version).
    version_line: ClassVar[re.Pattern[str]]
    #: How the line the engine prints as it sets up a time loop (a ``run``) starts: once it
    #: shows, a resumed segment has read its restart file.
    setup_line: ClassVar[str]
    #: Rotational inertias its planar (2D) integrator has; the first is what benchmarks use.
    planar_inertias: ClassVar[tuple[str, ...]] = ("sphere", "disc")
    #: Why the deck does not sum the contact torques in radial chunks (``circle_torque.dat``);
    #: None where it does. The run then writes the file with this as its one comment line.
    no_circle_sums: ClassVar[str | None] = None
    #: Whether the deck writes the time-averaged radial profiles per particle
    #: (``profile_atoms.dump``, fix ave/atom) instead of in chunks (``profiles.dat``).
    per_atom_profiles: ClassVar[bool] = False

    @property
    def log_name(self) -> str:
        """The engine log's file name in a run directory (``layout.ENGINE_LOGS``)."""
        return layout.ENGINE_LOGS[self.name]

    # ---- start-up -----------------------------------------------------------
    def refuse(self, scene: "Scene") -> str | None:
        """Why this engine cannot run ``scene`` (one line naming the key), or None."""
        return None

    def executable(self) -> str:
        """Path of the engine's executable; :class:`EngineError` with the install command if missing."""
        name = self.executable_name
        found = shutil.which(name) or shutil.which(name, path=str(Path(sys.executable).parent))
        if not found:
            raise EngineError(f"{self.name} executable '{name}' not found; install it with: {self.install_hint}")
        return found

    def program(self) -> list[str]:
        """How the engine's command line starts: its executable (and what runs it, where the engine needs that)."""
        return [self.executable()]

    def native_executable(self) -> list[str]:
        """The engine binary itself (for profilers that cannot follow a wrapper script)."""
        return [self.executable()]

    def launcher(self, mpi: str) -> list[str]:
        """The MPI launcher command (``mpi`` split, its program resolved on PATH)."""
        launcher = shlex.split(mpi)
        launcher[0] = shutil.which(launcher[0]) or launcher[0]
        return launcher

    def ranks_run(self, line: str) -> tuple[int, str] | None:
        """The ranks a line of the engine's output says its time loop ran on, and its words saying so, or None.

        ``Loop time of 0.0353 on 2 procs for 936 steps ...`` gives
        ``(2, "Loop time of 0.0353 on 2 procs")``. A launcher that cannot start
        this engine's MPI starts serial copies, each of which prints ``on 1
        procs``; the runner compares the ranks with those asked for.
        """
        m = LOOP_LINE.match(line)
        return (int(m.group(1)), m.group(0)) if m else None

    # ---- decks and data files --------------------------------------------------
    def restitution(self, damping: float) -> float:
        """The restitution coefficient to give the engine for the damping ``damping`` (Tsuji alpha)."""
        raise NotImplementedError

    def atom_types(self, scene: "Scene") -> int:
        """Atom (material) types the data file declares."""
        return 1

    def data_density(self, scene: "Scene", radius: float) -> float:
        """Density to list in the data file so that the engine gives a particle the sphere's mass."""
        return scene.density

    def deck_values(self, scene: "Scene", monolayer: bool) -> dict[str, Any]:
        """Template values only this engine's deck uses (formatted, or names the adapter chose)."""
        return {}

    def derived(self, scene: "Scene") -> dict[str, float | int]:
        """Engine-specific derived values recorded in ``scene.json``."""
        return {}

    # ---- runs -----------------------------------------------------------------
    def run_segment(self, scene: "Scene") -> int:
        """Steps the deck's run loop is cut into: a run's step count is a multiple of it."""
        return 1

    def numerical_reason(self, errors: list[str]) -> str | None:
        """The engine error line that marks numerical trouble (an unstable run), or None."""
        return alarms.engine_reason(errors)

    def read_frames(self, run_dir: str | Path, timestep: float,
                    ring_radii: tuple[float, float], outer_moves: bool = False) -> Iterator[Frame]:
        """Frames of a run of this engine's deck in ``run_dir``.

        ``outer_moves``: the outer ring is a servo wall (pressure control), whose
        radius at a snapshot is not ``ring_radii[1]`` (its time mean).
        """
        raise NotImplementedError
