"""Initial particle placements in the annulus at a target global solid fraction.

Two patterns of thesis section 3.4:

* ``triangular`` — a hexagonal lattice centred on the cell axis; the lattice
  spacing ``s >= d`` is scanned for the value whose particles (those wholly
  inside the gap) reach the target solid fraction most closely;
* ``circular`` — as many concentric rings as fit at radial distance ``>= d``,
  spread evenly over the gap, each holding as many particles as fit with
  centre distance ``>= s``.

The achieved solid fraction is reported; a target above what the pattern can
reach is an error naming ``scene.solid_fraction`` and the reachable maximum.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .scene import Scene

#: Spacings scanned, in units of d (from touching to a dilute gas).
_SPACING_SCAN = np.linspace(1.0, 2.0, 1001)
#: A target may exceed the best reachable value by this much (lattice granularity).
ALPHA_TOLERANCE = 0.005


@dataclass(frozen=True)
class Packing:
    """Particle centres and radii of an initial placement.

    Attributes
    ----------
    x, y : numpy.ndarray
        Centres [m].
    radius : numpy.ndarray
        Radii [m].
    spacing : float
        Lattice spacing used [m].
    solid_fraction : float
        Achieved global solid fraction, particle area / annulus area.
    """

    x: np.ndarray
    y: np.ndarray
    radius: np.ndarray
    spacing: float
    solid_fraction: float

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.x.size)


def _triangular(spacing: float, r_min: float, r_max: float, diameter: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(math.ceil(r_max / spacing)) + 2
    j, i = np.mgrid[-n : n + 1, -n : n + 1]
    x = (i + 0.5 * (j % 2)) * spacing
    y = j * spacing * math.sqrt(3.0) / 2.0
    rho = np.hypot(x, y)
    keep = (rho >= r_min) & (rho <= r_max)
    return x[keep], y[keep]


def _circular(spacing: float, r_min: float, r_max: float, diameter: float) -> tuple[np.ndarray, np.ndarray]:
    # as many rings as fit at radial distance >= d, spread evenly over the gap;
    # along each ring, neighbours are `spacing` apart (chord) or a little more
    k = int(math.floor((r_max - r_min) / diameter + 1e-9)) + 1
    xs, ys = [], []
    for i, rho in enumerate(np.linspace(r_min, r_max, k) if k > 1 else [r_min]):
        n = int(math.floor(math.pi / math.asin(min(1.0, spacing / (2.0 * rho)))))
        phi = 2.0 * math.pi * (np.arange(n) + 0.5 * (i % 2)) / n
        xs.append(rho * np.cos(phi))
        ys.append(rho * np.sin(phi))
    return np.concatenate(xs), np.concatenate(ys)


_PATTERNS = {"triangular": _triangular, "circular": _circular}


def max_solid_fraction(scene: Scene) -> float:
    """Highest global solid fraction the scene's pattern reaches (spacing scan)."""
    return max(_scan(scene)[1])


def check_reachable(scene: Scene) -> None:
    """Raise ValueError, naming ``scene.solid_fraction``, if the pattern cannot reach the target."""
    best = max_solid_fraction(scene)
    if scene.solid_fraction > best + ALPHA_TOLERANCE:
        raise ValueError(
            f"scene.solid_fraction = {scene.solid_fraction:g} is above what a {scene.packing} "
            f"packing reaches in this cell; allowed: solid_fraction <= {best:.3f}")


def _scan(scene: Scene) -> tuple[np.ndarray, tuple[float, ...]]:
    spacings = _SPACING_SCAN * scene.diameter
    return spacings, _scan_counts(scene.packing, scene.diameter, scene.inner_radius, scene.gap)


@functools.lru_cache(maxsize=256)
def _scan_counts(packing: str, diameter: float, inner_radius: float, gap: float) -> tuple[float, ...]:
    r = 0.5 * diameter
    place = _PATTERNS[packing]
    r_min, r_max = inner_radius + r, inner_radius + gap - r
    area = math.pi * ((inner_radius + gap) ** 2 - inner_radius**2)
    return tuple(place(s, r_min, r_max, diameter)[0].size * math.pi * r**2 / area
                 for s in _SPACING_SCAN * diameter)


def pack(scene: Scene) -> Packing:
    """Place monodisperse particles of the scene's pattern at its target solid fraction.

    Parameters
    ----------
    scene : Scene
        Geometry, diameter, ``packing`` and ``solid_fraction`` are used.

    Returns
    -------
    Packing
        The placement whose solid fraction is closest to the target.

    Raises
    ------
    ValueError
        If the target exceeds what the pattern can reach in this annulus.
    """
    check_reachable(scene)
    spacings, alphas = _scan(scene)
    k = int(np.argmin(np.abs(np.asarray(alphas) - scene.solid_fraction)))
    r = scene.radius
    x, y = _PATTERNS[scene.packing](spacings[k], scene.inner_radius + r, scene.outer_radius - r,
                                    scene.diameter)
    return Packing(x=x, y=y, radius=np.full(x.size, r), spacing=float(spacings[k]),
                   solid_fraction=float(alphas[k]))


def initial_velocities(n: int, agitation: float, seed: int) -> np.ndarray:
    """Random in-plane velocities, normal with std ``agitation``, zero net momentum.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2)`` [m/s]; reproducible for a given seed.
    """
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, agitation, size=(n, 2))
    if n > 1:
        v -= v.mean(axis=0)
    return v
