"""The per-snapshot reducers of the run analysis.

* :class:`LatzelBins`: weighted per-bin sums (force moments, areas, velocities,
  kinetic moments, floor torques) with Lätzel weights;
* :class:`DomainSeries`: one row of domain quantities per snapshot (time,
  kinetic energy, contact counts, the snapshot's own wall torques);
* :class:`StabilityWatch`: numerical trouble (:class:`shearcell.stability.Monitor`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import stability
from ..engines import Wall
from ..scene import Scene
from .base import Reducer
from .fields import angular_momentum, bin_sums, kinetic_energy
from .snapshot import Snapshot


class LatzelBins(Reducer):
    """Per-bin weighted sums of every snapshot (:func:`~.fields.bin_sums`).

    Attributes
    ----------
    sums : list of dict
        One dict per snapshot: ``m`` (n_bins, 2, 2), ``area``, ``w``, ``wu``, ``kin`` (n_bins, 6), ``base``.
    """

    def __init__(self, scene: Scene, edges: np.ndarray):
        self.scene, self.edges = scene, edges
        self.sums: list[dict[str, np.ndarray]] = []

    def accumulate(self, snapshot: Snapshot) -> None:
        """Add one snapshot's bin sums."""
        self.sums.append(bin_sums(snapshot.particles, self.scene, self.edges))

    def stack(self, key: str, rows: np.ndarray | None = None) -> np.ndarray:
        """One sum over the snapshots (all, or the given indices), stacked along a new first axis."""
        picked = self.sums if rows is None else [self.sums[i] for i in rows]
        return np.stack([s[key] for s in picked])


class DomainSeries(Reducer):
    """Domain quantities per snapshot: the first columns of timeseries.csv before the stresses.

    Attributes
    ----------
    rows : list of dict
        ``time, kinetic_energy, angular_momentum, n_contacts, n_wall_contacts, torque_inner,
        torque_outer, torque_base`` per snapshot (ring torques from the
        snapshot's own wall contacts; the analysis replaces them by the
        sampled ``ring_torque.dat`` where the run has it).
    """

    def __init__(self, scene: Scene):
        self.inertia = scene.inertia
        self.rows: list[dict[str, Any]] = []

    def accumulate(self, snapshot: Snapshot) -> None:
        """Add one snapshot's row."""
        frame = snapshot.frame
        self.rows.append({"time": frame.time, "kinetic_energy": float(kinetic_energy(frame.atoms, self.inertia)),
                          "angular_momentum": angular_momentum(frame.atoms, self.inertia),
                          "n_contacts": len(frame.contacts), "n_wall_contacts": len(frame.walls),
                          "torque_inner": snapshot.wall_torque_sum(Wall.INNER),
                          "torque_outer": snapshot.wall_torque_sum(Wall.OUTER),
                          "torque_base": snapshot.wall_torque_sum(Wall.BASE)})


class StabilityWatch(Reducer):
    """Numerical trouble seen in the snapshots (see :mod:`shearcell.stability`)."""

    def __init__(self, scene: Scene):
        self.monitor = stability.Monitor(scene)

    def accumulate(self, snapshot: Snapshot) -> None:
        """Check one snapshot."""
        self.monitor.update(snapshot.frame)

    def reasons(self) -> list[str]:
        """Everything found; empty for a sound run."""
        return self.monitor.reasons()
