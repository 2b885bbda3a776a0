"""Statistics on constructed series with known answers."""

import numpy as np
from numpy.testing import assert_allclose

from shearcell import stats


def _ar1(phi, n, replicas, seed=0):
    rng = np.random.default_rng(seed)
    e = rng.normal(size=(n + 200, replicas))
    x = np.empty_like(e)
    x[0] = e[0]
    for i in range(1, len(e)):
        x[i] = phi * x[i - 1] + e[i]
    return x[200:]


def test_autocorrelation_time_of_ar1():
    phi = 0.8
    x = _ar1(phi, 20000, 1)[:, 0]
    assert_allclose(stats.autocorrelation_time(x), (1 + phi) / (2 * (1 - phi)), rtol=0.15)
    assert stats.autocorrelation_time(np.ones(50)) == 0.5


def test_block_error_matches_the_true_scatter_of_the_mean():
    """AR(1), phi = 0.8: var(mean) = var(x) 2 tau / n with tau = 4.5 samples."""
    phi, n = 0.8, 2000
    x = _ar1(phi, n, 300)
    est = stats.block_mean(x)
    true = np.sqrt(1 / (1 - phi**2) * (1 + phi) / (1 - phi) / n)
    assert_allclose(np.sqrt(np.nanmean(est.error**2)), true, rtol=0.1)
    assert_allclose(x.mean(axis=0).std(), true, rtol=0.15)  # the replicas agree with theory
    assert_allclose(np.median(est.n_eff), n / (2 * 4.5), rtol=0.2)
    assert 20 <= np.median(est.block) <= 35  # 6 tau_int


def test_too_short_series_has_no_error():
    est = stats.block_mean(np.array([1.0, 2.0, 3.0]))
    assert np.isnan(est.error)


def test_mser_finds_a_known_step():
    rng = np.random.default_rng(3)
    x = np.concatenate([5 + 0.3 * rng.normal(size=60), 2 + 0.3 * rng.normal(size=240)])
    start = stats.mser_start(x)
    assert 58 <= start <= 62
    assert stats.mser_start(0.3 * rng.normal(size=200)) < 20  # stationary: (almost) nothing cut


def test_planted_spike_is_found_and_only_it():
    rng = np.random.default_rng(4)
    x = 1 + 0.1 * rng.normal(size=500)
    x[123] = 5.0
    mask = stats.spikes(x)
    assert mask[123] and mask.sum() == 1
    assert not stats.spikes(np.ones(10)).any()


def test_replica_mean_propagates_errors_and_measures_the_scatter():
    from shearcell.stats import replica_mean

    m, e, sc = replica_mean(np.array([1.0, 3.0]), np.array([0.3, 0.4]))
    assert_allclose([m, e, sc], [2.0, 0.25, 1.0])  # sqrt(0.09 + 0.16) / 2; std 1.414 / sqrt 2
    # per bin: replicas along axis 0
    m, e, sc = replica_mean(np.array([[1.0, 2.0], [1.0, 4.0]]), np.full((2, 2), 0.2))
    assert_allclose(m, [1.0, 3.0]) and assert_allclose(sc, [0.0, 1.0])
    assert_allclose(e, [0.2 / np.sqrt(2)] * 2)
    _, _, one = replica_mean(np.array([5.0]), np.array([0.1]))
    assert np.isnan(one)
    # many honest replicas: the propagated error and the scatter agree
    rng = np.random.default_rng(4)
    m, e, sc = replica_mean(rng.normal(10.0, 0.5, 400), np.full(400, 0.5))
    assert_allclose(sc, e, rtol=0.1)
