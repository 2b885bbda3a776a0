"""Per-bin fields of a snapshot and the formulas that turn bin sums into stresses, velocities and rates.

Bin stress (eq 3.5 with V^p sigma^p = M^p): ``sigma_b = -(1 / (A_b h)) sum_p w_p M^p``
in each particle's polar frame, h the cell thickness (default d), time-averaged
component by component; the invariants are those of the time-averaged tensor,
their errors by the delta method on the per-snapshot series
(:func:`linearised_errors`). Each output column is defined in :mod:`shearcell.columns`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import binning, stats, stress
from ..scene import Scene

#: Inertia factor I / (m r^2).
INERTIA_FACTOR = {"sphere": 0.4, "disc": 0.5}


def bin_sums(df: pd.DataFrame, scene: Scene, edges: np.ndarray) -> dict[str, np.ndarray]:
    """Weighted per-bin sums of one snapshot.

    Parameters
    ----------
    df : DataFrame
        A snapshot from :meth:`Run.snapshots` (needs ``radius, mass, x, y, vx, vy, mxx..myy``).
    scene : Scene
        For the weight method.
    edges : numpy.ndarray
        Bin edges [m].

    Returns
    -------
    dict
        ``m`` (n_bins, 2, 2) sum of w M^p in polar components [N m]; ``area``
        sum of w A^p [m^2]; ``w`` sum of weights; ``wu`` sum of w u_theta [m/s];
        ``kin`` (n_bins, 6) sums of w m times (1, v_r, v_t, v_r^2, v_r v_t, v_t^2);
        ``base`` sum of w times the z torque of floor and lid on the particle
        (column ``tz_base`` of the snapshot, if any) [N m].
    """
    x, y = df["x"].to_numpy(), df["y"].to_numpy()
    a = df["radius"].to_numpy()
    r = np.hypot(x, y)
    w = binning.weights(r, a, edges, scene.weights)
    m = df[["mxx", "mxy", "myx", "myy"]].to_numpy().reshape(-1, 2, 2)
    mp = stress.to_polar(m, x, y).reshape(-1, 4)
    vx, vy = df["vx"].to_numpy(), df["vy"].to_numpy()
    v_r = (x * vx + y * vy) / r
    v_t = (x * vy - y * vx) / r
    mass = df["mass"].to_numpy()
    kin = np.stack([mass, mass * v_r, mass * v_t, mass * v_r**2, mass * v_r * v_t, mass * v_t**2], 1)
    base = df["tz_base"].to_numpy() if "tz_base" in df else np.zeros(r.size)
    return {"m": (w.T @ mp).reshape(-1, 2, 2), "area": w.T @ (np.pi * a**2),
            "w": w.sum(axis=0), "wu": w.T @ v_t, "kin": w.T @ kin, "base": w.T @ base}


def bin_stress(m_sum: np.ndarray, areas: np.ndarray, thickness: float) -> dict[str, np.ndarray]:
    """Polar stress components and invariants from per-bin moment sums.

    Parameters
    ----------
    m_sum : numpy.ndarray
        ``(..., n_bins, 2, 2)`` sums of w M^p in polar components [N m].
    areas : numpy.ndarray
        Bin areas [m^2].
    thickness : float
        Cell thickness [m].
    """
    s_rr = stress.from_moments(m_sum[..., 0, 0], areas, thickness)
    s_tt = stress.from_moments(m_sum[..., 1, 1], areas, thickness)
    s_rt = stress.from_moments(0.5 * (m_sum[..., 0, 1] + m_sum[..., 1, 0]), areas, thickness)
    s_t = stress.trace(s_rr, s_tt)
    s_d = stress.deviatoric(s_rr, s_tt, s_rt)
    s_d3 = stress.deviatoric_3d(s_rr, s_tt, s_rt)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"sigma_rr": s_rr, "sigma_tt": s_tt, "sigma_rt": s_rt, "sigma_T": s_t, "sigma_D": s_d,
                "deviatoric_fraction": s_d / s_t, "sigma_D_3d": s_d3, "deviatoric_fraction_3d": s_d3 / s_t}


def domain_stresses(m: np.ndarray, areas: np.ndarray, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """The area means of sigma_D and sigma_T over the bins, per snapshot.

    Parameters
    ----------
    m : numpy.ndarray
        ``(n_snapshots, n_bins, 2, 2)`` Lätzel-weighted moment sums (:func:`bin_sums` ``m``).
    areas : numpy.ndarray
        Bin areas [m^2].
    thickness : float
        Cell thickness [m].

    Returns
    -------
    tuple of numpy.ndarray
        sigma_D and sigma_T [Pa], one value per snapshot (timeseries.csv's columns).
    """
    snap = bin_stress(m, areas, thickness)
    return snap["sigma_D"] @ areas / areas.sum(), snap["sigma_T"] @ areas / areas.sum()


def moment_of_inertia(atoms: pd.DataFrame, inertia: str) -> pd.Series:
    """Each particle's moment of inertia about its own axis [kg m^2]: I = k m r^2, k of :data:`INERTIA_FACTOR`."""
    return INERTIA_FACTOR[inertia] * atoms["mass"] * atoms["radius"] ** 2


def kinetic_energy(atoms: pd.DataFrame, inertia: str) -> float:
    """Translational plus rotational kinetic energy of a snapshot [J] (z parts where dumped)."""
    v2 = atoms["vx"] ** 2 + atoms["vy"] ** 2
    w2 = atoms["omega"] ** 2
    if "vz" in atoms:
        v2 = v2 + atoms["vz"] ** 2
        w2 = w2 + atoms["omega_x"] ** 2 + atoms["omega_y"] ** 2
    return float(0.5 * (atoms["mass"] * v2 + moment_of_inertia(atoms, inertia) * w2).sum())


def angular_momentum(atoms: pd.DataFrame, inertia: str) -> float:
    """Angular momentum of a snapshot's particles about the cell's axis [kg m^2/s] (z component).

    ``L = sum_p m (x v_y - y v_x) + I omega_z``: orbital plus spin. The walls
    are the only outside torques on the particles (contact forces come in
    pairs), so ``dL/dt = torque_inner + torque_outer + torque_base``; a
    window whose L drifts is not a steady state, and its ring torques cannot
    balance.
    """
    orbital = atoms["mass"] * (atoms["x"] * atoms["vy"] - atoms["y"] * atoms["vx"])
    return float((orbital + moment_of_inertia(atoms, inertia) * atoms["omega"]).sum())


def moving_average(t: np.ndarray, v: np.ndarray, window: float) -> np.ndarray:
    """Trailing moving average of v over the samples with ``t - window < t' <= t``."""
    c = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.searchsorted(t, t - window, side="right")
    hi = np.arange(1, t.size + 1)
    return (c[hi] - c[lo]) / (hi - lo)


def kinetic_stress(kin: np.ndarray, areas: np.ndarray, thickness: float) -> dict[str, np.ndarray]:
    """Kinetic (streaming) stress per snapshot and bin, compression positive [Pa].

    ``sigma^k = sum_p w m v' (x) v' / (A_b h)`` in polar components, with
    ``v' = v - u(r) e_theta`` and u(r) the mass-weighted mean azimuthal
    velocity of the bin over all the given snapshots.

    Parameters
    ----------
    kin : numpy.ndarray
        ``(n_snapshots, n_bins, 6)`` weighted sums of m (1, v_r, v_t, v_r^2,
        v_r v_t, v_t^2) from :func:`bin_sums`.
    areas : numpy.ndarray
        Bin areas [m^2].
    thickness : float
        Cell thickness [m].

    Returns
    -------
    dict
        ``rr, tt, rt``: arrays ``(n_snapshots, n_bins)``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.nan_to_num(kin[..., 2].sum(axis=0) / kin[..., 0].sum(axis=0))
    v = areas * thickness
    return {"rr": kin[..., 3] / v,
            "rt": (kin[..., 4] - u * kin[..., 1]) / v,
            "tt": (kin[..., 5] - 2 * u * kin[..., 2] + u**2 * kin[..., 0]) / v}


def local_shear_rate(r: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Eq 2.15 in the plane: ``|du/dr - u/r| / 2`` from a velocity profile u(r) [1/s].

    Zero for a rigid rotation u = omega r.
    """
    if r.size < 2:
        return np.full(r.shape, np.nan)
    return 0.5 * np.abs(np.gradient(u, r) - u / r)


#: A bin is next to a ring (``wall_bin``) when it reaches within this many mean diameters of one:
#: the layered, slipping first two layers, where no bulk law is expected to hold.
WALL_BIN_DIAMETERS = 2.0


def local_rheology(r: np.ndarray, u: np.ndarray, contact: dict[str, np.ndarray], kinetic: dict[str, np.ndarray],
                   diameter: float, areal_density: float, thickness: float) -> dict[str, stats.MeanError]:
    """Pressure, shear rate, inertial number and stress ratio per bin, each with its error.

    ``P = (σ_rr + σ_θθ)/2`` contact plus kinetic; ``γ̇ = |∂u_θ/∂r − u_θ/r|``
    (the full rate: twice eq 2.15's); ``I = γ̇ d̄ √(ρ₂ / (P h))`` with ρ₂ the
    grains' mass per disc area and P h the 2D pressure [N/m];
    ``μ = |σ_rθ + σ^k_rθ| / P``. The errors are block errors of each
    quantity's per-snapshot linearisation about the means (the delta method
    with the snapshots' own correlations), as for σ_D/σ_T.

    Parameters
    ----------
    r : numpy.ndarray
        Bin middles [m].
    u : numpy.ndarray
        ``(n_snapshots, n_bins)`` mean azimuthal velocity per bin and snapshot [m/s].
    contact, kinetic : dict
        Per-snapshot ``sigma_rr, sigma_tt, sigma_rt`` and kinetic ``rr, tt, rt`` [Pa],
        ``(n_snapshots, n_bins)`` each.
    diameter, areal_density, thickness : float
        Mean diameter d̄ [m], ρ₂ [kg/m²], cell thickness h [m].

    Returns
    -------
    dict
        ``pressure``, ``shear_rate``, ``inertial_number``, ``mu_local``:
        :class:`shearcell.stats.MeanError` per bin (means as defined above).
    """
    p_snap = 0.5 * (contact["sigma_rr"] + contact["sigma_tt"] + kinetic["rr"] + kinetic["tt"])
    tau_snap = contact["sigma_rt"] + kinetic["rt"]
    # the rate is linear in u: per snapshot, then its mean
    rate_snap = (np.gradient(u, r, axis=1) - u / r) if r.size >= 2 else np.full(u.shape, np.nan)
    pressure, rate, tau = stats.block_mean(p_snap), stats.block_mean(rate_snap), stats.block_mean(tau_snap)
    p, g, t = pressure.mean, rate.mean, tau.mean
    with np.errstate(divide="ignore", invalid="ignore"):
        inertial = np.abs(g) * diameter * np.sqrt(areal_density / (p * thickness))
        mu = np.abs(t) / p
        # first-order deviations of each snapshot's I and mu from the means', their block errors
        i_lin = inertial * (rate_snap / g - 0.5 * p_snap / p)
        mu_lin = mu * (tau_snap / t - p_snap / p)
    out = {"pressure": pressure, "shear_rate": stats.MeanError(np.abs(g), rate.error, rate.n_eff, rate.block)}
    for name, mean, lin in (("inertial_number", inertial, i_lin), ("mu_local", mu, mu_lin)):
        e = stats.block_mean(lin)
        out[name] = stats.MeanError(mean, e.error, e.n_eff, e.block)
    return out


def wall_bins(r_lo: np.ndarray, r_hi: np.ndarray, inner: float, outer: float, diameter: float) -> np.ndarray:
    """1 for the bins that reach within :data:`WALL_BIN_DIAMETERS` mean diameters of a ring, else 0."""
    reach = WALL_BIN_DIAMETERS * diameter
    return ((r_lo < inner + reach - 1e-12 * diameter) | (r_hi > outer - reach + 1e-12 * diameter)).astype(int)


def shear_band_width(x: np.ndarray, u_norm: np.ndarray, floor: float = 0.01) -> float:
    """e-folding length of u_theta / (Omega R) away from the inner ring, in diameters.

    Fits ``ln u = ln A - x / w`` over the bins from the ring outwards while
    ``u > floor``; NaN when fewer than two bins qualify or u does not decay.
    """
    ok = np.isfinite(u_norm) & (u_norm > floor)
    n = len(ok) if ok.all() else int(np.argmin(ok))
    if n < 2:
        return float("nan")
    slope = np.polyfit(x[:n], np.log(u_norm[:n]), 1)[0]
    return float(-1.0 / slope) if slope < 0 else float("nan")


def linearised_errors(snap: dict[str, np.ndarray], inv: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Standard errors of sigma_D and sigma_D/sigma_T of the mean tensor (delta method)."""
    a_t = 0.5 * (snap["sigma_rr"] - snap["sigma_tt"])
    a_m = 0.5 * (inv["sigma_rr"] - inv["sigma_tt"])
    with np.errstate(divide="ignore", invalid="ignore"):
        d_lin = (a_m * a_t + inv["sigma_rt"] * snap["sigma_rt"]) / inv["sigma_D"]
        f_lin = d_lin / inv["sigma_T"] - inv["sigma_D"] * snap["sigma_T"] / inv["sigma_T"] ** 2
    return {"sigma_D": stats.block_mean(d_lin).error,
            "deviatoric_fraction": stats.block_mean(f_lin).error}
