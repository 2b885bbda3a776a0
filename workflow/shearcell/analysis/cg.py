"""A second coarse-graining: a radial kernel, contact stress spread along the branch lines.

The Lätzel bins (:mod:`.reducers`, :mod:`.fields`) put each particle's whole
force moment on the area of its own disc. Here, in the Irving–Kirkwood /
Goldhirsch form that MercuryCG uses, each contact's ``f (x) b`` is spread
along its branch line (centre to centre; centre to contact point for a ring
contact), and every field is smoothed with one axisymmetric kernel ``w(r - R)``
of the radius alone, normalised so that ``∫ w ds = 1``. At radius R, with h the
cell thickness and ``N(R)`` the kernel's mass inside the gap:

* contact stress (compression positive, force index first)::

      sigma_ab(R) = sum_c f_a b_b ∫_0^1 w(|x_j + s b| - R) ds / (2 pi R h N(R))

  f the force on i, ``b = x_i - x_j``, both in the polar frame at the point
  ``x_j + s b`` of the line (so a hoop contact contributes its hoop stress at
  every point it spans);
* kinetic stress ``sum_p m v' (x) v' w(r_p - R) / (2 pi R h N)``, v' relative
  to the kernel-averaged streaming velocity ``u(R) = sum m v_t w / sum m w``
  over the steady snapshots (:func:`~.fields.kinetic_stress`);
* solid fraction ``sum_p pi a_p^2 w(r_p - R) / (2 pi R N)``, azimuthal
  velocity ``sum m v_t w / sum m w`` per snapshot;
* the floor and lid torque inside R: the particles' base torque weighted with
  the kernel's share of the gap beyond their centre.

``1 / (2 pi R)`` makes a uniform field come back exactly away from the rings
(a symmetric kernel integrates the linear growth of the annulus's
circumference exactly), and the integral ``∫ 2 pi R h sigma dR`` over all R
is the total ``sum_c f (x) b`` (each point of a line carries the kernel's unit
mass). ``N(R)`` (:meth:`Kernel.mass_between`) renormalises the part of the
kernel that reaches past a ring, as the Lätzel weights renormalise a disc's
sliver outside the gap: the field next to a ring is the kernel-weighted mean
of the gap's own field, not diluted by the wall.

The line integral is taken at :data:`GAUSS_POINTS` Gauss–Legendre points of
each segment (vectorised over contacts, points and radii); its accuracy is
measured in ``tests/test_cg.py`` and stated in docs/physics.md.

The torque profile is ``2 pi R^2 h (sigma_tr + sigma^k_rt) + base``, with
``sigma_tr`` the force-θ, normal-r component: the θ traction on the circle.

Its contact part needs no snapshot of the contacts. Along a branch line
``dρ = b_r ds`` and ``ρ f_θ`` is the line's torque about the axis, so the
line integral is a kernel mean of the torque ``T(ρ)`` through every circle::

    2 pi R^2 h sigma_tr(R) = (R / N(R)) ∫ w(ρ - R) T(ρ) / ρ dρ

(exact where each contact's torque is taken at its contact point, as the
circle torque takes it; the branch line's own point differs by the
contact's share of the antisymmetric moment, zero on average in a steady
state). The engine samples ``T(ρ)`` through Newton's law for the particles
inside ρ (``circle_torque.dat``, :func:`kernel_circle_weights`), so
:meth:`KernelCG.sampled_torque` gives the same torque profile from the
engine's samples, and its kinetic part from the engine's velocity moments
(``profiles.dat``) where the run has them.
See docs/physics.md, "Kernel coarse-graining".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import columns, stats
from ..engines import Wall
from ..scene import Scene
from ..stress import contact_branches, rows_of
from .base import Reducer
from .fields import bin_stress, kinetic_stress, linearised_errors
from .snapshot import Snapshot

#: Gauss–Legendre points per branch line for the kernel's line integral, for a kernel one diameter wide
#: (more for a narrower one: :func:`gauss_points`).
GAUSS_POINTS = 4
#: The kernels, by their ``cg_kernel`` name.
KERNELS = ("gaussian", "lucy")
#: A Gaussian is cut at this many standard deviations (as MercuryCG's) and renormalised.
GAUSS_CUTOFF = 3.0
#: Columns of bins_cg.csv, in order.
BIN_CG_COLUMNS = columns.names(columns.BINS_CG)
#: Columns of bins_cg.csv that hold averages (NaN in an unstable run).
BIN_CG_VALUE_COLUMNS = columns.names(columns.BIN_CG_VALUES)

_ERF_CUT = math.erf(GAUSS_CUTOFF / math.sqrt(2.0))


@dataclass(frozen=True)
class Kernel:
    """A normalised kernel of the radial distance ``s = r - R`` [1/m].

    Parameters
    ----------
    name : {"gaussian", "lucy"}
        ``lucy``: ``(5 / 4c) (1 + 3|s|/c) (1 - |s|/c)^3`` for ``|s| < c``, c the
        width (MercuryCG's Lucy, in 1D); ``gaussian``: standard deviation the
        width, cut at :data:`GAUSS_CUTOFF` widths and renormalised.
    width : float
        c or the standard deviation [m].
    """

    name: str
    width: float

    def __post_init__(self) -> None:
        if self.name not in KERNELS:
            raise ValueError(f"cg_kernel {self.name!r} is not allowed; allowed: {', '.join(KERNELS)}")
        if not self.width > 0:
            raise ValueError(f"cg_width must be positive, got {self.width!r}")

    @property
    def support(self) -> float:
        """Half-width of the kernel's support [m]."""
        return self.width * (GAUSS_CUTOFF if self.name == "gaussian" else 1.0)

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """The kernel w(s) [1/m]."""
        t = np.abs(np.asarray(s, dtype=float)) * (1.0 / self.width)
        if self.name == "lucy":
            # clipped at the cut-off, where (1 - t)^3 vanishes: no branch, products instead of powers (speed)
            u = 1.0 - np.minimum(t, 1.0)
            return (1.25 / self.width) * (4.0 - 3.0 * u) * (u * u * u)
        return np.where(t < GAUSS_CUTOFF, np.exp(-0.5 * t * t) / (self.width * math.sqrt(2 * math.pi) * _ERF_CUT),
                        0.0)

    def cdf(self, s: np.ndarray) -> np.ndarray:
        """``∫_-inf^s w``: 0 below the support, 1 above it."""
        t = np.asarray(s, dtype=float) / self.width
        if self.name == "lucy":
            a = np.minimum(np.abs(t), 1.0)
            # the integral of (1 + 3a)(1 - a)^3 = 1 - 6a^2 + 8a^3 - 3a^4 from 0 to a, times 5/4
            return 0.5 + np.sign(t) * 1.25 * (a - 2 * a**3 + 2 * a**4 - 0.6 * a**5)
        from scipy.special import erf  # only here: the Lucy kernel needs no scipy

        a = np.clip(t, -GAUSS_CUTOFF, GAUSS_CUTOFF)
        return 0.5 + 0.5 * erf(a / math.sqrt(2.0)) / _ERF_CUT

    def mass_between(self, lo: float, hi: float, at: np.ndarray) -> np.ndarray:
        """The kernel's mass between radii lo and hi when centred at each radius of ``at``."""
        return self.cdf(hi - at) - self.cdf(lo - at)


def kernel_of(scene: Scene) -> Kernel:
    """The scene's kernel: ``cg_kernel`` with width ``cg_width`` diameters."""
    return Kernel(scene.cg_kernel, scene.cg_width * scene.diameter)


def gauss_points(kernel: Kernel, diameter: float) -> int:
    """Points per branch line: :data:`GAUSS_POINTS` per kernel width along a line of one diameter.

    A Lucy kernel one diameter wide is integrated along the lines of a packing
    to 4e-4 of the largest stress component with 4 points (2e-3 with 3, 3e-5
    with 8); a kernel half as wide needs twice the points for the same accuracy.
    """
    return max(GAUSS_POINTS, math.ceil(GAUSS_POINTS * diameter / kernel.width - 1e-9))


def _polar(txx, txy, tyx, tyy, x, y):
    """Polar components (rr, rt, tr, tt) of Cartesian tensors at the points (x, y), any shape."""
    r = np.hypot(x, y)
    c, s = x / r, y / r
    # rows e_r = (c, s), e_t = (-s, c): T' = Q T Q^T
    rr = c * (c * txx + s * txy) + s * (c * tyx + s * tyy)
    rt = c * (-s * txx + c * txy) + s * (-s * tyx + c * tyy)
    tr = -s * (c * txx + s * txy) + c * (c * tyx + s * tyy)
    tt = -s * (-s * txx + c * txy) + c * (-s * tyx + c * tyy)
    return np.stack([rr, rt, tr, tt], axis=-1)


def branch_lines(snapshot: Snapshot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every branch line of a snapshot: its two ends and the force on its first end.

    Returns
    -------
    start, end : numpy.ndarray
        ``(n, 2)`` positions [m]: for a pair ``x_j`` and ``x_i`` (the dumped
        ``b = x_i - x_j``, its in-plane part in the monolayer mode); for a ring
        contact the contact point and the particle's centre.
    force : numpy.ndarray
        ``(n, 2)`` the force on the end's particle (on i; on the ring's
        particle) [N], so that each line contributes ``f (x) (end - start)``.
    """
    frame = snapshot.frame
    atoms, contacts, walls = frame.atoms, frame.contacts, frame.walls
    ids = atoms["id"].to_numpy()
    # columns one at a time: selecting several of a DataFrame costs more than the arithmetic here
    col = lambda df, *names: np.stack([df[n].to_numpy(dtype=float) for n in names], axis=1)  # noqa: E731
    pos = col(atoms, "x", "y")
    starts, ends, forces = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros((0, 2))]
    if len(contacts):
        pairs = contact_branches(ids, contacts)
        starts.append(pos[pairs.i] - pairs.branch)
        ends.append(pos[pairs.i])
        forces.append(pairs.force)
    rings = walls["wall"].to_numpy() != Wall.BASE  # floor and lid lie on the axis of their particle
    if rings.any():
        p = rows_of(ids, walls["id"].to_numpy()[rings].astype(np.int64))
        starts.append(col(walls, "cx", "cy")[rings])
        ends.append(pos[p])
        forces.append(col(walls, "fx", "fy")[rings])
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(forces)


def contact_sums(start: np.ndarray, end: np.ndarray, force: np.ndarray, radii: np.ndarray, kernel: Kernel,
                 n_gauss: int = GAUSS_POINTS) -> np.ndarray:
    """``sum_c f (x) b ∫_0^1 w(r(s) - R) ds`` in polar components at each radius R [N].

    Parameters
    ----------
    start, end, force : numpy.ndarray
        From :func:`branch_lines`; ``b = end - start``.
    radii : numpy.ndarray
        Where to evaluate [m].
    kernel : Kernel
        The radial kernel.
    n_gauss : int
        Gauss–Legendre points per line.

    Returns
    -------
    numpy.ndarray
        ``(n_radii, 2, 2)``, ``[..., 0, 1]`` = f_r b_θ, ``[..., 1, 0]`` = f_θ b_r;
        compression positive (a repulsive contact has f along b).
    """
    radii = np.asarray(radii, dtype=float)
    if not len(start):
        return np.zeros((radii.size, 2, 2))
    t, wt = np.polynomial.legendre.leggauss(n_gauss)
    t, wt = 0.5 * (t + 1.0), 0.5 * wt  # on [0, 1]
    b = end - start
    px = start[:, None, 0] + t[None, :] * b[:, None, 0]  # (n_lines, n_gauss)
    py = start[:, None, 1] + t[None, :] * b[:, None, 1]
    fb = [force[:, a, None] * b[:, c, None] for a in (0, 1) for c in (0, 1)]
    polar = _polar(*fb, px, py)  # (n_lines, n_gauss, 4)
    w = kernel(np.hypot(px, py)[..., None] - radii) * wt[:, None]  # (n_lines, n_gauss, n_radii)
    return np.einsum("lgk,lgr->rk", polar, w).reshape(-1, 2, 2)


#: Intervals per kernel width of the quadrature over ρ in :func:`kernel_circle_weights`: trapezoids
#: then integrate a Lucy kernel to about (1/400)² of its mass (1e-6 measured); a Gaussian's jump at its
#: cut makes the error first order, 1e-5.
CIRCLE_GRID = 400


def kernel_circle_weights(kernel: Kernel, radii: np.ndarray, points: np.ndarray, r_in: float, r_out: float,
                          mass: np.ndarray) -> np.ndarray:
    """``(R / N(R)) ∫_p^{r_out} w(ρ - R) / ρ dρ`` for each point p (rows) and radius R (columns).

    The kernel torque profile of a torque ``T(ρ) = T_in - sum_{r_i < ρ} tau_i``
    through the circles of the gap is then ``T_in g(r_in) - sum_i tau_i g(r_i)``.

    Parameters
    ----------
    kernel : Kernel
        The radial kernel.
    radii : numpy.ndarray
        Where the profile is evaluated (R) [m].
    points : numpy.ndarray
        Lower ends p of the integral [m], clipped into the gap.
    r_in, r_out : float
        The gap's rings [m].
    mass : numpy.ndarray
        The kernel's mass inside the gap at each R (:meth:`Kernel.mass_between`).

    Returns
    -------
    numpy.ndarray
        ``(n_points, n_radii)``.
    """
    n = max(1, math.ceil(CIRCLE_GRID * (r_out - r_in) / kernel.width))
    rho = np.linspace(r_in, r_out, n + 1)
    f = kernel(rho[:, None] - np.asarray(radii, float)[None, :]) / rho[:, None]
    steps = 0.5 * (f[1:] + f[:-1]) * np.diff(rho)[:, None]
    above = np.concatenate([np.cumsum(steps[::-1], axis=0)[::-1], np.zeros((1, f.shape[1]))])  # ∫_rho_k^r_out
    p = np.clip(np.asarray(points, float), r_in, r_out)
    k = np.minimum(np.searchsorted(rho, p, side="right") - 1, n - 1)
    frac = ((p - rho[k]) / (rho[k + 1] - rho[k]))[:, None]
    # within a grid cell the integrand is taken linear, as the trapezoids take it
    part = frac * (f[k] + 0.5 * frac * (f[k + 1] - f[k])) * (rho[k + 1] - rho[k])[:, None]
    return (above[k] - part) * (np.asarray(radii, float) / np.asarray(mass, float))[None, :]


class KernelCG(Reducer):
    """Per-snapshot kernel sums at the radii ``radii`` (bin middles in the run analysis).

    Parameters
    ----------
    scene : Scene
        Kernel (``cg_kernel``, ``cg_width``), rings, thickness, ring speed.
    radii : numpy.ndarray
        Where the fields are evaluated [m].
    kernel : Kernel, optional
        Instead of the scene's.
    renormalise : bool
        Divide by the kernel's mass inside the gap (default); without it every
        sum integrates over R to its total (for tests of that identity).

    Attributes
    ----------
    sums : list of dict
        Per snapshot: ``m`` (n_radii, 2, 2) kernel sum of ``-f (x) b`` (tension
        positive, as a Lätzel moment sum); ``area`` of π a²; ``kin``
        (n_radii, 6) of m (1, v_r, v_t, v_r², v_r v_t, v_t²); ``base`` the
        floor and lid torque on the particles inside R [N m].
    """

    def __init__(self, scene: Scene, radii: np.ndarray, kernel: Kernel | None = None, renormalise: bool = True):
        self.scene = scene
        self.radii = np.asarray(radii, dtype=float)
        self.kernel = kernel_of(scene) if kernel is None else kernel
        self.mass = (self.kernel.mass_between(scene.inner_radius, scene.outer_radius, self.radii) if renormalise
                     else np.ones(self.radii.size))
        self.renormalise = renormalise
        self.n_gauss = gauss_points(self.kernel, scene.diameter)
        #: ``2 pi R N(R)``: what a kernel sum is divided by to make an area density [m].
        self.areas = 2 * np.pi * self.radii * self.mass
        self.sums: list[dict[str, np.ndarray]] = []

    def accumulate(self, snapshot: Snapshot) -> None:
        """Add one snapshot's kernel sums."""
        start, end, force = branch_lines(snapshot)
        m = -contact_sums(start, end, force, self.radii, self.kernel, self.n_gauss)
        df = snapshot.particles
        x, y = df["x"].to_numpy(), df["y"].to_numpy()
        r = np.hypot(x, y)
        w = self.kernel(r[:, None] - self.radii)  # (n_particles, n_radii)
        vx, vy = df["vx"].to_numpy(), df["vy"].to_numpy()
        v_r, v_t = (x * vx + y * vy) / r, (x * vy - y * vx) / r
        mass = df["mass"].to_numpy()
        kin = np.stack([mass, mass * v_r, mass * v_t, mass * v_r**2, mass * v_r * v_t, mass * v_t**2], 1)
        base = np.zeros(self.radii.size)
        if "tz_base" in df:
            # the kernel-weighted mean over the gap of the base torque inside R', per R
            hi = self.scene.outer_radius if self.renormalise else np.inf
            beyond = self.kernel.cdf(hi - self.radii) - self.kernel.cdf(r[:, None] - self.radii)
            base = df["tz_base"].to_numpy() @ np.clip(beyond, 0.0, None) / self.mass
        self.sums.append({"m": m, "area": w.T @ (np.pi * df["radius"].to_numpy() ** 2), "kin": w.T @ kin,
                          "base": base})

    def stack(self, key: str, rows: np.ndarray | None = None) -> np.ndarray:
        """One sum over the snapshots (all, or the given indices), stacked along a new first axis."""
        picked = self.sums if rows is None else [self.sums[i] for i in rows]
        return np.stack([s[key] for s in picked])

    # ---- the fields ----------------------------------------------------------------
    def stress(self, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Contact stress per snapshot (:func:`~.fields.bin_stress`), plus ``sigma_tr``, the θ traction [Pa]."""
        m = self.stack("m", rows)
        out = bin_stress(m, self.areas, self.scene.cell_thickness)
        out["sigma_tr"] = -m[..., 1, 0] / (self.areas * self.scene.cell_thickness)
        return out

    def kinetic(self, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Kinetic stress per snapshot, v' relative to the kernel-averaged u(R) over these snapshots [Pa]."""
        return kinetic_stress(self.stack("kin", rows), self.areas, self.scene.cell_thickness)

    def torque(self, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Torque through each radius per snapshot, ``2 pi R^2 h (sigma_tr + sigma^k_rt) + base``, and base [N m]."""
        h, rho = self.scene.cell_thickness, self.radii
        base = -self.stack("base", rows)
        return 2 * np.pi * rho**2 * h * (self.stress(rows)["sigma_tr"] + self.kinetic(rows)["rt"]) + base, base

    def sampled_torque(self, inner: np.ndarray, tz: np.ndarray, r_lo: np.ndarray, r_hi: np.ndarray,
                       kin: np.ndarray | None = None, rows: np.ndarray | None = None) -> np.ndarray:
        """The torque profile from the engine's samples, per snapshot interval [N m].

        Contact part (with the floor and lid, monolayer mode): the kernel mean
        of the circle torque ``T(ρ) = T_in - sum of the chunks' torques inside ρ``
        (:func:`kernel_circle_weights`, each chunk at its middle); kinetic part:
        the kernel sums of the chunks' velocity moments ``kin`` where given,
        else of the snapshots ``rows``.

        Parameters
        ----------
        inner : numpy.ndarray
            ``(n,)`` the inner ring's torque on the particles, interval means [N m].
        tz : numpy.ndarray
            ``(n, n_chunks)`` chunk sums of the particles' torques about the axis, interval means [N m].
        r_lo, r_hi : numpy.ndarray
            The chunks' radii [m].
        kin : numpy.ndarray, optional
            ``(n, n_chunks, 6)`` the chunks' m (1, v_r, v_t, v_r², v_r v_t, v_t²), interval means.
        rows : numpy.ndarray, optional
            The snapshots whose kinetic sums stand in where ``kin`` is None.
        """
        s = self.scene
        middle = 0.5 * (np.asarray(r_lo, float) + np.asarray(r_hi, float))
        g = kernel_circle_weights(self.kernel, self.radii, np.concatenate([[s.inner_radius], middle]),
                                  s.inner_radius, s.outer_radius, self.mass)
        contact = np.asarray(inner, float)[:, None] * g[0] - np.asarray(tz, float) @ g[1:]
        if kin is None:
            k_rt = self.kinetic(rows)["rt"]
        else:
            w = self.kernel(middle[:, None] - self.radii[None, :])  # (n_chunks, n_radii)
            k_rt = kinetic_stress(np.einsum("ncq,cr->nrq", kin, w), self.areas, s.cell_thickness)["rt"]
        return contact + 2 * np.pi * self.radii**2 * s.cell_thickness * k_rt

    def table(self, idx: np.ndarray, t_from: float) -> pd.DataFrame:
        """bins_cg.csv: the time means over the snapshots ``idx`` and their block errors."""
        s = self.scene
        snap = self.stress(idx)
        m = self.stack("m", idx)
        inv = bin_stress(m.mean(axis=0), self.areas, s.cell_thickness)
        errors = {k: stats.block_mean(snap[k]).error for k in ("sigma_rr", "sigma_tt", "sigma_rt", "sigma_T")}
        errors.update(linearised_errors(snap, inv))
        phi = stats.block_mean(self.stack("area", idx) / self.areas)
        kin = self.stack("kin", idx)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = stats.block_mean(kin[..., 2] / kin[..., 0])
        k = self.kinetic(idx)
        k_rr, k_tt, k_rt = (k[c].mean(axis=0) for c in ("rr", "tt", "rt"))
        torque_snap, base = self.torque(idx)
        torque = stats.block_mean(torque_snap)
        out = pd.DataFrame({
            **self._geometry(),
            "solid_fraction": phi.mean, "solid_fraction_err": phi.error,
            **{c: inv[c] for c in ("sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "sigma_D", "deviatoric_fraction")},
            "sigma_tr": snap["sigma_tr"].mean(axis=0),
            **{f"{c}_err": v for c, v in errors.items()},
            "u_theta": u.mean, "u_theta_err": u.error,
            "u_theta_norm": u.mean / s.ring_speed, "u_theta_norm_err": u.error / s.ring_speed,
            "sigma_k_rr": k_rr, "sigma_k_tt": k_tt, "sigma_k_rt": k_rt, "sigma_k_T": k_rr + k_tt,
            "torque_base_inside": base.mean(axis=0),
            "torque_profile": torque.mean, "torque_profile_err": torque.error,
            # from the engine's samples: the run analysis fills them in where the run has them
            "torque_sampled": np.nan, "torque_sampled_err": np.nan,
            "n_snapshots": idx.size, "t_from": t_from,
        })
        with np.errstate(divide="ignore", invalid="ignore"):
            out["kinetic_fraction"] = out["sigma_k_T"] / (out["sigma_T"] + out["sigma_k_T"])
        return out[list(BIN_CG_COLUMNS)]

    def unstable_table(self) -> pd.DataFrame:
        """bins_cg.csv of a run that is not averaged: geometry, NaN, no snapshots."""
        out = pd.DataFrame(self._geometry())
        for c in BIN_CG_VALUE_COLUMNS + ("t_from",):
            out[c] = np.nan
        out["n_snapshots"] = 0
        return out[list(BIN_CG_COLUMNS)]

    def _geometry(self) -> dict[str, np.ndarray]:
        s = self.scene
        return {"bin": np.arange(self.radii.size), "r_mid": self.radii,
                "x_over_d": (self.radii - s.inner_radius) / s.diameter, "kernel_mass": self.mass}
