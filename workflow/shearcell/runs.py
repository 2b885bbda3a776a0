"""A finished run directory as Python objects: ``load_run(run_dir)``.

Layout of a run directory (written by the workflow)::

    scene.json      parameters, derived values (time step, ...), hash, packing
    deck.lmp        the rendered deck;  atoms.data  the initial packing
    log.lammps      engine log;  run.json  engine version, timings, commit
    atoms.dump      per-atom snapshots;  contacts.dump  pair contacts
    ring_torque.dat ring torques, mean over each snapshot interval (~one sample per collision)
    circle_torque.dat chunk sums of the particles' torques about the axis, on the same samples
    profiles.dat    chunk sums of polar moments, areas and velocity moments, every few samples
    bins.csv        radial bin table (from profiles.dat where the run has it, else the snapshots);
    bins_snapshots.csv  the same from the snapshots;  timeseries.csv  domain averages per snapshot
    summary.json    analysis parameters, steady-state start, torque balance, spikes
    shared.json     only in a run that reuses an identical sibling's simulation:
                    {"source": "<study>/<run>", "hash": ...}, another run of the same
                    study with the same scene hash; dumps, log and run.json are read there

A run identical to a run of another study holds a copy of that run's
simulation files (:func:`copy_simulation`); its run.json names the run in
``simulated_in``.

Every file is checked as it is read: a missing, damaged or inconsistent one
raises one :class:`~shearcell.errors.RunDirError` (or, for the engine's outputs,
:class:`~shearcell.errors.DumpError`), both :class:`~shearcell.errors.ShearcellError`
and so ``ValueError``, whose message is one line naming the file and what is wrong.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from collections.abc import Callable, Iterator
from functools import cache, cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import atomic, columns, layout, verdict
from .config import check_analysis, scene_defaults
from .engines import (ChunkProfiles, ChunkTable, CircleSums, Frame, interval_means, read_circle_sums, read_profiles,
                      read_ring_torques, resume)
from .engines import frames as read_frames
from .errors import DumpError, RunDirError, one_line
from .scene import ANALYSIS_KEYS, Scene

#: The statuses run.json and summary.json may record.
STATUSES = ("ok", "unstable")
#: Keys every scene.json holds (``packing`` too, once the packing is placed).
SCENE_RECORD_KEYS = ("study", "name", "hash", "parameters", "derived")
#: Keys of summary.json's ``torque_balance`` that every summary has (the others only where computed:
#: the profile fit with two bins holding an error bar, the base torque in monolayer mode, ...).
_REQUIRED_TORQUE_KEYS = ("balance", "reasons")
#: summary.json's verdict keys: optional on reading (older summaries are judged as they are read).
VERDICT_KEYS = ("verdict", "verdict_reason")


def json_kind(value: Any) -> str:
    """What a JSON value is, in JSON's words (object, array, string, number, true/false, null)."""
    for kind, name in ((dict, "object"), (list, "array"), (str, "string"), (bool, "true/false"),
                       ((int, float), "number")):
        if isinstance(value, kind):
            return name
    return "null" if value is None else type(value).__name__


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object from a run directory, or :class:`RunDirError` naming the file and what is wrong.

    Parameters
    ----------
    path : Path
        A JSON file the workflow wrote (scene.json, run.json, summary.json, shared.json).

    Returns
    -------
    dict
        The object.
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise RunDirError(f"{path}: missing") from None
    except OSError as exc:
        raise RunDirError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        record = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise RunDirError(f"{path}: not a text file (byte at offset {exc.start}); expected a JSON object") from None
    except json.JSONDecodeError as exc:
        what = "empty" if not raw.strip() else f"not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"
        raise RunDirError(f"{path}: {what}; expected a JSON object") from None
    if not isinstance(record, dict):
        raise RunDirError(f"{path}: holds a JSON {json_kind(record)}; expected a JSON object")
    return record


@cache
def _scene_types() -> dict[str, Any]:
    """Scene field -> its type (the dataclass annotations, evaluated)."""
    hints = typing.get_type_hints(Scene)
    return {f.name: hints[f.name] for f in dataclasses.fields(Scene) if f.name not in ("study", "name")}


def _type_name(hint: Any) -> str:
    args = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    words = {float: "a finite number", int: "an integer", str: "a string", bool: "true or false",
             type(None): "null"}
    return " or ".join(words.get(a, getattr(a, "__name__", str(a))) for a in args)


def _type_ok(value: Any, hint: Any) -> bool:
    """Whether a JSON value fits a Scene annotation (float, int, str, bool, or a union with None)."""
    if isinstance(hint, types.UnionType):
        return any(_type_ok(value, a) for a in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if hint is str:
        return isinstance(value, str)
    return True


def check_parameters(path: Path, params: dict[str, Any], keys: str) -> None:
    """Refuse parameters that the :class:`Scene` does not have, or whose value does not fit its field.

    Parameters
    ----------
    path : Path
        The file the parameters come from (named in the message).
    params : dict
        ``scene.json["parameters"]`` or ``summary.json["analysis"]``.
    keys : {"simulation", "analysis"}
        Which of the Scene's fields the mapping holds: all that are not analysis
        keys (each one required unless the field has a default), or analysis
        keys only (any subset; missing ones take their defaults).
    """
    types_ = _scene_types()
    allowed = ([k for k in types_ if k not in ANALYSIS_KEYS] if keys == "simulation" else list(ANALYSIS_KEYS))
    where = "parameters" if keys == "simulation" else "analysis"
    foreign = [k for k in params if k not in allowed]
    if foreign:
        raise RunDirError(f"{path}: unknown {where} key(s) {', '.join(map(repr, foreign))}; "
                          f"expected the scene's {keys} keys ({', '.join(allowed)})")
    if keys == "simulation":
        defaults = {f.name for f in dataclasses.fields(Scene) if f.default is not dataclasses.MISSING}
        missing = [k for k in allowed if k not in params and k not in defaults]
        if missing:
            raise RunDirError(f"{path}: {where} key(s) {', '.join(missing)} missing; expected every simulation key "
                              "of the scene")
    for k, v in params.items():
        if not _type_ok(v, types_[k]):
            raise RunDirError(f"{path}: {where}.{k} is {one_line(json.dumps(v))[:60]}; "
                              f"expected {_type_name(types_[k])}")


def read_scene_record(path: Path) -> dict[str, Any]:
    """A checked ``scene.json``: an object with study, name, hash, parameters (the Scene's keys), derived."""
    record = read_json(path)
    missing = [k for k in SCENE_RECORD_KEYS if k not in record]
    if missing:
        raise RunDirError(f"{path}: key(s) {', '.join(missing)} missing; expected {', '.join(SCENE_RECORD_KEYS)}")
    for k in ("study", "name", "hash"):
        if not isinstance(record[k], str) or not record[k]:
            raise RunDirError(f"{path}: {k} is {one_line(json.dumps(record[k]))[:60]}; expected a non-empty string")
    for k in ("parameters", "derived", "packing"):
        if k in record and not isinstance(record[k], dict):
            raise RunDirError(f"{path}: {k} is a JSON {json_kind(record[k])}; expected a JSON object")
    check_parameters(path, record["parameters"], "simulation")
    return record

#: What the parts of a shared.json source may be (the workflow's study and run wildcards).
_STUDY_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
_RUN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def source_parts(source: Any) -> tuple[str, str] | None:
    """``(study, run)`` of a ``"<study>/<run>"`` of plain names (the workflow's patterns), else None.

    Plain names hold no ``/``, no ``..`` and no absolute path: joined to a
    results folder they never lead out of it.
    """
    if not isinstance(source, str):
        return None
    parts = source.split("/")
    if (len(parts) != 2 or not _STUDY_NAME.fullmatch(parts[0]) or not _RUN_NAME.fullmatch(parts[1])
            or ".." in parts[1]):
        return None
    return parts[0], parts[1]


def simulation_path(run_dir: str | Path) -> Path:
    """Where a run directory's simulation lives: itself, or the run its shared.json names.

    The source is ``<study>/<run>``, a sibling of the same study (``run_dir/..``):
    the workflow shares the simulation of the study's first identical run
    (a run identical to one of another study holds its own copy of that
    run's files instead, so that no study depends on another's folder). Both
    parts are plain names (the workflow's study and run patterns: no ``..``,
    no ``/``, no absolute path), so a shared.json can never lead out of the
    study folder.

    Parameters
    ----------
    run_dir : str or Path
        The run directory.

    Raises
    ------
    RunDirError
        If ``shared.json`` is damaged, or its source is not another run of the
        same study that exists, holds a scene.json and shares no simulation
        itself.
    """
    run_dir = Path(run_dir)
    shared = run_dir / layout.SHARED
    if not shared.exists():
        return run_dir
    record = read_json(shared)
    source = record.get("source")
    expect = "expected {\"source\": \"<study>/<run>\"} naming another run of this study"
    if not isinstance(source, str):
        raise RunDirError(f"{shared}: source is {one_line(json.dumps(source))[:60]}; {expect}")
    parts = source_parts(source)
    if parts is None:
        raise RunDirError(f"{shared}: source {source!r} is not of the form <study>/<run> (plain names); {expect}")
    study = run_dir.resolve().parent.name  # resolved: a run directory given as "r" from inside its study
    if parts[0] != study:
        raise RunDirError(f"{shared}: source {source!r} is in study {parts[0]}, this run in {study}; {expect}")
    target = run_dir.parent / parts[1]
    if target == run_dir or (target.exists() and run_dir.exists() and target.samefile(run_dir)):
        raise RunDirError(f"{shared}: source {source!r} is this run itself; {expect}")
    if not (target / layout.SCENE).is_file():
        raise RunDirError(f"{shared}: source {source!r} has no {target / layout.SCENE}; {expect}")
    if (target / layout.SHARED).exists():
        raise RunDirError(f"{shared}: source {source!r} shares another run's simulation itself; "
                          "expected the run that holds the simulation")
    return target


def copy_simulation(source: Path, run_dir: Path, files: dict[Path, Path], source_name: str) -> None:
    """Give ``run_dir`` the simulation of the identical run ``source`` (of another study) as its own files.

    The engine's outputs are copied (not hard-linked: Snakemake resets the
    modification times of a job's outputs, which through a link would make
    the source and every other copy stale); run.json is the source's plus
    ``simulated_in``, the source. The two runs must have the same scene hash
    and the same rendered deck and data file, so that the files are exactly
    what this run's deck would give.

    Parameters
    ----------
    source : Path
        The run directory that was simulated.
    run_dir : Path
        The run's directory (its scene.json, deck and data file rendered).
    files : dict
        Source file -> this run's file, for every engine output but run.json.
    source_name : str
        ``<study>/<run>`` of the source, recorded in run.json.

    Raises
    ------
    RunDirError
        If the two scenes or their rendered files differ, or the source's
        run.json is damaged.
    """
    mine = read_scene_record(run_dir / layout.SCENE)
    theirs = read_scene_record(source / layout.SCENE)
    if mine["hash"] != theirs["hash"]:
        raise RunDirError(f"{run_dir / layout.SCENE}: scene hash {mine['hash']}, {source_name} has "
                          f"{theirs['hash']}; only an identical run can copy its simulation")
    meta = read_json(source / layout.META)
    for name, key in ((layout.DECK, "deck_sha256"), (layout.DATA, "data_sha256")):
        # the files on disk, as the runner checks them before an engine starts
        here = atomic.sha256(run_dir / name) if (run_dir / name).is_file() else None
        if here is None or meta.get(key) != here:
            raise RunDirError(f"{run_dir / name}: {'differs from' if here else 'missing, so not'} the {name} "
                              f"that {source_name} ran ({layout.META} {key}); render both from the same "
                              "shearcell and rerun")
    # a shared.json left from a config that shared within this study would override the copies
    (run_dir / layout.SHARED).unlink(missing_ok=True)
    for src, dst in files.items():
        atomic.copy(src, dst)
    # the engine's log is no declared output (its name is the engine's), but it is the run's provenance
    for log in layout.ENGINE_LOGS.values():
        if (source / log).is_file():
            atomic.copy(source / log, run_dir / log)
    atomic.write_json(run_dir / layout.META, {**meta, "simulated_in": source_name})


class Run:
    """One run directory.

    Attributes
    ----------
    path : Path
        The run directory.
    scene : Scene
        The scene the run was rendered from.
    """

    def __init__(self, path: str | Path, analysis: dict[str, Any] | None = None):
        self.path = Path(path)
        scene_file = self.path / layout.SCENE
        if not scene_file.exists():
            raise RunDirError(f"{scene_file}: missing; {self.path} is not a shearcell run directory")
        self.record: dict[str, Any] = read_scene_record(scene_file)
        defaults = scene_defaults()
        if analysis is not None:
            check_analysis(analysis)  # the config's own limits, one line naming the key
        if analysis is None:
            analysis = self.summary["analysis"] if (self.path / layout.SUMMARY).exists() else {}
        # analysis keys added after a run was analysed take their defaults
        analysis = {**{k: defaults[k] for k in ANALYSIS_KEYS}, **analysis}
        try:
            self.scene = Scene.from_json(self.record, analysis)
        except (TypeError, ValueError) as exc:
            raise RunDirError(f"{scene_file}: not a valid scene ({one_line(exc)})") from None
        if self.scene.hash != self.record["hash"]:
            raise RunDirError(f"{scene_file}: hash {self.record['hash']} does not match its parameters "
                              f"(hash {self.scene.hash}); the parameters were edited after the run was rendered")
        #: Folder holding the simulation (dumps, engine log, run.json): the run's
        #: own, or that of the identical run it shares (shared.json).
        self.data_path = simulation_path(self.path)
        if self.data_path != self.path:
            self._check_shared()
        if (self.data_path / layout.META).exists():
            self.simulated_in  # noqa: B018 (read run.json now: a damaged one is refused when the run is opened)
            self._check_rendered()
        if self.scene.pressure_controlled:
            radius = self._binned_radius()
            if radius is not None:
                self.scene = dataclasses.replace(self.scene, wall_radius=radius)

    def _binned_radius(self) -> float | None:
        """Under pressure control, the outer radius to bin to: the servo wall's mean over the run's second half.

        A rule that needs no analysis (the steady window depends on the
        bins): once the servo holds, its wall moves by a small fraction of a
        diameter (summary.json ``pressure_control``). None before the run has
        written any of ``ring_torque.dat``.
        """
        table = read_ring_torques(self.data_path / layout.TORQUE, self.scene.timestep)
        if table is None or table.empty or "outer_radius" not in table:
            return None
        steps = table["step"].to_numpy()
        late = steps >= 0.5 * steps[-1]
        return float(np.mean(table["outer_radius"].to_numpy()[late]))

    def _check_rendered(self) -> None:
        """The simulation ran the inputs scene.json describes (run.json's hashes against scene.json's).

        A run re-rendered after it was simulated (another config, another
        invocation) has dumps of one scene beside the parameters of another.
        """
        rendered = read_scene_record(self.data_path / layout.SCENE).get("rendered") or {}
        for name, key in ((layout.DECK, "deck_sha256"), (layout.DATA, "data_sha256")):
            ran, now = self.meta.get(key), rendered.get(name)
            if ran and now and ran != now:
                raise RunDirError(f"{self.data_path / layout.META}: the simulation ran another {name} (sha256 "
                                  f"{ran[:12]}) than scene.json records ({now[:12]}); the run was re-rendered after "
                                  "it was simulated: simulate it again")

    def _check_shared(self) -> None:
        """The shared simulation must be of this very scene (what share_run checked when it wrote shared.json)."""
        shared = self.path / layout.SHARED
        theirs = read_scene_record(self.data_path / layout.SCENE)["hash"]
        recorded = read_json(shared).get("hash", self.scene.hash)
        if theirs != self.scene.hash or recorded != self.scene.hash:
            raise RunDirError(f"{shared}: source {self.data_path.name} has scene hash {theirs}, this run "
                              f"{self.scene.hash} (shared.json says {recorded}); expected the same scene")

    @cached_property
    def simulated_in(self) -> str | None:
        """``<study>/<run>`` whose simulation this run reuses (shared.json or copied files); None if its own."""
        if self.data_path != self.path:
            return f"{self.data_path.parent.name}/{self.data_path.name}"
        source = self.meta.get("simulated_in")
        if source is not None and source_parts(source) is None:
            raise RunDirError(f"{self.data_path / layout.META}: simulated_in is {one_line(json.dumps(source))[:60]}; "
                              "expected \"<study>/<run>\" or no such key")
        return source

    @cached_property
    def meta(self) -> dict[str, Any]:
        """Engine metadata from ``run.json`` (version, wall time, atom-steps/s, ...)."""
        path = self.data_path / layout.META
        meta = read_json(path)
        if meta.get("status") not in STATUSES:
            raise RunDirError(f"{path}: status is {one_line(json.dumps(meta.get('status')))[:40]}; "
                              f"expected {' or '.join(STATUSES)}")
        return meta

    def frames(self) -> Iterator[Frame]:
        """Snapshots in the engine-independent :class:`~shearcell.engines.Frame` format.

        Only every ``snapshot_stride``-th snapshot up to ``average_until`` (analysis keys),
        and never a frame run.json lists in ``restart_frames``: the one a resumed
        segment writes as it starts holds ring forces and torques that an
        uninterrupted run would not have (docs/engines.md, "The restart frame");
        in an adaptive run none at a segment end (:meth:`Scene.analysed_step`).

        Raises
        ------
        DumpError
            If a dump is damaged (see :func:`shearcell.engines.dumps.read_frames`),
            or its frames are not the run's plan: one every ``sample_every``
            steps from step 0 and, when run.json says the run finished, up to
            its last step (a dump cut by whole frames).
        """
        stride, until = self.scene.snapshot_stride, self.scene.average_until
        every, dt = self.scene.sample_every, self.scene.timestep
        atoms = self.data_path / layout.ATOMS_DUMP
        step, skip = None, self._restart_frames()
        for k, frame in enumerate(read_frames(self.scene, self.data_path)):
            step = round(frame.time / dt)
            if step != k * every:
                raise DumpError(f"{atoms}: frame {k} is at step {step}; expected step {k * every} "
                                f"(one frame every {every} steps from 0: frames missing or out of place)")
            if until is not None and frame.time > until * (1 + 1e-9):
                return
            if k % stride == 0 and step not in skip and self.scene.analysed_step(step):
                yield frame
        n_steps = self._planned_steps()
        if n_steps is not None and (step is None or step < n_steps - n_steps % every):
            raise DumpError(f"{atoms}: ends at step {step}; run.json says the run finished {n_steps} steps, "
                            f"so frames up to step {n_steps - n_steps % every} were expected (the dump lost its end)")

    def _restart_frames(self) -> set[int]:
        """Steps of the frames written as a resumed segment started (run.json ``restart_frames``)."""
        if not (self.data_path / layout.META).exists():
            return set()
        steps = self.meta.get("restart_frames") or []
        if not (isinstance(steps, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in steps)):
            raise RunDirError(f"{self.data_path / layout.META}: restart_frames is {one_line(steps)[:40]}; "
                              "expected a list of time steps")
        return set(steps)

    def _planned_steps(self) -> int | None:
        """The steps of a run that run.json says finished ok (None: no run.json, or not ok)."""
        if not (self.data_path / layout.META).exists() or self.meta["status"] != "ok":
            return None
        n = self.meta.get("n_steps", self.scene.n_steps)
        return n if isinstance(n, int) and not isinstance(n, bool) else self.scene.n_steps

    def ring_torques(self, times: np.ndarray) -> pd.DataFrame | None:
        """Mean ring torques over the interval up to each analysed snapshot (``ring_torque.dat``).

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s] (those :meth:`frames` yields), increasing.

        Returns
        -------
        pandas.DataFrame or None
            One row per snapshot: ``torque_inner, torque_outer, torque_base`` [N m],
            the z torque of each ring (and of floor and lid) on the particles
            averaged over the table's rows after the previous snapshot up to this one
            (NaN for the first), and under pressure control the servo wall's
            ``outer_radius`` [m] and ``wall_pressure`` [Pa] averaged alike; None for
            a run without ``ring_torque.dat`` (decks before shearcell 0.3.0, or
            without stress output).
        """
        path = self.data_path / layout.TORQUE
        table = read_ring_torques(path, self.scene.timestep)
        if table is None:
            return None
        times = np.asarray(times, float)
        if table.empty and self._planned_steps() is not None:
            # an empty table is what an unstable run leaves; after a good run it is damage
            raise DumpError(f"{path}: empty, but run.json says the run finished ok; "
                            "expected one row per snapshot interval")
        servo = [c for c in columns.names(columns.TIMESERIES_SERVO) if c in table]  # pressure control
        if bool(servo) != self.scene.pressure_controlled and not table.empty:
            raise DumpError(f"{path}: {'has' if servo else 'lacks'} the servo wall's columns (radius, pressure), "
                            f"but the run is under control {self.scene.control}; expected "
                            f"{'5' if self.scene.pressure_controlled else '3 or 4'} columns")
        cols = ["torque_inner", "torque_outer", "torque_base"] + servo
        means = self._interval_means(path, "rows", times, table["step"].to_numpy(), table[cols].to_numpy())
        return pd.DataFrame(means, columns=cols)

    def _interval_means(self, path: Path, what: str, times: np.ndarray, steps: np.ndarray,
                        values: np.ndarray) -> np.ndarray:
        """:func:`~shearcell.engines.interval_means` of a table of this run, which must reach its last snapshot.

        Raises
        ------
        DumpError
            If the table ends before the last snapshot.
        """
        tol = 1e-6 * self.scene.timestep
        t = np.asarray(steps) * self.scene.timestep
        if times.size and t.size and t[-1] < times[-1] - tol:
            raise DumpError(f"{path}: ends at step {steps[-1]}, before the last snapshot at step "
                            f"{round(times[-1] / self.scene.timestep)}; expected {what} up to the last snapshot")
        return interval_means(times, steps, values, self.scene.timestep)


    def circle_sums(self, times: np.ndarray) -> tuple[CircleSums, np.ndarray] | None:
        """Chunk sums of the particles' torques about the axis over the interval up to each snapshot.

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s], increasing.

        Returns
        -------
        tuple or None
            The table (``circle_torque.dat``, :class:`~shearcell.engines.CircleSums`)
            and its ``tz`` averaged over the rows after the previous analysed
            snapshot up to each one, ``(n_snapshots, n_chunks)`` (NaN for the first);
            None where the run's deck does not write the file (LIGGGHTS, decks of
            shearcell 0.4.1 and earlier).
        """
        got = self._chunk_table(layout.CIRCLE, read_circle_sums, "the chunk sums of the run")
        if got is None:
            return None
        path, table = got
        return table, self._interval_means(path, "blocks", np.asarray(times, float), table.steps, table.tz)

    def profiles(self, times: np.ndarray) -> tuple[ChunkProfiles, dict[str, np.ndarray]] | None:
        """The engine's time-averaged chunk profiles over the interval up to each snapshot.

        Parameters
        ----------
        times : numpy.ndarray
            Times of the analysed snapshots [s], increasing.

        Returns
        -------
        tuple or None
            The table (``profiles.dat``, :class:`~shearcell.engines.ChunkProfiles`)
            and, per value (and ``count``), its means over the rows after the
            previous analysed snapshot up to each one, ``(n_snapshots, n_chunks)``
            (NaN for the first); None where the run's deck does not write the
            file (LIGGGHTS, the monolayer mode, decks rendered before it existed).
        """
        got = self._chunk_table(layout.PROFILES, read_profiles, "the run's radial profiles")
        if got is None:
            return None
        path, table = got
        names = ["count", *table.values]
        stacked = np.concatenate([table.count, *table.values.values()], axis=1)
        means = self._interval_means(path, "blocks", np.asarray(times, float), table.steps, stacked)
        n = table.count.shape[1]
        return table, {k: means[:, i * n:(i + 1) * n] for i, k in enumerate(names)}

    def _chunk_table(self, name: str, reader: Callable[[Path, float, float], ChunkTable], what: str
                     ) -> tuple[Path, ChunkTable] | None:
        """A chunk table of this run (``circle_torque.dat``, ``profiles.dat``), read and checked; None if not written.

        Raises
        ------
        DumpError
            If the deck writes the file but it is missing, holds no block after
            a run that finished ok, or its chunks are not the scene's.
        """
        if name not in resume.written_by(self.data_path, layout.DECK):
            return None
        path = self.data_path / name
        if not path.exists():
            raise DumpError(f"{path}: missing, but {layout.DECK} writes it; expected {what}")
        table = reader(path, self.scene.circle_chunk_lo, self.scene.circle_chunk_width)
        if table.steps.size == 0 and self._planned_steps() is not None:
            raise DumpError(f"{path}: no blocks, but run.json says the run finished ok; "
                            "expected one block per snapshot interval")
        if table.r_lo.size not in (0, self.scene.circle_chunks):
            raise DumpError(f"{path}: {table.r_lo.size} chunks; expected {self.scene.circle_chunks} "
                            "(circle_chunks in scene.json)")
        return path, table

    def snapshots(self, route: str = "auto") -> Iterator[tuple[float, pd.DataFrame]]:
        """Yield ``(time [s], DataFrame)`` per snapshot.

        The frame has the columns ``id, radius [m], x, y [m], vx, vy [m/s],
        omega [rad/s], mxx, mxy, myx, myy`` — the force moment
        ``M^p_ab = sum_c f_a l_b`` over pair and ring contacts [N m], by the
        ``route`` of :func:`shearcell.analysis.snapshot.snapshot_table` — plus ``type``, ``mass`` and, where
        dumped, the engine's pair stress x area ``sxx, syy, sxy`` and torque ``tqz`` [N m].
        """
        from .analysis.snapshot import snapshot_table  # analysis builds on runs, not the reverse

        for frame in self.frames():
            yield frame.time, snapshot_table(frame, route)

    @cached_property
    def bins(self) -> pd.DataFrame:
        """The radial bin table ``bins.csv`` (columns: :data:`shearcell.columns.BINS`).

        From the engine's time-averaged profiles where the run has them
        (``summary["profiles_from"]``), else from the snapshots.

        Raises
        ------
        RunDirError
            If the table is unreadable, its columns are not exactly those of
            :data:`shearcell.columns.BINS` or a column is not numeric, or it
            does not hold one row per bin (``n_bins``, bins 0, 1, ...).
        """
        return self._bin_table(layout.BINS)

    @cached_property
    def bins_snapshots(self) -> pd.DataFrame:
        """The same bin table from the snapshots alone, ``bins_snapshots.csv``: the cross-check of :attr:`bins`.

        Raises
        ------
        RunDirError
            As :attr:`bins`.
        """
        return self._bin_table(layout.BINS_SNAPSHOTS)

    def _bin_table(self, name: str) -> pd.DataFrame:
        path = self.path / name
        table = read_table(path, columns.names(columns.BINS))
        n = self.scene.n_bins
        if len(table) != n or not (table["bin"].to_numpy() == np.arange(len(table))).all():
            raise RunDirError(f"{path}: holds {len(table)} rows (bins {', '.join(map(str, table['bin'][:8]))}); "
                              f"expected one row per bin, 0 to {n - 1} (n_bins = {n})")
        return table

    @cached_property
    def timeseries(self) -> pd.DataFrame:
        """Domain averages per snapshot ``timeseries.csv`` (columns: :data:`shearcell.columns.TIMESERIES`)."""
        return read_table(self.path / layout.TIMESERIES, columns.timeseries_names(self.scene.pressure_controlled))

    @cached_property
    def summary(self) -> dict[str, Any]:
        """Per-run figures ``summary.json``: steady state, torque balance, spikes, shear band.

        Raises
        ------
        RunDirError
            If it is not a JSON object with exactly the keys of
            :data:`shearcell.columns.SUMMARY_JSON`, a status of ok or unstable,
            analysis parameters the scene knows and a torque balance object.
        """
        path = self.path / layout.SUMMARY
        summary = read_json(path)
        # read while the run is opened (its analysis keys), before the scene exists: the record says
        expected = columns.summary_names(self.record["parameters"].get("control") == "pressure")
        _check_keys(path, summary, expected, "", optional=columns.SUMMARY_ADDED)
        if summary["status"] not in STATUSES:
            raise RunDirError(f"{path}: status is {one_line(json.dumps(summary['status']))[:40]}; "
                              f"expected {' or '.join(STATUSES)}")
        for key, kind in (("analysis", dict), ("torque_balance", dict), ("spikes", list)):
            if not isinstance(summary[key], kind):
                raise RunDirError(f"{path}: {key} is a JSON {json_kind(summary[key])}; "
                                  f"expected a JSON {'object' if kind is dict else 'array'}")
        check_parameters(path, summary["analysis"], "analysis")
        if summary["steady"] is not None:
            if not isinstance(summary["steady"], dict):
                raise RunDirError(f"{path}: steady is a JSON {json_kind(summary['steady'])}; "
                                  "expected a JSON object or null")
            _check_keys(path, summary["steady"], columns.names(columns.STEADY), "steady.")
        tb = summary["torque_balance"]
        names = columns.names(columns.TORQUE_BALANCE)
        optional = tuple(k for k in names if k not in _REQUIRED_TORQUE_KEYS)
        _check_keys(path, tb, names, "torque_balance.", optional=optional)
        if not (isinstance(tb["reasons"], list) and all(isinstance(r, str) for r in tb["reasons"])):
            raise RunDirError(f"{path}: torque_balance.reasons is {one_line(json.dumps(tb['reasons']))[:40]}; "
                              "expected a JSON array of strings")
        # judged as it is read, by the rule that wrote it: a summary.json from before the verdict
        # (shearcell 0.4) gets one, and an edited one cannot claim what its own checks deny
        judged = verdict.judge(summary)
        summary.update(zip(VERDICT_KEYS, (judged.verdict, judged.reason)))
        return summary


def _check_keys(path: Path, record: dict[str, Any], expected: tuple[str, ...], prefix: str,
                optional: tuple[str, ...] = ()) -> None:
    """Refuse a JSON object with keys missing (besides ``optional``) or foreign to ``expected``."""
    missing = [k for k in expected if k not in record and k not in optional]
    foreign = [k for k in record if k not in expected]
    if missing or foreign:
        what = "; ".join(part for part in (
            f"key(s) {', '.join(prefix + k for k in missing)} missing" if missing else "",
            f"unknown key(s) {', '.join(repr(prefix + k) for k in foreign)}" if foreign else "") if part)
        raise RunDirError(f"{path}: {what}; expected the keys of shearcell.columns "
                          f"({', '.join(prefix + k for k in expected)})")


def read_table(path: Path, names: tuple[str, ...]) -> pd.DataFrame:
    """A run table (CSV) whose columns are exactly ``names``, all numeric, in that order.

    Parameters
    ----------
    path : Path
        bins.csv or timeseries.csv of a run.
    names : tuple of str
        The columns it must have (:mod:`shearcell.columns`).

    Raises
    ------
    RunDirError
        One line naming the file: missing, unreadable, not CSV, missing or
        foreign columns, or a non-numeric value.
    """
    try:
        table = pd.read_csv(path)
    except FileNotFoundError:
        raise RunDirError(f"{path}: missing; the run has not been analysed") from None
    except UnicodeDecodeError as exc:
        raise RunDirError(f"{path}: not a text file (byte at offset {exc.start}); expected a CSV table") from None
    except pd.errors.EmptyDataError:
        raise RunDirError(f"{path}: empty; expected a CSV table with columns {', '.join(names)}") from None
    except (pd.errors.ParserError, ValueError, OSError) as exc:
        raise RunDirError(f"{path}: not a CSV table ({one_line(exc)[:120]})") from None
    missing = [c for c in names if c not in table.columns]
    foreign = [str(c) for c in table.columns if c not in names]
    if missing or foreign:
        what = "; ".join(part for part in (
            f"column(s) {', '.join(missing)} missing" if missing else "",
            f"unknown column(s) {', '.join(map(repr, foreign))}" if foreign else "") if part)
        raise RunDirError(f"{path}: {what}; expected the columns of shearcell.columns ({', '.join(names)})")
    if table.empty:
        raise RunDirError(f"{path}: a header and no rows; expected one row per "
                          f"{'bin' if 'bin' in names else 'snapshot'}")
    for c in names:
        # booleans (timeseries' steady, spike) are numbers too; an empty column reads as float NaN
        if not (pd.api.types.is_numeric_dtype(table[c]) or pd.api.types.is_bool_dtype(table[c])):
            bad = table[c][pd.to_numeric(table[c], errors="coerce").isna() & table[c].notna()]
            raise RunDirError(f"{path}: column {c} holds a non-numeric value "
                              f"({one_line(bad.iloc[0] if len(bad) else table[c].iloc[0])[:40]!r}); expected numbers")
    return table[list(names)]


def load_run(run_dir: str | Path, analysis: dict[str, Any] | None = None) -> Run:
    """Open a run directory written by the workflow.

    ``analysis`` overrides the analysis parameters (``n_bins``, ``weights``,
    ``transient``, ``transient_method``, ``thickness``); by default they are
    those recorded in ``summary.json``.

    Examples
    --------
    >>> run = load_run("results/smoke/alpha0.8")          # doctest: +SKIP
    >>> for t, df in run.snapshots():                     # doctest: +SKIP
    ...     print(t, df[["mxx", "myy"]].sum().values)
    >>> run.bins[["x_over_d", "sigma_T", "deviatoric_fraction"]]  # doctest: +SKIP
    """
    return Run(run_dir, analysis)

