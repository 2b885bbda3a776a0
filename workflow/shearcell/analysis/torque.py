"""The torque balance: the torque carried across the gap, and whether the run's torques close.

In a steady state the torque carried across every circle equals the inner
ring's torque, and the ring (and, in the monolayer mode, floor and lid)
torques cancel.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import stats
from ..steady import LATE_START_FRACTION

#: chi^2/dof above 1 + BALANCE_SIGMAS * sqrt(2/dof) fails the torque balance.
BALANCE_SIGMAS = 3.0
#: Fewer effectively independent samples than this cannot test the balance.
MIN_EFFECTIVE_SAMPLES = 10


def profile_weights(profile: stats.MeanError) -> tuple[np.ndarray, np.ndarray]:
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
    good, wt = profile_weights(profile)
    if good.sum() < 2:
        return None
    return stats.block_mean(samples[:, good] @ wt / wt.sum())


def torque_balance(profile: stats.MeanError, inner: stats.MeanError, outer: stats.MeanError,
                   late_start: bool, base: stats.MeanError | None = None,
                   gap: stats.MeanError | None = None, what: str = "torque profile",
                   samples: np.ndarray | None = None,
                   spin: tuple[float, float] | None = None) -> dict[str, Any]:
    """Torque-balance figures of a run: ring torques, the profile's mean, spread and chi^2/dof, a verdict.

    The balance ``fails`` with reasons when the profile is not flat within
    :data:`BALANCE_SIGMAS`, the ring (and base) torques do not cancel, there
    are fewer than :data:`MIN_EFFECTIVE_SAMPLES` independent samples, or
    ``late_start`` (the steady state starts at or after :data:`LATE_START_FRACTION`
    of the snapshots).

    ``base`` is the torque of floor and lid on the particles (monolayer mode):
    in a steady state inner + outer + base = 0. ``gap`` is :func:`gap_torque`;
    it sets ``profile_mean_err`` (without it the bins are taken as independent,
    which understates the error). ``what`` names the profile in the reasons.

    With ``samples`` (the per-snapshot profile, ``(n, n_bins)``) the chi^2 is
    that of each bin's deviation from the weighted gap mean, snapshot by
    snapshot, against the deviation's own block error: the test for a profile
    whose bins share a large common noise (the sampled circle torque: every
    circle's carries the inner ring's), which the bins' own errors would
    count once per bin and so hide any slope.

    ``spin`` is the rate of change of the particles' angular momentum over the
    window and its error (:func:`shearcell.steady.trend`; by dL/dt = the sum
    of the wall torques, what the rings fail to cancel by): reported as
    ``angular_momentum_rate(_err)``, and named in the reason when the rings do
    not cancel.
    """
    p = profile.mean
    good, wt = profile_weights(profile)
    out: dict[str, Any] = {
        "torque_inner": float(inner.mean), "torque_inner_err": float(inner.error),
        "torque_outer": float(outer.mean), "torque_outer_err": float(outer.error),
        "inner_over_outer": float(-inner.mean / outer.mean) if outer.mean else float("nan"),
    }
    reasons = []
    if good.sum() >= 2:
        mu = float(np.sum(wt * p[good]) / wt.sum())
        dof = int(good.sum() - 1)
        if samples is None:
            chi2 = float(np.sum(wt * (p[good] - mu) ** 2)) / dof
        else:
            dev = stats.block_mean(samples[:, good] - (samples[:, good] @ wt / wt.sum())[:, None])
            with np.errstate(divide="ignore", invalid="ignore"):
                chi2 = float(np.nansum((dev.mean / dev.error) ** 2)) / dof
        mu_err = float(gap.error) if gap is not None else float(wt.sum() ** -0.5)
        out.update(profile_mean=mu, profile_mean_err=mu_err,
                   profile_spread=float(np.std(p[good]) / abs(mu)) if mu else float("nan"),
                   chi2_dof=chi2, dof=dof)
        if chi2 > 1 + BALANCE_SIGMAS * np.sqrt(2.0 / dof):
            reasons.append(f"{what} not constant across the gap (chi2/dof = {chi2:.2f})")
    else:
        reasons.append("too few bins with an error bar")
    ring_sum, ring_err = inner.mean + outer.mean, float(np.hypot(inner.error, outer.error))
    if base is not None:
        out.update(torque_base=float(base.mean), torque_base_err=float(base.error))
        ring_sum, ring_err = ring_sum + base.mean, float(np.hypot(ring_err, base.error))
    if spin is not None:
        out.update(angular_momentum_rate=spin[0], angular_momentum_rate_err=spin[1])
    if np.isfinite(ring_err) and abs(ring_sum) > BALANCE_SIGMAS * ring_err:
        why = (f"ring{' and base' if base is not None else ''} torques do not cancel within "
               f"{BALANCE_SIGMAS:g} standard errors (sum {ring_sum:.3g} ± {ring_err:.2g} N·m")
        if spin is not None and np.isfinite(spin[0]):
            why += f"; the grains' angular momentum changes at {spin[0]:.3g} ± {spin[1]:.2g} N·m"
        reasons.append(why + ")")
    n_eff = float(np.nanmedian(profile.n_eff)) if profile.n_eff.size else 0.0
    if n_eff < MIN_EFFECTIVE_SAMPLES:
        reasons.append(f"too few independent samples (n_eff = {n_eff:.1f})")
    if late_start:
        reasons.append(f"not yet steady (the detected steady state starts at or after "
                       f"{100 * LATE_START_FRACTION:g} % of the snapshots)")
    out["balance"] = "ok" if not reasons else "fails"
    out["reasons"] = reasons
    return out
