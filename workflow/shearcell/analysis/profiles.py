"""The bins from the engine's time-averaged radial profiles (``profiles.dat``): bins.csv's primary route.

A LAMMPS deck in the planar mode sums, in the radial chunks of d/10 that the
circle torque uses, each particle's force moment in its own polar frame and
its velocity moments, every few collision times (``Scene.profile_every``), and
averages those sums over each snapshot interval (``fix ave/chunk``). A
LIGGGHTS deck (no chunks) averages the same per particle, and
:func:`shearcell.engines.read_atom_profiles` puts each particle into the
chunk of its mean distance from the axis: the same table, from here on. A snapshot
sees the contacts of one step; the interval mean sees dozens. Where the stress
is carried by brief contacts (next to the inner ring, in dilute layers) that
is the difference between a noisy and a usable error bar.

The chunks are mapped onto the Lätzel-weighted bins afterwards: a particle's
weights depend only on its radius and size, so each chunk's sums are weighted
as those of one particle at the chunk's middle with the chunk's mean radius
(:func:`chunk_weights`). The chunks are a tenth of a diameter wide, so a
particle's centre is at most d/20 from where its weights are evaluated; for
unequal sizes the mean radius stands in for each particle's own, which only
moves weight between the two bins on either side of an edge.

:class:`SampledBins` has the interface of :class:`~.reducers.LatzelBins`
(``stack``), one row per snapshot interval instead of one per snapshot, so the
run analysis builds ``bins.csv`` from it with the same code and columns as
``bins_snapshots.csv``, the snapshots' table that stays as the cross-check.

What differs from the snapshot route, by construction:

* a pair's moment is split evenly between its two particles (LAMMPS's
  ``stress/atom``), where the snapshot route gives each particle the part of the
  branch line on its side of the contact point; identical for equal sizes;
* a chunk's particles share their weights (above);
* the samples: every ``Scene.profile_every`` steps, against one step per snapshot.
"""

from __future__ import annotations

import numpy as np

from .. import binning
from ..engines import ChunkProfiles
from .fields import bin_stress

#: The kinetic moments in the order of :func:`~.fields.bin_sums` ``kin``.
KINETIC = ("mass", "m_vr", "m_vt", "m_vr2", "m_vrvt", "m_vt2")


def chunk_weights(table: ChunkProfiles, count: np.ndarray, radius_sum: np.ndarray, edges: np.ndarray,
                  method: str, mean_radius: float) -> np.ndarray:
    """Lätzel weights of the chunks in the bins, ``(n_chunks, n_bins)``.

    Parameters
    ----------
    table : ChunkProfiles
        For the chunks' radii.
    count, radius_sum : numpy.ndarray
        Per interval and chunk, the mean number of particles and the mean sum of
        their radii, ``(n_intervals, n_chunks)``; their time means give each
        chunk's mean radius (``mean_radius`` where a chunk was always empty).
    edges : numpy.ndarray
        Bin edges [m].
    method : {"exact", "chord"}
        The weights' area rule (:func:`shearcell.binning.weights`).
    mean_radius : float
        The scene's mean particle radius [m].

    Returns
    -------
    numpy.ndarray
        Row k: the weights of a particle at chunk k's middle with its mean
        radius (:func:`shearcell.binning.weights`), summing to 1 over the gap.
    """
    n = np.nansum(count, axis=0)
    a = np.divide(np.nansum(radius_sum, axis=0), n, out=np.full(n.shape, mean_radius), where=n > 0)
    return binning.weights(0.5 * (table.r_lo + table.r_hi), a, edges, method)


class SampledBins:
    """Lätzel-weighted bin sums per snapshot interval, from the engine's chunk profiles.

    Parameters
    ----------
    table : ChunkProfiles
        ``profiles.dat``.
    means : dict of numpy.ndarray
        Its values averaged over each snapshot interval (:meth:`shearcell.runs.Run.profiles`),
        ``(n_snapshots, n_chunks)`` each, NaN for the first snapshot.
    edges : numpy.ndarray
        Bin edges [m].
    method : str
        The weights' area rule.
    mean_radius : float
        The scene's mean particle radius [m].

    Attributes
    ----------
    weights : numpy.ndarray
        ``(n_chunks, n_bins)``, from :func:`chunk_weights`.
    valid : numpy.ndarray
        Snapshot indices with an interval mean (all but the first).
    """

    def __init__(self, table: ChunkProfiles, means: dict[str, np.ndarray], edges: np.ndarray, method: str,
                 mean_radius: float):
        self.weights = chunk_weights(table, means["count"], means["radius"], edges, method, mean_radius)
        self.valid = np.flatnonzero(np.isfinite(means["count"]).all(axis=1))
        w = self.weights
        rr, rt, tt = (means[k] @ w for k in ("mrr", "mrt", "mtt"))
        self._sums = {
            # the symmetric part only: the invariants and the torque profile use nothing else
            "m": np.stack([np.stack([rr, rt], -1), np.stack([rt, tt], -1)], -2),
            "area": means["area"] @ w,
            "w": means["count"] @ w,
            "wu": means["v_t"] @ w,
            "kin": np.stack([means[k] @ w for k in KINETIC], axis=-1),
            "base": np.zeros((means["count"].shape[0], w.shape[1])),
        }

    def stack(self, key: str, rows: np.ndarray | None = None) -> np.ndarray:
        """One bin sum per snapshot interval, along the first axis (as :meth:`.reducers.LatzelBins.stack`).

        Parameters
        ----------
        key : str
            ``m`` (symmetric polar moments), ``area``, ``w``, ``wu``, ``kin`` or ``base`` (zero).
        rows : numpy.ndarray, optional
            Snapshot indices (each names the interval that ends at it); all if None.
        """
        v = self._sums[key]
        return v if rows is None else v[np.asarray(rows)]


def interval_sigma_t(table: ChunkProfiles, means: dict[str, np.ndarray], edges: np.ndarray, method: str,
                     mean_radius: float, thickness: float) -> np.ndarray:
    """The area mean over the bins of each snapshot interval's σ_T [Pa] from the engine's profiles.

    The series bins.csv's area-mean σ_T is the mean of (summary.json
    ``sigma_T_mean_err`` is its block error), and the one the stopping rule
    judges where the run has profiles (:class:`shearcell.accuracy.Controller`):
    the contact part of each bin's σ_T from the interval's Lätzel bin sums
    (:func:`~.fields.bin_stress`), weighted by the bins' areas.

    Parameters
    ----------
    table, means, edges, method, mean_radius
        As for :class:`SampledBins`.
    thickness : float
        Cell thickness [m].

    Returns
    -------
    numpy.ndarray
        One value per row of ``means`` (NaN where a row has no interval).
    """
    sb = SampledBins(table, means, edges, method, mean_radius)
    areas = binning.bin_areas(edges)
    with np.errstate(invalid="ignore"):  # rows without an interval: NaN
        sigma_t = bin_stress(sb.stack("m"), areas, thickness)["sigma_T"]
    return sigma_t @ areas / areas.sum()
