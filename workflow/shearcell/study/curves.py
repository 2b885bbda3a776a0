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
squares (``scipy.stats.linregress``), with a 95 % confidence interval from
Student's t (``scipy.stats.t.ppf``), over all of the study's Omega values and
over its low and high halves; and
``mu(I) = mu_s + (mu_2 - mu_s) / (I_0 / I + 1)`` (Jop, Forterre & Pouliquen
2006) where at least 4 points span a decade of I: linear least squares in
(mu_s, mu_2) for each I_0 on a log grid, the best I_0 kept.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

#: Confidence level of the slope intervals.
CONFIDENCE = 0.95


def t_quantile(p: float, dof: float) -> float:
    """Student t quantile (:func:`scipy.stats.t.ppf`; ``dof = inf`` gives the normal quantile)."""
    return float(scipy.stats.t.ppf(p, dof))


def power_law_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Fit ``y = A x^n`` in log-log space (least squares, :func:`scipy.stats.linregress`).

    Returns
    -------
    dict
        ``n``, ``n_lo``, ``n_hi`` (95 % interval from Student's t; NaN with
        fewer than 3 points), ``A`` and ``points``. All NaN but ``points`` with
        fewer than 2 points or a single shear rate (no slope to fit).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    lx, ly = np.log(x[ok]), np.log(y[ok])
    m = lx.size
    if m < 2 or np.ptp(lx) == 0:
        return {"n": float("nan"), "n_lo": float("nan"), "n_hi": float("nan"), "A": float("nan"), "points": m}
    fit = scipy.stats.linregress(lx, ly)
    # two points fix the line exactly: no residuals, so no interval
    half = t_quantile(0.5 + CONFIDENCE / 2, m - 2) * fit.stderr if m >= 3 else float("nan")
    n = float(fit.slope)
    return {"n": n, "n_lo": n - half, "n_hi": n + half, "A": math.exp(fit.intercept), "points": m}


def jop(i_num: np.ndarray, mu_s: float, mu_2: float, i_0: float) -> np.ndarray:
    """μ(I) = μ_s + (μ₂ − μ_s) / (1 + I₀/I) (Jop, Forterre & Pouliquen 2006): the one writing of the law."""
    return mu_s + (mu_2 - mu_s) / (1.0 + i_0 / i_num)


def mu_of_i_fit(i_num: np.ndarray, mu: np.ndarray) -> dict[str, float] | None:
    """Fit mu(I) = mu_s + (mu_2 - mu_s) / (I_0 / I + 1) (:func:`jop`); None where the data do not allow it."""
    i_num, mu = np.asarray(i_num, float), np.asarray(mu, float)
    ok = (i_num > 0) & np.isfinite(i_num) & np.isfinite(mu)
    i_num, mu = i_num[ok], mu[ok]
    if i_num.size < 4 or i_num.max() / i_num.min() < 10:
        return None
    best = None
    for i0 in np.logspace(math.log10(i_num.min()) - 1, math.log10(i_num.max()) + 1, 400):
        # the law is linear in (mu_s, mu_2): its columns are the law at (1, 0) and at (0, 1)
        a = np.stack([jop(i_num, 1.0, 0.0, i0), jop(i_num, 0.0, 1.0, i0)], 1)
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
    inertial_number_local, mu_eff, gravity_rate_tardos, gravity_rate_local, verdict``
    (``gravity_rate_*`` is ``gamma_dot sqrt(d / g)``, dimensionless; ``verdict``
    the run's, :mod:`shearcell.verdict`, for the figures). Unstable runs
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
    out["verdict"] = s["verdict"] if "verdict" in s else None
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
