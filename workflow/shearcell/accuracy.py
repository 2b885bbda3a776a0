"""Accuracy on demand: a run goes in segments until it is steady and its targets are met.

With a target (scene keys ``target_sigma_T``, ``target_torque``) the engine
runner stops after every segment of ``segment_time`` and asks
:class:`Controller` whether to go on. The controller reads the segment's new
snapshots from the run's partial dumps (only the new ones: a decision costs
the analysis of one segment, not of the whole run so far) and
:func:`decide` answers with the tests of :mod:`shearcell.steady`, in this order:

1. numerical trouble in the snapshots → stop, ``unstable``;
2. the steady state (MSER-5 on sigma_D, sigma_T, kinetic energy, the
   particles' angular momentum and the ring torque, the latest start) starts
   in the last 55 % of the snapshots → go on ("not yet steady");
3. any of the five drifts over the kept window (``|z| > 2``), or a third of
   the window is too short to test → go on;
4. every target met by :func:`shearcell.steady.stopping_rule` (at least 100
   effective samples and 20 blocks of 6 tau_int, and met at the last two
   segment ends) and ``min_time`` reached → stop, ``targets met``;
5. else go on, until the budget ``time``: stop, ``max_time``.

A decision at the end of a segment (step E) sees the snapshots before E only.
The snapshot at E is written twice, once by the segment that ends there and
once by the one resumed from E's restart file, and the second carries ring
forces an uninterrupted run would not have (docs/engines.md): an adaptive
run analyses no snapshot at a segment end (:meth:`Scene.analysed_step`). So every
decision is a function of data that every way of reaching E writes alike:
a killed run that resumes from a segment end decides as the uninterrupted
run did, and a rerun with the same config and seed repeats the segments.
The final analysis applies :func:`evaluate` to its own series
(:func:`summary_block`), and with the default analysis keys finds the
numbers the last decision used.
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, TextIO

import numpy as np

from . import binning, engines, layout, resume, steady
from .analysis.fields import bin_sums, domain_stresses
from .analysis.reducers import DomainSeries, StabilityWatch
from .analysis.snapshot import Snapshot
from .analysis.torque import LATE_START_FRACTION
from .config import scene_defaults
from .scene import ANALYSIS_KEYS, Scene
# what ended a run (summary.json ``accuracy.stopped_because``), defined with the verdicts that read it
from .verdict import FIXED_TIME, MAX_TIME, STOPPED_BECAUSE, TARGETS_MET, UNSTABLE  # noqa: F401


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
        ``min_time``, ``not yet steady``, ``drifting``, ``above target``, ...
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
             targets: Mapping[str, float]) -> dict[str, Any]:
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

    Returns
    -------
    dict
        ``start`` (time), ``set_by``, ``late`` (the start lies in the last
        55 %), ``drift_z`` per observable, ``drifting`` (their names), and
        ``targets``: per target its ``target``, ``rel_error``, ``n_eff``,
        ``tau_int``, ``met`` and ``reason`` (:class:`shearcell.steady.StopDecision`).
    """
    n = time.size
    i0 = steady.steady_start(series, skip=1).index
    late = bool(i0 >= LATE_START_FRACTION * n)
    window = {k: np.asarray(v, float)[i0:] for k, v in series.items()}
    rep = steady.report(time, series, np.arange(i0, n))
    in_window = np.asarray([e - i0 for e in ends if e - i0 > 0], dtype=int)
    got = {}
    for name, target in targets.items():
        x = window[name]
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
    parts = [f"t = {t_end:.4g} s", f"steady from {ev['start']:.3g} s ({ev['set_by']})"]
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
        stop, because = budget_reached, MAX_TIME if budget_reached else "not yet steady"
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


class Controller:
    """The segment controller the engine runner consults (``engines.run(..., control=...)``).

    Parameters
    ----------
    scene : Scene
        An adaptive scene (:attr:`Scene.adaptive`).
    run_dir : Path
        Where the engine writes its parts.
    label : str
        Prefix of the progress lines.
    err : file, optional
        Where the per-segment progress line goes (stderr).
    log_path : Path, optional
        A log the same lines are appended to (the rule's ``simulate.log``).
    """

    def __init__(self, scene: Scene, run_dir: str | Path, label: str = "", err: TextIO | None = None,
                 log_path: str | Path | None = None):
        if not scene.adaptive:
            raise ValueError(f"{scene.study}/{scene.name}: no accuracy target set; a fixed-time run has no segments")
        self.scene, self.run_dir, self.label = scene, Path(run_dir), label
        self.err = err if err is not None else sys.stderr
        self.log_path = None if log_path is None else Path(log_path)
        self.every, self.n_steps, self.min_steps = scene.segment_every, scene.n_steps, scene.min_steps
        # under pressure control the ring moves: bins out to its largest radius hold every particle at
        # every segment end, so the domain sums are the final analysis's over another, constant area
        edges = binning.bin_edges(scene.inner_radius, scene.max_outer_radius, scene.n_bins)
        self._edges, self._areas = edges, binning.bin_areas(edges)
        self._series, self._watch = DomainSeries(scene), StabilityWatch(scene)
        self._m: list[np.ndarray] = []
        self._steps: list[int] = []
        self._offsets = {name: 0 for name in layout.DUMPS}
        self.decisions: list[Decision] = []

    @classmethod
    def for_run(cls, record: Mapping[str, Any], run_dir: str | Path, label: str = "",
                log_path: str | Path | None = None) -> "Controller | None":
        """The controller of a rendered run (its ``scene.json`` record); None for a fixed-time run.

        The decisions use the schema's default analysis keys, whatever the
        config's: they decide how long the engine runs, so they may depend on
        the simulation parameters (the hash) only, as a shared run's must.
        """
        defaults = scene_defaults()
        scene = Scene.from_json(dict(record), {k: defaults[k] for k in ANALYSIS_KEYS})
        return cls(scene, run_dir, label, log_path=log_path) if scene.adaptive else None

    def until(self, start: int) -> int:
        """The last step of the segment that starts at ``start``."""
        return min(self.n_steps, (start // self.every + 1) * self.every)

    def decide(self, step: int) -> Decision:
        """The decision at the segment end ``step``, made (and written to the progress output) once.

        The decisions at earlier segment ends that this controller has not
        made (a run resumed in a new process) are made first, from the same
        parts, so that the record holds every segment.
        """
        for d in self.decisions:
            if d.step == step:
                return d
        ends = [e for e in range(self.every, step, self.every)
                if not any(d.step == e for d in self.decisions)] + [step]
        for end in ends:
            d = self._decide_at(end)
            self.decisions.append(d)
            line = (f"[{self.label}] segment {len(self.decisions)}: "
                    f"{'stop, ' if d.stop else 'go on, '}{d.because}; {d.detail}\n")
            self.err.write(line)
            self.err.flush()
            if self.log_path is not None:
                with open(self.log_path, "a") as log:
                    log.write("shearcell: " + line)
        return self.decisions[-1]

    def record(self) -> dict[str, Any]:
        """What run.json keeps: the plan and every decision (``accuracy``)."""
        last = self.decisions[-1] if self.decisions else None
        return {"targets": self.scene.targets, "segment_every": self.every, "min_steps": self.min_steps,
                "budget_steps": self.n_steps, "segments": [d.record for d in self.decisions],
                "stopped_because": last.because if last is not None and last.stop else None}

    # ---- reading the parts ---------------------------------------------------------
    def _decide_at(self, end: int) -> Decision:
        self._read_before(end)
        dt = self.scene.timestep
        time = np.asarray(self._steps, float) * dt
        rows = self._series.rows
        sigma_d, sigma_t = (domain_stresses(np.stack(self._m), self._areas, self.scene.cell_thickness)
                            if self._m else (np.zeros(0), np.zeros(0)))
        series = {"sigma_D": sigma_d, "sigma_T": sigma_t,
                  "kinetic_energy": np.asarray([r["kinetic_energy"] for r in rows], float),
                  "angular_momentum": np.asarray([r["angular_momentum"] for r in rows], float),
                  "torque_inner": self._ring_torques(time)}
        ends = segment_ends(np.asarray(self._steps), self.every, end)
        reasons = self._watch.reasons()
        if time.size < 2 * steady.MSER_BATCH:
            ev = {"start": float(time[0]) if time.size else 0.0, "set_by": None, "late": True, "drift_z": {},
                  "drifting": [], "untested": [], "targets": {}}
        else:
            ev = evaluate(time, series, ends, self.scene.targets)
        return decide(end, end * dt, ev, min_reached=end >= self.min_steps, budget_reached=end >= self.n_steps,
                      unstable="; ".join(reasons) if reasons else None)

    def _read_before(self, end: int) -> None:
        """Take the complete snapshots of the parts after the last one read and before ``end``."""
        if not self._offsets_valid():
            # the parts were cut below what was read (a restart file that could not be read, so an older
            # one resumed): read them again from the start; the decisions made stay (same data before them)
            self._reset_reading()
        cuts = {}
        for name in layout.DUMPS:
            path = self.run_dir / (name + resume.PART)
            cuts[name] = resume.dump_frames(path, self._offsets[name], before=end)
        # the frames both dumps hold complete (a resumed run's parts may end in a cut frame)
        steps = [s for s, _ in cuts[layout.ATOMS_DUMP]]
        if cuts[layout.CONTACTS_DUMP] or (self.run_dir / (layout.CONTACTS_DUMP + resume.PART)).exists():
            both = [s for s, _ in cuts[layout.CONTACTS_DUMP]]
            last = min(steps[-1] if steps else -1, both[-1] if both else -1)
            cuts = {name: [(s, o) for s, o in frames if s <= last] for name, frames in cuts.items()}
            steps = [s for s, _ in cuts[layout.ATOMS_DUMP]]
        if not steps:
            return
        with tempfile.TemporaryDirectory(prefix="shearcell-segment-") as tmp:
            probe = Path(tmp)
            for name in layout.DUMPS:
                if not cuts[name]:
                    continue
                src = self.run_dir / (name + resume.PART)
                with open(src, "rb") as fh, open(probe / name, "wb") as out:
                    fh.seek(self._offsets[name])
                    out.write(fh.read(cuts[name][-1][1] - self._offsets[name]))
            stride = self.scene.snapshot_stride
            for frame in engines.frames(self.scene, probe):
                step = round(frame.time / self.scene.timestep)
                if (step // self.scene.sample_every) % stride or not self.scene.analysed_step(step):
                    continue
                snapshot = Snapshot.of(frame)
                self._watch.accumulate(snapshot)
                self._series.accumulate(snapshot)
                self._m.append(bin_sums(snapshot.particles, self.scene, self._edges)["m"])
                self._steps.append(step)
        for name in layout.DUMPS:
            if cuts[name]:
                self._offsets[name] = cuts[name][-1][1]

    def _offsets_valid(self) -> bool:
        """Each dump still holds what was read: a frame (or the end of the file) at the read position."""
        for name, offset in self._offsets.items():
            if offset == 0:
                continue
            path = self.run_dir / (name + resume.PART)
            if not path.exists() or path.stat().st_size < offset:
                return False
            with open(path, "rb") as fh:
                fh.seek(offset)
                head = fh.read(len(b"ITEM: TIMESTEP\n"))
            if head and head != b"ITEM: TIMESTEP\n":
                return False
        return True

    def _reset_reading(self) -> None:
        self._series, self._watch = DomainSeries(self.scene), StabilityWatch(self.scene)
        self._m, self._steps = [], []
        self._offsets = {name: 0 for name in layout.DUMPS}

    def _ring_torques(self, time: np.ndarray) -> np.ndarray:
        """The inner ring's torque per snapshot interval (ring_torque.dat's parts), as the analysis maps it."""
        from .runs import interval_means  # local: runs imports the analysis package

        rows = resume.table_lines(self.run_dir, layout.TORQUE)
        if not rows:
            return np.full(time.size, np.nan)
        table = np.loadtxt(rows, ndmin=2)
        steps, order = np.unique(table[:, 0].astype(int), return_index=True)
        values = table[order, 1:2]
        return interval_means(time, steps, values, self.scene.timestep)[:, 0]


def summary_block(scene: Scene, time: np.ndarray, series: Mapping[str, np.ndarray], idx: np.ndarray,
                  meta: Mapping[str, Any], steps: np.ndarray) -> dict[str, Any]:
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
    """
    record = meta.get("accuracy") or {}
    targets = scene.targets
    if scene.adaptive:
        ends = segment_ends(steps, scene.segment_every, meta.get("n_steps", scene.n_steps))
        ev = evaluate(time, series, ends, targets)
        again = {k: v["rel_error"] for k, v in ev["targets"].items()}
        # what the stopping rule judged (the decisions use the default analysis keys); the same
        # rule on this analysis's series beside it, equal where the analysis keys are the defaults
        last = (record.get("segments") or [{}])[-1].get("targets") or {}
        achieved = {k: last[k]["rel_error"] for k in targets if k in last} or again
        because = UNSTABLE if meta.get("status") == "unstable" else record.get("stopped_because")
    else:
        achieved = {}
        for k in ("sigma_T", "torque_inner"):
            x = np.asarray(series[k], float)[idx]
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
