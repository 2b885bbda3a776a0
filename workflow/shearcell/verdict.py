"""Whether a run's numbers can be quoted: one verdict per run, from its summary.json.

The process status (``ok``, ``unstable``, ``failed``, ...) says what the
pipeline did; the verdict says what the numbers are worth. It is read from the
checks the analysis already made, in this order, the first that applies
deciding:

==================  =====================================================================
``unstable``        the engine run went numerically bad: nothing was averaged
``drifting``        an observable drifts over the averaging window (``steady.drifting``)
``too short``       an observable's drift could not be tested over the averaging window
                    (``steady.drift_z`` null), or a fixed-time run has no error bar for
                    σ_T or the inner-ring torque
``budget reached``  accuracy on demand stopped at its time budget with a target unmet
``unbalanced``      the torque balance fails (``torque_balance.reasons``)
``pressure off``    under pressure control, the wall's mean pressure missed its target
``converged``       steady on every observable, targets met (or, for a fixed time, errors
                    reported) and the torque balance holds
==================  =====================================================================

Where the snapshots and the engine's profiles, paired over the same intervals,
differ beyond their error (``routes.agree`` false), a converged run's reason
says so (:func:`routes_note`): the reported numbers are the profiles', and a
small bias of the snapshot instants (docs/statistics-results.md) grows in z
with the run's length, so it is a note, not a verdict.

This module imports nothing from the package, so that the analysis, the run
reader and the study tables can all use it. The stop reasons a verdict reads
(``accuracy.stopped_because``) are defined here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

#: What ended a run (summary.json ``accuracy.stopped_because``).
TARGETS_MET, MAX_TIME, FIXED_TIME, UNSTABLE = "targets met", "max_time", "fixed time", "unstable"
STOPPED_BECAUSE = (TARGETS_MET, MAX_TIME, FIXED_TIME, UNSTABLE)

#: The verdicts, best first.
CONVERGED, TOO_SHORT, DRIFTING, BUDGET_REACHED, UNBALANCED, PRESSURE_OFF = (
    "converged", "too short", "drifting", "budget reached", "unbalanced", "pressure off")
VERDICTS = (CONVERGED, DRIFTING, TOO_SHORT, BUDGET_REACHED, UNBALANCED, PRESSURE_OFF, UNSTABLE)
#: Opens the note a converged run's reason ends with where its two routes disagree.
NOTE = "; note: "

#: What the accuracy block calls each target's observable, in words.
_OBSERVABLE = {"sigma_T": "σ_T", "torque_inner": "inner-ring torque"}


@dataclass(frozen=True)
class Verdict:
    """A run's verdict and its one-line reason.

    Attributes
    ----------
    verdict : str
        One of :data:`VERDICTS`.
    reason : str
        Why, in one line a user can act on.
    """

    verdict: str
    reason: str

    @property
    def converged(self) -> bool:
        """True when the numbers can be quoted with their error bars."""
        return self.verdict == CONVERGED


def _pct(x: Any) -> str:
    return f"{100 * x:.1f} %" if finite_number(x) else "no error"


def finite_number(x: Any) -> bool:
    """True for a finite int or float (summary.json writes NaN as null; a bool is no number here)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)



def judge(summary: Mapping[str, Any]) -> Verdict:
    """The verdict of one run from its summary record (summary.json, with or without the verdict keys).

    Parameters
    ----------
    summary : mapping
        A run's summary.json: ``status``, ``reason``, ``steady``, ``accuracy``,
        ``torque_balance``, ``routes`` and, under pressure control, ``pressure_control``.

    Returns
    -------
    Verdict
        The first rule of the module's table that applies.

    Examples
    --------
    >>> judge({"status": "unstable", "reason": "lost atoms"}).verdict
    'unstable'
    """
    if summary.get("status") == UNSTABLE:
        return Verdict(UNSTABLE, f"unstable run: {summary.get('reason') or 'no reason recorded'}")
    steady = summary.get("steady") or {}
    acc = summary.get("accuracy") or {}
    window = f"{summary.get('n_steady', 0)} snapshots from {_seconds(summary.get('cut'))}"
    simulated = acc.get("simulated_time")
    if steady.get("verdict", TOO_SHORT) == TOO_SHORT:
        return Verdict(TOO_SHORT, f"averaging window ({window}) too short for a drift test"
                                  f"{_after(simulated)}: simulate longer")
    z = steady.get("drift_z") or {}
    if steady.get("verdict") == DRIFTING:
        drifting = ", ".join(f"{k} (z = {z[k]:+.1f})" if finite_number(z.get(k)) else k
                             for k in steady.get("drifting", []))
        return Verdict(DRIFTING, f"drifting over the averaging window ({window}): {drifting}")
    untested = [k for k, v in z.items() if not finite_number(v)]
    if untested:  # steady by the others, but these could not be tested: not "steady on every observable"
        return Verdict(TOO_SHORT, f"averaging window ({window}) too short for a drift test of "
                                  f"{', '.join(untested)}{_after(simulated)}: simulate longer")
    achieved, targets = acc.get("achieved") or {}, acc.get("targets") or {}
    if acc.get("stopped_because") == MAX_TIME:
        unmet = [f"{_OBSERVABLE.get(k, k)} {_pct(achieved.get(k))} (target {_pct(t)})"
                 for k, t in targets.items() if not (finite_number(achieved.get(k)) and achieved[k] <= t)]
        return Verdict(BUDGET_REACHED, f"time budget of {_seconds(simulated)} reached with "
                                       f"{', '.join(unmet) or 'a target unmet'}")
    # a fixed-time run must report both errors; an adaptive one met its targets by them
    needed = ("sigma_T", "torque_inner") if acc.get("stopped_because") != TARGETS_MET else tuple(targets)
    missing = [_OBSERVABLE.get(k, k) for k in needed if not finite_number(achieved.get(k))]
    if missing:
        return Verdict(TOO_SHORT, f"no error bar for {' and '.join(missing)} over the averaging window "
                                  f"({window}): simulate longer")
    tb = summary.get("torque_balance") or {}
    if tb.get("balance") != "ok":
        why = "; ".join(tb.get("reasons") or []) or f"torque balance {tb.get('balance', 'missing')}"
        return Verdict(UNBALANCED, f"torque balance fails: {why}")
    pc = summary.get("pressure_control")
    if pc and not pc.get("held"):
        return Verdict(PRESSURE_OFF, f"wall pressure {pc.get('mean', float('nan')):.4g} Pa against the target "
                                     f"{pc.get('target', float('nan')):.4g} Pa ({_pct(pc.get('deviation'))} off)")
    errors = ", ".join(f"{_OBSERVABLE.get(k, k)} to {_pct(v)}" for k, v in achieved.items())
    how = "targets met" if acc.get("stopped_because") == TARGETS_MET else "fixed time"
    note = "; ".join(n for n in (routes_note(summary), order_note(summary), slow_note(summary)) if n)
    return Verdict(CONVERGED, f"steady on every observable, {how}{': ' + errors if errors else ''}, "
                              f"torque balanced{NOTE + note if note else ''}")


def order_note(summary: Mapping[str, Any]) -> str | None:
    """Where the packing's hexatic order still drifts over the window: that, and what it means, in one line."""
    order = summary.get("hexatic_order")
    if not isinstance(order, Mapping) or order.get("ordering") is not True:
        return None
    z, mean = order.get("drift_z"), order.get("mean")
    got = f" (|psi6| {mean:.3f}, drift z = {z:+.1f})" if finite_number(z) and finite_number(mean) else ""
    return (f"the packing is still ordering{got}: its stresses may still be relaxing with it, which a longer "
            "run, or a warm-up past it (scene key warmup), tells "
            "(docs/statistics-results.md#why-seeds-disagree-the-packing-orders-itself)")


#: How the verdict names the headline quantities of summary.json ``slow_modes``.
_SLOW_NAMES = {"sigma_T_mean": "σ_T", "torque_inner": "the inner-ring torque", "torque_outer": "the outer-ring torque"}


def slow_note(summary: Mapping[str, Any]) -> str | None:
    """Where the slow-mode guard raised a headline error: that, and what it means for the next seed, in one line."""
    slow = summary.get("slow_modes")
    if not isinstance(slow, (list, tuple)) or not slow:
        return None
    names = " and ".join(_SLOW_NAMES.get(k, str(k)) for k in slow)
    return (f"a slow mode in {names}: the error is from the longest blocks, and the run may sit in one of "
            "several long-lived states (replicas tell)")


def routes_note(summary: Mapping[str, Any]) -> str | None:
    """Where the snapshots disagree with the engine's profiles over the same intervals: that, in one line."""
    routes = summary.get("routes")
    if isinstance(routes, Mapping) and routes.get("agree") is False:
        return f"the snapshots disagree with the engine's profiles: {routes.get('reason')}"
    return None


def _seconds(t: Any) -> str:
    return f"{t:.3g} s" if finite_number(t) else "?"


def _after(simulated: Any) -> str:
    return f" ({_seconds(simulated)} simulated)" if finite_number(simulated) else ""
