"""Shear-rate curves: stress against shear rate, slope fits, mu(I) (thesis fig 4.14).

Per run (one row of a study's summary table):

* shear rates: Tardos ``omega R / H`` (eq 2.16) and the area mean of the local
  rate of eq 2.15 from the velocity profile;
* stresses: the area-mean deviatoric (shear) stress ``tau = sigma_D`` and the
  2D mean normal stress ``P = sigma_T / 2`` [Pa];
* dimensionless: the inertial number ``I = gamma_dot d sqrt(rho / P)`` (rho the
  particle density) for both rates, the effective friction ``mu = tau / P``,
  and ``gamma_dot sqrt(d / g)`` — the shear rate in units of the free-fall
  time over a diameter, the scaling of the quasi-2D monolayer where gravity
  presses the particles onto the floor (reported for every run; in the planar
  mode g plays no part).

Fits: the log-log slope n of tau against gamma_dot per solid fraction, by least
squares, with a 95 % confidence interval from Student's t (quantile exact for
1 and 2 degrees of freedom, else by the Cornish-Fisher expansion, within 1 %
for 3 or more), over all of the study's Omega values and over its low and high
halves; and
``mu(I) = mu_s + (mu_2 - mu_s) / (I_0 / I + 1)`` (Jop, Forterre & Pouliquen
2006) where at least 4 points span a decade of I: linear least squares in
(mu_s, mu_2) for each I_0 on a log grid, the best I_0 kept.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

#: Confidence level of the slope intervals.
CONFIDENCE = 0.95


def _z(p: float) -> float:
    """Standard normal quantile (Acklam's rational approximation, |error| < 1.2e-9)."""
    a = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
         -3.066479806614716e01, 2.506628277459239e00)
    b = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
         -1.328068155288572e01)
    c = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
         4.374664141464968e00, 2.938163982698783e00)
    d = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
    if p < 0.02425:
        q = math.sqrt(-2 * math.log(p))
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / \
            ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1)
    if p > 1 - 0.02425:
        return -_z(1 - p)
    q = p - 0.5
    r = q * q
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q / \
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1)


def t_quantile(p: float, dof: int) -> float:
    """Student t quantile: exact for 1 and 2 degrees of freedom, else the Cornish-Fisher expansion."""
    if dof == 1:
        return math.tan(math.pi * (p - 0.5))
    if dof == 2:
        a = 2.0 * p - 1.0
        return a * math.sqrt(2.0 / (1.0 - a * a))
    z = _z(p)
    v = float(dof)
    return (z + (z**3 + z) / (4 * v) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * v**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * v**3))


def power_law_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Fit ``y = A x^n`` in log-log space.

    Returns
    -------
    dict
        ``n``, ``n_lo``, ``n_hi`` (95 % interval; NaN with fewer than 3 points),
        ``A`` and ``points``.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    lx, ly = np.log(x[ok]), np.log(y[ok])
    m = lx.size
    if m < 2:
        return {"n": float("nan"), "n_lo": float("nan"), "n_hi": float("nan"), "A": float("nan"), "points": m}
    n, c = np.polyfit(lx, ly, 1)
    half = float("nan")
    if m >= 3:
        resid = ly - (n * lx + c)
        s2 = float(resid @ resid) / (m - 2)
        se = math.sqrt(s2 / float(((lx - lx.mean()) ** 2).sum()))
        half = t_quantile(0.5 + CONFIDENCE / 2, m - 2) * se
    return {"n": float(n), "n_lo": float(n - half), "n_hi": float(n + half), "A": float(math.exp(c)), "points": m}


def mu_of_i_fit(i_num: np.ndarray, mu: np.ndarray) -> dict[str, float] | None:
    """Fit mu(I) = mu_s + (mu_2 - mu_s) / (I_0 / I + 1); None where the data do not allow it."""
    i_num, mu = np.asarray(i_num, float), np.asarray(mu, float)
    ok = (i_num > 0) & np.isfinite(i_num) & np.isfinite(mu)
    i_num, mu = i_num[ok], mu[ok]
    if i_num.size < 4 or i_num.max() / i_num.min() < 10:
        return None
    best = None
    for i0 in np.logspace(math.log10(i_num.min()) - 1, math.log10(i_num.max()) + 1, 400):
        g = 1.0 / (i0 / i_num + 1.0)
        a = np.stack([1.0 - g, g], 1)
        coef, *_ = np.linalg.lstsq(a, mu, rcond=None)
        sse = float(((a @ coef - mu) ** 2).sum())
        if best is None or sse < best[0]:
            best = (sse, float(i0), float(coef[0]), float(coef[1]))
    sse, i0, mu_s, mu_2 = best
    return {"mu_s": mu_s, "mu_2": mu_2, "I_0": i0, "rms": math.sqrt(sse / i_num.size), "points": int(i_num.size)}


def curve_table(summary: pd.DataFrame, diameter: float, density: float, gravity: float = 9.81) -> pd.DataFrame:
    """One row per run: shear rates, stresses, inertial numbers and mu (see the module docstring).

    Columns: ``run, solid_fraction, omega [rad/s], shear_rate_tardos,
    shear_rate_local [1/s], tau, pressure [Pa], inertial_number_tardos,
    inertial_number_local, mu_eff, gravity_rate_tardos, gravity_rate_local``
    (the last two ``gamma_dot sqrt(d / g)``, dimensionless). Unstable runs
    (``status != ok``) are left out.
    """
    s = summary[summary["status"] == "ok"]
    pressure = s["sigma_T_mean"] / 2.0
    out = pd.DataFrame({
        "run": s["run"], "solid_fraction": s["solid_fraction"], "omega": s["omega"],
        "shear_rate_tardos": s["shear_rate_tardos"], "shear_rate_local": s["shear_rate_local_mean"],
        "tau": s["sigma_D_mean"], "pressure": pressure,
    })
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(density / pressure)
        out["inertial_number_tardos"] = out["shear_rate_tardos"] * diameter * root
        out["inertial_number_local"] = out["shear_rate_local"] * diameter * root
        out["mu_eff"] = out["tau"] / pressure
    scale = math.sqrt(diameter / gravity)
    out["gravity_rate_tardos"] = out["shear_rate_tardos"] * scale
    out["gravity_rate_local"] = out["shear_rate_local"] * scale
    return out.reset_index(drop=True)


def fits(curves: pd.DataFrame) -> dict[str, Any]:
    """Slope fits per solid fraction for both shear-rate definitions, and mu(I) over all runs.

    Each slope is fitted over three ranges of Omega (``range``): ``all``, and
    the ``low`` and ``high`` halves, split at the geometric middle of the
    study's Omega values (the middle point belongs to both), so that a change
    of regime (n from ~0-1 at low rates to ~2 at high rates, thesis 4.3) shows.
    """
    out: dict[str, Any] = {"slopes": [], "mu_of_I": None}
    omega = curves["omega"].to_numpy(float)
    mid = math.sqrt(omega.min() * omega.max()) if omega.size else float("nan")
    ranges = {"all": np.ones(omega.size, bool), "low": omega <= mid * (1 + 1e-9),
              "high": omega >= mid * (1 - 1e-9)}
    for alpha, part in curves.groupby("solid_fraction"):
        for name, mask in ranges.items():
            sel = part[mask[part.index]]
            for rate in ("tardos", "local"):
                fit = power_law_fit(sel[f"shear_rate_{rate}"], sel["tau"])
                out["slopes"].append({"solid_fraction": float(alpha), "shear_rate": rate, "range": name,
                                      "omega_min": float(sel["omega"].min()) if len(sel) else None,
                                      "omega_max": float(sel["omega"].max()) if len(sel) else None, **fit})
    out["mu_of_I"] = mu_of_i_fit(curves["inertial_number_tardos"], curves["mu_eff"])
    return out
