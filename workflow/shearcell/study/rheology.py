"""Local rheology of a study: every flowing bin of every run, and the local laws fitted to them.

From the study's long ``bins.csv`` (the per-bin columns of docs/rheology.md):

* :func:`rheology_table` — one row per bin of every run (``rheology.csv``,
  columns :data:`shearcell.columns.RHEOLOGY`), flagged ``flowing`` where the
  bin is not next to a ring, its values are finite and I >= :data:`I_MIN`;
* :func:`fit_mu_of_i` — μ(I) = μ_s + (μ₂ − μ_s) / (1 + I₀/I) (Jop, Forterre &
  Pouliquen 2006; :func:`shearcell.study.curves.jop`) over the flowing bins;
* :func:`fit_phi_of_i` — Φ(I) = Φ_max − a I (da Cruz et al. 2005, GDR MiDi
  2004) over the same bins;
* :func:`nonlocal_fit` — the amplitude A of the nonlocal fluidity model
  (:mod:`.fluidity`) fitted to every non-wall bin's shear rate, with the
  μ(I) fit as the local law;
* :func:`rheology_fits` — all three, for ``rheology.json``, over the bins
  of the converged runs (:func:`fitted_runs`).

The fits are weighted least squares (:func:`scipy.optimize.curve_fit` with
the bins' errors as sigma). Their 95 % intervals are Student's t (dof = bins
− parameters) times the parameter errors of the covariance, scaled by the
reduced χ² where it exceeds 1: bins of one run share force chains and their
errors understate the scatter about the law, and the scaling makes the
interval cover what the law does not explain.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
import pandas as pd
import scipy.optimize

from .. import columns
from ..analysis.fields import WALL_BIN_DIAMETERS
from . import fluidity
from .curves import CONFIDENCE, jop, mu_of_i_fit, t_quantile  # jop: the mu(I) law, written once (rheology.jop too)

#: The smallest inertial number a bin must have to count as flowing: below it
#: lies the slow creep far from the ring, where a local law is not expected
#: (the nonlocal zone, docs/rheology.md).
I_MIN = 1.0e-3
#: Fewest flowing bins, and the span of I they must cover, for a fit.
MIN_POINTS, MIN_DECADES = 5, 1.0


def rheology_table(bins: pd.DataFrame) -> pd.DataFrame:
    """One row per bin of every run of a study's long bins.csv, with the ``flowing`` flag.

    Parameters
    ----------
    bins : pandas.DataFrame
        The study's bins.csv (:data:`shearcell.columns.STUDY_BINS`).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`shearcell.columns.RHEOLOGY`, in order.
    """
    names = columns.names(columns.RHEOLOGY)
    out = bins.reindex(columns=[c for c in names if c != "flowing"]).copy()  # the predictions: NaN until fitted
    values = out[["inertial_number", "mu_local", "solid_fraction"]].to_numpy(float)
    ok = np.isfinite(values).all(axis=1) & (out["wall_bin"].to_numpy(float) == 0)
    out["flowing"] = (ok & (out["inertial_number"].to_numpy(float) >= I_MIN)).astype(int)
    return out[list(names)].reset_index(drop=True)


def _sigma(err: np.ndarray) -> np.ndarray | None:
    """The bins' errors as curve_fit's sigma, or None (unweighted) where any is missing or zero."""
    err = np.asarray(err, float)
    return err if err.size and np.all(np.isfinite(err) & (err > 0)) else None


def _interval(popt: np.ndarray, pcov: np.ndarray, chi2_dof: float, dof: int) -> np.ndarray:
    """Half-widths of the 95 % intervals (the covariance scaled by max(1, χ²/dof), Student's t)."""
    scale = max(1.0, chi2_dof) if np.isfinite(chi2_dof) else 1.0
    return t_quantile(0.5 + CONFIDENCE / 2, max(dof, 1)) * np.sqrt(np.diag(pcov) * scale)


def _fit(f: Any, x: np.ndarray, y: np.ndarray, err: np.ndarray, p0: list[float], names: tuple[str, ...],
         bounds: tuple[Any, Any] = (-np.inf, np.inf)) -> dict[str, Any]:
    sigma = _sigma(err)
    popt, pcov = scipy.optimize.curve_fit(f, x, y, p0=p0, sigma=sigma, absolute_sigma=sigma is not None,
                                          bounds=bounds, maxfev=20000)
    resid = (y - f(x, *popt)) / (sigma if sigma is not None else 1.0)
    dof = x.size - len(popt)
    chi2_dof = float(resid @ resid / dof) if dof > 0 and sigma is not None else float("nan")
    half = _interval(popt, pcov, chi2_dof, dof)
    out: dict[str, Any] = {}
    for name, v, h in zip(names, popt, half):
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = float(v), float(v - h), float(v + h)
    out.update(chi2_dof=chi2_dof, points=int(x.size), weighted=sigma is not None)
    return out


def _usable(x: np.ndarray, *ys: np.ndarray) -> np.ndarray:
    ok = np.isfinite(x) & (x > 0)
    for y in ys:
        ok &= np.isfinite(y)
    return ok


def dilatancy(i_num: np.ndarray, phi_max: float, a: float) -> np.ndarray:
    """Φ(I) = Φ_max − a I."""
    return phi_max - a * i_num


def fit_mu_of_i(i_num: np.ndarray, mu: np.ndarray, mu_err: np.ndarray) -> dict[str, Any] | None:
    """Fit the Jop law; None with fewer than :data:`MIN_POINTS` bins or less than a decade of I.

    The start is the best grid point of :func:`shearcell.study.curves.mu_of_i_fit`.

    Returns
    -------
    dict or None
        ``mu_s, mu_2, I_0`` and each's ``_lo``/``_hi`` (95 %; I_0's from the
        interval of ln I_0), ``chi2_dof``, ``points``, ``weighted``.
    """
    i_num, mu, mu_err = (np.asarray(a, float) for a in (i_num, mu, mu_err))
    ok = _usable(i_num, mu)
    i_num, mu, mu_err = i_num[ok], mu[ok], mu_err[ok]
    if i_num.size < MIN_POINTS or math.log10(i_num.max() / i_num.min()) < MIN_DECADES:
        return None
    start = mu_of_i_fit(i_num, mu)
    p0 = [start["mu_s"], start["mu_2"], start["I_0"]] if start else [float(mu.min()), float(mu.max()), 0.1]
    p0[2] = math.log(p0[2])
    try:
        # I_0 is a scale: fitted as ln I_0, so that its interval is positive (and asymmetric)
        got = _fit(lambda i, mu_s, mu_2, ln_i0: jop(i, mu_s, mu_2, np.exp(ln_i0)), i_num, mu, mu_err, p0,
                   ("mu_s", "mu_2", "ln_I_0"))
    except (RuntimeError, ValueError):
        return None
    for suffix in ("", "_lo", "_hi"):
        got[f"I_0{suffix}"] = math.exp(got.pop(f"ln_I_0{suffix}"))
    return {k: got[k] for k in ("mu_s", "mu_s_lo", "mu_s_hi", "mu_2", "mu_2_lo", "mu_2_hi", "I_0", "I_0_lo",
                                "I_0_hi", "chi2_dof", "points", "weighted")}


def fit_phi_of_i(i_num: np.ndarray, phi: np.ndarray, phi_err: np.ndarray) -> dict[str, Any] | None:
    """Fit the linear dilatancy law; None under the same conditions as :func:`fit_mu_of_i`.

    Returns
    -------
    dict or None
        ``phi_max, a`` and each's ``_lo``/``_hi`` (95 %), ``chi2_dof``, ``points``, ``weighted``.
    """
    i_num, phi, phi_err = (np.asarray(a, float) for a in (i_num, phi, phi_err))
    ok = _usable(i_num, phi)
    i_num, phi, phi_err = i_num[ok], phi[ok], phi_err[ok]
    if i_num.size < MIN_POINTS or math.log10(i_num.max() / i_num.min()) < MIN_DECADES:
        return None
    slope, intercept = np.polyfit(i_num, phi, 1)
    return _fit(dilatancy, i_num, phi, phi_err, [float(intercept), float(-slope)], ("phi_max", "a"))


def nonlocal_runs(table: pd.DataFrame) -> list[dict[str, Any]]:
    """Per run, what :func:`shearcell.study.fluidity.fit_amplitude` needs, from rheology.csv's rows.

    The rate scale √(P h/ρ₂)/d̄ of each bin is γ̇/I (both from the same
    definitions, docs/rheology.md), taken where both are positive and
    interpolated over the rest; the walls lie half a bin beyond the first and
    last bin middles (equal bins). The fit uses the bins that are not next to
    a ring and whose rate is resolved (more than twice its error: the mean of
    a noisy |∂u/∂r − u/r| has a floor of its own), creeping ones included: the
    slow tail is what the nonlocal term is for.
    """
    out = []
    for run, part in table.groupby("run", sort=False):
        part = part.sort_values("bin")
        r = part["r_mid"].to_numpy(float)
        rate, i_num, mu = (part[c].to_numpy(float) for c in ("shear_rate", "inertial_number", "mu_local"))
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = rate / i_num
        good = np.isfinite(scale) & (scale > 0) & np.isfinite(mu)
        if good.sum() < 2 or r.size < 2:
            continue
        scale = np.interp(r, r[good], scale[good])
        mu = np.interp(r, r[good], mu[good])
        half = 0.5 * (r[1] - r[0])
        resolved = rate > 2 * part["shear_rate_err"].to_numpy(float)
        use = (part["wall_bin"].to_numpy(float) == 0) & np.isfinite(rate) & resolved & good
        out.append({"run": str(run), "r": r, "mu": mu, "rate_scale": scale, "shear_rate": rate, "use": use,
                    "walls": (float(r[0] - half), float(r[-1] + half))})
    return out


def nonlocal_fit(table: pd.DataFrame, mu_fit: dict[str, Any] | None, diameter: float) -> dict[str, Any] | None:
    """The nonlocal amplitude A fitted to the runs' shear rates; None without a μ(I) fit (the local law)."""
    if not mu_fit or not (mu_fit["I_0"] > 0 and mu_fit["mu_2"] > mu_fit["mu_s"]):
        return None
    flow = table[table["flowing"] == 1]
    law = {"mu_s": mu_fit["mu_s"], "mu_2": mu_fit["mu_2"], "I_0": mu_fit["I_0"],
           "I_cap": float(flow["inertial_number"].max())}
    got = fluidity.fit_amplitude(nonlocal_runs(table), law, diameter)
    return None if got is None else {"law": law, **got}


def with_predictions(table: pd.DataFrame, fits: dict[str, Any]) -> pd.DataFrame:
    """rheology.csv with the fitted laws' shear rates at every bin (``shear_rate_local_law``, ``shear_rate_nonlocal``)."""
    out = table.copy()
    nl = fits.get("nonlocal")
    if not nl:
        return out
    for run in nonlocal_runs(table):
        rows = out.index[out["run"].astype(str) == run["run"]]
        order = out.loc[rows].sort_values("bin").index
        out.loc[order, "shear_rate_local_law"] = fluidity.local_rate(run["mu"], run["rate_scale"], nl["law"])
        out.loc[order, "shear_rate_nonlocal"] = fluidity.predict(run["r"], run["mu"], run["rate_scale"], nl["law"],
                                                                 nl["A"], fits["mean_diameter"], run["walls"])
    return out


def fitted_runs(table: pd.DataFrame, converged: Mapping[str, bool] | None) -> tuple[list[str], list[str], bool]:
    """Which runs' bins the local laws are fitted to: the converged runs', unless none of them flows.

    A run that is not converged (:mod:`shearcell.verdict`) has means that
    drift or errors that cannot be trusted, so its bins are left out wherever
    a converged run has flowing bins to fit; where none has, every run is
    fitted, and the fits say so (``includes_unconverged``) rather than
    vanishing.

    Parameters
    ----------
    table : pandas.DataFrame
        rheology.csv's rows (:func:`rheology_table`).
    converged : mapping, optional
        Run name -> whether its verdict is ``converged``; a run it does not
        name, and every run without it, counts as converged.

    Returns
    -------
    tuple
        ``(fitted, unconverged, includes_unconverged)``: the names of the
        runs fitted, of the table's runs that are not converged (both
        sorted), and whether the fitted ones include those.
    """
    runs = sorted(map(str, table["run"].unique()))
    unconverged = [r for r in runs if not (converged or {}).get(r, True)]
    flowing = set(map(str, table.loc[table["flowing"] == 1, "run"]))
    good = [r for r in runs if r not in unconverged]
    if unconverged and any(r in flowing for r in good):
        return good, unconverged, False
    return runs, unconverged, bool(unconverged)


def rheology_fits(table: pd.DataFrame, diameter: float,
                  converged: Mapping[str, bool] | None = None) -> dict[str, Any]:
    """``rheology.json``: the flowing-bin rule, the μ(I) and Φ(I) fits over the flowing bins, the nonlocal A.

    The fits take the bins of the runs :func:`fitted_runs` picks: the
    converged runs' where one of them has flowing bins, else every run's.

    Parameters
    ----------
    table : pandas.DataFrame
        rheology.csv's rows (:func:`rheology_table`).
    diameter : float
        The study's mean particle diameter d̄ [m] (the nonlocal length ξ = A d̄ / √|μ − μ_s|).
    converged : mapping, optional
        Run name -> whether its verdict is ``converged``
        (:func:`shearcell.verdict.judge` of its summary.json); default every
        run counts as converged.

    Returns
    -------
    dict
        ``I_min, wall_bin_diameters`` (the flowing-bin rule), ``flowing_bins``
        and ``runs`` (the flowing bins fitted and their runs), ``unconverged``
        (the study's runs that are not converged), ``includes_unconverged``
        (whether the fits use their bins: only where no converged run flows),
        ``mean_diameter``, and the fits ``mu_of_I``, ``phi_of_I``, ``nonlocal``
        (each None where there are too few bins).
    """
    fitted, unconverged, includes = fitted_runs(table, converged)
    table = table[table["run"].astype(str).isin(fitted)]
    flow = table[table["flowing"] == 1]
    i_num = flow["inertial_number"].to_numpy(float)
    mu_fit = fit_mu_of_i(i_num, flow["mu_local"].to_numpy(float), flow["mu_local_err"].to_numpy(float))
    return {"I_min": I_MIN, "wall_bin_diameters": WALL_BIN_DIAMETERS, "flowing_bins": int(len(flow)),
            "runs": sorted(map(str, flow["run"].unique())), "unconverged": unconverged,
            "includes_unconverged": includes, "mean_diameter": float(diameter),
            "mu_of_I": mu_fit,
            "phi_of_I": fit_phi_of_i(i_num, flow["solid_fraction"].to_numpy(float),
                                     flow["solid_fraction_err"].to_numpy(float)),
            "nonlocal": nonlocal_fit(table, mu_fit, diameter)}
