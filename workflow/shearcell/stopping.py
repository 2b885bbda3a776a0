"""The stopping decision of accuracy on demand: series in, decision out.

An adaptive run (scene keys ``target_sigma_T``, ``target_torque``) goes in
segments of ``segment_time``; at every segment end the segment controller
(:class:`shearcell.accuracy.Controller`, which reads the run's parts) hands
the analysed snapshots' series to :func:`at_segment_end`, and :func:`decide`
answers with the tests of :mod:`shearcell.steady`, in this order:

1. numerical trouble in the snapshots → stop, ``unstable``;
2. the steady state (MSER-5 on sigma_D, sigma_T, kinetic energy, the
   particles' angular momentum and the ring torque, the latest start) starts
   in the last 55 % of the snapshots → go on ("not yet steady"); with a
   ``warmup``, the snapshots before it are never judged: the start is sought
   after it and the 55 % count from it;
3. any of the five drifts over the kept window (``|z| > 2``), or a third of
   the window is too short to test → go on;
4. every target met by :func:`shearcell.steady.stopping_rule` (at least 100
   effective samples and 20 blocks of 6 tau_int, and met at the last two
   segment ends) and ``min_time`` reached → stop, ``targets met``; a target
   judges the quantity the run reports: σ_T from the engine's time-averaged
   profiles where the run has them (``judged``), else the snapshots';
5. else go on, until the budget ``time``: stop, ``max_time``.

The final analysis applies :func:`evaluate` to its own series
(:func:`summary_block`, summary.json ``accuracy``), and with the default
analysis keys finds the numbers the last decision used.

Nothing here reads a file or keeps state between calls: the same series give
the same decision, so a resumed run repeats the decisions of the run it
continues. The stop reasons are :mod:`shearcell.verdict`'s, whose verdicts read them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from . import steady
from .verdict import FIXED_TIME, MAX_TIME, TARGETS_MET, UNSTABLE

if TYPE_CHECKING:
    from .scene import Scene


@dataclass(frozen=True)
class Decision:
    """What the controller decided at a segment end, and the numbers it used.

    Attributes
    ----------
    step : int
        The segment's last step.
    stop : bool
        Stop (True) or go on.
    because : str
        ``targets met``, ``max_time``, ``unstable``, or why the run goes on:
        ``min_time``, ``warming up``, ``not yet steady``, ``drifting``, ``above target``, ...
    detail : str
        One line with the numbers (steady start, drifting observables, each
        target's relative error against it).
    record : dict
        The same as JSON (run.json ``accuracy.segments``).
    """

    step: int
    stop: bool
    because: str
    detail: str
    record: dict[str, Any] = field(repr=False)


def evaluate(time: np.ndarray, series: Mapping[str, np.ndarray], ends: np.ndarray,
             targets: Mapping[str, float], judged: Mapping[str, np.ndarray] | None = None,
             warmup: float = 0.0) -> dict[str, Any]:
    """The steady state, drift test and each target's stopping rule on the snapshots so far.

    Parameters
    ----------
    time : numpy.ndarray
        Times of the analysed snapshots [s].
    series : mapping
        :data:`shearcell.steady.OBSERVABLES` -> one value per snapshot.
    ends : numpy.ndarray
        Snapshot counts at the earlier segment ends (for the stopping rule's confirmation).
    targets : mapping
        Observable -> target relative standard error.
    judged : mapping, optional
        Observable -> the series its target judges, one value per snapshot
        (NaN where none), where that is not ``series``'s: the quantity the
        run reports (σ_T from the engine's profiles, per interval,
        :func:`shearcell.analysis.profiles.interval_sigma_t`). The steady
        start and the drift test stay on ``series``.
    warmup : float
        Simulated time judged by nothing [s] (scene key ``warmup``): the
        steady start is sought after it, and "late" counts from it. Fewer
        than two MSER batches after it: nothing yet (:func:`too_few`).

    Returns
    -------
    dict
        ``start`` (time), ``set_by``, ``late`` (the start lies in the last
        55 %), ``drift_z`` per observable, ``drifting`` (their names), and
        ``targets``: per target its ``target``, ``rel_error``, ``n_eff``,
        ``tau_int``, ``met`` and ``reason`` (:class:`shearcell.steady.StopDecision`).
    """
    n = time.size
    skip = steady.warmup_skip(time, warmup)
    if warmup > 0 and n - skip < 2 * steady.MSER_BATCH:
        return too_few(time, warmup)
    i0 = steady.steady_start(series, skip=skip).index
    late = steady.late_start(i0, time, warmup)
    window = {k: np.asarray(v, float)[i0:] for k, v in series.items()}
    rep = steady.report(time, series, np.arange(i0, n), skip=skip)
    in_window = np.asarray([e - i0 for e in ends if e - i0 > 0], dtype=int)
    got = {}
    for name, target in targets.items():
        x = np.asarray(judged[name], float)[i0:] if judged and name in judged else window[name]
        x = x[np.isfinite(x)]
        if x.size < 4:
            got[name] = {"target": target, "rel_error": None, "n_eff": 0.0, "tau_int": None, "met": False,
                         "reason": "too few samples"}
            continue
        d = steady.stopping_rule(x, in_window[in_window < x.size], target)
        got[name] = {"target": target, "rel_error": _num(d.rel_error), "n_eff": _num(d.n_eff),
                     "tau_int": _num(d.tau_int), "mean": _num(d.mean), "error": _num(d.error), "met": d.stop,
                     "reason": d.reason}
    # a third of the window shorter than 4 tau_int cannot be tested: not yet steady by the test
    untested = [k for k, z in rep["drift_z"].items() if z is None]
    return {"start": rep["start"], "set_by": rep["set_by"], "late": late, "drift_z": rep["drift_z"],
            "drifting": rep["drifting"], "untested": untested, "targets": got}


def too_few(time: np.ndarray, warmup: float = 0.0) -> dict[str, Any]:
    """What :func:`evaluate` would say of fewer snapshots than two MSER batches (after ``warmup``): not steady.

    With a warm-up, the record says so (``warming_up``: the time it ends), and the decision goes on as
    ``warming up``.
    """
    out = {"start": float(time[0]) if time.size else 0.0, "set_by": None, "late": True, "drift_z": {},
           "drifting": [], "untested": [], "targets": {}}
    return {**out, "warming_up": float(warmup)} if warmup > 0 else out


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def decide(step: int, t_end: float, evaluation: dict[str, Any], *, min_reached: bool, budget_reached: bool,
           unstable: str | None = None) -> Decision:
    """Stop or go on at the end of a segment (the rules in the module's docstring).

    Parameters
    ----------
    step, t_end : int, float
        The segment's last step and its time [s].
    evaluation : dict
        :func:`evaluate` on the snapshots before ``step``.
    min_reached, budget_reached : bool
        ``min_time`` reached; the budget ``time`` reached (the run stops whatever the numbers).
    unstable : str, optional
        Numerical trouble seen in the snapshots: stop.
    """
    ev = evaluation
    parts = [f"t = {t_end:.4g} s", f"steady from {ev['start']:.3g} s ({ev['set_by']})"
             if "warming_up" not in ev else f"warming up until {ev['warming_up']:.4g} s"]
    if ev["drifting"]:
        parts.append("drifting: " + ", ".join(f"{k} z = {ev['drift_z'][k]:.2f}" for k in ev["drifting"]))
    if ev.get("untested"):
        parts.append("too short to test: " + ", ".join(ev["untested"]))
    for name, got in ev["targets"].items():
        rel = "n/a" if got["rel_error"] is None else f"{100 * got['rel_error']:.2f} %"
        parts.append(f"{name} {rel} of {100 * got['target']:g} % ({got['reason']}, n_eff {got['n_eff']:.3g})")
    met = all(g["met"] for g in ev["targets"].values())
    if unstable:
        stop, because = True, UNSTABLE
    elif ev["late"]:
        stop = budget_reached
        because = MAX_TIME if budget_reached else ("warming up" if "warming_up" in ev else "not yet steady")
    elif ev["drifting"] or ev["untested"]:
        stop, because = budget_reached, MAX_TIME if budget_reached else (
            "drifting" if ev["drifting"] else "drift not yet testable")
    elif met and min_reached:
        stop, because = True, TARGETS_MET
    elif budget_reached:
        stop, because = True, MAX_TIME
    else:
        stop = False
        because = "min_time" if met else next(g["reason"] for g in ev["targets"].values() if not g["met"])
    record = {"step": int(step), "time": float(t_end), "stop": stop, "because": because, **ev}
    if unstable:
        record["unstable"] = unstable
    return Decision(int(step), stop, because, "; ".join(parts), record)


def at_segment_end(scene: Scene, end: int, steps: np.ndarray, series: Mapping[str, np.ndarray],
                   unstable: str | None = None, judged: Mapping[str, np.ndarray] | None = None) -> Decision:
    """The decision at the segment end ``end`` on the snapshots analysed before it.

    Parameters
    ----------
    scene : Scene
        The adaptive run's scene (targets, segments, ``min_time`` and budget in steps).
    end : int
        The segment's last step.
    steps : numpy.ndarray
        The analysed snapshots' steps, increasing, all before ``end``.
    series : mapping
        :data:`shearcell.steady.OBSERVABLES` -> one value per snapshot.
    unstable : str, optional
        Numerical trouble seen in the snapshots (the reasons, one line): stop.
    judged : mapping, optional
        The series a target judges where not ``series``'s (:func:`evaluate`).
    """
    dt = scene.timestep
    time = np.asarray(steps, float) * dt
    ends = segment_ends(np.asarray(steps), scene.segment_every, end)
    ev = (too_few(time, scene.warmup) if time.size < 2 * steady.MSER_BATCH
          else evaluate(time, series, ends, scene.targets, judged, scene.warmup))
    return decide(end, end * dt, ev, min_reached=end >= scene.min_steps, budget_reached=end >= scene.n_steps,
                  unstable=unstable)


def summary_block(scene: Scene, time: np.ndarray, series: Mapping[str, np.ndarray], idx: np.ndarray,
                  meta: Mapping[str, Any], steps: np.ndarray,
                  judged: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """summary.json ``accuracy``: the targets, what was achieved, why the run stopped, its length.

    Parameters
    ----------
    scene : Scene
        The run's scene.
    time, series : numpy.ndarray, mapping
        The analysed snapshots' times and the observables of :data:`shearcell.steady.OBSERVABLES`.
    idx : numpy.ndarray
        The averaged snapshots (the steady window).
    meta : mapping
        run.json (``accuracy`` for an adaptive run, ``n_steps``, ``status``).
    steps : numpy.ndarray
        The analysed snapshots' steps.
    judged : mapping, optional
        The series a target judges where not ``series``'s (:func:`evaluate`): the reported σ_T.
    """
    record = meta.get("accuracy") or {}
    targets = scene.targets
    if scene.adaptive:
        ends = segment_ends(steps, scene.segment_every, meta.get("n_steps", scene.n_steps))
        ev = evaluate(time, series, ends, targets, judged, scene.warmup)
        again = {k: v["rel_error"] for k, v in ev["targets"].items()}
        # what the stopping rule judged (the decisions use the default analysis keys); the same
        # rule on this analysis's series beside it, equal where the analysis keys are the defaults
        last = (record.get("segments") or [{}])[-1].get("targets") or {}
        achieved = {k: last[k]["rel_error"] for k in targets if k in last} or again
        because = UNSTABLE if meta.get("status") == "unstable" else record.get("stopped_because")
    else:
        achieved = {}
        for k in ("sigma_T", "torque_inner"):
            x = np.asarray((judged or {}).get(k, series[k]), float)[idx]
            x = x[np.isfinite(x)]
            e = steady.tau_errors(x) if x.size >= 4 else None
            achieved[k] = None if e is None else _num(float(e.error / abs(e.mean)))
        because = UNSTABLE if meta.get("status") == "unstable" else FIXED_TIME
        again = achieved
    return {"targets": targets, "achieved": achieved, "achieved_analysis": again, "stopped_because": because,
            **_run_length(scene, meta)}


def unstable_block(scene: Scene, meta: Mapping[str, Any]) -> dict[str, Any]:
    """summary.json ``accuracy`` of a run that went bad: nothing achieved, ``stopped_because: unstable``."""
    return {"targets": scene.targets, "achieved": {}, "achieved_analysis": {}, "stopped_because": UNSTABLE,
            **_run_length(scene, meta)}


def _run_length(scene: Scene, meta: Mapping[str, Any]) -> dict[str, Any]:
    """summary.json ``accuracy``'s simulated time, segments and segment time, from run.json."""
    n_steps = meta.get("n_steps", scene.n_steps)
    return {"simulated_time": float(n_steps * scene.timestep),
            "n_segments": len((meta.get("accuracy") or {}).get("segments", [])) if scene.adaptive else 1,
            "segment_time": float(scene.segment_every * scene.timestep) if scene.adaptive else None}


def segment_ends(steps: np.ndarray, every: int, end: int) -> np.ndarray:
    """How many of the analysed snapshots (their ``steps``) lie before each segment end below ``end``."""
    return np.searchsorted(steps, np.arange(every, end, every)).astype(int)
