"""Numerical trouble in a run's snapshots (the engine's own alarms are :mod:`shearcell.engines.alarms`).

A run is ``unstable`` (and its snapshots are not averaged) when any of these holds:

* the engine stopped on a numerical error (lost atoms, atoms out of range, a
  neighbour-list overflow), printed a non-finite thermo value, or its adapter's
  own alarm fired (:mod:`shearcell.engines.alarms`);
* a snapshot holds a non-finite position, velocity or force moment;
* a pair or ring overlap exceeds ``MAX_OVERLAP`` = 5 % of the particle
  diameter (a head-on Hertz collision at the standard case's ring speed,
  1 m/s, compresses by 0.45 % of d: ten times that means the contacts are
  not resolved);
* the kinetic energy exceeds ``KE_LIMIT`` = 10 times that of all particles
  moving at the larger of the ring speed and the agitation (energy has been
  created, not brought in by the ring);
* the time step exceeds ``1/MIN_STEPS_PER_COLLISION`` = 1/3 of the Hertz
  collision time at the fastest particle speed seen (fewer than 3 steps per
  collision cannot resolve it).
"""

from __future__ import annotations

import math

import numpy as np

from . import stress
from .engines.base import Wall

MAX_OVERLAP = 0.05
KE_LIMIT = 10.0
MIN_STEPS_PER_COLLISION = 3.0

class Monitor:
    """Watches the snapshots of a run for numerical trouble (see the module docstring).

    Feed every frame to :meth:`update`, then ask :meth:`reasons`.
    """

    def __init__(self, scene):
        self.scene = scene
        self.found: list[str] = []
        self.worst_overlap = 0.0
        self.v_max = 0.0
        self.ke_max = 0.0
        self.n_atoms: int | None = None

    def update(self, frame) -> None:
        """Check one frame (engine-independent format)."""
        if self.found:
            return
        at = frame.atoms
        self.n_atoms = len(at) if self.n_atoms is None else self.n_atoms
        values = at[["x", "y", "vx", "vy"]].to_numpy()
        if not np.isfinite(values).all():
            self.found.append(f"non-finite positions or velocities at t = {frame.time:.4g} s")
            return
        if len(at) != self.n_atoms:
            self.found.append(f"atoms lost: {self.n_atoms} -> {len(at)} at t = {frame.time:.4g} s")
            return
        ids = at["id"].to_numpy()
        radius = at["radius"].to_numpy()
        if len(frame.contacts):
            i = stress.rows_of(ids, frame.contacts["i"].to_numpy().astype(np.int64))
            j = stress.rows_of(ids, frame.contacts["j"].to_numpy().astype(np.int64))
            c = frame.contacts
            bz = c["bz"].to_numpy() if "bz" in c else 0.0
            dist = np.sqrt(c["bx"].to_numpy() ** 2 + c["by"].to_numpy() ** 2 + bz**2)
            ov = (radius[i] + radius[j] - dist) / (radius[i] + radius[j])
            self.worst_overlap = max(self.worst_overlap, float(ov.max()))
        rings = frame.walls[frame.walls["wall"] != Wall.BASE]  # floor/lid contacts have no in-plane lever
        if len(rings):
            w, lx, ly = stress.wall_levers(at, rings)
            lever = np.hypot(lx, ly)
            self.worst_overlap = max(self.worst_overlap, float(((radius[w] - lever) / (2 * radius[w])).max()))
        if "z" in at:  # monolayer: depth into the floor or the lid
            z = at["z"].to_numpy()
            depth = np.maximum(radius - z, z + radius - self.scene.lid)
            self.worst_overlap = max(self.worst_overlap, float((depth / (2 * radius)).max()))
        speed = np.hypot(values[:, 2], values[:, 3])
        self.v_max = max(self.v_max, float(speed.max(initial=0.0)))
        self.ke_max = max(self.ke_max, float(0.5 * np.sum(at["mass"].to_numpy() * speed**2)))

    def reasons(self) -> list[str]:
        """Everything found so far; empty for a run that looks sound."""
        scene, out = self.scene, list(self.found)
        if self.worst_overlap > MAX_OVERLAP:
            out.append(f"maximum overlap {100 * self.worst_overlap:.1f} % of d exceeds {100 * MAX_OVERLAP:g} %")
        if self.n_atoms:
            ke_ref = 0.5 * self.n_atoms * scene.particle_mass * scene.impact_speed**2
            if self.ke_max > KE_LIMIT * ke_ref:
                out.append(f"kinetic energy blow-up: {self.ke_max:.3g} J > {KE_LIMIT:g} x {ke_ref:.3g} J")
        if self.v_max > 0:
            tc = scene.collision_time_at(self.v_max)
            if scene.timestep > tc / MIN_STEPS_PER_COLLISION:
                out.append(f"time step {scene.timestep:.3g} s exceeds 1/{MIN_STEPS_PER_COLLISION:g} of the "
                           f"collision time {tc:.3g} s at the fastest speed {self.v_max:.3g} m/s")
        return out
