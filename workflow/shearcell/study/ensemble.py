"""The replicas of a setting as one ensemble: its mean, with the seed scatter as the error.

A study with ``replicas: k`` runs each setting with k seeds
(:func:`shearcell.config.replica_groups`). Each run reports its own error from
its time series (block means over τ_int); the scatter of the k means is the
error a next seed obeys, whatever a single run cannot see (long-lived states,
slow modes, residual transients). Per setting and quantity:

* the ensemble mean ``x̄`` over the replicas that were analysed (not unstable,
  the value finite);
* its error ``s / √k`` (s the replicas' sample standard deviation): a 95 %
  interval is ``x̄ ± t(0.975, k − 1) s / √k`` (Student's t: 4.30 for k = 3,
  2.57 for k = 6);
* the scatter ratio ``R = s / rms(run errors)``, near 1 where the runs' own
  errors are honest (docs/statistics.md, "Error bars across seeds");
* whether the seeds agree: R within :func:`scatter_limit`, the bound an honest
  R stays below in 97.5 % of ensembles of k seeds. Where they do not, the runs
  sit in states that outlast a run, and only the ensemble's error holds;
* with a target relative error, the seeds that would meet it at the same
  run length (:func:`seeds_needed`).

With one replica the ensemble columns are the run's own values and the error
and ratio are empty.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from .. import stats

#: summary.csv columns averaged over a setting's replicas -> the column of each run's own error.
QUANTITIES = {"sigma_T_mean": "sigma_T_mean_err", "torque_inner": "torque_inner_err"}
#: Each quantity's scene key of a target relative error (accuracy on demand).
TARGETS = {"sigma_T_mean": "target_sigma_T", "torque_inner": "target_torque"}
#: One-sided level of the seeds' agreement test.
AGREE_LEVEL = 0.975


def scatter_limit(k: int, level: float = AGREE_LEVEL) -> float:
    """The scatter ratio an honest ensemble of ``k`` seeds stays below with probability ``level``.

    With honest errors ``s^2 / err^2`` follows ``chi2(k - 1) / (k - 1)``, so the
    bound is ``sqrt(chi2.ppf(level, k - 1) / (k - 1))``: 1.92 for k = 3, 1.67
    for 5, 1.60 for 6. NaN for fewer than two seeds.
    """
    if k < 2:
        return float("nan")
    return float(np.sqrt(stats.chi2_quantile(level, k - 1) / (k - 1)))


def seeds_needed(k: int, rel_err: float, target: float) -> int | None:
    """Seeds whose ensemble would meet a target relative error, each run as long as these ``k``.

    The seed scatter's error falls as ``1/sqrt(k)``: ``ceil(k (rel_err / target)^2)``,
    at least ``k``; None where either number is missing or not positive.
    """
    if not (np.isfinite(rel_err) and np.isfinite(target) and rel_err > 0 and target > 0 and k >= 2):
        return None
    return max(int(k), int(np.ceil(k * (rel_err / target) ** 2 - 1e-9)))


def scatter(values: Sequence[float], errors: Sequence[float] | None = None) -> dict[str, float]:
    """Ensemble mean, seed-scatter error and scatter ratio of one quantity over replicas.

    Parameters
    ----------
    values : sequence of float
        Each replica's mean (non-finite values are left out).
    errors : sequence of float, optional
        Each replica's own standard error, same order (for the ratio).

    Returns
    -------
    dict
        ``mean``, ``err`` (s/√k), ``t95`` (the 95 % half-width), ``ratio``
        (s / rms of the finite errors), ``limit`` (:func:`scatter_limit`) and
        ``n`` (replicas used); NaN where fewer than two replicas have a value.
    """
    v = np.asarray(values, float)
    keep = np.isfinite(v)
    v = v[keep]
    n = int(v.size)
    out = {"mean": np.nan, "err": np.nan, "t95": np.nan, "ratio": np.nan, "limit": scatter_limit(n), "n": n}
    if n == 0:
        return out
    e = np.full(n, np.nan) if errors is None else np.asarray(errors, float)[keep]
    mean, _, err = (float(x[0]) for x in stats.replica_mean(v[:, None], e[:, None]))
    out["mean"] = mean
    if n < 2:
        return out
    out["err"] = err
    out["t95"] = stats.t_quantile(0.975, n - 1) * err
    e = e[np.isfinite(e)]
    if e.size:
        out["ratio"] = float(err * np.sqrt(n) / np.sqrt(np.mean(e**2)))
    return out


def _setting_of(groups: Mapping[str, Sequence[str]]) -> dict[str, str]:
    return {run: setting for setting, runs in groups.items() for run in runs}


def ensemble_columns(summary: pd.DataFrame, groups: Mapping[str, Sequence[str]] | None,
                     targets: Mapping[str, Mapping[str, float | None]] | None = None) -> pd.DataFrame:
    """Per run of summary.csv: its setting, the setting's replica count, ensemble mean and error, and verdict.

    Parameters
    ----------
    summary : DataFrame
        One row per run with ``run``, ``status`` and the :data:`QUANTITIES` columns and their errors.
    groups : mapping, optional
        Setting -> its replicas' run names; default every run is its own setting.
    targets : mapping, optional
        Run name -> its scene's parameters (or any mapping holding the :data:`TARGETS` keys).

    Returns
    -------
    DataFrame
        Indexed like ``summary``: ``setting``, ``n_replicas``, ``seeds_agree``
        and, per quantity ``q`` of :data:`QUANTITIES`, ``q_ensemble``,
        ``q_ensemble_err``, ``q_scatter_ratio`` and ``q_seeds_needed`` (the
        same on every replica's row). Unstable runs take no part in the ensemble.
    """
    of = _setting_of(groups or {})
    setting = summary["run"].map(lambda r: of.get(r, r))
    out = pd.DataFrame({"setting": setting, "n_replicas": setting.map(setting.value_counts())}, index=summary.index)
    out["seeds_agree"] = None
    used = summary["status"] != "unstable"
    for q in QUANTITIES:
        for name in (f"{q}_ensemble", f"{q}_ensemble_err", f"{q}_scatter_ratio"):
            out[name] = np.nan
        out[f"{q}_seeds_needed"] = pd.array([pd.NA] * len(out), dtype="Int64")
    for _, rows in summary[used].groupby(setting[used], sort=False):
        at = setting == setting[rows.index[0]]
        agree = []
        for q, err in QUANTITIES.items():
            got = scatter(pd.to_numeric(rows[q], errors="coerce"), pd.to_numeric(rows[err], errors="coerce"))
            out.loc[at, f"{q}_ensemble"] = got["mean"]
            out.loc[at, f"{q}_ensemble_err"] = got["err"]
            out.loc[at, f"{q}_scatter_ratio"] = got["ratio"]
            if np.isfinite(got["ratio"]):
                agree.append(bool(got["ratio"] <= got["limit"]))
            target = (targets or {}).get(rows["run"].iloc[0], {}).get(TARGETS[q])
            with np.errstate(invalid="ignore", divide="ignore"):
                rel = got["err"] / abs(got["mean"])
            need = seeds_needed(got["n"], rel, np.nan if target is None else float(target))
            if need is not None:
                out.loc[at, f"{q}_seeds_needed"] = need
        if agree:
            out.loc[at, "seeds_agree"] = all(agree)
    return out


def ensemble_bins(bins: pd.DataFrame, groups: Mapping[str, Sequence[str]], skip: Sequence[str] = ()) -> pd.DataFrame:
    """The study's bin table with one profile per setting: each value the replicas' mean, each ``_err`` their
    seed scatter ``s/√k`` (NaN with one replica).

    Parameters
    ----------
    bins : DataFrame
        The study's long bin table (``run``, ``bin``, ``x_over_d``, values and ``_err`` columns).
    groups : mapping
        Setting -> its replicas' run names.
    skip : sequence of str
        Runs left out (unstable ones).

    Returns
    -------
    DataFrame
        Columns ``run`` (the setting), ``bin``, ``x_over_d``, ``n_replicas`` and
        every numeric value column with its ``_err``, in the settings' order.
    """
    of = _setting_of(groups)
    table = bins[~bins["run"].isin(list(skip))].copy()
    table["setting"] = table["run"].map(lambda r: of.get(r, r))
    values = [c for c in table.columns if f"{c}_err" in table.columns and pd.api.types.is_numeric_dtype(table[c])]
    parts = []
    for setting, rows in table.groupby("setting", sort=False):
        # replicas along axis 0, bins along axis 1 (every run has the same bins)
        wide = {c: rows.pivot(index="run", columns="bin", values=c) for c in ["x_over_d"] + values
                + [f"{c}_err" for c in values]}
        part = pd.DataFrame({"run": setting, "bin": wide["x_over_d"].columns.to_numpy(),
                             "x_over_d": wide["x_over_d"].to_numpy().mean(axis=0), "n_replicas": len(wide["x_over_d"])})
        for c in values:
            mean, _, err = stats.replica_mean(wide[c].to_numpy(), wide[f"{c}_err"].to_numpy())
            part[c], part[f"{c}_err"] = mean, err
        parts.append(part)
    return pd.concat(parts, ignore_index=True) if parts else table.iloc[0:0]
