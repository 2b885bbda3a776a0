"""Radial bins over the gap and Lätzel particle weights (thesis eq 3.3-3.4).

The weight of particle p in bin b is the fraction of its disc that lies in the
bin, ``w = A_b^p / A^p``. Two ways to get ``A_b^p``:

* ``exact`` (default): the intersection area of the disc with the annulus
  ``r_b <= r < r_b+1``, as a difference of two circle-circle intersections;
* ``chord``: the thesis's approximation, which cuts the disc with straight
  lines at distances ``r_b - r_p`` and ``r_b+1 - r_p`` from its centre (eq 3.4).

A particle pressed into a ring has a sliver outside the gap. That sliver is
given to the bins in proportion to the rest: the weights are renormalised to
sum to 1 over the gap, so every particle's force moment and area is counted
once, and the first/last bin is not diluted by area that lies in the wall.
"""

from __future__ import annotations

import numpy as np


def bin_edges(inner_radius: float, outer_radius: float, n_bins: int) -> np.ndarray:
    """``n_bins + 1`` equally spaced radii from the inner to the outer ring [m]."""
    return np.linspace(inner_radius, outer_radius, n_bins + 1)


def bin_areas(edges: np.ndarray) -> np.ndarray:
    """Areas of the annular bins [m^2]."""
    return np.pi * np.diff(edges**2)


def disc_in_circle(c: np.ndarray, a: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Area of a disc (centre at distance c from the origin, radius a) inside the circle |x| < radius."""
    c, a, big = np.broadcast_arrays(np.asarray(c, float), np.asarray(a, float), np.asarray(radius, float))
    out = np.zeros(c.shape)
    inside = c + a <= big
    covers = a >= c + big
    part = ~inside & ~covers & (c < big + a)
    out[inside] = np.pi * a[inside] ** 2
    out[covers] = np.pi * big[covers] ** 2
    cp, ap, rp = c[part], a[part], big[part]
    al = np.clip((cp**2 + ap**2 - rp**2) / (2 * cp * ap), -1.0, 1.0)
    be = np.clip((cp**2 + rp**2 - ap**2) / (2 * cp * rp), -1.0, 1.0)
    k = (-cp + ap + rp) * (cp + ap - rp) * (cp - ap + rp) * (cp + ap + rp)
    out[part] = ap**2 * np.arccos(al) + rp**2 * np.arccos(be) - 0.5 * np.sqrt(np.clip(k, 0, None))
    return out


def disc_below_chord(h: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Area of a disc of radius a beyond a straight line at signed distance h from its centre.

    ``h > 0``: the line misses the centre and the smaller segment is returned;
    ``h <= -a``: the whole disc.
    """
    x = np.clip(h / a, -1.0, 1.0)
    return a**2 * (np.arccos(x) - x * np.sqrt(1.0 - x**2))


def raw_areas(r: np.ndarray, a: np.ndarray, edges: np.ndarray, method: str = "exact") -> np.ndarray:
    """Area of each particle in each bin, ``A_b^p`` [m^2], shape ``(n_particles, n_bins)``."""
    r = np.asarray(r, dtype=float)[:, None]
    a = np.asarray(a, dtype=float)[:, None]
    if method == "exact":
        inside = disc_in_circle(r, a, edges[None, :])
        return np.diff(inside, axis=1)
    if method == "chord":
        lo, hi = edges[None, :-1], edges[None, 1:]
        # eq 3.4: the disc minus its segments below r_b and above r_b+1
        return np.pi * a**2 - disc_below_chord(r - lo, a) - disc_below_chord(hi - r, a)
    raise ValueError(f"weights method {method!r} is not allowed; allowed: exact, chord")


def weights(r: np.ndarray, a: np.ndarray, edges: np.ndarray, method: str = "exact") -> np.ndarray:
    """Lätzel weights of particles in bins, each row summing to 1 over the gap.

    Parameters
    ----------
    r : numpy.ndarray
        Radial positions of the particle centres [m].
    a : numpy.ndarray
        Particle radii [m].
    edges : numpy.ndarray
        Bin edges from :func:`bin_edges` [m].
    method : {"exact", "chord"}
        How the area in a bin is computed.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_particles, n_bins)``; rows of particles wholly outside the gap are zero.
    """
    area = np.clip(raw_areas(r, a, edges, method), 0.0, None)
    total = area.sum(axis=1, keepdims=True)
    return np.divide(area, total, out=np.zeros_like(area), where=total > 0)
