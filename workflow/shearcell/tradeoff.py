"""Speed against accuracy: every run of a trade-off study against its reference run.

For each run the table ``tradeoff.csv`` holds (one row per run, the reference included):

==============================  =====  =====================================================
column                          unit   meaning
==============================  =====  =====================================================
run, changed                    -      run name; the parameters it sets on top of the study
cost_s                          s      wall time of the simulation this run stands for
cost_basis                      -      ``measured`` (its own engine run), ``until`` (the
                                       reference run's wall time scaled to the shorter
                                       time analysed), ``shared`` (the reference's
                                       simulation, re-analysed: bins, snapshot stride)
speedup                         -      reference cost_s / cost_s (measured wall times: noisy
                                       on a shared machine)
atom_steps, speedup_steps       -      particles x time steps of the simulation this run
                                       stands for (scaled like cost_s), and the reference's
                                       over it: the machine-independent cost
atom_steps_per_s                1/s    engine throughput of the simulation used
l2_profile, l2_profile_noise    -      relative L2 distance of the sigma_D/sigma_T profile
                                       from the reference's, sqrt(mean (f - f_ref)^2) /
                                       rms(f_ref), on the run's bins (reference
                                       interpolated); the noise is the same norm of the
                                       two standard errors, the value pure noise gives
l2_velocity, l2_velocity_noise  -      the same for u_theta / (Omega R)
sigma_T_rel, sigma_T_rel_err    -      relative error of the area-mean sigma_T, and its
                                       standard error (block averages of both runs)
sigma_T_scaled_rel(_err)        -      the same for sigma_T / E (stiffness-scaled: under
                                       volume control stresses scale with the stiffness)
torque_rel, torque_rel_err      -      relative error of the inner-ring torque
resolved_profile, ...           -      whether |error| exceeds 2 x its noise (a
                                       difference inside the noise is not a result)
==============================  =====  =====================================================

Runs re-analysed from the reference's own simulation (``shared``, ``until``)
share its noise, so their noise columns overstate the noise of the
difference; the docs say so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import stats
from .runs import Run

#: An error counts as resolved when it exceeds this many times its noise.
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


def ratio_error(value: float | None, error: float | None, ref: float | None, ref_error: float | None) -> tuple[float, float]:
    """Relative error ``value / ref - 1`` and its standard error (independent errors; None reads as NaN)."""
    value, error, ref, ref_error = (np.nan if v is None else float(v) for v in (value, error, ref, ref_error))
    ratio = value / ref
    return ratio - 1.0, abs(ratio) * float(np.hypot(error / value, ref_error / ref))


def _mean_trace(run: Run) -> tuple[float, float]:
    """Area-mean sigma_T over the steady snapshots, with its block-averaged standard error."""
    ts = run.timeseries
    steady = ts.loc[ts["steady"] == 1, "sigma_T"].to_numpy()
    m = stats.block_mean(steady)
    return float(m.mean), float(m.error)


def _changed(over: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{k}={v}"
                     for k, v in over.items()) or "(reference)"


def tradeoff_table(run_dirs: list[str], reference: str, overrides: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """The trade-off table of a study (see the module docstring).

    Parameters
    ----------
    run_dirs : list of str
        The study's analysed run directories.
    reference : str
        Name of the reference run (the finest setting).
    overrides : dict
        Run name -> the parameters it sets on top of the study's base scene.
    """
    runs = {Path(d).name: Run(d) for d in run_dirs}
    if reference not in runs:
        raise ValueError(f"reference run {reference!r} is not in the study; allowed: one of {', '.join(runs)}")
    ref = runs[reference]
    ref_wall = float(ref.meta["wall_time_s"])
    ref_steps = float(ref.record["packing"]["n_particles"]) * ref.record["derived"]["n_steps"]
    ref_trace = _mean_trace(ref)
    ref_torque = ref.summary["torque_balance"]
    rb = ref.bins
    rows = []
    for name, run in runs.items():
        s = run.scene
        if run.summary["status"] != "ok":
            rows.append({"run": name, "changed": _changed(overrides.get(name, {})), "status": run.summary["status"]})
            continue
        own = run.data_path == run.path
        steps = float(run.record["packing"]["n_particles"]) * run.record["derived"]["n_steps"]
        if own:
            cost, basis = float(run.meta["wall_time_s"]), "measured"
        elif s.average_until is not None and s.average_until < s.time:
            cost, basis = float(run.meta["wall_time_s"]) * s.average_until / s.time, "until"
            steps *= s.average_until / s.time
        else:
            cost, basis = float(run.meta["wall_time_s"]), "shared"
        b = run.bins
        l2, l2_noise = profile_l2(b["x_over_d"].to_numpy(), b["deviatoric_fraction"].to_numpy(),
                                  b["deviatoric_fraction_err"].to_numpy(), rb["x_over_d"].to_numpy(),
                                  rb["deviatoric_fraction"].to_numpy(), rb["deviatoric_fraction_err"].to_numpy())
        lu, lu_noise = profile_l2(b["x_over_d"].to_numpy(), b["u_theta_norm"].to_numpy(),
                                  b["u_theta_norm_err"].to_numpy(), rb["x_over_d"].to_numpy(),
                                  rb["u_theta_norm"].to_numpy(), rb["u_theta_norm_err"].to_numpy())
        trace = _mean_trace(run)
        t_rel, t_err = ratio_error(*trace, *ref_trace)
        stiff = ref.scene.youngs_modulus / s.youngs_modulus
        ts_rel, ts_err = ratio_error(trace[0] * stiff, trace[1] * stiff, *ref_trace)
        tb = run.summary["torque_balance"]
        q_rel, q_err = ratio_error(tb["torque_inner"], tb["torque_inner_err"],
                                   ref_torque["torque_inner"], ref_torque["torque_inner_err"])
        rows.append({
            "run": name, "changed": _changed(overrides.get(name, {})), "status": "ok",
            "cost_s": cost, "cost_basis": basis, "speedup": ref_wall / cost,
            "atom_steps": steps, "speedup_steps": ref_steps / steps,
            "atom_steps_per_s": run.meta["atom_steps_per_s"], "n_particles": run.record["packing"]["n_particles"],
            "n_steady": run.summary["n_steady"],
            "l2_profile": l2, "l2_profile_noise": l2_noise,
            "l2_velocity": lu, "l2_velocity_noise": lu_noise,
            "sigma_T_rel": t_rel, "sigma_T_rel_err": t_err,
            "sigma_T_scaled_rel": ts_rel, "sigma_T_scaled_rel_err": ts_err,
            "torque_rel": q_rel, "torque_rel_err": q_err,
        })
    out = pd.DataFrame(rows)
    ok = out["status"] == "ok"
    for col, noise in (("l2_profile", "l2_profile_noise"), ("l2_velocity", "l2_velocity_noise"),
                       ("sigma_T_rel", "sigma_T_rel_err"), ("sigma_T_scaled_rel", "sigma_T_scaled_rel_err"),
                       ("torque_rel", "torque_rel_err")):
        key = "resolved_" + col.replace("_rel", "").replace("l2_", "")
        out[key] = np.where(ok, np.abs(out[col]) > RESOLVED_SIGMAS * out[noise], False)
    out.loc[out["run"] == reference, [c for c in out.columns if c.startswith("resolved_")]] = False
    return out


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Boolean mask of the points no other point beats in both cost and error."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    front = np.ones(cost.size, dtype=bool)
    for i in range(cost.size):
        better = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        front[i] = not better.any()
    return front

