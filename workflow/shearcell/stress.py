"""Force moments and stress invariants: the one home of the stress formulas.

Conventions (documented in docs/physics.md):

* force moment of particle p: ``M^p_ab = sum_c f_a l_b`` (eq 2.9 times V^p), f the
  force on p at contact c, l the vector from p's centre to the contact point;
  for a pair the contact point is the middle of the overlap,
  ``l = -n (r_p - xi/2)`` with n the unit vector from the partner to p; for a
  ring it is the ring's contact point. M is tension-positive [N m].
* stresses are reported compression-positive, ``sigma = -M / V``;
* 2D invariants of the symmetric part: trace ``sigma_T = s_rr + s_tt`` and
  ``sigma_D = sqrt(((s_rr - s_tt)/2)^2 + s_rt^2)``, the maximum in-plane shear
  stress (radius of Mohr's circle); ``sigma_D_3d`` is thesis eq 2.10 with the
  out-of-plane principal stress zero, which is 1/sqrt(3) of the in-plane mean
  stress for an isotropic state (the thesis's "limit of 0.3" of sigma_D/sigma_T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd


def rows_of(ids: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Row of each queried atom id in ``ids``; ValueError for an id not in the snapshot."""
    lookup = np.full(int(max(ids.max(initial=0), query.max(initial=0))) + 1, -1, dtype=np.int64)
    lookup[ids] = np.arange(ids.size)
    rows = lookup[query]
    if (rows < 0).any():
        missing = np.unique(query[rows < 0])[:5]
        raise ValueError(f"contacts name atom ids not in the snapshot: {missing.tolist()}")
    return rows


@dataclass(frozen=True)
class Branches:
    """A snapshot's pair contacts as arrays, each pair once (:func:`contact_branches`).

    Attributes
    ----------
    i, j : numpy.ndarray
        Rows of the two particles in the snapshot's atoms.
    force : numpy.ndarray
        ``(n, 2)`` the force on i [N].
    branch : numpy.ndarray
        ``(n, 2)`` the in-plane branch vector ``b = x_i - x_j`` as dumped [m].
    bz : numpy.ndarray or float
        Its out-of-plane part (the monolayer mode's dumped ``bz``), else 0.
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    branch: np.ndarray
    bz: np.ndarray | float

    @property
    def distance(self) -> np.ndarray:
        """The distance between the two centres, along the 3D line in the monolayer mode [m]."""
        return np.sqrt(self.branch[:, 0] ** 2 + self.branch[:, 1] ** 2 + self.bz**2)


def contact_branches(ids: np.ndarray, contacts: pd.DataFrame) -> Branches:
    """The pair contacts of a snapshot: rows, forces and branch vectors (every consumer of the contacts reads them so).

    Parameters
    ----------
    ids : numpy.ndarray
        The snapshot's atom ids, in row order.
    contacts : DataFrame
        Columns ``i, j, fx, fy`` (force on i), ``bx, by`` (x_i - x_j; and ``bz``
        in the monolayer mode); each pair once.

    Raises
    ------
    ValueError
        A contact names an atom id that the snapshot does not hold.
    """
    # columns one at a time: selecting several of a DataFrame costs more than the arithmetic that follows
    col = lambda *names: np.stack([contacts[n].to_numpy(dtype=float) for n in names], axis=1)  # noqa: E731
    i = rows_of(ids, contacts["i"].to_numpy().astype(np.int64))
    j = rows_of(ids, contacts["j"].to_numpy().astype(np.int64))
    bz = contacts["bz"].to_numpy() if "bz" in contacts else 0.0
    return Branches(i, j, col("fx", "fy"), col("bx", "by"), bz)


def force_moments(atoms: pd.DataFrame, contacts: pd.DataFrame, walls: pd.DataFrame) -> np.ndarray:
    """Per-particle force moment tensors from pair and wall contacts.

    Parameters
    ----------
    atoms : DataFrame
        Columns ``id, radius, x, y``.
    contacts : DataFrame
        Columns ``i, j, fx, fy`` (force on i), ``bx, by`` (x_i - x_j; and ``bz``
        in the monolayer mode); each pair once.
    walls : DataFrame
        Columns ``id, fx, fy`` (force on the particle), ``cx, cy`` (contact
        point). Floor and lid contacts lie on the particle's axis: no in-plane lever.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_atoms, 2, 2)``; ``M[p, a, b] = sum_c f_a l_b`` [N m].
    """
    ids = atoms["id"].to_numpy()
    n = ids.size
    out = np.zeros((4, n))
    radius = atoms["radius"].to_numpy()
    if len(contacts):
        pairs = contact_branches(ids, contacts)
        i, j, f, b = pairs.i, pairs.j, pairs.force, pairs.branch
        # the line of centres is 3D in the monolayer mode: its in-plane part sets the lever
        dist = pairs.distance
        nhat = b / dist[:, None]
        overlap = radius[i] + radius[j] - dist
        l_i = -nhat * (radius[i] - 0.5 * overlap)[:, None]
        l_j = nhat * (radius[j] - 0.5 * overlap)[:, None]
        for k, (a, c) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            out[k] += np.bincount(i, f[:, a] * l_i[:, c], minlength=n)
            out[k] += np.bincount(j, -f[:, a] * l_j[:, c], minlength=n)
    return out.T.reshape(n, 2, 2) + wall_moments(atoms, walls)


def wall_levers(atoms: pd.DataFrame, walls: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Atom rows of the ring contacts and their levers ``l = c - x`` (x and y components) [m]."""
    ids = atoms["id"].to_numpy()
    w = rows_of(ids, walls["id"].to_numpy().astype(np.int64))
    lx = walls["cx"].to_numpy() - atoms["x"].to_numpy()[w]
    ly = walls["cy"].to_numpy() - atoms["y"].to_numpy()[w]
    return w, lx, ly


def wall_moments(atoms: pd.DataFrame, walls: pd.DataFrame) -> np.ndarray:
    """Force moments ``f_a l_b`` of the ring contacts alone, shape ``(n_atoms, 2, 2)`` [N m]."""
    n = len(atoms)
    out = np.zeros((4, n))
    if len(walls):
        w, lx, ly = wall_levers(atoms, walls)
        f = walls[["fx", "fy"]].to_numpy()
        for k, (a, lever) in enumerate(((0, lx), (0, ly), (1, lx), (1, ly))):
            out[k] = np.bincount(w, f[:, a] * lever, minlength=n)
    return out.T.reshape(n, 2, 2)


def engine_moments(atoms: pd.DataFrame, walls: pd.DataFrame) -> np.ndarray:
    """Force moments from the engine's per-atom virial and torque, plus the ring contacts.

    LAMMPS ``stress/atom`` (pair part) holds ``sxx = sum l_x f_x``, ``syy`` and
    ``sxy = sum l_x f_y`` with the lever split half-way between centres, using
    exactly the forces that moved the particles in that step. The component it
    lacks, ``sum l_y f_x``, follows from the z torque of the pair contacts,
    ``tau = sum (l_x f_y - l_y f_x)``, which is the particle's total torque
    ``tqz`` minus the torque of its ring contacts.

    Parameters
    ----------
    atoms : DataFrame
        Columns ``id, x, y, sxx, syy, sxy, tqz``.
    walls : DataFrame
        Ring contacts, as for :func:`force_moments`.
    """
    n = len(atoms)
    wall = wall_moments(atoms, walls)
    tau_wall = wall[:, 1, 0] - wall[:, 0, 1]
    tau_pair = atoms["tqz"].to_numpy() - tau_wall
    m = np.empty((n, 2, 2))
    m[:, 0, 0] = atoms["sxx"].to_numpy()
    m[:, 1, 1] = atoms["syy"].to_numpy()
    m[:, 1, 0] = atoms["sxy"].to_numpy()
    m[:, 0, 1] = atoms["sxy"].to_numpy() - tau_pair
    return m + wall


def to_polar(m: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rotate tensors at positions (x, y) into the local polar frame (e_r, e_theta).

    Parameters
    ----------
    m : numpy.ndarray
        Shape ``(n, 2, 2)`` Cartesian tensors.
    x, y : numpy.ndarray
        Positions [m] defining the polar angle of each tensor.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2, 2)`` with ``[:, 0, 0] = rr, [:, 0, 1] = r theta,
        [:, 1, 0] = theta r, [:, 1, 1] = theta theta``.
    """
    phi = np.arctan2(y, x)
    c, s = np.cos(phi), np.sin(phi)
    q = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)  # rows e_r, e_theta
    return q @ m @ np.swapaxes(q, -1, -2)


def from_moments(m: np.ndarray, area: np.ndarray | float, thickness: float) -> np.ndarray:
    """Stress (compression positive) of a summed force moment over the volume ``area x thickness``.

    ``sigma = -M / (A h)`` (eq 2.9 / 3.5): for a bin, M the weighted moment sum
    and A its area; for one particle, M^p and its projected area pi r^2.
    """
    return -np.asarray(m) / (np.asarray(area) * thickness)


def trace(s_rr: np.ndarray, s_tt: np.ndarray) -> np.ndarray:
    """Trace sigma_T of a 2D stress tensor (eq 2.12 in the plane)."""
    return s_rr + s_tt


def deviatoric(s_rr: np.ndarray, s_tt: np.ndarray, s_rt: np.ndarray) -> np.ndarray:
    """In-plane deviatoric stress sigma_D = sqrt(((s_rr - s_tt)/2)^2 + s_rt^2)."""
    return np.hypot(0.5 * (s_rr - s_tt), s_rt)


def deviatoric_3d(s_rr: np.ndarray, s_tt: np.ndarray, s_rt: np.ndarray) -> np.ndarray:
    """Thesis eq 2.10 for a plane stress state (third principal stress zero)."""
    mean, rad = 0.5 * trace(s_rr, s_tt), deviatoric(s_rr, s_tt, s_rt)
    s1, s2 = mean + rad, mean - rad
    return np.sqrt((s1 - s2) ** 2 + s1**2 + s2**2) / np.sqrt(6.0)
