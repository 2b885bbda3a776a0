"""Hexatic (bond-orientational) order of the packing per snapshot: is the structure still changing?

Monodisperse discs order into a triangular crystal at solid fractions well
below those of the default study, and the thesis's packing starts as one.
Shear melts it next to the inner ring and it grows back elsewhere, over tens
of seconds at α = 0.77 (docs/statistics-results.md, "Why seeds disagree: the
packing orders itself"); while it grows the ring torque falls, slower than
the drift test of the stresses can see in their noise. The mean order of all particles is nearly
noise-free, so its drift over the averaging window is a sharp test of a
structure that has not settled.

Per particle ``|ψ6| = |Σ_k exp(6iθ_k)| / n`` over its n neighbours (centres
closer than :data:`NEIGHBOUR` mean diameters, θ_k the bond's angle): 1 in a
triangular lattice, 0 in a square one, 0.64-0.65 in the sheared polydisperse
packing measured here (sizes 0.8-1.2 d at α = 0.77), 0.85-0.88 in the
monodisperse one (Nelson & Halperin 1979; Steinhardt, Nelson & Ronchetti 1983). A
particle without neighbours counts 0. The plane is the x-y plane (a monolayer
is seen from above).
"""

from __future__ import annotations

import numpy as np

from .. import stats
from ..scene import Scene
from .base import Reducer
from .snapshot import Snapshot

#: Neighbours: centres closer than this many mean diameters (between the first and second shells of a lattice).
NEIGHBOUR = 1.2


def hexatic(xy: np.ndarray, diameter: float) -> np.ndarray:
    """|ψ6| of every particle.

    Parameters
    ----------
    xy : numpy.ndarray
        Centres, shape ``(n, 2)`` [m].
    diameter : float
        Mean diameter [m].

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, in [0, 1]; 0 for a particle without neighbours.
    """
    from scipy.spatial import cKDTree  # here only: the module is on the simulate script's import path

    xy = np.asarray(xy, float)
    pairs = cKDTree(xy).query_pairs(NEIGHBOUR * diameter, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = xy[j] - xy[i]
    bond = np.exp(6j * np.arctan2(d[:, 1], d[:, 0]))  # the same from either end: 6 x 180° is a full turn
    total = np.bincount(i, bond.real, len(xy)) + np.bincount(j, bond.real, len(xy)) \
        + 1j * (np.bincount(i, bond.imag, len(xy)) + np.bincount(j, bond.imag, len(xy)))
    count = np.bincount(i, minlength=len(xy)) + np.bincount(j, minlength=len(xy))
    return np.where(count > 0, np.abs(total) / np.maximum(count, 1), 0.0)


class HexaticOrder(Reducer):
    """The mean |ψ6| of the particles of every snapshot.

    Attributes
    ----------
    values : list of float
        One per snapshot, in order.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.values: list[float] = []

    def accumulate(self, snapshot: Snapshot) -> None:
        """Add one snapshot's mean order."""
        atoms = snapshot.frame.atoms
        if len(atoms) == 0:
            self.values.append(float("nan"))
            return
        diameter = 2.0 * float(atoms["radius"].mean())
        self.values.append(float(hexatic(atoms[["x", "y"]].to_numpy(), diameter).mean()))


#: The order's trend test: blocks of the window, and the t quantile its statistic is judged by.
TREND_BLOCKS = 8
TREND_LEVEL = 0.975


def trend_limit() -> float:
    """|z| above which the order drifts: Student's t(TREND_LEVEL, TREND_BLOCKS - 2), 2.45."""
    return stats.t_quantile(TREND_LEVEL, TREND_BLOCKS - 2)


def order_trend(time: np.ndarray, x: np.ndarray) -> tuple[float, float, float]:
    """The straight-line trend of the order over a window: its rate [1/s], the block slope's error and t.

    ``rate`` is the least-squares slope of all samples; ``err`` and ``z`` are
    those of the block means' slope (below).

    The order is a smooth series (it moves with the structure), so the drift
    test of the stresses, third against third, seldom has the samples to test
    it, and a slope judged against the residuals with an estimated
    correlation time is too often "significant" (18-20 % of stationary AR(1)
    series with tau_int 10-20 samples at |z| > 2). Instead the window is cut
    into :data:`TREND_BLOCKS` blocks, each at least ``6 tau_int`` long (the
    detrended series' tau_int, :data:`shearcell.stats.BLOCK_TAUS`), so that
    their means are nearly independent, and the block means' least-squares
    slope is judged by its own scatter: ``z = -slope / err`` follows Student's t
    with ``TREND_BLOCKS - 2`` degrees of freedom on a stationary window (5-7 %
    beyond :func:`trend_limit` on AR(1), tests/test_order.py); it has the sign
    of the drift test (negative while the order grows). Error and z are NaN
    where the window is too short for such blocks.
    """
    t, x = np.asarray(time, float), np.asarray(x, float)
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    if t.size < 2 * TREND_BLOCKS or t[-1] <= t[0]:
        return float("nan"), float("nan"), float("nan")
    rate = float(np.polyfit(t, x, 1)[0])
    tau = stats.autocorrelation_time(stats.detrend(x))
    size = t.size // TREND_BLOCKS
    if size < stats.BLOCK_TAUS * tau:
        return rate, float("nan"), float("nan")
    tb = t[: TREND_BLOCKS * size].reshape(TREND_BLOCKS, size).mean(axis=1)
    xb = x[: TREND_BLOCKS * size].reshape(TREND_BLOCKS, size).mean(axis=1)
    slope, offset = np.polyfit(tb, xb, 1)
    resid = xb - (slope * tb + offset)
    err = float(np.sqrt(resid.var(ddof=2) / np.sum((tb - tb.mean()) ** 2)))
    return rate, err, float(-slope / err) if err > 0 else float("nan")
