"""Per-run tables: the radial bin table, the domain time series and the run summary.

``bins.csv`` (one row per radial bin, averaged over the steady snapshots):

============================  =======  ================================================
column                        unit     meaning
============================  =======  ================================================
bin                           -        0 at the inner ring
r_lo, r_hi, r_mid             m        bin edges and middle radius
x_over_d                      -        (r_mid - R) / d, distance from the inner ring
area                          m^2      bin area A_b
solid_fraction                -        sum_p w A^p / A_b (eq 2.14 per bin)
sigma_rr, sigma_tt            Pa       polar normal stresses, compression positive
sigma_rt                      Pa       polar shear stress (symmetric part)
sigma_T                       Pa       trace sigma_rr + sigma_tt
sigma_D                       Pa       in-plane deviatoric stress (max shear stress)
deviatoric_fraction           -        sigma_D / sigma_T
sigma_D_3d                    Pa       thesis eq 2.10 with the out-of-plane stress zero
deviatoric_fraction_3d        -        sigma_D_3d / sigma_T (thesis-comparable)
u_theta                       m/s      weighted mean azimuthal velocity
u_theta_norm                  -        u_theta / (Omega R)
<quantity>_err                as is    standard error of the time mean (block averaging)
n_eff                         -        effectively independent samples (of sigma_T)
sigma_k_rr, _tt, _rt, _T      Pa       kinetic (streaming) stress sum w m v'v' / (A_b h),
                                       v' relative to the mean u_theta(r)
kinetic_fraction              -        sigma_k_T / (sigma_T + sigma_k_T)
torque_base_inside            N m      torque the floor and lid take from the particles
                                       inside r_mid (monolayer mode; 0 in 2D)
torque_profile(_err)          N m      2 pi r_mid^2 h (sigma_rt + sigma_k_rt) +
                                       torque_base_inside: the torque carried across
                                       radius r_mid by contacts and streaming, plus what
                                       the floor and lid took on the way; in a steady
                                       state it is the same at every radius and equals
                                       the inner-ring torque
shear_rate_local              1/s      |du/dr - u/r| / 2 (eq 2.15), from u_theta(r)
sigma_T_no_spikes, ...        Pa, -    sigma_T, sigma_D, deviatoric_fraction without the
                                       snapshots flagged as spikes
n_snapshots                   -        snapshots averaged
t_from                        s        first snapshot time used
============================  =======  ================================================

Bin stress (eq 3.5 with V^p sigma^p = M^p): ``sigma_b = -(1 / (A_b h)) sum_p w_p M^p``
in each particle's polar frame, h the cell thickness (default d), time-averaged
component by component; the invariants are those of the time-averaged tensor,
their errors by the delta method on the per-snapshot series.

``timeseries.csv`` (one row per snapshot): ``time [s]``, ``sigma_D, sigma_T [Pa]``
(area-weighted means of the bin values), ``deviatoric_fraction``, their trailing
0.4 s moving averages ``sigma_D_ma, sigma_T_ma`` (thesis fig 4.1),
``kinetic_energy [J]`` (translation + rotation), ``n_contacts``,
``n_wall_contacts``, ``torque_inner, torque_outer, torque_base [N m]`` (z torque of
each ring, and of floor and lid, on the particles about the axis: the mean over
the interval since the previous snapshot, sampled every ``Scene.torque_every``
steps, from ``ring_torque.dat``, NaN at the first snapshot; from the snapshot's own wall contacts for runs without that
file), ``steady`` (1 for the snapshots averaged), ``spike`` (1 for flagged spikes).

``summary.json``: the analysis parameters, the detected steady-state start and
the cut used, the torque balance (ring torques with errors and where they came
from, ``ring_torques_from``: ``ring_torque.dat`` or ``snapshots``, their ratio, the
torque carried across the gap ``profile_mean`` with the error of its own block
averages, the spread and chi^2/dof of the torque profile, a verdict with
reasons), the spikes
(time, sigma_D, robust z, location), the shear-band width and the shear rates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import atomic, binning, stability, stats, stress
from .runs import Run, simulation_path, snapshot_table
from .scene import Scene

#: Window of the moving average in the time-development plot (thesis fig 4.1) [s].
MOVING_AVERAGE_WINDOW = 0.4
#: MSER batch size (MSER-5).
MSER_BATCH = 5
#: Sign that makes the torque profile positive when it carries the inner ring's drive.
TORQUE_SIGN = 1.0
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


def kinetic_energy(atoms: pd.DataFrame, inertia: str) -> float:
    """Translational plus rotational kinetic energy of a snapshot [J] (z parts where dumped)."""
    v2 = atoms["vx"] ** 2 + atoms["vy"] ** 2
    w2 = atoms["omega"] ** 2
    if "vz" in atoms:
        v2 = v2 + atoms["vz"] ** 2
        w2 = w2 + atoms["omega_x"] ** 2 + atoms["omega_y"] ** 2
    moment = INERTIA_FACTOR[inertia] * atoms["mass"] * atoms["radius"] ** 2
    return float(0.5 * (atoms["mass"] * v2 + moment * w2).sum())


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


#: chi^2/dof above 1 + BALANCE_SIGMAS * sqrt(2/dof) fails the torque balance.
BALANCE_SIGMAS = 3.0
#: Fewer effectively independent samples than this cannot test the balance.
MIN_EFFECTIVE_SAMPLES = 10


def _linearised_errors(snap: dict[str, np.ndarray], inv: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Standard errors of sigma_D and sigma_D/sigma_T of the mean tensor (delta method)."""
    a_t = 0.5 * (snap["sigma_rr"] - snap["sigma_tt"])
    a_m = 0.5 * (inv["sigma_rr"] - inv["sigma_tt"])
    with np.errstate(divide="ignore", invalid="ignore"):
        d_lin = (a_m * a_t + inv["sigma_rt"] * snap["sigma_rt"]) / inv["sigma_D"]
        f_lin = d_lin / inv["sigma_T"] - inv["sigma_D"] * snap["sigma_T"] / inv["sigma_T"] ** 2
    return {"sigma_D": stats.block_mean(d_lin).error,
            "deviatoric_fraction": stats.block_mean(f_lin).error}


def _profile_weights(profile: stats.MeanError) -> tuple[np.ndarray, np.ndarray]:
    """Bins of a torque profile that have an error bar, and their weights ``1 / err^2``."""
    e = profile.error
    good = np.isfinite(profile.mean) & np.isfinite(e) & (e > 0)
    return good, 1.0 / e[good] ** 2


def gap_torque(samples: np.ndarray, profile: stats.MeanError) -> stats.MeanError | None:
    """The torque carried across the gap: the weighted mean of the torque profile over the bins.

    Each snapshot's profile (rows of ``samples``, shape ``(n_steady, n_bins)``)
    is averaged over the bins with the fixed weights ``1 / err^2`` of the time
    means, and that one series is block-averaged: its error keeps the
    correlation between neighbouring bins (they see the same force chains),
    which an inverse-variance sum over the bins would ignore. In a steady state
    it estimates the inner-ring torque with far less noise than the ring's own
    contacts (every contact in the gap takes part).

    Returns
    -------
    MeanError or None
        None when fewer than two bins have an error bar.
    """
    good, wt = _profile_weights(profile)
    if good.sum() < 2:
        return None
    return stats.block_mean(samples[:, good] @ wt / wt.sum())


def torque_balance(profile: stats.MeanError, inner: stats.MeanError, outer: stats.MeanError,
                   late_start: bool, base: stats.MeanError | None = None,
                   gap: stats.MeanError | None = None) -> dict[str, Any]:
    """Torque-balance figures of a run (see the module docstring).

    ``base`` is the torque of floor and lid on the particles (monolayer mode):
    in a steady state inner + outer + base = 0. ``gap`` is :func:`gap_torque`;
    it sets ``profile_mean_err`` (without it the bins are taken as independent,
    which understates the error).
    """
    p = profile.mean
    good, wt = _profile_weights(profile)
    out: dict[str, Any] = {
        "torque_inner": float(inner.mean), "torque_inner_err": float(inner.error),
        "torque_outer": float(outer.mean), "torque_outer_err": float(outer.error),
        "inner_over_outer": float(-inner.mean / outer.mean) if outer.mean else float("nan"),
    }
    reasons = []
    if good.sum() >= 2:
        mu = float(np.sum(wt * p[good]) / wt.sum())
        dof = int(good.sum() - 1)
        chi2 = float(np.sum(wt * (p[good] - mu) ** 2)) / dof
        mu_err = float(gap.error) if gap is not None else float(wt.sum() ** -0.5)
        out.update(profile_mean=mu, profile_mean_err=mu_err,
                   profile_spread=float(np.std(p[good]) / abs(mu)) if mu else float("nan"),
                   chi2_dof=chi2, dof=dof)
        if chi2 > 1 + BALANCE_SIGMAS * np.sqrt(2.0 / dof):
            reasons.append(f"torque profile not constant across the gap (chi2/dof = {chi2:.2f})")
    else:
        reasons.append("too few bins with an error bar")
    ring_sum, ring_err = inner.mean + outer.mean, float(np.hypot(inner.error, outer.error))
    if base is not None:
        out.update(torque_base=float(base.mean), torque_base_err=float(base.error))
        ring_sum, ring_err = ring_sum + base.mean, float(np.hypot(ring_err, base.error))
    if np.isfinite(ring_err) and abs(ring_sum) > BALANCE_SIGMAS * ring_err:
        reasons.append(f"ring{' and base' if base is not None else ''} torques do not cancel within "
                       f"{BALANCE_SIGMAS:g} standard errors")
    n_eff = float(np.nanmedian(profile.n_eff)) if profile.n_eff.size else 0.0
    if n_eff < MIN_EFFECTIVE_SAMPLES:
        reasons.append(f"too few independent samples (n_eff = {n_eff:.1f})")
    if late_start:
        reasons.append("not yet steady (the detected steady state starts in the second half)")
    out["balance"] = "ok" if not reasons else "fails"
    out["reasons"] = reasons
    return out


#: Columns of timeseries.csv, in order.
TIMESERIES_COLUMNS = ("time", "sigma_D", "sigma_T", "deviatoric_fraction", "sigma_D_ma", "sigma_T_ma",
                      "kinetic_energy", "n_contacts", "n_wall_contacts", "torque_inner", "torque_outer",
                      "torque_base", "steady", "spike")


def _unstable(run: Run, reason: str) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """Tables of a run that went bad: geometry only, every average NaN, and the reason."""
    scene = run.scene
    edges = binning.bin_edges(scene.inner_radius, scene.outer_radius, scene.n_bins)
    r_mid = 0.5 * (edges[:-1] + edges[1:])
    bins = pd.DataFrame({"bin": np.arange(scene.n_bins), "r_lo": edges[:-1], "r_hi": edges[1:],
                         "r_mid": r_mid, "x_over_d": (r_mid - scene.inner_radius) / scene.diameter,
                         "area": binning.bin_areas(edges)})
    for col in BIN_VALUE_COLUMNS + ("t_from",):
        bins[col] = np.nan
    bins["n_snapshots"] = 0
    bins = bins[list(BIN_COLUMNS)]
    summary = {"study": scene.study, "run": scene.name, "hash": scene.hash, "status": "unstable",
               "reason": reason, "analysis": scene.analysis_parameters(), "n_snapshots": 0, "n_steady": 0,
               "steady_state_start": None, "steady_state_start_ke": None, "cut": None, "cut_method": scene.transient_method,
               "n_eff_median": None, "spikes": [],
               "torque_balance": {"balance": "not computed", "reasons": [f"unstable run: {reason}"]},
               "shear_band_width_d": None, "shear_rate_tardos": scene.tardos_shear_rate,
               "shear_rate_local_mean": None, "sigma_T_mean": None, "sigma_D_mean": None,
               "kinetic_fraction_max": None}
    return bins, pd.DataFrame({c: [] for c in TIMESERIES_COLUMNS}), summary


def analyse(run: Run) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """Bin table, time series and summary of a run (see the module docstring).

    A run marked unstable by the engine runner, or whose snapshots show
    numerical trouble (:class:`shearcell.stability.Monitor`), is not averaged:
    its tables hold NaN and its summary ``status: unstable`` with the reason.
    """
    scene = run.scene
    meta = run.meta if (run.data_path / "run.json").exists() else {}
    if meta.get("status") == "unstable":
        return _unstable(run, meta.get("reason") or "marked unstable by the engine run")
    monitor = stability.Monitor(scene)
    edges = binning.bin_edges(scene.inner_radius, scene.outer_radius, scene.n_bins)
    areas = binning.bin_areas(edges)
    r_mid = 0.5 * (edges[:-1] + edges[1:])
    h = scene.cell_thickness
    rows, sums = [], []
    for frame in run.frames():
        monitor.update(frame)
        df = snapshot_table(frame)
        wl = frame.walls
        tz = (wl["cx"] * wl["fy"] - wl["cy"] * wl["fx"]).to_numpy()
        code = wl["wall"].to_numpy()
        if (code == 2).any():  # floor and lid torques per particle, for the balance
            rows_base = stress.rows_of(df["id"].to_numpy(), wl["id"].to_numpy()[code == 2].astype(np.int64))
            df["tz_base"] = np.bincount(rows_base, tz[code == 2], minlength=len(df))
        sums.append(bin_sums(df, scene, edges))
        ke = float(kinetic_energy(frame.atoms, scene.inertia))
        rows.append({"time": frame.time, "kinetic_energy": float(ke), "n_contacts": len(frame.contacts),
                     "n_wall_contacts": len(wl), "torque_inner": float(tz[code == 0].sum()),
                     "torque_outer": float(tz[code == 1].sum()), "torque_base": float(tz[code == 2].sum())})
    if monitor.reasons():
        return _unstable(run, "; ".join(monitor.reasons()))
    if len(rows) < 2:
        raise ValueError(f"{run.path}: {len(rows)} snapshot(s); at least 2 are needed")
    m_all = np.stack([s["m"] for s in sums])
    snap = bin_stress(m_all, areas, h)
    ts = pd.DataFrame(rows)
    t = ts["time"].to_numpy()
    # the ring torques sampled once per collision time (ring_torque.dat) where
    # the deck wrote them: the snapshots' own are a rare-event sample next to a dilute layer
    sampled = run.ring_torques(t)
    if sampled is not None:
        ts[["torque_inner", "torque_outer", "torque_base"]] = sampled.to_numpy()
    ts.insert(1, "sigma_D", snap["sigma_D"] @ areas / areas.sum())
    ts.insert(2, "sigma_T", snap["sigma_T"] @ areas / areas.sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        ts.insert(3, "deviatoric_fraction", ts["sigma_D"] / ts["sigma_T"])
    ts.insert(4, "sigma_D_ma", moving_average(t, ts["sigma_D"].to_numpy(), MOVING_AVERAGE_WINDOW))
    ts.insert(5, "sigma_T_ma", moving_average(t, ts["sigma_T"].to_numpy(), MOVING_AVERAGE_WINDOW))

    # ---- steady state ------------------------------------------------------
    # MSER-5 on sigma_D after the first snapshot (the contact-free packing, never
    # part of a steady state); the same rule on the kinetic energy is reported beside it
    i_steady = 1 + stats.mser_start(ts["sigma_D"].to_numpy()[1:], batch=MSER_BATCH)
    i_steady_ke = 1 + stats.mser_start(ts["kinetic_energy"].to_numpy()[1:], batch=MSER_BATCH)
    t_steady = float(t[i_steady])
    t_cut = t_steady if scene.transient_method == "mser" else scene.transient
    use = t >= t_cut - 1e-9 * scene.timestep
    if use.sum() < 2:
        raise ValueError(f"{run.path}: fewer than 2 snapshots after the cut at {t_cut:g} s")
    idx = np.flatnonzero(use)
    ts["steady"] = use.astype(int)

    # ---- spikes --------------------------------------------------------------
    spike = np.zeros(t.size, dtype=bool)
    spike[idx] = stats.spikes(ts["sigma_D"].to_numpy()[idx])
    ts["spike"] = spike.astype(int)
    sd = ts["sigma_D"].to_numpy()[idx]
    med = float(np.median(sd))
    mad = float(np.median(np.abs(sd - med)) * stats.MAD_TO_SIGMA)
    spike_list = [{"time": float(t[i]), "sigma_D": float(ts["sigma_D"].iloc[i]),
                   "robust_z": float((ts["sigma_D"].iloc[i] - med) / mad) if mad else float("inf"),
                   "x_over_d": float((r_mid[np.nanargmax(snap["sigma_D"][i])] - scene.inner_radius)
                                     / scene.diameter)}
                  for i in np.flatnonzero(spike)]

    # ---- means and errors ------------------------------------------------------
    inv = bin_stress(m_all[idx].mean(axis=0), areas, h)
    steady = {k: v[idx] for k, v in snap.items()}
    errors = {k: stats.block_mean(steady[k]).error for k in ("sigma_rr", "sigma_tt", "sigma_rt")}
    trace_stats = stats.block_mean(steady["sigma_T"])
    errors["sigma_T"] = trace_stats.error
    errors.update(_linearised_errors(steady, inv))
    phi = stats.block_mean(np.stack([sums[i]["area"] for i in idx]) / areas)
    with np.errstate(divide="ignore", invalid="ignore"):
        u_snap = np.stack([sums[i]["wu"] / sums[i]["w"] for i in idx])
    u = stats.block_mean(u_snap)
    quiet = np.setdiff1d(idx, np.flatnonzero(spike))
    no_spike = bin_stress(m_all[quiet].mean(axis=0), areas, h) if quiet.size else inv

    # ---- kinetic stress ----------------------------------------------------------
    kinetic = kinetic_stress(np.stack([sums[i]["kin"] for i in idx]), areas, h)
    k_rr, k_tt, k_rt = (kinetic[k].mean(axis=0) for k in ("rr", "tt", "rt"))
    k_rt_snap = kinetic["rt"]

    # ---- torque balance ------------------------------------------------------------
    # angular momentum crosses a circle by contacts and by streaming particles
    # and the floor and lid take their share on the way out (monolayer mode)
    base_b = np.stack([sums[i]["base"] for i in idx])
    base_inside = -(np.cumsum(base_b, axis=1) - 0.5 * base_b)
    profile_snap = TORQUE_SIGN * 2 * np.pi * r_mid**2 * h * (steady["sigma_rt"] + k_rt_snap) + base_inside
    profile = stats.block_mean(profile_snap)
    rings = idx[np.isfinite(ts["torque_inner"].to_numpy()[idx])]  # the first snapshot has no interval mean
    inner = stats.block_mean(ts["torque_inner"].to_numpy()[rings])
    outer = stats.block_mean(ts["torque_outer"].to_numpy()[rings])
    base = stats.block_mean(ts["torque_base"].to_numpy()[rings]) if scene.monolayer else None
    late = i_steady >= 0.45 * t.size

    u_norm = u.mean / scene.ring_speed
    x_over_d = (r_mid - scene.inner_radius) / scene.diameter
    gamma_local = local_shear_rate(r_mid, u.mean)
    bins = pd.DataFrame({
        "bin": np.arange(scene.n_bins), "r_lo": edges[:-1], "r_hi": edges[1:], "r_mid": r_mid,
        "x_over_d": x_over_d, "area": areas,
        "solid_fraction": phi.mean, "solid_fraction_err": phi.error,
        **{k: inv[k] for k in ("sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "sigma_D",
                               "deviatoric_fraction", "sigma_D_3d", "deviatoric_fraction_3d")},
        **{f"{k}_err": v for k, v in errors.items()},
        "u_theta": u.mean, "u_theta_err": u.error,
        "u_theta_norm": u_norm, "u_theta_norm_err": u.error / scene.ring_speed,
        "n_eff": trace_stats.n_eff,
        "sigma_k_rr": k_rr, "sigma_k_tt": k_tt, "sigma_k_rt": k_rt, "sigma_k_T": k_rr + k_tt,
        "torque_base_inside": base_inside.mean(axis=0),
        "torque_profile": profile.mean, "torque_profile_err": profile.error,
        "shear_rate_local": gamma_local,
        "sigma_T_no_spikes": no_spike["sigma_T"], "sigma_D_no_spikes": no_spike["sigma_D"],
        "deviatoric_fraction_no_spikes": no_spike["deviatoric_fraction"],
        "n_snapshots": idx.size, "t_from": float(t[idx[0]]),
    })
    with np.errstate(divide="ignore", invalid="ignore"):
        bins.insert(bins.columns.get_loc("torque_profile"), "kinetic_fraction",
                    bins["sigma_k_T"] / (bins["sigma_T"] + bins["sigma_k_T"]))
    summary = {
        "study": scene.study, "run": scene.name, "hash": scene.hash, "status": "ok", "reason": None,
        "analysis": scene.analysis_parameters(),
        "n_snapshots": int(t.size), "n_steady": int(idx.size),
        "steady_state_start": t_steady, "steady_state_start_ke": float(t[i_steady_ke]), "cut": float(t_cut),
        "cut_method": scene.transient_method,
        "n_eff_median": float(np.nanmedian(trace_stats.n_eff)),
        "torque_balance": {**torque_balance(profile, inner, outer, late, base, gap_torque(profile_snap, profile)),
                           "ring_torques_from": "snapshots" if sampled is None else "ring_torque.dat"},
        "spikes": spike_list,
        "shear_band_width_d": shear_band_width(x_over_d, u_norm),
        "shear_rate_tardos": scene.tardos_shear_rate,
        "shear_rate_local_mean": float(np.nansum(gamma_local * areas) / areas.sum()),
        "sigma_T_mean": float(np.sum(inv["sigma_T"] * areas) / areas.sum()),
        "sigma_D_mean": float(np.sum(inv["sigma_D"] * areas) / areas.sum()),
        "kinetic_fraction_max": float(np.nanmax(bins["kinetic_fraction"])),
    }
    return bins[list(BIN_COLUMNS)], ts[list(TIMESERIES_COLUMNS)], summary


#: Columns of bins.csv after the geometry (bin, r_lo, r_hi, r_mid, x_over_d, area), in order.
BIN_VALUE_COLUMNS = (
    "solid_fraction", "solid_fraction_err", "sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "sigma_D",
    "deviatoric_fraction", "sigma_D_3d", "deviatoric_fraction_3d", "sigma_rr_err", "sigma_tt_err",
    "sigma_rt_err", "sigma_T_err", "sigma_D_err", "deviatoric_fraction_err", "u_theta", "u_theta_err",
    "u_theta_norm", "u_theta_norm_err", "n_eff", "sigma_k_rr", "sigma_k_tt", "sigma_k_rt", "sigma_k_T",
    "kinetic_fraction", "torque_base_inside", "torque_profile", "torque_profile_err", "shear_rate_local", "sigma_T_no_spikes",
    "sigma_D_no_spikes", "deviatoric_fraction_no_spikes")
#: All columns of bins.csv, in order.
BIN_COLUMNS = ("bin", "r_lo", "r_hi", "r_mid", "x_over_d", "area") + BIN_VALUE_COLUMNS + ("n_snapshots", "t_from")


def write_csv_atomic(df: pd.DataFrame, path) -> None:
    """Write a CSV through a temporary file so that no partial table is left behind."""
    atomic.write_text(path, df.to_csv(index=False, float_format="%.10g"))


def study_table(run_dirs: list[str]) -> pd.DataFrame:
    """All runs' bin tables in one long table, with the study, run, hash and key parameters."""
    parts = []
    for d in run_dirs:
        run = Run(d)
        b = run.bins.copy()
        p = run.scene.parameters()
        front = {"study": run.scene.study, "run": run.scene.name, "hash": run.scene.hash,
                 "target_solid_fraction": p["solid_fraction"],
                 "packing_solid_fraction": run.record.get("packing", {}).get("solid_fraction"),
                 "omega": p["omega"], "friction": p["friction"], "packing": p["packing"]}
        for i, (k, v) in enumerate(front.items()):
            b.insert(i, k, v)
        parts.append(b)
    return pd.concat(parts, ignore_index=True)


def study_summary(run_dirs: list[str]) -> pd.DataFrame:
    """One row per run: parameters, steady state, headline numbers, balance, cost.

    Columns: ``study, run, hash, status`` (ok or unstable), ``reason``,
    ``solid_fraction`` (target), ``packing_solid_fraction``,
    ``omega [rad/s], friction, packing, size_distribution, mode, confine, n_particles,
    steady_state_start [s], cut [s], n_steady,
    n_eff_median, sigma_T_mean, sigma_D_mean [Pa]`` (area-weighted over the gap),
    ``torque_inner, torque_outer, torque_profile [N m], torque_balance, reasons,
    n_spikes, shear_band_width_d, shear_rate_tardos, shear_rate_local_mean [1/s],
    kinetic_fraction_max, wall_time_s, atom_steps_per_s`` (of the engine run) and
    ``shared_with`` (``study/run`` whose simulation a shared run reuses; its
    wall time is not spent again).
    """
    rows = []
    for d in run_dirs:
        run = Run(d)
        s, p, tb = run.summary, run.scene.parameters(), run.summary["torque_balance"]
        rows.append({
            "study": run.scene.study, "run": run.scene.name, "hash": run.scene.hash,
            "status": s["status"], "reason": s["reason"],
            "solid_fraction": p["solid_fraction"],
            "packing_solid_fraction": run.record.get("packing", {}).get("solid_fraction"),
            "omega": p["omega"], "friction": p["friction"], "packing": p["packing"],
            "size_distribution": p["size_distribution"], "mode": p["mode"], "confine": p["confine"],
            "n_particles": run.record.get("packing", {}).get("n_particles"),
            "steady_state_start": s["steady_state_start"], "cut": s["cut"], "n_steady": s["n_steady"],
            "n_eff_median": s["n_eff_median"], "sigma_T_mean": s["sigma_T_mean"],
            "sigma_D_mean": s["sigma_D_mean"], "torque_inner": tb.get("torque_inner"),
            "torque_outer": tb.get("torque_outer"), "torque_profile": tb.get("profile_mean"),
            "torque_balance": tb["balance"], "reasons": "; ".join(tb["reasons"]),
            "n_spikes": len(s["spikes"]), "shear_band_width_d": s["shear_band_width_d"],
            "shear_rate_tardos": s["shear_rate_tardos"], "shear_rate_local_mean": s["shear_rate_local_mean"],
            "kinetic_fraction_max": s["kinetic_fraction_max"],
            "wall_time_s": run.meta["wall_time_s"], "atom_steps_per_s": run.meta["atom_steps_per_s"],
            "shared_with": (None if run.data_path == run.path
                            else f"{run.data_path.parent.name}/{run.data_path.name}"),
        })
    return pd.DataFrame(rows)


def run_status(run_dirs: list[str]) -> pd.DataFrame:
    """Where every run of a study stands, readable even when some runs failed.

    Columns: ``run``, ``status`` (``ok`` or ``unstable`` once analysed,
    ``simulated`` before the analysis, ``failed`` when the engine stopped with
    an error, ``pending`` when not run yet) and ``reason`` (the engine's error
    line, or the instability). A run that shares another's simulation
    (shared.json) reports that simulation's engine state until it is analysed.
    """
    rows = []
    for run_dir in map(Path, run_dirs):
        status, reason = "pending", None
        d = simulation_path(run_dir)
        if (run_dir / "summary.json").exists():
            summary = json.loads((run_dir / "summary.json").read_text())
            status, reason = summary["status"], summary["reason"]
        elif (d / "run.json").exists():
            status = "simulated"
        elif (d / "logs" / "simulate.log").exists():
            # the engine's own ERROR lines, or the runner's EngineError (which quotes them)
            errors = [line.split("EngineError: ", 1)[-1].strip()
                      for line in (d / "logs" / "simulate.log").read_text().splitlines()
                      if line.startswith("ERROR") or "EngineError: " in line]
            if errors:
                status, reason = "failed", errors[-1]
        rows.append({"run": run_dir.name, "status": status, "reason": reason})
    return pd.DataFrame(rows, columns=["run", "status", "reason"])
