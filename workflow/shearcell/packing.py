"""Initial particle placements in the annulus at a target global solid fraction.

Two patterns of thesis section 3.4, and a random one:

* ``triangular`` — a hexagonal lattice centred on the cell axis; the lattice
  spacing ``s >= d`` is scanned for the value whose particles (those wholly
  inside the gap) reach the target solid fraction most closely;
* ``circular`` — as many concentric rings as fit at radial distance ``>= d``,
  spread evenly over the gap, each holding as many particles as fit with
  centre distance ``>= s``;
* ``random`` — the particle count that gives the target solid fraction (for a
  bimodal mix: large and small particles in the configured number fraction),
  uniform random centres in the gap, then overlaps removed by repeatedly moving
  every overlapping pair apart along its line of centres (a Jacobi relaxation of
  the harmonic overlap energy, vectorised over a Verlet list) until the largest
  overlap is below :data:`RANDOM_OVERLAP_TOLERANCE`. Below random close packing
  (about 0.84 for 2D bidisperse discs) this converges; :data:`RANDOM_MAX`
  keeps a margin. In a narrow gap the layers next to the rings are looser
  than the bulk, and the placement reaches less:
  :func:`random_max_solid_fraction`, an upper envelope of what its own loop
  reached.

The achieved solid fraction is reported; a target above what the pattern can
reach is an error naming ``scene.solid_fraction`` and the reachable maximum.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import PackingError
from .scene import LOGNORMAL_CUT, Scene

#: Spacings scanned, in units of d (from touching to a dilute gas).
_SPACING_SCAN = np.linspace(1.0, 2.0, 1001)
#: A target may exceed the best reachable value by this much (lattice granularity).
ALPHA_TOLERANCE = 0.005
#: Highest solid fraction the random placement is asked to reach.
RANDOM_MAX = 0.81
#: The random placement's reach in a gap of g = gap / d diameters: alpha <= RANDOM_BULK - RANDOM_WALL_LOSS / g
#: (each ring's layer is looser than the bulk, a loss that goes as d / gap), below RANDOM_MAX from g of about
#: 5 down. An upper envelope of the highest alpha its own loop reached in 3 seeds at g = 3, 4, 5, 6, 8, 10
#: (inner radius 10 d, also 5 and 20 d at g = 3 to 5; monodisperse, bimodal, uniform +-20 % and +-40 %,
#: lognormal 0.2; docs/physics-results.md "Random placement in a narrow gap"): at g = 3 it reached 0.751
#: (bimodal) to 0.789 (monodisperse), so a target above the envelope cannot be placed, and one below it may
#: still fail (a one-line failed render).
RANDOM_BULK = 0.843
RANDOM_WALL_LOSS = 0.163
#: Largest overlap a random placement may keep, in units of d.
RANDOM_OVERLAP_TOLERANCE = 1e-4
#: Relaxation steps before the random placement gives up.
RANDOM_MAX_SWEEPS = 40000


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
        Lattice spacing used [m] (NaN for a random placement).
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


def random_max_solid_fraction(scene: Scene) -> float:
    """Highest global solid fraction the random placement reaches in the scene's gap.

    :data:`RANDOM_MAX`, or less in a narrow gap: ``RANDOM_BULK - RANDOM_WALL_LOSS d / gap``
    (d the scene's ``diameter``: the large grains' of a bimodal mix, the mean of a continuous one).

    Parameters
    ----------
    scene : Scene
        Its ``gap`` and ``diameter`` are used.

    Returns
    -------
    float
        The limit, an upper envelope of what :func:`random_packing` reached (see :data:`RANDOM_BULK`).
    """
    return min(RANDOM_MAX, RANDOM_BULK - RANDOM_WALL_LOSS * scene.diameter / scene.gap)


def max_solid_fraction(scene: Scene) -> float:
    """Highest global solid fraction the scene's pattern reaches (spacing scan; :func:`random_max_solid_fraction`
    for random)."""
    if scene.packing == "random":
        return random_max_solid_fraction(scene)
    return max(_scan(scene)[1])


def check_reachable(scene: Scene) -> None:
    """Raise ValueError, naming ``scene.solid_fraction``, if the pattern cannot place the target.

    A lattice cannot be spread wider than twice its touching spacing (the scan's
    end), so below its loosest placement it would give a denser packing than
    asked for, and a random packing cannot be denser than
    :func:`random_max_solid_fraction` (:data:`RANDOM_MAX`, less in a narrow gap).
    """
    best = max_solid_fraction(scene)
    if scene.solid_fraction > best + ALPHA_TOLERANCE:
        if scene.packing == "random" and best < RANDOM_MAX:
            raise ValueError(
                f"scene.solid_fraction = {scene.solid_fraction:g} is above what a random packing reaches in a gap "
                f"of {scene.gap / scene.diameter:.3g} diameters (the layers at the rings are looser: "
                f"{RANDOM_BULK:g} - {RANDOM_WALL_LOSS:g} d / gap); allowed: solid_fraction <= {best:.3f}, "
                "or a wider gap")
        raise ValueError(
            f"scene.solid_fraction = {scene.solid_fraction:g} is above what a {scene.packing} "
            f"packing reaches in this cell; allowed: solid_fraction <= {best:.3f}")
    if scene.packing != "random":
        loosest = min(_scan(scene)[1])
        if scene.solid_fraction < loosest - ALPHA_TOLERANCE:
            raise ValueError(
                f"scene.solid_fraction = {scene.solid_fraction:g} is below the loosest {scene.packing} "
                f"packing of this cell; allowed: solid_fraction >= {loosest:.3f}, or packing random")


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
    """Place the scene's particles (its pattern, its size distribution) at its target solid fraction.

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
    if scene.packing == "random":
        return random_packing(scene)
    spacings, alphas = _scan(scene)
    k = int(np.argmin(np.abs(np.asarray(alphas) - scene.solid_fraction)))
    r = scene.radius
    x, y = _PATTERNS[scene.packing](spacings[k], scene.inner_radius + r, scene.outer_radius - r,
                                    scene.diameter)
    return Packing(x=x, y=y, radius=np.full(x.size, r), spacing=float(spacings[k]),
                   solid_fraction=float(alphas[k]))


def _pairs(x: np.ndarray, y: np.ndarray, reach: np.ndarray, chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs i < j whose centre distance is below ``reach[i] + reach[j]`` (chunked brute force)."""
    ii, jj = [], []
    for lo in range(0, x.size, chunk):
        hi = min(lo + chunk, x.size)
        dx = x[lo:hi, None] - x[None, :]
        dy = y[lo:hi, None] - y[None, :]
        near = dx * dx + dy * dy < (reach[lo:hi, None] + reach[None, :]) ** 2
        near &= np.arange(lo, hi)[:, None] < np.arange(x.size)[None, :]
        i, j = np.nonzero(near)
        ii.append(i + lo)
        jj.append(j)
    return np.concatenate(ii), np.concatenate(jj)


def _overlap_forces(x: np.ndarray, y: np.ndarray, radius: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Forces of the harmonic overlap energy (pairs i, j and both rings) and the largest overlap."""
    dx, dy = x[i] - x[j], y[i] - y[j]
    dist = np.maximum(np.hypot(dx, dy), 1e-300)
    overlap = np.maximum(radius[i] + radius[j] - dist, 0.0)
    f = overlap / dist
    n = x.size
    fx = np.bincount(i, f * dx, minlength=n) - np.bincount(j, f * dx, minlength=n)
    fy = np.bincount(i, f * dy, minlength=n) - np.bincount(j, f * dy, minlength=n)
    rho = np.hypot(x, y)
    wall = np.maximum(lo - rho, 0.0) - np.maximum(rho - hi, 0.0)  # > 0 pushes outwards
    fx += wall * x / rho
    fy += wall * y / rho
    return fx, fy, float(max(overlap.max(initial=0.0), np.abs(wall).max()))


def sample_diameters(scene: Scene, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` diameters drawn from a continuous size distribution (:attr:`Scene.continuous`) [m].

    Uniform on d (1 ± w); lognormal: ln D = ln d + w z with z standard normal
    cut at ±:data:`shearcell.scene.LOGNORMAL_CUT` (drawn again where outside).
    """
    d, w = scene.diameter, scene.size_spread
    if scene.size_distribution == "uniform":
        return d * (1.0 + w * (2.0 * rng.random(n) - 1.0))
    z = rng.standard_normal(n)
    while np.any(bad := np.abs(z) > LOGNORMAL_CUT):
        z[bad] = rng.standard_normal(int(bad.sum()))
    return d * np.exp(w * z)


def random_packing(scene: Scene) -> Packing:
    """Random placement at the scene's solid fraction, mono-, bi- or polydisperse, without overlaps.

    The overlaps of uniform random centres are removed by minimising the
    harmonic overlap energy with FIRE (Bitzek et al. 2006, standard parameters),
    in units where the step is dimensionless.

    Raises
    ------
    PackingError
        If the overlaps are not removed within :data:`RANDOM_MAX_SWEEPS` steps
        (a target too close to jamming): one line, a failed render in status.csv.
    """
    rng = np.random.default_rng([scene.seed, 1])  # a stream apart from the velocities'
    n = int(round(scene.solid_fraction * scene.annulus_area / scene.mean_particle_area))
    if scene.continuous:
        # as many drawn particles as fill the target area (the count from the mean area would miss it
        # by the sampling noise of the sizes, about 1 % of alpha for a thousand particles)
        d = sample_diameters(scene, int(1.3 * n) + 100, rng)
        filled = np.cumsum(np.pi / 4 * d**2)
        n = int(np.argmin(np.abs(filled - scene.solid_fraction * scene.annulus_area))) + 1
        radius = 0.5 * d[:n]
    else:
        n_small = int(round(scene.number_fraction_small * n))
        radius = rng.permutation(np.r_[np.full(n_small, 0.5 * scene.small_diameter),
                                       np.full(n - n_small, scene.radius)])
    lo, hi = scene.inner_radius + radius, scene.outer_radius - radius
    rho = np.sqrt(lo**2 + rng.random(n) * (hi**2 - lo**2))
    phi = rng.random(n) * 2.0 * np.pi
    x, y = rho * np.cos(phi), rho * np.sin(phi)
    vx, vy = np.zeros(n), np.zeros(n)
    skin = 0.3 * scene.diameter
    tol = RANDOM_OVERLAP_TOLERANCE * scene.diameter
    dt, mix, n_pos = 0.1, 0.1, 0
    x0, y0 = x.copy(), y.copy()
    i, j = _pairs(x, y, radius + 0.5 * skin)
    for _ in range(RANDOM_MAX_SWEEPS):
        if np.max(np.hypot(x - x0, y - y0)) > 0.25 * skin:  # Verlet list out of date
            x0, y0 = x.copy(), y.copy()
            i, j = _pairs(x, y, radius + 0.5 * skin)
        fx, fy, worst = _overlap_forces(x, y, radius, lo, hi, i, j)
        if worst < tol:
            break
        if np.sum(fx * vx + fy * vy) > 0:  # downhill: steer the velocity along the force
            scale = np.sqrt(np.sum(vx**2 + vy**2) / max(np.sum(fx**2 + fy**2), 1e-300))
            vx, vy = (1 - mix) * vx + mix * scale * fx, (1 - mix) * vy + mix * scale * fy
            n_pos += 1
            if n_pos > 5:
                dt, mix = min(1.1 * dt, 1.0), 0.99 * mix
        else:  # uphill: stop, shorten the step
            n_pos, dt, mix = 0, 0.5 * dt, 0.1
            vx, vy = np.zeros(n), np.zeros(n)
        vx, vy = vx + dt * fx, vy + dt * fy
        x, y = x + dt * vx, y + dt * vy
    else:
        raise PackingError(
            f"scene.solid_fraction = {scene.solid_fraction:g}: the random placement kept overlaps after "
            f"{RANDOM_MAX_SWEEPS} relaxation steps; allowed: a lower solid_fraction")
    alpha = float(np.sum(np.pi * radius**2) / scene.annulus_area)
    return Packing(x=x, y=y, radius=radius, spacing=float("nan"), solid_fraction=alpha)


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
