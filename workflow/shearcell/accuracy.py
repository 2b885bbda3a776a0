"""Accuracy on demand: a run goes in segments until it is steady and its targets are met.

With a target (scene keys ``target_sigma_T``, ``target_torque``) the engine
runner stops after every segment of ``segment_time`` and asks
:class:`Controller` whether to go on. The controller reads the segment's new
snapshots from the run's partial dumps (only the new ones: a decision costs
the analysis of one segment, not of the whole run so far), builds the
observables' series as the analysis does, and hands them to the stopping
decision (:func:`shearcell.stopping.at_segment_end`; its rules are in
:mod:`shearcell.stopping`, which reads no file and which the final analysis
uses too).

A decision at the end of a segment (step E) sees the snapshots before E only.
The snapshot at E is written twice, once by the segment that ends there and
once by the one resumed from E's restart file, and the second carries ring
forces an uninterrupted run would not have (docs/engines.md): an adaptive
run analyses no snapshot at a segment end (:meth:`Scene.analysed_step`). So every
decision is a function of data that every way of reaching E writes alike:
a killed run that resumes from a segment end decides as the uninterrupted
run did, and a rerun with the same config and seed repeats the segments.
The final analysis applies :func:`shearcell.stopping.evaluate` to its own series
(:func:`shearcell.stopping.summary_block`), and with the default analysis keys
finds the numbers the last decision used.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any, Mapping, TextIO

import numpy as np

from . import binning, engines, layout, stopping
from .engines import ChunkProfiles, interval_means, read_atom_profiles, read_profiles, resume
from .engines.dumps import frame_rows
from .engines.readers import complete_blocks
from .analysis.fields import bin_sums, domain_stresses
from .analysis.profiles import interval_sigma_t
from .analysis.reducers import DomainSeries, StabilityWatch
from .analysis.snapshot import Snapshot
from .config import scene_defaults
from .scene import ANALYSIS_KEYS, Scene
# the decision and the stop reasons, importable from here as before (the reasons are defined with the verdicts)
from .stopping import Decision, decide, evaluate, segment_ends, summary_block, unstable_block  # noqa: F401
from .verdict import FIXED_TIME, MAX_TIME, STOPPED_BECAUSE, TARGETS_MET, UNSTABLE  # noqa: F401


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
        # the engine's time-averaged profiles, read as they grow: σ_T's target judges the σ_T the run reports
        written = resume.written_by(self.run_dir, layout.DECK)
        self._profile_name = next((n for n in (layout.PROFILES, layout.PROFILE_ATOMS) if n in written), None)
        self._reset_profiles()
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
                with open(self.log_path, "a", encoding="utf-8", errors="replace") as log:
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
        time = np.asarray(self._steps, float) * self.scene.timestep
        rows = self._series.rows
        sigma_d, sigma_t = (domain_stresses(np.stack(self._m), self._areas, self.scene.cell_thickness)
                            if self._m else (np.zeros(0), np.zeros(0)))
        series = {"sigma_D": sigma_d, "sigma_T": sigma_t,
                  "kinetic_energy": np.asarray([r["kinetic_energy"] for r in rows], float),
                  "angular_momentum": np.asarray([r["angular_momentum"] for r in rows], float),
                  "torque_inner": self._ring_torques(time)}
        reasons = self._watch.reasons()
        profiled = self._profile_sigma_t(time)
        return stopping.at_segment_end(self.scene, end, np.asarray(self._steps), series,
                                       unstable="; ".join(reasons) if reasons else None,
                                       judged=None if profiled is None else {"sigma_T": profiled})

    def _read_before(self, end: int) -> None:
        """Take the complete snapshots of the parts after the last one read and before ``end``."""
        if not resume.parts_hold(self.run_dir, self._offsets):
            # the parts were cut below what was read (a restart file that could not be read, so an older
            # one resumed): read them again from the start; the decisions made stay (same data before them)
            self._reset_reading()
        cuts = resume.new_frames(self.run_dir, self._offsets, end)
        if not cuts[layout.ATOMS_DUMP]:
            return
        ends = {name: frames[-1][1] for name, frames in cuts.items() if frames}
        with tempfile.TemporaryDirectory(prefix="shearcell-segment-") as tmp:
            # the new frames as dumps of their own, read by the engine's own reader
            probe = Path(tmp)
            resume.copy_frames(self.run_dir, self._offsets, ends, probe)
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
        self._offsets.update(ends)

    def _reset_reading(self) -> None:
        self._series, self._watch = DomainSeries(self.scene), StabilityWatch(self.scene)
        self._m, self._steps = [], []
        self._offsets = {name: 0 for name in layout.DUMPS}
        self._reset_profiles()

    def _reset_profiles(self) -> None:
        self._profile_offset, self._profile_head = 0, ""
        self._profile_tables: list[ChunkProfiles] = []

    def _profile_sigma_t(self, time: np.ndarray) -> np.ndarray | None:
        """The area-mean σ_T per analysed snapshot's interval from the profiles' parts, as the analysis takes it.

        The run's part grows by appending (a resumed segment's rows are joined
        to it at each segment end): each decision parses only what was added,
        and the rows of a resumed segment not joined yet (the decisions a
        resumed process makes before it resumes) without keeping them. None
        where the deck writes no profiles.
        """
        name = self._profile_name
        if name is None:
            return None
        part = self.run_dir / (name + resume.PART)
        size = part.stat().st_size if part.exists() else 0
        if size < self._profile_offset:  # cut below what was read: read again (as the dumps)
            self._reset_profiles()
        text, used = self._profile_text(part, self._profile_offset)
        if (table := self._parse_profiles(text)) is not None:
            self._profile_tables.append(table)
        self._profile_offset += used
        last = max((int(t.steps[-1]) for t in self._profile_tables if t.steps.size), default=-1)
        resumed = self.run_dir / (name + resume.RESUMED + resume.PART)
        tables = [t for t in self._profile_tables if t.steps.size]
        if resumed.exists():
            more = self._parse_profiles(self._profile_text(resumed, 0, skip_head=True)[0], after=last)
            tables += [more] if more is not None and more.steps.size else []
        if not tables:
            return np.full(time.size, np.nan)
        s = self.scene
        table = ChunkProfiles.joined(tables)
        return interval_sigma_t(table, table.interval_means(time, s.timestep), self._edges, s.weights,
                                0.5 * s.mean_diameter, s.cell_thickness)

    def _profile_text(self, path: Path, offset: int, skip_head: bool = False) -> tuple[str, int]:
        """The complete rows (blocks, frames) of a profile part from ``offset``, and the bytes they take."""
        text = ""
        if path.exists():
            with open(path, "rb") as fh:
                fh.seek(offset)
                text = fh.read().decode("ascii", errors="replace")
        if self._profile_name in resume.FRAME_TABLES:
            rows = frame_rows(text)
            body = "".join(r for _, r in rows)
            return body, len(body)
        head, rows = complete_blocks(self._profile_head + text)
        if not self._profile_head and not skip_head:
            self._profile_head = head  # the comment lines at the start of the run's part
        body = "".join(r for _, r in rows)
        # the comment lines come first in the file: the rows end where the first one begins plus their length
        return body, (text.find(rows[0][1]) + len(body)) if rows else 0

    def _parse_profiles(self, body: str, after: int = -1) -> ChunkProfiles | None:
        """A profile table of the rows ``body`` (those after step ``after``), read by the route's own reader."""
        if not body:
            return None
        s = self.scene
        with tempfile.TemporaryDirectory(prefix="shearcell-profiles-") as tmp:
            probe = Path(tmp) / self._profile_name
            if self._profile_name in resume.FRAME_TABLES:
                probe.write_text("".join(r for st, r in frame_rows(body) if st > after), encoding="ascii")
                if probe.stat().st_size == 0:
                    return None
                return read_atom_profiles(probe, s.circle_chunk_lo, s.circle_chunk_width, s.circle_chunks)
            _, rows = complete_blocks(self._profile_head + body)
            kept = "".join(r for st, r in rows if st > after)
            if not kept:
                return None
            probe.write_text(self._profile_head + kept, encoding="ascii")
            return read_profiles(probe, s.circle_chunk_lo, s.circle_chunk_width)

    def _ring_torques(self, time: np.ndarray) -> np.ndarray:
        """The inner ring's torque per snapshot interval (ring_torque.dat's parts), as the analysis maps it."""
        table = resume.part_rows(self.run_dir, layout.TORQUE)
        if table is None:
            return np.full(time.size, np.nan)
        steps, order = np.unique(table[:, 0].astype(int), return_index=True)
        values = table[order, 1:2]
        return interval_means(time, steps, values, self.scene.timestep)[:, 0]
