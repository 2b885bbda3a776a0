"""Steady state and stopping: is a window steady, and is its error bar good enough to stop?

The statistical foundation of accuracy on demand (issue 20; methods and their
measured error rates in docs/statistics.md, "Steady state and stopping"):

* :func:`steady_start` — MSER-5 (:func:`shearcell.stats.mser_start`) on several
  observables (sigma_D, sigma_T, kinetic energy, the particles' angular
  momentum, ring torque); the steady window starts at the latest of their
  starts, and the result says which observable set it.
* :func:`drift_test` — a Geweke-type z on the kept window: the mean of its
  first third against the mean of its last third, each with the standard
  error ``s_part sqrt(2 tau_int / n_part)`` (the part's own standard
  deviation, corrected for its length, and the integrated autocorrelation
  time of the whole window). The window passes when ``|z| <= DRIFT_Z``.
* :func:`stopping_rule` — "run until the relative standard error of the mean
  is below a target", with guards against the optional-stopping bias: at
  least ``MIN_EFF`` effective samples (and ``MIN_BLOCKS`` blocks of 6
  tau_int), and the target met at the last ``CONFIRM`` segment ends, not only
  at the last one. Its errors come from :func:`tau_errors` (tau_int with
  finite-sample corrections), which cover at the nominal rate where the
  block means of :func:`shearcell.stats.block_mean` are 7-9 % low.
  ``stopping_rule(..., min_blocks=2, min_eff=0, confirm=1)`` is the naive
  rule (stop when the error first drops below the target), which
  under-covers.

Every function takes plain arrays and returns a small frozen dataclass with
the numbers a log line needs; nothing here keeps state between calls, so a
resumed run that sees the same series makes the same decisions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from . import stats
from .stats import BLOCK_TAUS, autocorrelation_times, mser_start

#: Threshold of the drift test: a window passes when |z| <= DRIFT_Z.
DRIFT_Z = 2.0
#: The drift test's parts: the first ``DRIFT_FIRST`` and the last ``DRIFT_LAST`` of the window (thirds; Geweke's
#: 0.1 and 0.5 false-alarm at 20-36 % where the first tenth is short against tau_int, docs/statistics.md).
DRIFT_FIRST = 1 / 3
DRIFT_LAST = 1 / 3
#: Batch of the MSER rule (MSER-5).
MSER_BATCH = 5
#: A steady state detected this far into the run (fraction of the snapshots) is "not yet steady".
LATE_START_FRACTION = 0.45
#: Stopping rule: fewest blocks of 6 tau_int, fewest effective samples, segment ends that must meet the target.
MIN_BLOCKS = 20
MIN_EFF = 100.0
CONFIRM = 2


# ---------------------------------------------------------------- standard error for stopping
@dataclass(frozen=True)
class TauErrors:
    """Means and standard errors from the integrated autocorrelation time (see :func:`tau_errors`).

    Attributes
    ----------
    mean, error : numpy.ndarray
        Per column: mean and standard error (NaN where the series is too short
        for the corrections, ``n <= 2 (2 M + 1)``).
    n_eff, tau : numpy.ndarray
        Effective samples ``n / (2 tau)`` and the corrected tau_int, in samples.
    n_blocks : numpy.ndarray
        Whole blocks of ``ceil(6 tau)`` samples the series would hold (a guard
        of the stopping rule, as :func:`shearcell.stats.block_mean` cuts them).
    """

    mean: np.ndarray
    error: np.ndarray
    n_eff: np.ndarray
    tau: np.ndarray
    n_blocks: np.ndarray


def tau_errors(x: np.ndarray) -> TauErrors:
    """Standard error of the mean of every column from tau_int, with the finite-sample corrections.

    ``error^2 = s^2 (n - 1) / (n - 2 tau) * 2 tau / n``, with
    ``tau = tau_hat / (1 - (2 M + 1) / n)``: tau_hat is Sokal's estimate
    (:func:`shearcell.stats.autocorrelation_times`, the block means' too), low
    by about ``(2 M + 1) / n`` because every autocorrelation up to its window
    ``M = ceil(5 tau_hat)`` is measured about the sample mean; ``s^2`` is low by ``(n - 2 tau) / (n - 1)``
    for the same reason. Block means of ``6 tau_int`` samples
    (:func:`shearcell.stats.block_mean`) are low by a bias of their own: on
    AR(1) with tau_int = 2-5 samples their error is 7-9 % below the true
    scatter of the mean at any length (neighbouring blocks correlate), and a
    68 % interval covers 63-65 %; this estimate covers 67-68 % from
    ``n_eff >= 100`` on (docs/statistics.md). The slow-mode guard
    (:func:`shearcell.stats.long_blocks`) raises it as it raises theirs.

    Parameters
    ----------
    x : numpy.ndarray
        Shape ``(n,)`` or ``(n, m)``, time along axis 0, finite.

    Returns
    -------
    TauErrors
        Arrays of shape ``x.shape[1:]``.
    """
    a = np.asarray(x, dtype=float)
    flat = a.reshape(a.shape[0], -1)
    n = flat.shape[0]
    t_hat = autocorrelation_times(flat)
    window = 2 * np.ceil(5 * t_hat) + 1
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = np.where(n > 2 * window, np.maximum(0.5, t_hat / (1 - window / n)), np.nan)
        s2 = flat.var(axis=0, ddof=1) if n > 1 else np.full(flat.shape[1], np.nan)
        err = np.sqrt(s2 * (n - 1) / (n - 2 * tau) * 2 * tau / n)
    b = np.maximum(1, np.ceil(BLOCK_TAUS * np.where(np.isfinite(tau), tau, t_hat))).astype(int)
    # the slow mode the window misses raises this error as it raises the tables' (one guard for both)
    err, _ = stats.long_blocks(flat, b, err)
    shape = a.shape[1:]
    return TauErrors(flat.mean(axis=0).reshape(shape), err.reshape(shape),
                     np.where(np.isfinite(tau), n / (2 * tau), 0.0).reshape(shape),
                     np.where(np.isfinite(tau), tau, t_hat).reshape(shape), (n // b).reshape(shape))


# ---------------------------------------------------------------- steady-state start
@dataclass(frozen=True)
class SteadyStart:
    """Where the steady window starts, by the latest of several MSER starts.

    Attributes
    ----------
    index : int
        First sample of the steady window (the latest of the observables' starts).
    observable : str
        The observable whose start it is (the first of them on a tie).
    starts : dict
        Each observable's own MSER start, in samples.
    skipped : tuple of str
        Observables left out because their series holds non-finite values.
    """

    index: int
    observable: str
    starts: dict = field(default_factory=dict)
    skipped: tuple = ()


def steady_start(series: Mapping[str, np.ndarray], batch: int = MSER_BATCH, skip: int = 0) -> SteadyStart:
    """Latest MSER-``batch`` start over several observables of one run.

    One observable can look steady while another still drifts: at α = 0.81
    the default study's σ_D was steady from 0.3 s, its kinetic energy from
    4.3 s. The window is steady only from where every observable is.

    Parameters
    ----------
    series : mapping of str to numpy.ndarray
        Observable name -> its series, all of the same length, e.g.
        ``{"sigma_D": ..., "sigma_T": ..., "kinetic_energy": ..., "torque_inner": ...}``.
    batch : int
        MSER batch (5: MSER-5).
    skip : int
        Leading samples left out of every series (e.g. 1: the contact-free
        first snapshot); the returned indices count them.

    Returns
    -------
    SteadyStart

    Raises
    ------
    ValueError
        Without observables, with series of unequal length, or when none is finite.
    """
    if not series:
        raise ValueError("steady_start needs at least one observable")
    lengths = {len(v) for v in series.values()}
    if len(lengths) != 1:
        raise ValueError(f"observables of unequal length: { {k: len(v) for k, v in series.items()} }")
    starts, skipped = {}, []
    for name, x in series.items():
        x = np.asarray(x, dtype=float)[skip:]
        if not np.all(np.isfinite(x)):
            skipped.append(name)
            continue
        starts[name] = skip + mser_start(x, batch=batch)
    if not starts:
        raise ValueError(f"no observable with a finite series: {sorted(series)}")
    name = max(starts, key=lambda k: starts[k])  # max keeps the first of equal starts
    return SteadyStart(int(starts[name]), name, starts, tuple(skipped))


def warmup_skip(time: np.ndarray, warmup: float) -> int:
    """Leading snapshots an analysis leaves out: the contact-free first one, and every one before ``warmup``.

    Parameters
    ----------
    time : numpy.ndarray
        Snapshot times [s], increasing.
    warmup : float
        Simulated time never judged nor averaged (scene key ``warmup``) [s].

    Returns
    -------
    int
        ``max(1, the number of snapshots before warmup)``; with ``warmup`` 0, 1.
    """
    t = np.asarray(time, dtype=float)
    # a snapshot written at the warm-up's end belongs to the judged part (times carry rounding)
    return max(1, int(np.searchsorted(t, warmup - 1e-9 * max(1.0, warmup)))) if warmup > 0 else 1


def late_start(start: int, time: np.ndarray, warmup: float = 0.0) -> bool:
    """Whether a steady start lies in the last ``1 - LATE_START_FRACTION`` of the snapshots it was sought in.

    Parameters
    ----------
    start : int
        The steady start (a snapshot index).
    time : numpy.ndarray
        The snapshots' times [s].
    warmup : float
        The scene key ``warmup`` [s]: with one, the snapshots count from the first after it
        (:func:`warmup_skip`); without, from the first snapshot, as they always have.
    """
    first = warmup_skip(time, warmup) if warmup > 0 else 0
    return bool(start - first >= LATE_START_FRACTION * (len(time) - first))


# ---------------------------------------------------------------- drift test
@dataclass(frozen=True)
class DriftTest:
    """A Geweke-type drift test of one window.

    Attributes
    ----------
    z : float
        ``(mean_first - mean_last) / sqrt(err_first^2 + err_last^2)``; NaN
        when the window is too short (fewer than 4 samples in a part) or constant.
    passed : bool
        ``|z| <= threshold`` (False for NaN z).
    threshold : float
        The threshold used.
    mean_first, err_first, mean_last, err_last : float
        The two parts' means and standard errors.
    n_first, n_last : int
        Samples in each part.
    tau_int : float
        Integrated autocorrelation time of the linearly detrended window, in samples.
    """

    z: float
    passed: bool
    threshold: float
    mean_first: float
    err_first: float
    mean_last: float
    err_last: float
    n_first: int
    n_last: int
    tau_int: float


def _part_variance(p: np.ndarray, two_tau: np.ndarray) -> np.ndarray:
    """Variance of the mean of each column of a part: ``s^2 (k - 1) / (k - 2 tau) * 2 tau / k``.

    ``s^2`` of k correlated samples is low by ``(k - 2 tau) / (k - 1)`` (its
    expectation is ``sigma^2 - var(mean)``); NaN where the part is not longer
    than ``4 tau`` (two independent samples).
    """
    k = p.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        v = p.var(axis=0, ddof=1) * (k - 1) / (k - two_tau) * two_tau / k
    return np.where(k > 2 * two_tau, v, np.nan)


def _detrended_tau(flat: np.ndarray) -> np.ndarray:
    """tau_int of each column after a linear trend is taken out, corrected for what the fit removes.

    Removing the mean and the slope lowers every autocorrelation up to the
    window M by about ``2 / n`` each: ``tau = tau_hat / (1 - 2 (2 M + 1) / n)``
    (NaN where that is not positive: too short).
    """
    n = flat.shape[0]
    t_hat = autocorrelation_times(stats.detrend(flat, axis=0))
    shrink = 1 - 2 * (2 * np.ceil(5 * t_hat) + 1) / n
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(shrink > 0, t_hat / shrink, np.nan)


def drift_z(x: np.ndarray, first: float = DRIFT_FIRST, last: float = DRIFT_LAST) -> np.ndarray:
    """Geweke z of every column of ``x`` (time along axis 0), vectorised; see :func:`drift_test`.

    Returns
    -------
    numpy.ndarray
        z per column, shape ``x.shape[1:]`` (NaN where a part has fewer than 4
        samples or no variance).
    """
    a = np.asarray(x, dtype=float)
    flat = a.reshape(a.shape[0], -1)
    n = flat.shape[0]
    na, nb = int(np.floor(first * n)), int(np.floor(last * n))
    if na < 4 or nb < 4 or na + nb > n:
        return np.full(a.shape[1:], np.nan)
    two_tau = 2 * _detrended_tau(flat)
    va = _part_variance(flat[:na], two_tau)
    vb = _part_variance(flat[n - nb:], two_tau)
    pa, pb = flat[:na], flat[n - nb:]
    with np.errstate(invalid="ignore", divide="ignore"):
        z = (pa.mean(axis=0) - pb.mean(axis=0)) / np.sqrt(va + vb)
    z = np.where(va + vb > 0, z, np.nan)  # NaN variances stay NaN
    return z.reshape(a.shape[1:])


def drift_test(x: np.ndarray, first: float = DRIFT_FIRST, last: float = DRIFT_LAST,
               threshold: float = DRIFT_Z) -> DriftTest:
    """Does the kept window still drift? Its first part's mean against its last part's.

    ``z = (m_a - m_b) / sqrt(e_a^2 + e_b^2)`` with the means ``m`` of the first
    ``first`` and the last ``last`` share of the window and their standard
    errors ``e^2 = s^2 (k - 1) / (k - 2 tau) * 2 tau / k`` over the k samples
    of a part: ``s`` is the part's own standard deviation (a relaxing
    observable's noise changes with its mean), corrected for the part's
    length, tau the integrated autocorrelation time of the whole window
    after a linear trend is taken out (a drift would otherwise count as
    correlation and widen the errors it is tested against; the
    parts are too short to estimate their own; a 10 % part of a 180-snapshot
    window would give 3 blocks of 6 tau_int). A part of at most ``4 tau``
    samples gives NaN: the window is too short to tell. Under a stationary window z is close
    to a standard normal; the false-alarm rate and the power on the issue's
    α = 0.77 relaxation are in docs/statistics.md.

    Parameters
    ----------
    x : numpy.ndarray
        The kept window of one observable, shape ``(n,)``, finite.
    first, last : float
        Shares of the window in the two parts (default the first and the last
        third; Geweke's 0.1 and 0.5 need longer windows).
    threshold : float
        The window passes when ``|z| <= threshold``.

    Returns
    -------
    DriftTest
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"drift_test takes one series, got shape {x.shape}")
    n = x.size
    na, nb = int(np.floor(first * n)), int(np.floor(last * n))
    z = float(drift_z(x, first, last))
    tau = float(_detrended_tau(x[:, None])[0]) if n >= 4 else 0.5
    if na >= 2 and nb >= 2 and na + nb <= n:
        pa, pb = x[:na], x[n - nb:]
        ea = float(np.sqrt(_part_variance(pa[:, None], np.array([2 * tau]))[0]))
        eb = float(np.sqrt(_part_variance(pb[:, None], np.array([2 * tau]))[0]))
        ma, mb = float(pa.mean()), float(pb.mean())
    else:
        ma = mb = ea = eb = float("nan")
    return DriftTest(z, bool(np.isfinite(z) and abs(z) <= threshold), float(threshold),
                     ma, ea, mb, eb, na, nb, tau)


#: The observables of a run's steady-state check (:func:`report`), timeseries.csv columns.
OBSERVABLES = ("sigma_D", "sigma_T", "kinetic_energy", "angular_momentum", "torque_inner")
#: Observables whose drift is tested end to end (:func:`trend`) instead of by thirds: the particles'
#: angular momentum, whose change over a window is what the wall torques fail to cancel by, and whose slow
#: modes outlast the thirds' tau_int (on slow runs it was untestable by thirds while changing at 5-7 sigma).
TREND_OBSERVABLES = ("angular_momentum",)


#: Fewest samples of a window :func:`trend` tests (the noise s from at least 18 degrees of freedom).
TREND_MIN = 20


@dataclass(frozen=True)
class Trend:
    """The end-to-end change of one window.

    Attributes
    ----------
    rate, error : float
        ``(x_last - x_first) / (t_last - t_first)`` and its error
        ``sqrt(2) s / (t_last - t_first)``, s the standard deviation of x about
        its straight-line fit over the window (NaN for fewer than
        :data:`TREND_MIN` samples).
    z : float
        ``-rate / error``: the sign of :func:`drift_test`'s z (first minus last);
        0 for a constant window, NaN for a change without noise (nothing to test it against).
    """

    rate: float
    error: float
    z: float


def trend(time: np.ndarray, x: np.ndarray) -> Trend:
    """Has a window's observable changed from its start to its end, against the ends' own noise?

    The ends' difference has the variance ``2 s^2 (1 - rho)``, rho their
    correlation, so ``sqrt(2) s`` is an upper bound on its error wherever the
    fluctuations are stationary; a slow mode as long as the window reads as a
    change, which for the angular momentum it is (the window's wall torques do
    not cancel). Under a stationary window with short correlations z is close
    to a standard normal (docs/statistics.md).

    Parameters
    ----------
    time, x : numpy.ndarray
        The window's times [s] and values, finite, shape ``(n,)``.

    Returns
    -------
    Trend
    """
    t, x = np.asarray(time, float), np.asarray(x, float)
    if t.size < TREND_MIN or t[-1] <= t[0]:
        return Trend(float("nan"), float("nan"), float("nan"))
    span, change = t[-1] - t[0], x[-1] - x[0]
    s = float((x - np.polyval(np.polyfit(t, x, 1), t)).std(ddof=2))
    error = np.sqrt(2.0) * s / span
    if change == 0:
        return Trend(0.0, float(error), 0.0)
    return Trend(float(change / span), float(error), float(-change / span / error) if error > 0 else float("nan"))


def report(time: np.ndarray, series: Mapping[str, np.ndarray], window: np.ndarray,
           threshold: float = DRIFT_Z, skip: int = 1) -> dict:
    """Is a run's averaging window steady? The multi-observable start and the drift test of each observable.

    Parameters
    ----------
    time : numpy.ndarray
        Snapshot times [s], ``(n,)``.
    series : mapping of str to numpy.ndarray
        Observable -> its series over all snapshots (the first, contact-free
        snapshot is left out of the MSER starts; non-finite values are left
        out of each observable's drift test).
    window : numpy.ndarray
        Indices of the averaged snapshots.
    threshold : float
        |z| above it is a drift.
    skip : int
        Leading snapshots left out of the MSER starts (1: the contact-free
        first one; more where a warm-up is never judged, :func:`warmup_skip`).

    Returns
    -------
    dict
        ``start`` (the latest of the observables' MSER-5 starts [s]),
        ``set_by`` (its observable), ``starts`` and ``drift_z`` (per
        observable; z over the window by :func:`drift_test`, or :func:`trend`
        for :data:`TREND_OBSERVABLES`; null where too short), ``drifting``
        (the observables with |z| > threshold) and ``verdict``: ``steady``,
        ``drifting``, or ``too short`` (no observable could be tested).
    """
    time = np.asarray(time, dtype=float)
    start = steady_start(series, skip=skip)
    drift: dict[str, float | None] = {}
    for name, x in series.items():
        x = np.asarray(x, dtype=float)[window]
        ok = np.isfinite(x)
        if name in TREND_OBSERVABLES:
            z = trend(time[window][ok], x[ok]).z
        else:
            z = drift_test(x[ok], threshold=threshold).z
        drift[name] = float(z) if np.isfinite(z) else None
    drifting = [k for k, z in drift.items() if z is not None and abs(z) > threshold]
    verdict = "drifting" if drifting else ("too short" if all(z is None for z in drift.values()) else "steady")
    return {"start": float(time[start.index]), "set_by": start.observable,
            "starts": {k: float(time[i]) for k, i in start.starts.items()},
            "drift_z": drift, "drift_threshold": float(threshold), "drifting": drifting, "verdict": verdict}


# ---------------------------------------------------------------- stopping rule
@dataclass(frozen=True)
class StopDecision:
    """Stop or go on, with the numbers the decision used.

    Attributes
    ----------
    stop : bool
        True when the target is met under every guard.
    reason : str
        ``"target met"``, or why not: ``"too few blocks"``, ``"too few
        effective samples"``, ``"above target"``, ``"target not yet confirmed"``
        (met at the last segment end but not at the ``confirm - 1`` before).
    mean, error, rel_error : float
        The window's mean, its standard error (:func:`tau_errors`) and
        ``error / |mean|`` (what to report when stopping).
    n, n_blocks : int
        Samples in the window and blocks of 6 tau_int it holds.
    n_eff, tau_int : float
        Effective samples and integrated autocorrelation time (samples).
    history : tuple of float
        Relative errors at the segment ends checked, oldest first (the last is ``rel_error``).
    target : float
        The target relative standard error.
    """

    stop: bool
    reason: str
    mean: float
    error: float
    rel_error: float
    n: int
    n_blocks: int
    n_eff: float
    tau_int: float
    history: tuple
    target: float


def _rel_error(be: TauErrors) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return be.error / np.abs(be.mean)


def stopping_rule(x: np.ndarray, segment_ends: np.ndarray, target: float, min_blocks: int = MIN_BLOCKS,
                  min_eff: float = MIN_EFF, confirm: int = CONFIRM) -> StopDecision:
    """Stop when the relative standard error of the mean is below ``target``, honestly.

    Checking an error estimate after every segment and stopping the first
    time it is below the target selects the segment ends where the estimate
    happens to be low: the reported error is then too small, and with few
    blocks (a noisy estimate) much too small. Three guards: the window must
    hold at least ``min_eff`` effective samples and ``min_blocks`` blocks of
    6 tau_int (the error estimate is then precise to about 15 %), and the
    target must be met at each of the last ``confirm`` segment ends (each
    re-estimated on the series up to that end), not only at the last. The
    error is :func:`tau_errors`'.

    Parameters
    ----------
    x : numpy.ndarray
        The steady window so far, shape ``(n,)``, finite (segments appended
        at the end).
    segment_ends : array_like of int
        Sample counts of the window at the end of each segment so far,
        increasing; the last is ``len(x)`` (it is added if missing).
    target : float
        Target relative standard error, e.g. 0.05.
    min_blocks, min_eff, confirm : int, float, int
        The guards. ``min_blocks=2, min_eff=0, confirm=1`` is the naive rule.

    Returns
    -------
    StopDecision
        With the estimate at the last segment end.
    """
    x = np.asarray(x, dtype=float)
    ends = [int(e) for e in np.asarray(segment_ends, dtype=int).ravel() if 0 < e < x.size] + [x.size]
    checked = ends[-max(1, confirm):]
    rel = [float(_rel_error(tau_errors(x[:e]))) for e in checked]
    be = tau_errors(x)
    mean, err = float(be.mean), float(be.error)
    nb, neff = int(be.n_blocks), float(be.n_eff)
    if nb < max(2, min_blocks):
        reason = "too few blocks"
    elif neff < min_eff:
        reason = "too few effective samples"
    elif not rel[-1] <= target:
        reason = "above target"
    elif len(rel) < confirm or not all(r <= target for r in rel):
        reason = "target not yet confirmed"
    else:
        reason = "target met"
    return StopDecision(reason == "target met", reason, mean, err, rel[-1], int(x.size), nb, neff,
                        float(be.tau), tuple(rel), float(target))
