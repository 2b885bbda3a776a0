"""The DEM engines: one adapter per engine behind one interface, the runner, the readers.

::

    base      Frame (the engine-neutral snapshot), Wall codes, the Engine interface
    lammps    the LAMMPS adapter (ring bands, its MPICH, its dumps)
    liggghts  the LIGGGHTS adapter (material types, 2D conventions, its dumps)
    runner    command line, progress, resume from restarts, run.json
    cores     the cores other runs leave idle, as MPI ranks
    resume    restart files and the partial outputs of a killed or segmented run
    readers   the frame loop both engines share; the sampled tables, strict and lenient
    dumps     LAMMPS-style text dumps, frame by frame (strict) or their complete frames (lenient)

Adding an engine means one new adapter module and one line in
:data:`runner.ENGINES`; nothing outside this package names an engine.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from .base import Engine, EngineError, Frame, Wall
from .dumps import DumpError
from .readers import (ChunkProfiles, ChunkTable, CircleSums, interval_means, read_atom_profiles, read_circle_sums,
                      read_profiles, read_ring_torques)
from .runner import ENGINES, command, engine_environment, executable, get, run

if TYPE_CHECKING:
    from ..scene import Scene


def derived(scene: "Scene") -> dict[str, float | int]:
    """The values of ``scene`` that its engine derives, for :meth:`Scene.derived` (scene.json's ``derived``).

    The restitution coefficient the engine takes for the scene's damping (its
    adapter's rule), then the adapter's own values (LAMMPS: the ring bands).
    """
    adapter = get(scene.engine)
    return {"restitution": adapter.restitution(scene.damping), **adapter.derived(scene)}


def frames(scene: "Scene", run_dir: str | Path) -> Iterator[Frame]:
    """Frames of a run of ``scene`` in ``run_dir``, read with its engine's reader."""
    return get(scene.engine).read_frames(run_dir, scene.timestep, (scene.inner_radius, scene.outer_radius),
                                         outer_moves=scene.pressure_controlled)


__all__ = ["ENGINES", "ChunkProfiles", "ChunkTable", "CircleSums", "DumpError", "Engine", "EngineError", "Frame",
           "Wall", "command", "derived", "engine_environment", "executable", "frames", "get", "interval_means",
           "read_atom_profiles", "read_circle_sums", "read_profiles", "read_ring_torques", "run"]
