"""The records of a run directory, read, checked and written in one place.

Layout of a run directory (written by the workflow; file names in :mod:`shearcell.layout`)::

    scene.json      parameters, derived values (time step, ...), hash, packing
    deck.lmp        the rendered deck;  atoms.data  the initial packing
    log.lammps      engine log;  run.json  engine version, timings, commit
    atoms.dump      per-atom snapshots;  contacts.dump  pair contacts
    ring_torque.dat ring torques, mean over each snapshot interval (~one sample per collision)
    circle_torque.dat chunk sums of the particles' torques about the axis, on the same samples
    profiles.dat    chunk sums of polar moments, areas and velocity moments, every few samples
    profile_atoms.dump  LIGGGHTS: the same per particle (interval means), put into the chunks when read
    bins.csv        radial bin table (from the profiles where the run has them, else the snapshots);
    bins_snapshots.csv  the same from the snapshots;  timeseries.csv  domain averages per snapshot
    summary.json    analysis parameters, steady-state start, torque balance, spikes
    shared.json     only in a run that reuses an identical sibling's simulation:
                    {"source": "<study>/<run>", "hash": ...}, another run of the same
                    study with the same scene hash; dumps, log and run.json are read there

A run identical to a run of another study holds a copy of that run's
simulation files (:func:`copy_simulation`); its run.json names the run in
``simulated_in``.

This module owns the records: scene.json, run.json, summary.json and
shared.json (``read_*``, ``write_*`` and the checks between them), and the
analysis tables bins.csv and timeseries.csv (:func:`read_table`). The engine's
own files (dumps, sampled tables, the parts of a killed run) are read by
:mod:`shearcell.engines` (``dumps``, ``readers``, ``resume``);
:class:`shearcell.runs.Run` joins both into one run.

Every reader here is strict: a missing, damaged or inconsistent file raises one
:class:`~shearcell.errors.RunDirError` (a :class:`~shearcell.errors.ShearcellError`
and so ``ValueError``) whose message is one line naming the file and what is
wrong. The one lenient reader, :func:`derived_value`, answers None for a record
it cannot use, where its caller (the engine runner's plan) has a fallback.

It stands low in the house: it imports the scene's fields, the columns and the
verdict, never the engines, the config or the analysis, so that every one of
them can read a record through it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from functools import cache
from pathlib import Path
from typing import Any, NotRequired, TypedDict

import numpy as np
import pandas as pd

from . import atomic, columns, layout, verdict
from .errors import RunDirError, one_line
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


class SceneRecord(TypedDict):
    """``scene.json``: what :meth:`Scene.to_json` writes, with the packing and the rendered files' hashes."""

    study: str
    name: str
    hash: str
    #: The scene's simulation keys (:meth:`Scene.simulation_parameters`).
    parameters: dict[str, Any]
    #: :meth:`Scene.derived`: time step, strides, the engine's values, ...
    derived: dict[str, Any]
    #: ``n_particles``, ``spacing``, ``solid_fraction`` of the placement made.
    packing: NotRequired[dict[str, Any]]
    #: File name -> SHA-256 of the deck, resume deck and data file as rendered.
    rendered: NotRequired[dict[str, str]]


class SharedRecord(TypedDict):
    """``shared.json``: the run of the same study whose simulation this run reuses."""

    #: ``<study>/<run>`` (plain names).
    source: str
    #: The scene hash both runs have.
    hash: NotRequired[str]


# ---- JSON records ---------------------------------------------------------------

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
        raw = Path(path).read_bytes()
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


def as_recorded(value: Any) -> Any:
    """``value`` as a JSON record holds it once read back (tuples as lists, ...): what a record is compared with."""
    return json.loads(json.dumps(value))


def _write(path: str | Path, record: Any) -> None:
    # every record is written whole or not at all: a reader never sees half of one
    atomic.write_json(path, record)


# ---- scene.json -------------------------------------------------------------------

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


def read_scene(path: Path) -> SceneRecord:
    """A checked ``scene.json``: an object with study, name, hash, parameters (the Scene's keys), derived.

    Raises
    ------
    RunDirError
        If it is missing or not a JSON object, lacks one of
        :data:`SCENE_RECORD_KEYS`, names an empty study, run or hash, or its
        parameters are not the scene's (:func:`check_parameters`).
    """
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
    return typing.cast(SceneRecord, record)


def scene_of(path: Path, record: SceneRecord, analysis: dict[str, Any]) -> Scene:
    """The :class:`Scene` a checked scene.json record (:func:`read_scene`) describes, with ``analysis``'s keys.

    Raises
    ------
    RunDirError
        If the scene cannot be built from it, or its hash is not that of its
        parameters (they were edited after the run was rendered).
    """
    try:
        scene = Scene.from_json(dict(record), analysis)
    except (TypeError, ValueError) as exc:
        raise RunDirError(f"{path}: not a valid scene ({one_line(exc)})") from None
    if scene.hash != record["hash"]:
        raise RunDirError(f"{path}: hash {record['hash']} does not match its parameters "
                          f"(hash {scene.hash}); the parameters were edited after the run was rendered")
    return scene


def derived_value(run_dir: Path, key: str, kind: type = int) -> Any:
    """A positive derived value of the run directory's ``scene.json``; None without one (lenient).

    None where scene.json is missing or damaged, or lacks ``key`` or holds a
    value that is not a positive ``kind``: the runner then goes without the
    plan (an ad-hoc deck), as it does for a run directory without a record.
    """
    try:
        derived = read_json(Path(run_dir) / layout.SCENE).get("derived")
    except RunDirError:
        return None
    value = derived.get(key) if isinstance(derived, dict) else None
    ok = isinstance(value, (int, float) if kind is float else int) and not isinstance(value, bool) and value > 0
    return value if ok else None


def write_scene(path: str | Path, record: SceneRecord) -> None:
    """Write ``scene.json`` (atomically; the renderer writes it last, once the files it hashes are written)."""
    _write(path, record)


# ---- shared.json and where the simulation lives ------------------------------------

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


def check_shared(run_dir: Path, data_path: Path, scene_hash: str) -> None:
    """The shared simulation in ``data_path`` is of this very scene (what share_run checked when it wrote shared.json).

    Raises
    ------
    RunDirError
        If the source's scene hash, or the hash shared.json records, is not ``scene_hash``.
    """
    shared = Path(run_dir) / layout.SHARED
    theirs = read_scene(data_path / layout.SCENE)["hash"]
    recorded = read_json(shared).get("hash", scene_hash)
    if theirs != scene_hash or recorded != scene_hash:
        raise RunDirError(f"{shared}: source {data_path.name} has scene hash {theirs}, this run "
                          f"{scene_hash} (shared.json says {recorded}); expected the same scene")


def write_shared(path: str | Path, source: str, scene_hash: str) -> None:
    """Write ``shared.json``: this run reuses the simulation of ``source`` (``<study>/<run>``), of scene ``scene_hash``."""
    record: SharedRecord = {"source": source, "hash": scene_hash}
    _write(path, record)


def remove_stale_shared(run_dir: str | Path) -> bool:
    """Remove a shared.json left from a config that shared another run's simulation; whether there was one.

    A run that has its own simulation now must not be read through it.
    """
    shared = Path(run_dir) / layout.SHARED
    if not shared.exists():
        return False
    shared.unlink()
    return True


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
    mine = read_scene(run_dir / layout.SCENE)
    theirs = read_scene(source / layout.SCENE)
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
    # the engine's log is no declared output (its name is the engine's), but it is the run's provenance;
    # nor are LIGGGHTS's profiles per particle (a deck of one engine writes them), which bins.csv comes from
    for name in (*layout.ENGINE_LOGS.values(), layout.PROFILE_ATOMS):
        if (source / name).is_file():
            atomic.copy(source / name, run_dir / name)
        elif name == layout.PROFILE_ATOMS:
            (run_dir / name).unlink(missing_ok=True)
    write_meta(run_dir / layout.META, {**meta, "simulated_in": source_name})


# ---- run.json -------------------------------------------------------------------------

def read_meta(path: Path) -> dict[str, Any]:
    """A checked ``run.json``: a JSON object whose status is one of :data:`STATUSES`.

    Its other keys are read where they are used (:func:`simulated_in`,
    :func:`restart_frames`), so that a run whose engine metadata lacks one is
    refused only by a reader that needs it.
    """
    meta = read_json(path)
    if meta.get("status") not in STATUSES:
        raise RunDirError(f"{path}: status is {one_line(json.dumps(meta.get('status')))[:40]}; "
                          f"expected {' or '.join(STATUSES)}")
    return meta


def simulated_in(path: Path, meta: dict[str, Any]) -> str | None:
    """run.json's ``simulated_in`` (``<study>/<run>`` of the run a copy came from), None if absent.

    Raises
    ------
    RunDirError
        If it is not a ``<study>/<run>`` of plain names.
    """
    source = meta.get("simulated_in")
    if source is not None and source_parts(source) is None:
        raise RunDirError(f"{path}: simulated_in is {one_line(json.dumps(source))[:60]}; "
                          "expected \"<study>/<run>\" or no such key")
    return source


def restart_frames(path: Path, meta: dict[str, Any]) -> set[int]:
    """Steps of the frames written as a resumed segment started (run.json ``restart_frames``).

    Raises
    ------
    RunDirError
        If it is not a list of time steps.
    """
    steps = meta.get("restart_frames") or []
    if not (isinstance(steps, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in steps)):
        raise RunDirError(f"{path}: restart_frames is {one_line(steps)[:40]}; expected a list of time steps")
    return set(steps)


def check_rendered(data_path: Path, meta: dict[str, Any]) -> None:
    """The simulation ran the inputs scene.json describes (run.json's hashes against scene.json's).

    A run re-rendered after it was simulated (another config, another
    invocation) has dumps of one scene beside the parameters of another.

    Raises
    ------
    RunDirError
        If run.json records another deck or data file than scene.json's ``rendered``.
    """
    rendered = read_scene(data_path / layout.SCENE).get("rendered") or {}
    for name, key in ((layout.DECK, "deck_sha256"), (layout.DATA, "data_sha256")):
        ran, now = meta.get(key), rendered.get(name)
        if ran and now and ran != now:
            raise RunDirError(f"{data_path / layout.META}: the simulation ran another {name} (sha256 "
                              f"{ran[:12]}) than scene.json records ({now[:12]}); the run was re-rendered after "
                              "it was simulated: simulate it again")


def write_meta(path: str | Path, meta: dict[str, Any]) -> None:
    """Write ``run.json`` (atomically, NaN as null)."""
    _write(path, meta)


# ---- summary.json ---------------------------------------------------------------------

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


def read_summary(path: Path, pressure_controlled: bool) -> dict[str, Any]:
    """A checked ``summary.json``, judged as it is read (its ``verdict`` and ``verdict_reason``).

    Parameters
    ----------
    path : Path
        The run's summary.json.
    pressure_controlled : bool
        Whether the run is under pressure control (its summary has the servo wall's keys).

    Raises
    ------
    RunDirError
        If it is not a JSON object with exactly the keys of
        :data:`shearcell.columns.SUMMARY_JSON` (those of
        :data:`shearcell.columns.SUMMARY_ADDED` may be missing), a status of
        ok or unstable, analysis parameters the scene knows and a torque
        balance object.
    """
    summary = read_json(path)
    _check_keys(path, summary, columns.summary_names(pressure_controlled), "", optional=columns.SUMMARY_ADDED)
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
    if summary.get("routes") is not None:
        if not isinstance(summary["routes"], dict):
            raise RunDirError(f"{path}: routes is a JSON {json_kind(summary['routes'])}; "
                              "expected a JSON object or null")
        _check_keys(path, summary["routes"], columns.names(columns.ROUTES), "routes.")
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


def write_summary(path: str | Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` (atomically, NaN as null)."""
    _write(path, summary)


# ---- the analysis tables ----------------------------------------------------------------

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


def read_bin_table(path: Path, n_bins: int) -> pd.DataFrame:
    """A bin table (bins.csv, bins_snapshots.csv): :func:`read_table` with the columns of
    :data:`shearcell.columns.BINS`, one row per bin, 0 to ``n_bins - 1``.

    Raises
    ------
    RunDirError
        As :func:`read_table`, or if it does not hold one row per bin.
    """
    table = read_table(path, columns.names(columns.BINS))
    if len(table) != n_bins or not (table["bin"].to_numpy() == np.arange(len(table))).all():
        raise RunDirError(f"{path}: holds {len(table)} rows (bins {', '.join(map(str, table['bin'][:8]))}); "
                          f"expected one row per bin, 0 to {n_bins - 1} (n_bins = {n_bins})")
    return table
