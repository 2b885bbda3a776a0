"""One snapshot ready for the reducers: the atoms with their force moments, and the wall torques.

The force moments come by one of two routes (:func:`snapshot_table`); a
:class:`Snapshot` carries them with the frame it came from, so that every
reducer of a run analysis sees the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..engines import Frame, Wall
from ..stress import engine_moments, force_moments, rows_of

SNAPSHOT_COLUMNS = ["id", "radius", "x", "y", "vx", "vy", "omega", "mxx", "mxy", "myx", "myy"]


ENGINE_ROUTE_COLUMNS = {"sxx", "syy", "sxy", "tqz"}


def snapshot_table(frame: Frame, route: str = "auto") -> pd.DataFrame:
    """The atoms of a frame with their force moments ``mxx, mxy, myx, myy`` [N m].

    Parameters
    ----------
    frame : Frame
        One snapshot.
    route : {"auto", "engine", "contacts"}
        ``engine``: the engine's per-atom virial and torque plus the ring
        contacts (:func:`~shearcell.stress.engine_moments`; the forces that
        moved the particles in that step); ``contacts``: sums over the dumped
        pair contacts (:func:`~shearcell.stress.force_moments`); ``auto``:
        engine where the dump has its columns and all radii are equal, else
        contacts. The engine's virial splits each pair's lever half-way
        between the centres while its torque uses the contact point; the two
        agree only for equal radii, so a bimodal mix takes the contact sums
        (eq 2.9 with contact-point levers).
    """
    if route == "auto":
        equal = np.ptp(frame.atoms["radius"].to_numpy()) <= 1e-12 * frame.atoms["radius"].max()
        route = "engine" if equal and ENGINE_ROUTE_COLUMNS <= set(frame.atoms.columns) else "contacts"
    if route == "engine":
        m = engine_moments(frame.atoms, frame.walls)
    elif route == "contacts":
        m = force_moments(frame.atoms, frame.contacts, frame.walls)
    else:
        raise ValueError(f"route {route!r} is not allowed; allowed: auto, engine, contacts")
    df = frame.atoms.copy()
    df["mxx"], df["mxy"], df["myx"], df["myy"] = m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1]
    extra = [c for c in df.columns if c not in SNAPSHOT_COLUMNS]
    return df[SNAPSHOT_COLUMNS + extra]


@dataclass(frozen=True)
class Snapshot:
    """A frame, its particle table with force moments, and each wall contact's z torque about the axis.

    Attributes
    ----------
    frame : Frame
        The engine-neutral snapshot.
    particles : pandas.DataFrame
        :func:`snapshot_table` of the frame, plus ``tz_base`` (the z torque of
        floor and lid on each particle [N m]) where the frame has base contacts.
    wall_torque : numpy.ndarray
        ``cx fy - cy fx`` of each row of ``frame.walls`` [N m].
    """

    frame: Frame
    particles: pd.DataFrame
    wall_torque: np.ndarray

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.frame.time

    @classmethod
    def of(cls, frame: Frame) -> "Snapshot":
        """Compute the moments and wall torques of a frame."""
        df = snapshot_table(frame)
        wl = frame.walls
        tz = (wl["cx"] * wl["fy"] - wl["cy"] * wl["fx"]).to_numpy()
        base = wl["wall"].to_numpy() == Wall.BASE
        if base.any():  # floor and lid torques per particle, for the balance
            rows = rows_of(df["id"].to_numpy(), wl["id"].to_numpy()[base].astype(np.int64))
            df["tz_base"] = np.bincount(rows, tz[base], minlength=len(df))
        return cls(frame, df, tz)

    def wall_torque_sum(self, wall: Wall) -> float:
        """Total z torque of one kind of wall on the particles [N m]."""
        return float(self.wall_torque[self.frame.walls["wall"].to_numpy() == wall].sum())
