"""Steady state and stopping (shearcell.steady) on synthetic series with known answers.

The rates asserted here are the numbers in docs/statistics.md, "Steady state
and stopping"; ``python tests/test_steady.py`` prints them (fixed seeds, 1000
replicas each). Tolerances are about 3 binomial standard deviations.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.signal import lfilter

from shearcell import columns, load_run, stats, steady
from shearcell.analysis import analyse

from conftest import TINY_ANALYSIS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from stopping_coverage import stopping_rule_batch  # noqa: E402

#: tau_int of sigma_T in the default study's alpha = 0.77 run (steady rows of timeseries.csv, main f28c063), snapshots.
TAU_SIGMA_T = 0.73
#: Its relative standard deviation per snapshot (4.98 Pa on a mean of 7.12 Pa).
REL_SD_SIGMA_T = 0.70
#: The issue's alpha = 0.77 seed-mean relaxation fitted as a + b exp(-t / T), per-second means 16.8 ... 7.2 Pa.
RELAX = (6.03, 13.07, 2.34)  # Pa, Pa, s
DT = 0.05  # s between snapshots
REPLICAS = 1000


def ar1(tau, n, replicas, seed):
    """Stationary AR(1) with unit variance and integrated autocorrelation time tau (samples)."""
    phi = (2 * tau - 1) / (2 * tau + 1)
    e = np.random.default_rng(seed).normal(size=(n + 300, replicas)) * np.sqrt(1 - phi**2)
    return lfilter([1.0], [1.0, -phi], e, axis=0)[300:]


def relaxing(t_end, seed, replicas=REPLICAS):
    """sigma_T of alpha = 0.77 relaxing from t = 0: the fitted exponential times (1 + 0.7 AR(1) noise)."""
    t = np.arange(int(round(t_end / DT)) + 1) * DT
    a, b, T = RELAX
    return (a + b * np.exp(-t / T))[:, None] * (1 + REL_SD_SIGMA_T * ar1(TAU_SIGMA_T, t.size, replicas, seed))


def false_alarm_rate(tau, n, seed):
    return float(np.mean(~(np.abs(steady.drift_z(ar1(tau, n, REPLICAS, seed))) <= steady.DRIFT_Z)))


def power(t0, t1, seed=5):
    x = relaxing(t1, seed)[int(round(t0 / DT)):]
    return float(np.mean(~(np.abs(steady.drift_z(x)) <= steady.DRIFT_Z)))


def after_mser(seed=6):
    """A 10 s run cut by MSER-5 on sigma_T (first snapshot skipped), then the drift test: flagged share, bias."""
    x = relaxing(10.0, seed)
    flagged, bias = [], []
    for k in range(x.shape[1]):
        start = 1 + stats.mser_start(x[1:, k], batch=5)
        flagged.append(not steady.drift_test(x[start:, k]).passed)
        bias.append(x[start:, k].mean() / RELAX[0] - 1)
    flagged, bias = np.array(flagged), np.array(bias)
    return float(flagged.mean()), float(np.mean(bias[~flagged])), float(np.mean(bias[flagged]))


#: Coverage study: relative sd 0.5 per sample, target 5 % (n_eff about 100 at the stop), segments of 20 samples.
COVERAGE_TAUS = (0.73, 2.0, 5.0)
NAIVE = dict(min_blocks=2, min_eff=0, confirm=1)


def coverage(tau, rule, seed=None):
    mu, sd, target, seg = 10.0, 0.5, 0.05, 20
    n_max = int(np.ceil(3 * (sd / target) ** 2 * 2 * tau / seg)) * seg
    x = mu * (1 + sd * ar1(tau, n_max, REPLICAS, int(100 * tau) if seed is None else seed))
    n, mean, err = stopping_rule_batch(x, seg, target, **rule)
    d = np.abs(mean - mu)
    return np.mean(d <= err), np.mean(d <= 2 * err), np.mean(n == n_max), np.median(n) / (2 * tau * 100)


# ---------------------------------------------------------------- estimators
def _block_mean_by_definition(c):
    """One column the plain way: rho_k summed lag by lag to Sokal's window, blocks of ceil(6 tau_int)."""
    n, y = c.size, c - c.mean()
    var, tau, k = np.dot(y, y) / n, 0.5, 0
    while var > 0 and k < n - 1 and not (k >= 5 * tau and k > 0):
        k += 1
        tau += np.dot(y[:-k], y[k:]) / (n * var)
    tau = max(0.5, tau) if var > 0 else 0.5
    b = max(1, int(np.ceil(6 * tau)))
    nb = n // b
    err = c[: nb * b].reshape(nb, b).mean(axis=1).std(ddof=1) / np.sqrt(nb) if nb >= 2 else np.nan
    return tau, err, min(n, n / (2 * tau)), b


def test_vectorised_estimators_match_their_definition_column_by_column():
    x = ar1(2.0, 300, 40, 1)
    x[:, 0] = 1.0  # constant column
    ref = [_block_mean_by_definition(c) for c in x.T]
    be = stats.block_mean(x)
    assert_allclose(be.error[1:], [r[1] for r in ref[1:]], rtol=1e-10)
    assert_allclose(be.n_eff, [r[2] for r in ref], rtol=1e-12)
    assert (be.block == [r[3] for r in ref]).all()
    assert_allclose(steady.autocorrelation_times(x), [r[0] for r in ref], rtol=1e-12)
    assert steady.autocorrelation_times(np.ones(3)) == 0.5
    # each column's tau_int and block error are its own series': the same alone as among others, to the last bit
    alone = [stats.block_mean(c) for c in x.T]
    for name in ("error", "n_eff", "block"):
        assert_array_equal(getattr(be, name), [getattr(a, name) for a in alone])
    assert_array_equal(steady.autocorrelation_times(x), [stats.autocorrelation_time(c) for c in x.T])


def test_tau_errors_cover_at_fixed_length_where_block_means_under_cover():
    """tau_int = 5, n = 1000 (n_eff 100), 2000 replicas: 68.3 % expected."""
    x = ar1(5.0, 1000, 2000, 7)
    te, be = steady.tau_errors(x), stats.block_mean(x)
    d = np.abs(x.mean(axis=0))
    assert 0.65 <= np.mean(d <= te.error) <= 0.715
    assert 0.93 <= np.mean(d <= 2 * te.error) <= 0.97
    assert np.mean(d <= be.error) < np.mean(d <= te.error)  # 6 tau blocks: 7-9 % low on AR(1)
    assert_allclose(np.sqrt(np.mean(te.error**2)), x.mean(axis=0).std(), rtol=0.06)
    assert np.isnan(steady.tau_errors(np.arange(10.0)).error)  # too short for the corrections


# ---------------------------------------------------------------- steady start
def test_steady_start_is_the_latest_and_names_its_observable():
    rng = np.random.default_rng(3)
    n = 300
    sd = 2 + 0.3 * rng.normal(size=n)
    sd[:30] += 3
    ke = 1 + 0.1 * rng.normal(size=n)
    ke[:90] += 1
    torque = np.r_[np.nan, 5 + rng.normal(size=n - 1)]
    s = steady.steady_start({"sigma_D": sd, "kinetic_energy": ke, "torque_inner": torque}, skip=0)
    assert s.observable == "kinetic_energy" and 85 <= s.index <= 95
    assert 25 <= s.starts["sigma_D"] <= 45  # MSER-5 finds the step at 30 at 40
    assert s.skipped == ("torque_inner",)
    s1 = steady.steady_start({"sigma_D": sd, "torque_inner": torque}, skip=1)
    assert s1.skipped == () and s1.index == max(s1.starts.values()) and s1.index >= 1
    with pytest.raises(ValueError):
        steady.steady_start({"a": sd, "b": ke[:10]})
    with pytest.raises(ValueError):
        steady.steady_start({})


# ---------------------------------------------------------------- drift test
def test_drift_test_reports_its_numbers():
    x = np.linspace(2, 1, 300) + 0.3 * np.random.default_rng(0).normal(size=300)
    d = steady.drift_test(x)
    assert not d.passed and d.z > 10 and d.n_first == d.n_last == 100
    assert d.tau_int < 1  # the trend is not taken for correlation
    assert_allclose(d.mean_first, 1.83, atol=0.05)
    assert_allclose(d.z, (d.mean_first - d.mean_last) / np.hypot(d.err_first, d.err_last))
    assert_allclose(d.z, steady.drift_z(x))
    assert not steady.drift_test(np.ones(50)).passed  # constant: NaN, cannot pass
    assert not steady.drift_test(np.arange(8.0)).passed  # too short


@pytest.mark.parametrize("tau, n, seed", [(TAU_SIGMA_T, 40, 11), (TAU_SIGMA_T, 180, 12), (2.0, 180, 13),
                                          (5.0, 400, 16)])
def test_drift_false_alarm_rate_on_stationary_ar1_is_nominal(tau, n, seed):
    """|z| > 2 under a standard normal: 4.6 %; 1000 replicas, 3 sigma = 2.0 % (measured 6.2, 4.5, 5.7, 4.3 %)."""
    assert 0.025 <= false_alarm_rate(tau, n, seed) <= 0.075


def test_drift_false_alarms_rise_on_windows_short_against_tau():
    """n = 36 tau_int: 14.9 % (the documented limit: windows of at least 80 tau_int)."""
    assert 0.08 <= false_alarm_rate(5.0, 180, 14) <= 0.2


def test_drift_power_on_the_alpha077_relaxation():
    """A window kept from 1 s of a 10 s run is flagged in most replicas, one from 4 s rarely (the drift is small)."""
    assert power(1.0, 10.0) >= 0.8  # measured 0.857
    assert power(0.3, 6.0) >= 0.72  # 0.777
    assert power(4.0, 10.0) <= 0.22  # 0.167: from 4 s on the drift is small against the noise
    flagged, bias_passed, bias_flagged = after_mser()
    assert 0.14 <= flagged <= 0.215  # 0.176
    assert bias_flagged > bias_passed > 0  # flagged windows are the more biased ones; passing ones still are


def trend_false_alarm_rate(tau, n, seed):
    x, t = ar1(tau, n, REPLICAS, seed), DT * np.arange(n)
    return float(np.mean([not abs(steady.trend(t, x[:, k]).z) <= steady.DRIFT_Z for k in range(REPLICAS)]))


@pytest.mark.parametrize("tau, n, seed, low, high", [
    (TAU_SIGMA_T, 40, 21, 0.025, 0.075), (2.0, 180, 22, 0.025, 0.075), (5.0, 400, 23, 0.025, 0.075),
    (5.0, 40, 24, 0.10, 0.19), (20.0, 100, 25, 0.15, 0.24)])
def test_trend_false_alarm_rate_on_stationary_ar1(tau, n, seed, low, high):
    """Nominal (4.6 %) on windows of 80 tau_int and more; a slow mode as long as the window reads as a change.

    Measured 5.0, 4.4, 6.3 %; 12.4 % at n = 8 tau_int, 17.9 % at n = 5 tau_int (docs/statistics.md).
    """
    assert low <= trend_false_alarm_rate(tau, n, seed) <= high


def test_trend_reports_rate_error_and_z():
    t = DT * np.arange(100)
    noise = 0.01 * np.random.default_rng(8).normal(size=t.size)
    tr = steady.trend(t, 1.0 - 0.02 * t + noise)
    assert_allclose(tr.rate, (noise[-1] - noise[0]) / (t[-1] - t[0]) - 0.02)
    assert_allclose(tr.error, np.sqrt(2) * 0.01 / (t[-1] - t[0]), rtol=0.2)
    assert tr.z == -tr.rate / tr.error > 2  # falling: positive, as drift_test's first-minus-last
    assert np.isnan(steady.trend(t[:steady.TREND_MIN - 1], t[:steady.TREND_MIN - 1]).z)  # too short
    assert steady.trend(t, np.full(t.size, 3.0)).z == 0.0


# ---------------------------------------------------------------- stopping rule
def test_stopping_rule_decides_with_its_numbers():
    x = 10 * (1 + 0.5 * ar1(0.73, 400, 1, 2)[:, 0])
    early = steady.stopping_rule(x[:60], [20, 40, 60], 0.05)
    assert not early.stop and early.reason == "too few blocks" and early.n == 60 and early.n_eff < steady.MIN_EFF
    late = steady.stopping_rule(x, np.arange(20, 401, 20), 0.05)
    assert late.stop and late.reason == "target met" and late.rel_error <= 0.05 and len(late.history) == 2
    assert late.n_eff >= steady.MIN_EFF and late.n_blocks >= steady.MIN_BLOCKS
    assert not steady.stopping_rule(x, np.arange(20, 401, 20), 0.01).stop


def test_stopping_rule_agrees_with_its_batch_form():
    x = 10 * (1 + 0.5 * ar1(2.0, 1200, 8, 9))
    n, mean, err = stopping_rule_batch(x, 20, 0.05)
    for k in range(x.shape[1]):
        ends = np.arange(20, n[k] + 1, 20)
        first = next(e for e in ends if steady.stopping_rule(x[:e, k], ends[ends <= e], 0.05).stop)
        assert first == n[k]
        d = steady.stopping_rule(x[: n[k], k], ends, 0.05)
        assert_allclose([d.mean, d.error], [mean[k], err[k]])


def test_honest_stopping_covers_and_the_naive_rule_under_covers():
    """68.3 % and 95.4 % nominal; 3000 replicas pooled over tau_int = 0.73, 2, 5 (3 sigma: 2.6 %, 1.2 %)."""
    honest = np.array([coverage(t, {}) for t in COVERAGE_TAUS])
    naive = np.array([coverage(t, NAIVE) for t in COVERAGE_TAUS])
    assert (honest[:, 2] == 0).all()  # every replica stopped inside the budget
    assert 0.655 <= honest[:, 0].mean() <= 0.71  # measured 0.668
    assert 0.925 <= honest[:, 1].mean() <= 0.97  # 0.938
    assert (np.abs(honest[:, 0] - 0.683) <= 0.045).all()  # each tau on its own (1000 replicas)
    assert naive[:, 0].mean() <= honest[:, 0].mean() - 0.01  # 0.643
    assert naive[:, 1].mean() <= honest[:, 1].mean() - 0.008  # 0.920
    assert naive[2, 1] <= 0.925  # tau 5: 0.909


if __name__ == "__main__":
    for tau, n, seed in [(TAU_SIGMA_T, 40, 11), (TAU_SIGMA_T, 100, 15), (TAU_SIGMA_T, 180, 12), (2.0, 180, 13),
                         (5.0, 180, 14), (5.0, 400, 16)]:
        print(f"false alarms tau {tau} n {n}: {false_alarm_rate(tau, n, seed):.3f}")
    for t0, t1 in [(0.3, 6), (1, 6), (2, 6), (0.3, 10), (1, 10), (2, 10), (3, 10), (4, 10)]:
        print(f"power window {t0}-{t1} s: {power(t0, t1):.3f}")
    print("after MSER-5 (flagged, bias passed, bias flagged): %.3f %.3f %.3f" % after_mser())
    for tau, n, seed, *_ in [(TAU_SIGMA_T, 40, 21), (2.0, 180, 22), (5.0, 400, 23), (5.0, 40, 24), (20.0, 100, 25)]:
        print(f"trend false alarms tau {tau} n {n}: {trend_false_alarm_rate(tau, n, seed):.3f}")
    for name, rule in [("honest", {}), ("naive", NAIVE)]:
        for t in COVERAGE_TAUS:
            c1, c2, budget, length = coverage(t, rule)
            print(f"{name} tau {t}: 1 sigma {c1:.3f} 2 sigma {c2:.3f} at budget {budget:.3f} median n/n_expected {length:.2f}")


# ---- the run's steady-state record (summary.json["steady"]) -------------------------------
def _ar1(n: int, phi: float, rng: np.random.Generator) -> np.ndarray:
    e = rng.normal(size=n)
    x = np.empty(n)
    x[0] = e[0]
    for k in range(1, n):
        x[k] = phi * x[k - 1] + np.sqrt(1 - phi**2) * e[k]
    return x


def test_report_finds_the_drifting_observable_and_the_latest_start():
    rng = np.random.default_rng(3)
    n = 200
    t = 0.05 * np.arange(n)
    flat = {k: 10 + _ar1(n, 0.5, rng) for k in steady.OBSERVABLES}
    window = np.arange(20, n)
    # stationary: nothing drifts, and the start is the latest observable's
    rec = steady.report(t, flat, window)
    assert rec["verdict"] == "steady" and rec["drifting"] == []
    assert rec["starts"][rec["set_by"]] == rec["start"] == max(rec["starts"].values())
    assert all(abs(z) <= 2 for z in rec["drift_z"].values())
    # a kinetic energy that loses a third over the window (as alpha = 0.73's in the default study)
    falling = flat["kinetic_energy"] + 3.0 * (1 - t / t[-1])
    rec = steady.report(t, {**flat, "kinetic_energy": falling}, window)
    assert rec["drifting"] == ["kinetic_energy"] and rec["verdict"] == "drifting"
    assert rec["drift_z"]["kinetic_energy"] > 4
    # grains spinning down by 2 % over the window: tested end to end (its thirds would need 80 tau_int)
    spinning = 1e-4 * (1 - 0.02 * t / t[-1]) + 1e-7 * rng.normal(size=n)
    rec = steady.report(t, {**flat, "angular_momentum": spinning}, window)
    assert rec["drifting"] == ["angular_momentum"]
    assert_allclose(rec["drift_z"]["angular_momentum"], steady.trend(t[window], spinning[window]).z)
    # too short to test: each third at most 4 tau_int
    short = steady.report(t[:12], {k: v[:12] for k, v in flat.items()}, np.arange(1, 12))
    assert short["verdict"] == "too short" and all(z is None for z in short["drift_z"].values())
    assert set(rec) == set(columns.names(columns.STEADY))


def test_run_summary_reports_the_steady_check(tiny_run):
    _, _, summary = analyse(load_run(tiny_run, TINY_ANALYSIS))
    rec = summary["steady"]
    assert set(rec) == set(columns.names(columns.STEADY)) and rec["verdict"] in ("steady", "drifting", "too short")
    assert set(rec["drift_z"]) == set(steady.OBSERVABLES) == set(rec["starts"])
