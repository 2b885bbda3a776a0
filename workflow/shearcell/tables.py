"""Per-run tables: the radial bin table and the domain time series.

``bins.csv`` (one row per radial bin, averaged over the snapshots after the transient):

==========================  =======  ==================================================
column                      unit     meaning
==========================  =======  ==================================================
bin                         -        0 at the inner ring
r_lo, r_hi, r_mid           m        bin edges and middle radius
x_over_d                    -        (r_mid - R) / d, distance from the inner ring
area                        m^2      bin area A_b
solid_fraction              -        sum_p w A^p / A_b (eq 2.14 per bin), time mean
sigma_rr, sigma_tt          Pa       polar normal stresses, compression positive
sigma_rt                    Pa       polar shear stress (symmetric part)
sigma_T                     Pa       trace sigma_rr + sigma_tt
sigma_D                     Pa       in-plane deviatoric stress (max shear stress)
deviatoric_fraction         -        sigma_D / sigma_T
sigma_D_3d                  Pa       thesis eq 2.10 with the out-of-plane stress zero
deviatoric_fraction_3d      -        sigma_D_3d / sigma_T (thesis-comparable)
u_theta                     m/s      weighted mean azimuthal velocity
u_theta_norm                -        u_theta / (Omega R)
n_snapshots                 -        snapshots averaged
t_from                      s        first snapshot time used
==========================  =======  ==================================================

Bin stress (eq 3.5 with V^p sigma^p = M^p): ``sigma_b = -(1 / (A_b h)) sum_p w_p M^p``
in each particle's polar frame, h the cell thickness (default d), time-averaged
component by component; the invariants are those of the time-averaged tensor.

``timeseries.csv`` (one row per snapshot): ``time [s]``, ``sigma_D, sigma_T [Pa]``
(area-weighted means of the bin values), ``deviatoric_fraction``, their trailing
0.4 s moving averages ``sigma_D_ma, sigma_T_ma`` (thesis fig 4.1),
``kinetic_energy [J]`` (translation + rotation), ``n_contacts``,
``n_wall_contacts``, ``torque_inner, torque_outer [N m]`` (z torque of each ring
on the particles about the axis).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import binning, stress
from .runs import Run, snapshot_table
from .scene import Scene

#: Window of the moving average in the time-development plot (thesis fig 4.1) [s].
MOVING_AVERAGE_WINDOW = 0.4
#: Inertia factor I / (m r^2).
INERTIA_FACTOR = {"sphere": 0.4, "disc": 0.5}


def bin_sums(df: pd.DataFrame, scene: Scene, edges: np.ndarray) -> dict[str, np.ndarray]:
    """Weighted per-bin sums of one snapshot.

    Parameters
    ----------
    df : DataFrame
        A snapshot from :meth:`Run.snapshots` (needs ``radius, x, y, vx, vy, mxx..myy``).
    scene : Scene
        For the weight method.
    edges : numpy.ndarray
        Bin edges [m].

    Returns
    -------
    dict
        ``m`` (n_bins, 2, 2) sum of w M^p in polar components [N m]; ``area``
        sum of w A^p [m^2]; ``w`` sum of weights; ``wu`` sum of w u_theta [m/s].
    """
    x, y = df["x"].to_numpy(), df["y"].to_numpy()
    a = df["radius"].to_numpy()
    r = np.hypot(x, y)
    w = binning.weights(r, a, edges, scene.weights)
    m = df[["mxx", "mxy", "myx", "myy"]].to_numpy().reshape(-1, 2, 2)
    mp = stress.to_polar(m, x, y).reshape(-1, 4)
    u_theta = (x * df["vy"].to_numpy() - y * df["vx"].to_numpy()) / r
    return {"m": (w.T @ mp).reshape(-1, 2, 2), "area": w.T @ (np.pi * a**2),
            "w": w.sum(axis=0), "wu": w.T @ u_theta}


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
    scale = -1.0 / (areas * thickness)
    s_rr = m_sum[..., 0, 0] * scale
    s_tt = m_sum[..., 1, 1] * scale
    s_rt = 0.5 * (m_sum[..., 0, 1] + m_sum[..., 1, 0]) * scale
    s_t = stress.trace(s_rr, s_tt)
    s_d = stress.deviatoric(s_rr, s_tt, s_rt)
    s_d3 = stress.deviatoric_3d(s_rr, s_tt, s_rt)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"sigma_rr": s_rr, "sigma_tt": s_tt, "sigma_rt": s_rt, "sigma_T": s_t, "sigma_D": s_d,
                "deviatoric_fraction": s_d / s_t, "sigma_D_3d": s_d3, "deviatoric_fraction_3d": s_d3 / s_t}


def moving_average(t: np.ndarray, v: np.ndarray, window: float) -> np.ndarray:
    """Trailing moving average of v over the samples with ``t - window < t' <= t``."""
    c = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.searchsorted(t, t - window, side="right")
    hi = np.arange(1, t.size + 1)
    return (c[hi] - c[lo]) / (hi - lo)


def analyse(run: Run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Bin table and time series of a run (see the module docstring for the columns)."""
    scene = run.scene
    edges = binning.bin_edges(scene.inner_radius, scene.outer_radius, scene.n_bins)
    areas = binning.bin_areas(edges)
    h = scene.cell_thickness
    rows, sums = [], []
    for frame in run.frames():
        df = snapshot_table(frame)
        s = bin_sums(df, scene, edges)
        snap = bin_stress(s["m"], areas, h)
        at = frame.atoms
        inertia = INERTIA_FACTOR[scene.inertia] * at["mass"] * at["radius"] ** 2
        ke = 0.5 * (at["mass"] * (at["vx"] ** 2 + at["vy"] ** 2) + inertia * at["omega"] ** 2).sum()
        wl = frame.walls
        tz = (wl["cx"] * wl["fy"] - wl["cy"] * wl["fx"]).to_numpy()
        code = wl["wall"].to_numpy()
        rows.append({
            "time": frame.time,
            "sigma_D": float(np.sum(areas * snap["sigma_D"]) / areas.sum()),
            "sigma_T": float(np.sum(areas * snap["sigma_T"]) / areas.sum()),
            "kinetic_energy": float(ke),
            "n_contacts": len(frame.contacts),
            "n_wall_contacts": len(wl),
            "torque_inner": float(tz[code == 0].sum()),
            "torque_outer": float(tz[code == 1].sum()),
        })
        sums.append(s)
    if not rows:
        raise ValueError(f"{run.path}: no snapshots to analyse")
    ts = pd.DataFrame(rows)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts.insert(3, "deviatoric_fraction", ts["sigma_D"] / ts["sigma_T"])
    t = ts["time"].to_numpy()
    ts.insert(4, "sigma_D_ma", moving_average(t, ts["sigma_D"].to_numpy(), MOVING_AVERAGE_WINDOW))
    ts.insert(5, "sigma_T_ma", moving_average(t, ts["sigma_T"].to_numpy(), MOVING_AVERAGE_WINDOW))

    use = t >= scene.transient - 1e-9 * scene.timestep
    if not use.any():
        raise ValueError(f"{run.path}: no snapshot after the transient ({scene.transient} s)")
    idx = np.flatnonzero(use)
    inv = bin_stress(np.stack([sums[i]["m"] for i in idx]).mean(axis=0), areas, h)
    area_sum = np.mean([sums[i]["area"] for i in idx], axis=0)
    w_sum = np.sum([sums[i]["w"] for i in idx], axis=0)
    wu_sum = np.sum([sums[i]["wu"] for i in idx], axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        u_theta = np.where(w_sum > 0, wu_sum / w_sum, np.nan)
    r_mid = 0.5 * (edges[:-1] + edges[1:])
    bins = pd.DataFrame({
        "bin": np.arange(scene.n_bins), "r_lo": edges[:-1], "r_hi": edges[1:], "r_mid": r_mid,
        "x_over_d": (r_mid - scene.inner_radius) / scene.diameter, "area": areas,
        "solid_fraction": area_sum / areas,
        **{k: inv[k] for k in ("sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "sigma_D", "deviatoric_fraction", "sigma_D_3d",
                               "deviatoric_fraction_3d")},
        "u_theta": u_theta, "u_theta_norm": u_theta / scene.ring_speed,
        "n_snapshots": idx.size, "t_from": float(t[idx[0]]),
    })
    return bins, ts


def write_csv_atomic(df: pd.DataFrame, path) -> None:
    """Write a CSV through a temporary file so that no partial table is left behind."""
    import os
    from pathlib import Path

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.10g")
    os.replace(tmp, path)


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
