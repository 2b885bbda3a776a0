"""Two routes through one trajectory, compared over the same intervals.

Where the engine writes time-averaged profiles (``profiles.dat``), bins.csv
comes from them and bins_snapshots.csv from the snapshots' Lätzel sums. Both
estimate the same steady-state means, so over the same snapshot intervals
(each snapshot against the interval that ends at it) the difference of the two
routes is a series with mean zero. Its block mean and standard error
(:func:`shearcell.stats.block_mean`, which keeps the correlation between
neighbouring intervals) give a paired z per quantity:

* ``sigma_T``: the area-mean σ_T over the gap (summary.json ``sigma_T_mean``);
* ``torque_profile``: the torque carried across the gap, both routes'
  profiles averaged over the bins with the same fixed weights, those of the
  reported profile (:func:`shearcell.analysis.torque.gap_torque`).

A paired test is the right one here: the bins of one snapshot move together (a
force chain spans several), so a shift of the whole profile is one event, not
one per bin, and the intervals are the same on both sides. The routes agree
when every finite |z| is at most :data:`ROUTES_Z`, the drift test's threshold.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import stats
from ..steady import DRIFT_Z

#: The routes agree when every quantity's paired |z| is at most this (the drift test's threshold).
ROUTES_Z = DRIFT_Z
#: The quantities compared, in summary.json ``routes`` order, with their words for a reason line.
QUANTITIES = {"sigma_T": "area-mean σ_T", "torque_profile": "gap torque"}


def paired(first: np.ndarray, second: np.ndarray) -> dict[str, float | None]:
    """The mean difference of two paired series, its standard error and z.

    Parameters
    ----------
    first, second : numpy.ndarray
        One value per interval, the same intervals in the same order.

    Returns
    -------
    dict
        ``difference`` (mean of first − second), ``error`` (its block error),
        ``z`` (difference / error; None without an error).
    """
    d = np.asarray(first, float) - np.asarray(second, float)
    m = stats.block_mean(d)
    diff, err = float(m.mean), float(m.error)
    ok = np.isfinite(err) and err > 0
    return {"difference": diff, "error": err if ok else None, "z": diff / err if ok else None}


def area_mean(per_bin: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """The area-weighted mean over the bins of each row of ``per_bin`` (shape ``(n, n_bins)``)."""
    return per_bin @ areas / areas.sum()


def compare(sigma_t: tuple[np.ndarray, np.ndarray], torque: tuple[np.ndarray, np.ndarray] | None,
            areas: np.ndarray, weights: np.ndarray | None) -> dict[str, Any]:
    """summary.json ``routes``: the snapshots' route against the engine profiles', interval by interval.

    Parameters
    ----------
    sigma_t : tuple of numpy.ndarray
        Per-bin σ_T of each compared interval, ``(snapshots, profiles)``, each of shape ``(n, n_bins)``.
    torque : tuple of numpy.ndarray, optional
        The two routes' torque profiles on the same intervals, same shapes.
    areas : numpy.ndarray
        The bins' areas (the area mean's weights).
    weights : numpy.ndarray, optional
        Fixed weights of the bins in the gap torque (``1/err²`` of the reported
        profile, zero where it has none); without them the gap torque is not compared.

    Returns
    -------
    dict
        ``n_intervals``; per quantity of :data:`QUANTITIES` the output of
        :func:`paired` (snapshots − profiles); ``agree`` (True, False, or None
        where no quantity has a z) and ``reason`` (one line when they disagree).
    """
    snaps, profs = sigma_t
    out: dict[str, Any] = {"n_intervals": int(snaps.shape[0]),
                           "sigma_T": paired(area_mean(snaps, areas), area_mean(profs, areas))}
    if torque is not None and weights is not None and np.count_nonzero(weights) >= 2:
        w = np.where(np.isfinite(weights), weights, 0.0)
        keep = w > 0
        out["torque_profile"] = paired(torque[0][:, keep] @ w[keep] / w[keep].sum(),
                                       torque[1][:, keep] @ w[keep] / w[keep].sum())
    else:
        out["torque_profile"] = {"difference": None, "error": None, "z": None}
    zs = {k: out[k]["z"] for k in QUANTITIES if out[k]["z"] is not None}
    off = [k for k, z in zs.items() if abs(z) > ROUTES_Z]
    out["agree"] = None if not zs else not off
    out["reason"] = ("; ".join(f"{QUANTITIES[k]} of the snapshots differs from the engine profiles' by "
                               f"{out[k]['difference']:+.3g} ± {out[k]['error']:.2g} (z = {out[k]['z']:+.1f}) "
                               f"over the same {out['n_intervals']} intervals" for k in off) or None)
    return out
