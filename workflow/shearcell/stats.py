"""Statistics: block-averaged errors, steady-state detection, spikes, replica tests.

Methods (documented in docs/statistics.md):

* **Standard error of a time mean** — the series is cut into blocks of length
  ``b = ceil(6 tau_int)`` samples, tau_int the integrated autocorrelation time
  (Sokal's automatic window: the normalised autocorrelation summed up to the
  first lag M >= 5 tau_int), and the error is the standard deviation of the
  block means over sqrt(number of blocks). Blocks of 6 tau_int are long enough
  for their means to be nearly independent: on AR(1) series with tau_int up
  to 10 samples and 2000 samples, the error matches the true scatter of the
  mean within 5 % (shorter blocks, 2 tau_int, underestimate it by 20 %). The
  effective number of independent samples is ``n / (2 tau_int)``.
* **Slow-mode guard** — Sokal's window sums the autocorrelation over about
  5 tau_int and misses a slow mode of small amplitude and long memory (the
  torque of a dense flow). The blocking analysis of Flyvbjerg & Petersen
  (1989) sees it: the error estimated from longer blocks keeps growing. The
  guard cuts the series again into the longest doubling of the block that
  still gives 8 blocks; where that error exceeds the short blocks' by more
  than an honest estimate with k - 1 degrees of freedom does in 97.5 % of
  series (``sqrt(chi2.ppf(0.975, k - 1) / (k - 1))``), the error is the long
  blocks' and the column is marked slow.
* **Steady-state start** — MSER-5 (White 1997; Franklin & White 2008): on
  means of 5 consecutive samples, the truncation point d that minimises
  ``sum_{i>=d} (x_i - mean_d)^2 / (n - d)^2``, searched over the first half
  of the series.
* **Spikes** — samples more than ``k`` robust standard deviations above the
  median, the robust standard deviation being 1.4826 x the median absolute
  deviation; default k = 6.
* **Do two settings differ?** — a permutation test on their replicas
  (independent seeds): under the null hypothesis that the setting makes no
  difference the replicas of both are exchangeable, so the p-value is the
  share of relabellings (all of them where there are few, else a fixed
  random sample) whose statistic reaches the observed one. Replicas that
  share a simulation (two analyses of one run) are relabelled within each
  pair only. It needs no assumption on the distribution or on the
  correlation between bins, and it is exact for a handful of seeds, where a
  2-sigma rule with 4 degrees of freedom would flag about 1 in 9 null cells.
* **Many tests at once** — Benjamini-Hochberg q-values over a table's
  p-values: flagging q < 0.05 bounds the expected share of false alarms among
  the flagged cells, where p < 0.05 expects 1 in 20 of the null cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

#: MAD -> standard deviation for a normal distribution, 1 / Phi^-1(3/4) (what
#: ``scipy.stats.median_abs_deviation(scale="normal")`` divides by; kept for callers that scale a MAD).
MAD_TO_SIGMA = 1.482602218505602
#: Default spike threshold in robust standard deviations.
SPIKE_SIGMAS = 6.0

# scipy is imported inside the functions that use it: this module is on every script's import path
# (config -> steady -> stats), and scipy.stats and scipy.signal would add 0.8 s to the start of each,
# most of which (render, simulate, plot) never call them


def t_quantile(p: float, df: float) -> float:
    """Student's t quantile ``t.ppf(p, df)`` (:data:`scipy.stats.t`)."""
    import scipy.stats

    return float(scipy.stats.t.ppf(p, df))


def chi2_quantile(p: float, df: float | np.ndarray) -> float | np.ndarray:
    """The chi-squared quantile ``chi2.ppf(p, df)`` (:data:`scipy.stats.chi2`)."""
    import scipy.stats

    return scipy.stats.chi2.ppf(p, df)


def detrend(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """``x`` less its least-squares straight line along ``axis`` (:func:`scipy.signal.detrend`)."""
    import scipy.signal

    return scipy.signal.detrend(x, axis=axis)


def autocorrelation_times(x: np.ndarray, window: float = 5.0) -> np.ndarray:
    """Integrated autocorrelation time of every column of ``x``, in samples (>= 0.5), vectorised.

    ``tau_int = 1/2 + sum_{k=1}^{M} rho_k`` with Sokal's window: the smallest
    M with ``M >= window * tau_int``. 0.5 for uncorrelated, constant or too
    short (< 4 samples) series. Each column is reduced as a series of its own
    (one row per column: the same sums in the same order whatever the other
    columns), so a column's tau_int does not depend on what it is computed with.

    Parameters
    ----------
    x : numpy.ndarray
        Shape ``(n,)`` or ``(n, m)``, time along axis 0, finite.
    window : float
        Sokal's window: the sum runs to the first lag M >= window * tau_int.

    Returns
    -------
    numpy.ndarray
        tau_int in samples, shape ``x.shape[1:]``.
    """
    a = np.asarray(x, dtype=float)
    rows = np.ascontiguousarray(a.reshape(a.shape[0], -1).T)
    m, n = rows.shape
    if n < 4:
        return np.full(a.shape[1:], 0.5)
    y = rows - rows.mean(axis=1)[:, None]
    var = np.einsum("ij,ij->i", y, y) / n
    f = np.fft.rfft(y, 2 * n, axis=1)
    acf = np.fft.irfft(f * np.conj(f), axis=1)[:, :n]
    with np.errstate(invalid="ignore", divide="ignore"):
        acf = acf / (n * var)[:, None]
    tau = 0.5 + np.cumsum(acf[:, 1:], axis=1)
    hit = np.arange(1, n) >= window * tau
    first = np.argmax(hit, axis=1)
    out = np.where(hit.any(axis=1), tau[np.arange(m), first], tau[:, -1])
    out = np.where(var > 0, np.maximum(0.5, out), 0.5)
    return out.reshape(a.shape[1:])


def autocorrelation_time(x: np.ndarray, window: float = 5.0) -> float:
    """Integrated autocorrelation time of a 1D series, in samples (>= 0.5): :func:`autocorrelation_times`."""
    return float(autocorrelation_times(np.asarray(x, dtype=float).ravel(), window))


#: Block length in units of the integrated autocorrelation time.
BLOCK_TAUS = 6.0
#: Slow-mode guard: the fewest long blocks it cuts, and its one-sided level.
SLOW_MIN_BLOCKS = 8
SLOW_LEVEL = 0.975


@dataclass(frozen=True)
class MeanError:
    """A time mean with its standard error.

    Attributes
    ----------
    mean, error : numpy.ndarray
        Mean over the samples and its standard error (same shape as one sample).
    n_eff : numpy.ndarray
        Effective number of independent samples.
    block : numpy.ndarray
        Block length used, in samples.
    slow : numpy.ndarray or None
        Where the slow-mode guard fired (:func:`long_blocks`): the error is
        the long blocks'; None where no guard was run.
    """

    mean: np.ndarray
    error: np.ndarray
    n_eff: np.ndarray
    block: np.ndarray
    slow: np.ndarray | None = None


def long_blocks(flat: np.ndarray, block: np.ndarray, error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The slow-mode guard: each column's error, raised to its long blocks' where those show a slow mode.

    The long block is the largest ``block * 2^j`` (j >= 1) that still cuts
    :data:`SLOW_MIN_BLOCKS` blocks from the column. With ``k`` of them and the
    scatter of their means ``e_L = sd / sqrt(k)``, the column is slow where
    ``e_L > sqrt(chi2.ppf(SLOW_LEVEL, k - 1) / (k - 1)) * error``: an honest
    ``error`` is exceeded so far in 2.5 % of series (a little more, since
    the short blocks' error is itself low by 7-9 % and noisy).

    Parameters
    ----------
    flat : numpy.ndarray
        Shape ``(n, m)``, time along axis 0.
    block, error : numpy.ndarray
        Shape ``(m,)``: each column's short block (samples) and its error
        (NaN where it has none: left as it is).

    Returns
    -------
    tuple of numpy.ndarray
        The guarded errors and the slow mask, shape ``(m,)``.
    """
    n = flat.shape[0]
    out, slow = np.array(error, float), np.zeros(flat.shape[1], bool)
    b = np.maximum(1, np.asarray(block, int))
    doublings = np.floor(np.log2(np.maximum(n // (SLOW_MIN_BLOCKS * b), 1))).astype(int)
    size = b * 2**doublings
    for L in np.unique(size[(doublings >= 1) & np.isfinite(out)]):
        cols = np.flatnonzero((size == L) & (doublings >= 1) & np.isfinite(out))
        k = n // L
        means = np.ascontiguousarray(flat[: k * L, cols].T).reshape(cols.size, k, L).mean(axis=2)
        e_long = means.std(axis=1, ddof=1) / np.sqrt(k)
        hit = e_long > np.sqrt(chi2_quantile(SLOW_LEVEL, k - 1) / (k - 1)) * out[cols]
        out[cols[hit]], slow[cols[hit]] = e_long[hit], True
    return out, slow


def block_mean(samples: np.ndarray) -> MeanError:
    """Mean and standard error of each column of ``samples`` (time along axis 0), vectorised.

    Blocks of ``ceil(6 tau_int)`` samples (:func:`autocorrelation_times`),
    the scatter of the block means over sqrt(number of blocks), raised by the
    slow-mode guard (:func:`long_blocks`) where longer blocks show a slow
    mode; the effective samples ``min(n, n / (2 tau_int))``, scaled down by
    the guard's (short/long error)^2 where it fired. A column with a
    non-finite sample gets no error (NaN), no effective samples and blocks of 1.

    Parameters
    ----------
    samples : numpy.ndarray
        Shape ``(n_times,)`` or ``(n_times, n_series)``.

    Returns
    -------
    MeanError
        Arrays of shape ``samples.shape[1:]``. With fewer than two blocks the
        error is NaN (not enough data to tell).
    """
    a = np.asarray(samples, dtype=float)
    flat = a.reshape(a.shape[0], -1)
    n = flat.shape[0]
    mean = flat.mean(axis=0)
    err = np.full(flat.shape[1], np.nan)
    neff = np.zeros(flat.shape[1])
    blocks = np.ones(flat.shape[1], dtype=int)
    finite = np.flatnonzero(np.isfinite(flat).all(axis=0))
    if finite.size:
        tau = autocorrelation_times(flat[:, finite])
        b = np.maximum(1, np.ceil(BLOCK_TAUS * tau)).astype(int)
        neff[finite] = np.minimum(n, n / (2 * tau))
        blocks[finite] = b
        nb = n // b
        for size in np.unique(b[nb >= 2]):
            cols = finite[(b == size) & (nb >= 2)]
            k = n // size
            # one row of blocks per column, each block mean and their scatter summed as the column's own series
            means = np.ascontiguousarray(flat[: k * size, cols].T).reshape(cols.size, k, size).mean(axis=2)
            err[cols] = means.std(axis=1, ddof=1) / np.sqrt(k)
    slow = np.zeros(flat.shape[1], bool)
    if finite.size:
        guarded, slow[finite] = long_blocks(flat[:, finite], blocks[finite], err[finite])
        with np.errstate(invalid="ignore", divide="ignore"):
            neff[finite] = np.where(slow[finite], neff[finite] * (err[finite] / guarded) ** 2, neff[finite])
        err[finite] = guarded
    shape = a.shape[1:]
    return MeanError(mean.reshape(shape), err.reshape(shape), neff.reshape(shape), blocks.reshape(shape),
                     slow.reshape(shape))


def mser_start(x: np.ndarray, batch: int = 1) -> int:
    """Index where the steady part of a series starts (MSER over the first half).

    With ``batch > 1`` the rule is applied to means of ``batch`` consecutive
    samples (MSER-5 for batch = 5), which tames single spikes; the returned
    index is in samples of ``x``.
    """
    x = np.asarray(x, dtype=float)
    if batch > 1:
        nb = x.size // batch
        return batch * mser_start(x[: nb * batch].reshape(nb, batch).mean(axis=1))
    n = x.size
    if n < 4:
        return 0
    tail = x[::-1]
    k = np.arange(1, n + 1)
    mean = np.cumsum(tail) / k
    sq = np.cumsum(tail**2) / k
    var_sum = (sq - mean**2) * k  # sum of squared deviations of the last k samples
    d = np.arange(n)  # truncation points; last k = n - d samples kept
    kept = n - d
    score = var_sum[kept - 1] / kept.astype(float) ** 2
    half = n // 2
    return int(np.argmin(score[: half + 1]))


def robust_sigma(x: np.ndarray) -> float:
    """Robust standard deviation: the median absolute deviation scaled to a normal's sigma (NaN ignored)."""
    # scale=1 times the constant, not scale="normal" (which divides by Phi^-1(3/4)): the two differ
    # in the last bit, and the spike tables of earlier versions are reproduced to the digit
    import scipy.stats

    mad = scipy.stats.median_abs_deviation(np.asarray(x, float), scale=1.0, nan_policy="omit")
    return float(mad * MAD_TO_SIGMA)


def spikes(x: np.ndarray, k: float = SPIKE_SIGMAS) -> np.ndarray:
    """Boolean mask of samples more than k robust standard deviations above the median."""
    x = np.asarray(x, dtype=float)
    med = np.nanmedian(x)
    mad = robust_sigma(x)
    if not np.isfinite(mad) or mad == 0:
        return np.zeros(x.shape, dtype=bool)
    return (x - med) > k * mad


def replica_mean(means: np.ndarray, errors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Average of independent replicas (axis 0), its propagated error and the replicas' own scatter.

    Parameters
    ----------
    means, errors : numpy.ndarray
        Each replica's time mean and standard error, replicas along axis 0.

    Returns
    -------
    tuple of numpy.ndarray
        ``(mean, sqrt(sum err^2) / n, std(means, ddof=1) / sqrt(n))``; the last
        is NaN for one replica. The first error comes from each run's block
        averages, the second from the spread between the runs: they agree when
        the block averages are honest.
    """
    m, e = np.asarray(means, float), np.asarray(errors, float)
    n = m.shape[0]
    scatter = m.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(m.shape[1:], np.nan)
    return m.mean(axis=0), np.sqrt(np.sum(e**2, axis=0)) / n, scatter


#: Relabellings a permutation test draws when there are more than this many in all.
PERMUTATIONS = 9999


def permutation_pvalue(a: np.ndarray, b: np.ndarray, statistic: Callable[[np.ndarray, np.ndarray], np.ndarray],
                       paired: bool = False, n_max: int = PERMUTATIONS, seed: int = 0) -> float:
    """p-value of a permutation test that two sets of replicas come from one distribution.

    A wrapper of :func:`scipy.stats.permutation_test` (``alternative="greater"``)
    that permutes replica indices, so that a replica may be a whole profile
    and the statistic sees the two groups' means.

    Parameters
    ----------
    a, b : numpy.ndarray
        The replicas of the two settings along axis 0 (scalars or profiles
        ``(n, n_bins)``); with ``paired``, replica k of ``a`` and of ``b`` come
        from the same simulation and the two must be equally many.
    statistic : callable
        ``statistic(mean_a, mean_b)`` of the two groups' means, vectorised
        along axis 0 (one row per relabelling); larger is more extreme, e.g.
        ``abs(mean_a / mean_b - 1)``.
    paired : bool
        Relabel within each pair only (``2**n`` labellings, scipy's
        ``permutation_type="samples"``) instead of across the pooled replicas
        (``comb(n_a + n_b, n_a)``, ``"independent"``).
    n_max : int
        Enumerate every labelling where there are at most this many, else
        draw this many at random (with ``seed``, so the answer is reproducible).

    Returns
    -------
    float
        Share of labellings whose statistic reaches the observed one, the
        observed labelling counted: ``k / N`` enumerated, ``(k + 1) / (N + 1)``
        drawn. The smallest possible value is ``1 / N`` (2 / N for a symmetric
        statistic), so 5 seeds against 5 can reach 0.008, 5 paired seeds only
        0.0625.
    """
    import scipy.stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    if paired and a.shape != b.shape:
        raise ValueError(f"paired replicas must match: {a.shape} against {b.shape}")
    pool = np.concatenate([a, b])

    def means(ia: np.ndarray, ib: np.ndarray, axis: int = -1) -> np.ndarray:
        # scipy hands over index arrays (relabellings x replicas); replicas are rows of the pool
        return statistic(pool[ia].mean(axis=ia.ndim - 1), pool[ib].mean(axis=ib.ndim - 1))

    labels = (np.arange(len(a)), np.arange(len(a), len(pool)))
    res = scipy.stats.permutation_test(labels, means, permutation_type="samples" if paired else "independent",
                                       vectorized=True, n_resamples=n_max, alternative="greater",
                                       random_state=np.random.default_rng(seed))
    return float(res.pvalue)


def fdr_qvalues(p: np.ndarray) -> np.ndarray:
    """Benjamini-Hochberg q-values of a family of p-values (NaN stays NaN and is not counted).

    ``q_(i) = min_{j >= i} p_(j) m / j`` over the m finite p-values sorted
    ascending (capped at 1; :func:`scipy.stats.false_discovery_control`,
    method ``bh``). Flagging every test with q < 0.05 keeps the expected
    share of false alarms among the flagged ones below 5 % (Benjamini &
    Hochberg 1995; for independent or positively dependent tests), where
    flagging p < 0.05 expects 5 % of all the null tests.

    Parameters
    ----------
    p : numpy.ndarray
        p-values, any shape.

    Returns
    -------
    numpy.ndarray
        q-values, same shape.
    """
    p = np.asarray(p, float)
    q = np.full(p.shape, np.nan)
    finite = np.isfinite(p)
    # scipy has no NaN policy here: the missing tests are left out of the family, not counted as tests
    if finite.any():
        import scipy.stats

        q[finite] = scipy.stats.false_discovery_control(p[finite], method="bh")
    return q
