"""Speed against accuracy: every setting of a trade-off study against its reference.

A setting is a run as written in the study; with ``replicas: n`` it is run n
times with independent seeds and every value below is the replica average.
Its errors: with 3 or more seeds the standard error of the replica means (the
honest one: on the trade-off study the replicas scatter 1.5-3x more than each
run's block errors say, see docs/tradeoff.md), with fewer the block errors
propagated. ``tradeoff.csv`` holds one row per setting, the reference included;
its columns, in order, are :func:`table_columns` (front columns, then each
measure of :data:`MEASURES` with its noise and extra columns, then the
``p_*``, ``resolved_*`` and ``q_*`` of each measure), listed in docs/outputs.md.

Settings re-analysed from the reference's own simulations (``shared``, ``until``)
share their noise. With at least :data:`MIN_REPLICAS` replicas their noise columns
come from the scatter of the per-seed differences (``noise_basis`` ``paired
(n seeds)``), where that shared noise cancels; with fewer they are the two
standard errors combined (``independent``), which overstates the noise of the
difference.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from .. import stats
from ..columns import Column, names
from ..runs import Run
from ..verdict import CONVERGED

#: A difference counts as resolved when its permutation test gives a p-value below this.
SIGNIFICANCE = 0.05

#: Without a p-value (too few seeds) an error counts as resolved when it exceeds this many times its noise.
RESOLVED_SIGMAS = 2.0


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(np.asarray(x, float) ** 2)))


def profile_l2(x: np.ndarray, f: np.ndarray, f_err: np.ndarray, x_ref: np.ndarray, f_ref: np.ndarray,
               f_ref_err: np.ndarray) -> tuple[float, float]:
    """Relative L2 distance of a profile from the reference, and the value pure noise gives.

    Parameters
    ----------
    x, f, f_err : numpy.ndarray
        Bin positions, values and standard errors of the run.
    x_ref, f_ref, f_ref_err : numpy.ndarray
        The same for the reference, interpolated onto ``x``.

    Returns
    -------
    tuple of float
        ``(sqrt(mean (f - f_ref)^2) / rms(f_ref), sqrt(mean (f_err^2 + f_ref_err^2)) / rms(f_ref))``.
    """
    ref = np.interp(x, x_ref, f_ref)
    ref_err = np.interp(x, x_ref, f_ref_err)
    scale = _rms(ref)
    return _rms(f - ref) / scale, _rms(np.hypot(f_err, ref_err)) / scale


#: Fewest replicas whose scatter gives the errors (of a setting, or of paired differences).
MIN_REPLICAS = 3


def _on_bins(x: np.ndarray, x_ref: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Per-replica profiles ``rows`` (replicas x bins at ``x_ref``) interpolated onto the bins ``x``."""
    return np.stack([np.interp(x, x_ref, row) for row in rows])


def l2_statistic(mean: np.ndarray, mean_ref: np.ndarray) -> np.ndarray:
    """Relative L2 distance ``rms(mean - mean_ref) / rms(mean_ref)`` along the last axis (bins)."""
    return np.sqrt(np.nanmean((mean - mean_ref) ** 2, axis=-1) / np.nanmean(mean_ref**2, axis=-1))


def ratio_statistic(mean: np.ndarray, mean_ref: np.ndarray) -> np.ndarray:
    """Size of the relative error ``|mean / mean_ref - 1|``."""
    return np.abs(mean / mean_ref - 1.0)


def difference_pvalues(st: Setting, ref: Setting, stiffness_ratio: float, paired: bool) -> dict[str, float]:
    """Permutation-test p-values that a setting and the reference differ, one per measure of the table.

    Each statistic is the table's own measure (the L2 distance of the two
    means' profiles, or the size of a relative error), so a p-value says how
    often relabelled seeds reach the error the table shows
    (:func:`shearcell.stats.permutation_pvalue`). NaN where either side has
    fewer than :data:`MIN_REPLICAS` seeds or a value is missing.

    Returns
    -------
    dict
        :attr:`Measure.key` -> p-value, for every measure of :data:`MEASURES`.
    """
    if min(len(st.runs), len(ref.runs)) < MIN_REPLICAS:
        return {m.key: np.nan for m in MEASURES}
    return {m.key: m.pvalue(st, ref, stiffness_ratio, paired) for m in MEASURES}


def paired_l2(x: np.ndarray, f: np.ndarray, x_ref: np.ndarray, f_ref: np.ndarray) -> tuple[float, float]:
    """Relative L2 distance of two profiles measured on the same simulations, and its noise.

    Replica k of the setting and of the reference come from one engine run
    (only the analysis differs), so their noise largely cancels in the
    difference: the noise is taken from the scatter of the per-replica
    differences, not from the two standard errors.

    Parameters
    ----------
    x, f : numpy.ndarray
        Bin positions ``(n_bins,)`` and per-replica profiles ``(n_replicas, n_bins)``.
    x_ref, f_ref : numpy.ndarray
        The same for the reference (same replica order), interpolated onto ``x``.

    Returns
    -------
    tuple of float
        ``(rms(mean_k d_k) / rms(ref), rms(std_k d_k / sqrt n) / rms(ref))``, ``d_k = f_k - ref_k``.
    """
    diff, diff_err = paired_difference(x, f, x_ref, f_ref)
    scale = _rms(_on_bins(x, x_ref, f_ref).mean(axis=0))
    return _rms(diff) / scale, _rms(diff_err) / scale


def paired_difference(x: np.ndarray, f: np.ndarray, x_ref: np.ndarray,
                      f_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-bin mean of the per-replica differences ``f_k - ref_k`` and its standard error (their scatter / sqrt n).

    Arguments as for :func:`paired_l2`.
    """
    d = f - _on_bins(x, x_ref, f_ref)
    return d.mean(axis=0), d.std(axis=0, ddof=1) / np.sqrt(d.shape[0])


def paired_ratio(value: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Relative error ``mean(value) / mean(ref) - 1`` of paired replicas, with its noise from their scatter.

    The noise is the standard error of ``value_k - (1 + rel) ref_k`` over the
    pairs, divided by ``mean(ref)`` (the delta method for a ratio of means).
    """
    value, ref = np.asarray(value, float), np.asarray(ref, float)
    rel = value.mean() / ref.mean() - 1.0
    resid = value - (1.0 + rel) * ref
    return float(rel), float(resid.std(ddof=1) / np.sqrt(resid.size) / abs(ref.mean()))


def ratio_error(value: float | None, error: float | None, ref: float | None, ref_error: float | None) -> tuple[float, float]:
    """Relative error ``value / ref - 1`` and its standard error (independent errors; None reads as NaN)."""
    value, error, ref, ref_error = (np.nan if v is None else float(v) for v in (value, error, ref, ref_error))
    ratio = value / ref
    return ratio - 1.0, abs(ratio) * float(np.hypot(error / value, ref_error / ref))


@dataclass(frozen=True)
class Measure:
    """One error measure of the trade-off table: how it is found, its noise, its columns and its plot panel.

    Attributes
    ----------
    key : str
        Its name in the ``p_*``, ``q_*`` and ``resolved_*`` columns.
    value, noise : str
        The columns of the error and of its noise (the value pure noise gives).
    quantity : str
        The per-replica quantity compared (a key of :attr:`Setting.each`).
    profile : bool
        A profile per bin, compared by the relative L2 distance (the
        reference interpolated onto the setting's bins); else a scalar,
        compared by its relative error.
    scaled : bool
        Compare ``quantity / E`` (the setting's value times E_ref / E): under
        volume control stresses scale with the stiffness.
    title, label : str
        The Pareto plot's panel title (``{torque_from}`` is filled in with
        where the torques came from) and y-axis label, with its unit.
    meaning : str
        What the error is, for the column specification.
    extra : callable, optional
        ``extra(setting)`` -> further columns written right after this
        measure's own (the setting's own errors, the torque's source).
    extra_columns : tuple of Column
        The specification of those further columns.
    """

    key: str
    value: str
    noise: str
    quantity: str
    profile: bool
    title: str
    label: str
    meaning: str = ""
    scaled: bool = False
    extra: Callable[[Setting], dict[str, Any]] | None = None
    extra_columns: tuple[Column, ...] = ()

    @property
    def p(self) -> str:
        return "p_" + self.key

    @property
    def q(self) -> str:
        return "q_" + self.key

    @property
    def resolved(self) -> str:
        return "resolved_" + self.key

    def replicas(self, st: Setting, ref: Setting, stiffness_ratio: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-replica values of the setting and of the reference as compared (profiles on the setting's bins)."""
        a = st.each[self.quantity] * stiffness_ratio if self.scaled else st.each[self.quantity]
        b = _on_bins(st.x, ref.x, ref.each[self.quantity]) if self.profile else ref.each[self.quantity]
        return a, b

    def error(self, st: Setting, ref: Setting, stiffness_ratio: float, paired: bool) -> tuple[float, float]:
        """The error of a setting against the reference and its noise (paired: from the per-seed differences)."""
        q, scale = self.quantity, stiffness_ratio if self.scaled else 1.0
        if self.profile:
            if paired:
                return paired_l2(st.x, st.each[q], ref.x, ref.each[q])
            return profile_l2(st.x, *st.mean_error[q], ref.x, *ref.mean_error[q])
        if paired:
            return paired_ratio(st.each[q] * scale, ref.each[q])
        (m, e), (m_ref, e_ref) = st.mean_error[q], ref.mean_error[q]
        return ratio_error(m * scale, e * scale, m_ref, e_ref)

    def specification(self) -> tuple[Column, ...]:
        """This measure's columns in tradeoff.csv, after the front columns: error, noise, extras."""
        return (Column(self.value, "-", self.meaning),
                Column(self.noise, "-", f"noise of `{self.value}`: the value pure noise gives (the two settings' "
                                        "errors combined, or the scatter of the per-seed differences when paired)"),
                *self.extra_columns)

    def tests(self) -> tuple[Column, ...]:
        """This measure's p-value, verdict and q-value columns."""
        return (Column(self.p, "-", f"permutation-test p-value that the setting and the reference differ in "
                                    f"`{self.value}` (relabelling within each seed when paired); NaN with fewer "
                                    "than MIN_REPLICAS seeds"),
                Column(self.resolved, "-", f"difference in `{self.value}` resolved: p < 0.05, or without a "
                                           "p-value |error| > 2 x its noise"),
                Column(self.q, "-", f"Benjamini-Hochberg q-value of `{self.p}` over every p-value of the table "
                                    "(the reference's row left out)"))

    def columns(self, st: Setting, ref: Setting, stiffness_ratio: float, paired: bool) -> dict[str, Any]:
        """This measure's columns of a setting's row: error, noise, and its extra columns."""
        value, noise = self.error(st, ref, stiffness_ratio, paired)
        return {self.value: value, self.noise: noise, **(self.extra(st) if self.extra else {})}

    def pvalue(self, st: Setting, ref: Setting, stiffness_ratio: float, paired: bool) -> float:
        """Permutation-test p-value that the setting and the reference differ in this measure (NaN if a value is missing)."""
        a, b = self.replicas(st, ref, stiffness_ratio)
        if not self.profile and not (np.isfinite(a).all() and np.isfinite(b).all()):
            return np.nan
        statistic = l2_statistic if self.profile else ratio_statistic
        return stats.permutation_pvalue(a, b, statistic, paired=paired)


def _own_trace_errors(st: Setting) -> dict[str, float]:
    return {"sigma_T_err_block": st.trace_block / st.trace[0], "sigma_T_err_scatter": st.trace_scatter / st.trace[0]}


#: The table's error measures, in the order of their columns (and of the Pareto plot's panels).
MEASURES = (
    Measure("profile", "l2_profile", "l2_profile_noise", "deviatoric_fraction", True,
            r"$\sigma_D/\sigma_T$ profile", r"L2 error of the $\sigma_D/\sigma_T$ profile [-]",
            meaning="relative L2 distance of the σ_D/σ_T profile from the reference's, √(mean (f − f_ref)²) / "
                    "rms(f_ref), on the setting's bins (reference interpolated)"),
    Measure("velocity", "l2_velocity", "l2_velocity_noise", "u_theta_norm", True,
            r"$u_\theta/\Omega R$ profile", r"L2 error of the $u_\theta/\Omega R$ profile [-]",
            meaning="the same relative L2 distance for u_θ / (ΩR)"),
    Measure("sigma_T", "sigma_T_rel", "sigma_T_rel_err", "trace", False,
            r"area-mean $\sigma_T$", r"|relative error| of $\sigma_T$ [-]", extra=_own_trace_errors,
            meaning="relative error of the area-mean σ_T",
            extra_columns=(Column("sigma_T_err_block", "-", "the setting's own relative standard error of σ_T "
                                                            "from its block averages, propagated"),
                           Column("sigma_T_err_scatter", "-", "the same from the scatter of its replicas (NaN for "
                                                              "one); the two agree when block errors are honest"))),
    Measure("sigma_T_scaled", "sigma_T_scaled_rel", "sigma_T_scaled_rel_err", "trace", False,
            r"$\sigma_T / E$ (stiffness-scaled)", r"|relative error| of $\sigma_T / E$ [-]", scaled=True,
            meaning="relative error of σ_T / E (under volume control stresses scale with the stiffness)"),
    Measure("torque", "torque_rel", "torque_rel_err", "torque", False,
            "inner-ring torque (from {torque_from})", "|relative error| of the inner-ring torque [-]",
            extra=lambda st: {"torque_from": st.torque_from},
            meaning="relative error of the inner-ring torque",
            extra_columns=(Column("torque_from", "-", "`ring_torque.dat` (sampled once per collision time) or "
                                                      "`snapshots` (the snapshots' ring contacts, a rare-event "
                                                      "sample): where the ring torques came from"),)),
    Measure("torque_gap", "torque_gap_rel", "torque_gap_rel_err", "gap", False,
            "torque across the gap", "|relative error| of the torque across the gap [-]",
            meaning="relative error of the torque carried across the gap (summary's `profile_mean`)"),
)

#: Each measure by its key.
MEASURE_BY_KEY = {m.key: m for m in MEASURES}


def _mean_trace(run: Run) -> tuple[float, float]:
    """Area-mean sigma_T over the steady snapshots, with its block-averaged standard error."""
    ts = run.timeseries
    steady = ts.loc[ts["steady"] == 1, "sigma_T"].to_numpy()
    m = stats.block_mean(steady)
    return float(m.mean), float(m.error)


def _changed(over: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{k}={v}"
                     for k, v in over.items()) or "(study scene)"


def _cost(run: Run) -> tuple[float, float, str]:
    """Wall time [s] and atom-steps of the simulation a run stands for, and how they were found."""
    s = run.scene
    # the steps simulated (an adaptive run's are fewer than its budget)
    steps = float(run.record["packing"]["n_particles"]) * run.meta.get("n_steps", run.record["derived"]["n_steps"])
    wall = float(run.meta["wall_time_s"])
    if run.data_path == run.path:
        return wall, steps, "measured"
    if s.average_until is not None and s.average_until < s.time:
        return wall * s.average_until / s.time, steps * s.average_until / s.time, "until"
    return wall, steps, "shared"


class Setting:
    """One setting of a trade-off study: the average over its replicas.

    With at least :data:`MIN_REPLICAS` replicas the error of every mean is the
    standard error of the replica means (their scatter / sqrt n): it holds
    whatever the correlation inside a run, including slow drifts and
    seed-dependent structures that a run's own block averages cannot see.
    With fewer it is the block errors propagated.

    Attributes
    ----------
    runs : list of Run
        The replicas (independent seeds), all analysed.
    x : numpy.ndarray
        Bin positions (r - R) / d.
    profile, velocity : tuple of numpy.ndarray
        ``(mean, error)`` per bin of sigma_D/sigma_T and u_theta/(Omega R).
    trace, torque, gap : tuple of float
        ``(mean, error)`` of the area-mean sigma_T, the inner-ring torque and the
        torque carried across the gap.
    trace_block, trace_scatter : float
        The two errors of sigma_T side by side (block errors propagated; replica
        scatter, NaN for one replica).
    each : dict
        Per-replica values (replicas along axis 0), for paired differences.
    mean_error : dict
        The same keys -> ``(mean, error)``: the attributes above by the name of
        the quantity (:attr:`Measure.quantity`).
    """

    def __init__(self, runs: list[Run]):
        self.runs = runs
        self.by_scatter = len(runs) >= MIN_REPLICAS
        bins = [r.bins for r in runs]
        self.x = bins[0]["x_over_d"].to_numpy()
        self.each: dict[str, np.ndarray] = {}

        def combine(key: str, values: np.ndarray, errors: np.ndarray) -> tuple[Any, Any, Any, Any]:
            """(mean, the error used, block error propagated, replica scatter) of one quantity."""
            self.each[key] = values
            m, block, scatter = stats.replica_mean(values, errors)
            return m, (scatter if self.by_scatter else block), block, scatter

        def per_bin(col: str) -> tuple[np.ndarray, np.ndarray]:
            m, err, _, _ = combine(col, np.stack([b[col].to_numpy() for b in bins]),
                                   np.stack([b[col + "_err"].to_numpy() for b in bins]))
            return m, err

        def scalar(key: str, pairs: list[tuple[float, float]]) -> tuple[float, float, float, float]:
            out = combine(key, np.array([p[0] for p in pairs], float), np.array([p[1] for p in pairs], float))
            return tuple(float(v) for v in out)

        self.profile = per_bin("deviatoric_fraction")
        self.velocity = per_bin("u_theta_norm")
        mean, err, self.trace_block, self.trace_scatter = scalar("trace", [_mean_trace(r) for r in runs])
        self.trace = (mean, err)
        balance = [r.summary["torque_balance"] for r in runs]
        self.torque = scalar("torque", [(b["torque_inner"], b["torque_inner_err"]) for b in balance])[:2]
        self.gap = scalar("gap", [(b.get("profile_mean", np.nan), b.get("profile_mean_err", np.nan))
                                  for b in balance])[:2]
        sources = {b.get("ring_torques_from", "snapshots") for b in balance}
        self.torque_from = sources.pop() if len(sources) == 1 else "mixed"
        self.mean_error = {"deviatoric_fraction": self.profile, "u_theta_norm": self.velocity, "trace": self.trace,
                           "torque": self.torque, "gap": self.gap}
        costs = [_cost(r) for r in runs]
        self.cost = float(np.median([c[0] for c in costs]))
        self.steps = float(np.median([c[1] for c in costs]))
        self.basis = costs[0][2]


def _paired(st: Setting, ref: Setting) -> bool:
    """Whether a setting re-analyses the reference's own simulations, seed by seed (enough of them)."""
    return (st is not ref and st.basis != "measured" and len(st.runs) == len(ref.runs) >= MIN_REPLICAS
            and all(r.data_path == q.data_path for r, q in zip(st.runs, ref.runs)))


class StudyRuns:
    """A trade-off study's runs, read once for both of its tables.

    Parameters
    ----------
    run_dirs : list of str
        The study's analysed run directories.
    groups : dict, optional
        Setting name -> the names of its replica runs
        (:func:`shearcell.config.replica_groups`); default: every run is its own setting.

    Attributes
    ----------
    runs : dict
        Run name -> :class:`Run`.
    groups : dict
        Setting name -> its runs' names.
    settings : dict
        Setting name -> :class:`Setting`, for the settings whose replicas all ended ``ok``.
    """

    def __init__(self, run_dirs: list[str], groups: dict[str, list[str]] | None = None):
        self.runs = {Path(d).name: Run(d) for d in run_dirs}
        self.groups = groups or {name: [name] for name in self.runs}
        self.settings = {name: Setting([self.runs[m] for m in members]) for name, members in self.groups.items()
                         if all(self.runs[m].summary["status"] == "ok" for m in members)}


def _study(run_dirs: list[str] | StudyRuns, groups: dict[str, list[str]] | None) -> StudyRuns:
    return run_dirs if isinstance(run_dirs, StudyRuns) else StudyRuns(run_dirs, groups)


#: The columns of tradeoff.csv before the measures'.
FRONT_COLUMNS = (
    Column("run", "-", "setting (run) name"),
    Column("changed", "-", "the parameters it sets on top of the study (\"(study scene)\" for none)"),
    Column("n_replicas", "-", "runs averaged (independent seeds)"),
    Column("status", "-", "ok, or the status of its first failed replica (\"unstable (k of n)\"): no errors then"),
    Column("verdict", "-", "`converged` when every replica is (summary.json `verdict`), else the verdict of its "
                           "first replica that is not (with replicas \"drifting (k of n)\"); the figures mark "
                           "such a setting"),
    Column("noise_basis", "-", "how the noise columns were found: `replica scatter (n seeds)`, `block errors`, "
                               "`mixed` (one of each) or `paired (n seeds)`"),
    Column("cost_s", "s", "wall time of the simulation one run stands for (median over the replicas)"),
    Column("cost_basis", "-", "`measured` (its own engine run), `until` (the reference's wall time scaled to the "
                              "shorter time analysed) or `shared` (the reference's simulation, re-analysed)"),
    Column("speedup", "-", "reference cost_s / cost_s (measured wall times: noisy on a shared machine)"),
    Column("atom_steps", "-", "particles × time steps of the simulation this run stands for (scaled like cost_s)"),
    Column("speedup_steps", "-", "the reference's atom_steps over this one's: the machine-independent cost"),
    Column("atom_steps_per_s", "1/s", "engine throughput of the simulation used (median over the replicas)"),
    Column("n_particles", "-", "particles in the cell"),
    Column("n_steady", "-", "steady snapshots averaged, summed over the replicas"),
)


def table_columns() -> tuple[Column, ...]:
    """Every column of tradeoff.csv, in order (p-values absent from a table without enough seeds)."""
    return (FRONT_COLUMNS + tuple(c for m in MEASURES for c in m.specification())
            + tuple(c for kind in range(3) for m in MEASURES for c in (m.tests()[kind],)))


def tradeoff_table(run_dirs: list[str] | StudyRuns, reference: str, overrides: dict[str, dict[str, Any]],
                   groups: dict[str, list[str]] | None = None) -> pd.DataFrame:
    """The trade-off table of a study (see the module docstring): one row per setting.

    Parameters
    ----------
    run_dirs : list of str or StudyRuns
        The study's analysed run directories, or those runs already read
        (then ``groups`` is theirs).
    reference : str
        Name of the reference setting (the finest).
    overrides : dict
        Run name -> the parameters it sets on top of the study's base scene.
    groups : dict, optional
        Setting name -> the names of its replica runs
        (:func:`shearcell.config.replica_groups`); default: every run is its own setting.
    """
    study = _study(run_dirs, groups)
    runs, groups, settings = study.runs, study.groups, study.settings
    if reference not in groups:
        raise ValueError(f"reference run {reference!r} is not in the study; allowed: one of {', '.join(groups)}")
    rows = []
    for name, members in groups.items():
        bad = [m for m in members if runs[m].summary["status"] != "ok"]
        row: dict[str, Any] = {"run": name, "changed": _changed(overrides.get(name, {})),
                               "n_replicas": len(members), "verdict": _verdict([runs[m] for m in members])}
        if bad:
            if name == reference:
                raise ValueError(f"reference run(s) {', '.join(bad)} not ok; the trade-off table needs a reference")
            status = runs[bad[0]].summary["status"]
            rows.append({**row, "status": status if len(members) == 1 else f"{status} ({len(bad)} of {len(members)})"})
            continue
        rows.append(row)
    ref = settings[reference]
    for row in rows:
        if row["run"] in settings:
            row.update(_setting_columns(settings[row["run"]], ref))
    out = pd.DataFrame(rows)
    _add_resolved(out, reference)
    _add_qvalues(out, reference)
    order = [c for c in names(table_columns()) if c in out]
    unspecified = sorted(set(out) - set(order))
    if unspecified:  # a column added to the table but not to table_columns()
        raise RuntimeError(f"tradeoff.csv columns without a specification: {', '.join(unspecified)}")
    return out[order]


def _verdict(replicas: list[Run]) -> str:
    """A setting's verdict: ``converged`` when every replica is, else its first other one, counted as status is."""
    verdicts = [r.summary["verdict"] for r in replicas]  # judged as the run's summary.json was read
    other = [v for v in verdicts if v != CONVERGED]
    if not other:
        return CONVERGED
    return other[0] if len(replicas) == 1 else f"{other[0]} ({len(other)} of {len(replicas)})"


def _noise_basis(st: Setting, ref: Setting, paired: bool) -> str:
    if paired:
        return f"paired ({len(st.runs)} seeds)"
    if st.by_scatter and ref.by_scatter:
        return f"replica scatter ({len(st.runs)} seeds)"
    return "mixed" if st.by_scatter or ref.by_scatter else "block errors"


def _setting_columns(st: Setting, ref: Setting) -> dict[str, Any]:
    """The columns of an analysed setting's row: cost, then every measure against the reference."""
    first = st.runs[0]
    stiff = ref.runs[0].scene.youngs_modulus / first.scene.youngs_modulus
    # re-analyses of the reference's own engine runs: the noise of a difference is the scatter
    # of the per-seed differences (most of each run's noise cancels)
    paired = _paired(st, ref)
    row: dict[str, Any] = {
        "status": "ok", "noise_basis": _noise_basis(st, ref, paired),
        "cost_s": st.cost, "cost_basis": st.basis, "speedup": ref.cost / st.cost,
        "atom_steps": st.steps, "speedup_steps": ref.steps / st.steps,
        "atom_steps_per_s": float(np.median([r.meta["atom_steps_per_s"] for r in st.runs])),
        "n_particles": first.record["packing"]["n_particles"],
        "n_steady": int(sum(r.summary["n_steady"] for r in st.runs)),
    }
    for measure in MEASURES:
        row.update(measure.columns(st, ref, stiff, paired))
    row.update({MEASURE_BY_KEY[k].p: v for k, v in difference_pvalues(st, ref, stiff, paired).items()})
    return row


def _pvalues(out: pd.DataFrame, measure: Measure) -> pd.Series:
    """A measure's p-values (NaN where the table has none: too few seeds anywhere)."""
    return out.get(measure.p, pd.Series(np.nan, index=out.index))


def _add_resolved(out: pd.DataFrame, reference: str) -> None:
    """``resolved_*``: p < SIGNIFICANCE where there is a p-value, else |error| > RESOLVED_SIGMAS x noise."""
    ok = out["status"] == "ok"
    for m in MEASURES:
        pvalue = _pvalues(out, m)
        by_noise = np.abs(out[m.value]) > RESOLVED_SIGMAS * out[m.noise]
        out[m.resolved] = np.where(ok, np.where(np.isfinite(pvalue), pvalue < SIGNIFICANCE, by_noise), False)
    out.loc[out["run"] == reference, [m.resolved for m in MEASURES]] = False


def _add_qvalues(out: pd.DataFrame, reference: str) -> None:
    """``q_*``: the table's tests as one family (the reference's row left out), for reading many cells at once."""
    tested = ((out["status"] == "ok") & (out["run"] != reference)).to_numpy()
    pvalues = np.stack([_pvalues(out, m).to_numpy(float) for m in MEASURES], axis=1)
    q = np.full(pvalues.shape, np.nan)
    q[tested] = stats.fdr_qvalues(pvalues[tested])
    for j, m in enumerate(MEASURES):
        out[m.q] = q[:, j]


#: The profiles of tradeoff_profiles.csv (columns of bins.csv): the quantities of the profile measures.
PROFILES = tuple(m.quantity for m in MEASURES if m.profile)


def tradeoff_profiles(run_dirs: list[str] | StudyRuns, reference: str,
                      groups: dict[str, list[str]] | None = None) -> pd.DataFrame:
    """Each setting's mean profiles and their difference from the reference's, bin by bin.

    Where the table's L2 errors say how far a profile is from the
    reference's, this table says where: ``tradeoff_profiles.csv``, one row
    per setting and bin (settings with a failed replica left out):

    =============================  =====  ================================================
    column                         unit   meaning
    =============================  =====  ================================================
    setting                        -      setting name (as in tradeoff.csv)
    bin, x_over_d                  -      bin index; its centre (r - R) / d
    <profile>, <profile>_err       -      replica mean, and its error (as in the table:
                                          replica scatter / sqrt n with 3 or more seeds,
                                          else block errors propagated)
    d_<profile>, d_<profile>_err   -      setting minus reference (the reference
                                          interpolated onto the setting's bins) and the
                                          noise of that difference: both errors combined,
                                          or the scatter of the per-seed differences for
                                          re-analyses of the reference's simulations; for
                                          the reference itself 0 and its own error
    =============================  =====  ================================================

    ``<profile>`` is each entry of :data:`PROFILES`: ``deviatoric_fraction``
    (sigma_D / sigma_T) and ``u_theta_norm`` (u_theta / (Omega R)), both
    dimensionless.

    Parameters
    ----------
    run_dirs, reference, groups
        As for :func:`tradeoff_table`.
    """
    settings = _study(run_dirs, groups).settings
    if reference not in settings:
        raise ValueError(f"reference run {reference!r} is not an analysed setting of the study; "
                         f"allowed: one of {', '.join(settings) or '(none)'}")
    ref = settings[reference]
    frames = []
    for name, st in settings.items():
        frame: dict[str, Any] = {"setting": name, "bin": np.arange(st.x.size), "x_over_d": st.x}
        for col in PROFILES:
            mean, err = st.mean_error[col]
            ref_mean, ref_err = (np.interp(st.x, ref.x, v) for v in ref.mean_error[col])
            if st is ref:
                diff, diff_err = np.zeros_like(mean), err
            elif _paired(st, ref):
                diff, diff_err = paired_difference(st.x, st.each[col], ref.x, ref.each[col])
            else:
                diff, diff_err = mean - ref_mean, np.hypot(err, ref_err)
            frame.update({col: mean, col + "_err": err, "d_" + col: diff, "d_" + col + "_err": diff_err})
        frames.append(pd.DataFrame(frame))
    return pd.concat(frames, ignore_index=True)


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Boolean mask of the points no other point beats in both cost and error."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    front = np.ones(cost.size, dtype=bool)
    for i in range(cost.size):
        better = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        front[i] = not better.any()
    return front

