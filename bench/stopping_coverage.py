"""The stopping rule on many replicas at once: the research tool behind its coverage numbers.

:func:`stopping_rule_batch` is :func:`shearcell.steady.stopping_rule` applied
to many synthetic replicas segment by segment, vectorised over the replicas
(the rule itself decides one run at a time). It measures how often the
error a run stops with covers the true mean (docs/statistics.md, "Stopping
rule"): ``tests/test_steady.py`` asserts those rates and holds this form to
the rule, and ``python tests/test_steady.py`` prints them. Nothing in the
pipeline uses it.
"""

from __future__ import annotations

import numpy as np

from shearcell.steady import CONFIRM, MIN_BLOCKS, MIN_EFF, _rel_error, tau_errors


def stopping_rule_batch(x: np.ndarray, segment: int, target: float, min_blocks: int = MIN_BLOCKS,
                        min_eff: float = MIN_EFF, confirm: int = CONFIRM) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`shearcell.steady.stopping_rule` applied to many replicas at once, segment by segment.

    Parameters
    ----------
    x : numpy.ndarray
        Shape ``(n_max, m)``: m replicas, each as long as the budget.
    segment : int
        Samples per segment; the rule is checked at ``segment, 2 segment, ...``.
    target, min_blocks, min_eff, confirm
        As in :func:`shearcell.steady.stopping_rule`.

    Returns
    -------
    tuple of numpy.ndarray
        ``(n_stop, mean, error)`` per replica: the sample count where the rule
        stopped (``n_max`` rounded down to whole segments where it never did:
        the budget), and the mean and error reported there.
    """
    x = np.asarray(x, dtype=float)
    n_max, m = x.shape
    ends = np.arange(segment, n_max + 1, segment)
    n_stop = np.full(m, ends[-1])
    mean, err = np.full(m, np.nan), np.full(m, np.nan)
    open_ = np.ones(m, dtype=bool)
    streak = np.zeros(m, dtype=int)
    for e in ends:
        cols = np.flatnonzero(open_)
        if cols.size == 0:
            break
        be = tau_errors(x[:e, cols])
        ok = (be.n_blocks >= max(2, min_blocks)) & (be.n_eff >= min_eff) & (_rel_error(be) <= target)
        # the confirmation re-checks the earlier ends' estimates on their own data, which are those of
        # the earlier loop steps: a streak of consecutive ends meeting the target (the guards included)
        met = _rel_error(be) <= target
        streak[cols] = np.where(met, streak[cols] + 1, 0)
        stop = ok & (streak[cols] >= confirm)
        last = e == ends[-1]
        take = cols[stop | last]
        sel = stop | last
        n_stop[take] = e
        mean[take], err[take] = be.mean[sel], be.error[sel]
        open_[take] = False
    return n_stop, mean, err
