"""Configuration: validation against the JSON schema and expansion of studies into scenes.

The schema (``workflow/schemas/config.schema.yaml``) is the single list of
keys, types, limits, defaults and descriptions. :func:`check` turns the first
violation into one line that names the key and what is allowed; the physics
limits a schema cannot express (a gap of a few diameters, a solid fraction the
packing can reach, a transient shorter than the run) are checked in
:func:`expand` once the scenes exist.
"""

from __future__ import annotations

import copy
import difflib
import functools
import itertools
import json
import math
import os
import re
import sys
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from . import engines, layout, resources
from .errors import ShearcellError
from .scene import Scene
from .steady import MSER_BATCH

#: The schema file, shipped with the package (:mod:`shearcell.resources`).
SCHEMA = "config.schema.yaml"

#: Short prefixes for run names built from varied keys (``alpha0.81``).
NAME_PREFIX = {"solid_fraction": "alpha", "friction": "mu", "omega": "omega", "packing": "",
               "size_distribution": "", "mode": ""}
RUN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")  # used with fullmatch
#: The narrowest gap, in particle diameters, that still makes a shear cell.
MIN_GAP_DIAMETERS = 3.0
#: Pressure control: the target pressure at most this fraction of E (grain overlaps stay small) ...
MAX_PRESSURE_OVER_E = 1e-3
#: ... and the servo wall's time t_P at least 1 / this many steps (its explicit drag stays stable).
MAX_STEP_OVER_PRESSURE_TIME = 0.1
#: Steps one engine run can take (a 32-bit step count in the run command).
MAX_STEPS = 2**31 - 1
#: Fewest snapshot intervals per segment of an adaptive run (its segment ends are not analysed).
MIN_SEGMENT_SNAPSHOTS = 5


#: Largest magnitude of a config number: every scene key has a far smaller bound in the schema,
#: and below this no product or square of two config numbers overflows a double.
MAX_MAGNITUDE = 1e150
#: Control characters: a trailing newline passes a ``$`` pattern, and none belongs in a name.
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")
#: Free-text keys, never rendered into a deck, where YAML block scalars put newlines and tabs.
FREE_TEXT_KEYS = ("description",)
#: Folders a results folder may never be in, nor be: the system's.
SYSTEM_FOLDERS = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc", "/run",
                  "/sbin", "/snap", "/sys", "/usr", "/var/backups", "/var/cache", "/var/lib", "/var/local",
                  "/var/lock", "/var/log", "/var/mail", "/var/opt", "/var/run", "/var/spool")
#: The project's own folders (beside the Snakefile), which results may never be in.
SOURCE_FOLDERS = (".ci", ".git", ".snakemake", "bench", "decks", "docs", "profiles", "scripts", "studies",
                  "tests", "workflow")


class ConfigError(ShearcellError):
    """A configuration problem, described in one line naming the key."""


def _bad(path: tuple[Any, ...], value: Any, allowed: str) -> ConfigError:
    shown = repr(value)
    shown = shown if len(shown) <= 40 else f"{shown[:20]}...({len(shown)} characters)"
    return ConfigError(f"config key {_key(path)}: {shown} is not allowed; allowed: {allowed}")


def check_values(obj: Any, path: tuple[Any, ...] = ()) -> None:
    """Refuse what no schema comparison catches, anywhere in a config.

    Non-finite numbers (JSON-schema bounds are comparisons NaN always passes),
    subnormal floats (engines cannot parse them back), magnitudes above
    :data:`MAX_MAGNITUDE`, mapping keys that are not strings (YAML reads ``on``,
    ``null`` and ``1`` as a boolean, None and a number), control characters in
    names and values, and values of types a config has no use for (YAML dates).

    Raises
    ------
    ConfigError
        One line naming the key.
    """
    if isinstance(obj, dict):
        for key, value in obj.items():
            if not isinstance(key, str):
                raise ConfigError(
                    f"config key {_key(path)}: name {key!r} is a {type(key).__name__}, not a string (YAML reads "
                    "on, off, yes, no, null and bare numbers so); allowed: names in quotes")
            if _CONTROL.search(key):
                raise ConfigError(f"config key {_key(path)}: name {key!r} holds a control character; "
                                  "allowed: printable names")
            check_values(value, path + (key,))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            check_values(value, path + (i,))
    elif isinstance(obj, str):
        text = obj.replace("\n", "").replace("\t", "") if path and path[-1] in FREE_TEXT_KEYS else obj
        if _CONTROL.search(text):
            raise _bad(path, obj, "text without control characters (no newline, tab or escape)")
    elif isinstance(obj, bool) or obj is None:
        return
    elif isinstance(obj, int):
        if abs(obj) > MAX_MAGNITUDE:
            raise _bad(path, obj, f"numbers of magnitude <= {MAX_MAGNITUDE:g}")
    elif isinstance(obj, float):
        if not math.isfinite(obj):
            raise _bad(path, obj, "finite numbers")
        if obj != 0.0 and abs(obj) < sys.float_info.min:
            raise _bad(path, obj, f"0 or numbers of magnitude >= {sys.float_info.min:g} (not subnormal)")
        if abs(obj) > MAX_MAGNITUDE:
            raise _bad(path, obj, f"numbers of magnitude <= {MAX_MAGNITUDE:g}")
    else:
        raise _bad(path, obj, "numbers, strings, booleans, null, lists and mappings")


def results_folder(results: str, workdir: str | Path, project: str | Path) -> Path:
    """Check the ``results`` key and return the folder it names.

    A relative folder must stay inside the working directory (no ``..`` that
    climbs out of it); an absolute one must not be ``/`` or a system folder.
    Neither may be the project's folder or lie inside its source folders.

    Raises
    ------
    ConfigError
        One line naming ``results`` and what is allowed.
    """
    workdir, project = Path(workdir).resolve(), Path(project).resolve()
    given = Path(results)
    folder = _resolve(given if given.is_absolute() else workdir / given, "results")
    # climbing is read from the path as written: a results link to a scratch disk is fine
    if not given.is_absolute() and os.path.normpath(given).split(os.sep)[0] == "..":
        raise _bad(("results",), results, f"a folder inside the working directory {workdir} (no '..' out of it), "
                                          "or an absolute path")
    if folder == Path("/") or any(folder.is_relative_to(s) for s in SYSTEM_FOLDERS):
        raise _bad(("results",), results, "a folder that is not / or inside a system folder "
                                          f"({', '.join(SYSTEM_FOLDERS)})")
    if os.path.normpath(given) == "." or folder == workdir:
        raise _bad(("results",), results, "a sub-folder of the working directory (study folders would mix with "
                                          "what is there)")
    if folder == project or any(folder.is_relative_to(project / s) for s in SOURCE_FOLDERS):
        raise _bad(("results",), results, f"a folder outside the project's own folders ({project} and its "
                                          f"{', '.join(SOURCE_FOLDERS)})")
    return folder


def _resolve(path: Path, key: str) -> Path:
    """``path`` with its symbolic links resolved; :class:`ConfigError` naming ``key`` for a symlink loop.

    A loop (a link to itself, two links to each other, a link below one) would
    otherwise be a ``RuntimeError`` traceback (an ``OSError`` from Python 3.13 on)
    from wherever the path is first resolved.
    """
    try:
        return path.resolve()
    except (RuntimeError, OSError) as err:
        raise ConfigError(f"config key {key}: its folder {path} cannot be resolved ({err.__class__.__name__}: "
                          f"{err}); allowed: a folder whose path holds no symbolic link loop") from None


#: The file that marks a folder as a shearcell results folder (written at start-up), so that another
#: config's results folder is not nested inside it, nor it inside another.
RESULTS_MARKER = ".shearcell-results"


def confine_runs(folder: Path, studies: dict[str, list[Scene]], project: str | Path) -> None:
    """Check that every study and run folder stays clear of the project and of other results folders.

    ``results`` itself is checked by :func:`results_folder`; a results folder
    that holds the checkout is allowed, so each study and run folder under it
    (symbolic links resolved) must neither be the project, hold it, nor lie in
    one of its source folders (:data:`SOURCE_FOLDERS`), nor be another
    config's results folder (it holds :data:`RESULTS_MARKER`): the outer
    config's tables would overwrite the inner one's. A results folder inside
    another one's own folder, beside its studies (``results/quick`` beside
    ``results/solid_fraction``), is allowed. A study or run folder that is a
    symbolic link must stay inside the results folder and may not be another
    run's folder (two runs would write one folder), and a symlink loop is
    refused (``results`` itself may be a link, to a scratch disk say).

    Raises
    ------
    ConfigError
        One line naming the study or run and the folder it would write.
    """
    project, folder = Path(project).resolve(), _resolve(Path(folder), "results")
    seen: dict[Path, str] = {}
    for study, scenes in studies.items():
        for name, path in ((f"studies.{study}", folder / study),
                           *((f"studies.{study} run {s.name}", folder / study / s.name) for s in scenes)):
            where = _resolve(path, name)
            if project.is_relative_to(where) or any(where.is_relative_to(project / s) for s in SOURCE_FOLDERS):
                raise ConfigError(f"config key {name}: its folder {where} would be or hold the project {project}, "
                                  "or lie in its source folders; allowed: study and run folders outside them")
            if where == folder or not where.is_relative_to(folder):
                raise ConfigError(f"config key {name}: its folder {path} is a symbolic link to {where}, out of the "
                                  f"results folder {folder}; allowed: study and run folders inside it")
            if where in seen:
                raise ConfigError(f"config key {name}: its folder {path} is a symbolic link to {where}, the folder "
                                  f"of {seen[where]}; allowed: a folder of its own for each study and run")
            seen[where] = name
            if (path / RESULTS_MARKER).exists():
                raise ConfigError(f"config key {name}: its folder {path} is another config's results folder; "
                                  "allowed: a study or run name that names no other results folder")


def _integral(value: Any, schema: dict[str, Any]) -> Any:
    """An integral float as an int where the schema asks for an integer; -0.0 as 0.0."""
    types = schema.get("type")
    types = types if isinstance(types, list) else [types]
    if isinstance(value, float) and not isinstance(value, bool):
        if "integer" in types and value.is_integer():
            return int(value)
        if value == 0.0:
            return 0.0
    return value


def normalise(params: dict[str, Any], scene_schema: dict[str, Any] | None = None) -> dict[str, Any]:
    """Scene parameters with integral floats as ints where the schema asks for integers (``seed: 2.0``)."""
    props = (scene_schema or load_schema()["properties"]["scene"])["properties"]
    return {k: _integral(v, props.get(k, {})) for k, v in params.items()}


def load_schema() -> dict[str, Any]:
    """The config schema as a dict (a fresh copy: callers may change it)."""
    return copy.deepcopy(_parsed_schema())


@functools.cache
def _parsed_schema() -> dict[str, Any]:
    """The schema file parsed once per process: parsing its YAML costs 50 ms, and a config check reads it
    several times."""
    return yaml.safe_load(resources.read_text("schemas", SCHEMA))


def _key(path: list[Any] | tuple[Any, ...]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _allowed(schema: dict[str, Any]) -> str:
    parts = []
    if "enum" in schema:
        # the values say it all: "one of lammps, liggghts", not "..., string"
        parts.append("one of " + ", ".join("null" if v is None else str(v) for v in schema["enum"]))
    elif "type" in schema:
        t = schema["type"]
        parts.append(" or ".join(t) if isinstance(t, list) else t)
    for word, op in (("exclusiveMinimum", ">"), ("minimum", ">="),
                     ("exclusiveMaximum", "<"), ("maximum", "<=")):
        if word in schema:
            parts.append(f"{op} {schema[word]:g}")
    if "pattern" in schema:
        parts.append(f"matching {schema['pattern']}")
    if "properties" in schema:
        parts.append("keys " + ", ".join(schema["properties"]))
    return ", ".join(parts) or "see workflow/schemas/config.schema.yaml"


def _did_you_mean(unknown: list[str], allowed: list[str]) -> str:
    """The hint ' (did you mean `solid_fraction`?)' for unknown keys close to an allowed one (difflib); or ''."""
    close = {k: difflib.get_close_matches(str(k), allowed, n=1) for k in unknown}
    close = {k: m[0] for k, m in close.items() if m}
    if not close:
        return ""
    if len(unknown) == 1:
        return f" (did you mean `{close[unknown[0]]}`?)"
    return " (did you mean " + ", ".join(f"`{m}` for {k!r}" for k, m in close.items()) + "?)"


def _one_line(err: jsonschema.ValidationError, prefix: tuple[Any, ...] = ()) -> str:
    path = prefix + tuple(err.absolute_path)
    sch = err.schema if isinstance(err.schema, dict) else {}
    if err.validator == "additionalProperties":
        allowed = list(sch.get("properties", {}))
        extra = sorted(set(err.instance) - set(allowed))
        names = ", ".join(map(repr, extra))
        return (f"config key {_key(path + (extra[0],)) if extra else _key(path)}: "
                f"unknown key{'s' if len(extra) > 1 else ''} {names}"
                f"{_did_you_mean(extra, allowed)}; allowed keys: {', '.join(allowed)}")
    if err.validator == "propertyNames":
        return (f"config key {_key(path)}: name {err.instance!r} is not allowed; "
                f"allowed: names matching {sch['propertyNames']['pattern']}")
    if err.validator == "required":
        return f"config key {_key(path)}: {err.message}"
    value = err.instance
    shown = repr(value) if not isinstance(value, (dict, list)) else type(value).__name__
    hint = ""
    if sch.get("type") == "boolean" and isinstance(value, str) and value.lower() in ("true", "false"):
        # Snakemake's --config reads only True and False as booleans; `false` stays a string
        hint = f" (true or false in YAML; on the command line --config {'.'.join(map(str, path))}=" \
               f"{value.capitalize()})"
    return f"config key {_key(path)}: {shown} is not allowed; allowed: {_allowed(sch)}{hint}"


def _validate(instance: Any, schema: dict[str, Any], prefix: tuple[Any, ...] = ()) -> None:
    validator = jsonschema.Draft202012Validator(schema)
    err = jsonschema.exceptions.best_match(validator.iter_errors(instance))
    if err is not None:
        raise ConfigError(_one_line(err, prefix))


def with_defaults(config: dict[str, Any], schema: dict[str, Any] | None = None) -> dict[str, Any]:
    """A copy of ``config`` with the schema's defaults filled in (top level and scene)."""
    schema = schema or load_schema()
    out = copy.deepcopy(config)
    for key, sub in schema["properties"].items():
        if "default" in sub:
            out.setdefault(key, copy.deepcopy(sub["default"]))
    scene = out.setdefault("scene", {})
    for key, sub in schema["properties"]["scene"]["properties"].items():
        scene.setdefault(key, sub.get("default"))
    return out


def scene_defaults() -> dict[str, Any]:
    """The schema's default scene."""
    return with_defaults({"studies": {}})["scene"]


def engine_defaults(params: dict[str, Any], engine: str) -> dict[str, Any]:
    """Scene parameters with the defaults that depend on the engine filled in (the one place they are).

    ``inertia`` left out (the schema's null) becomes the first rotational
    inertia of the engine's 2D integrator (:attr:`~shearcell.engines.base.Engine.planar_inertias`):
    sphere on LAMMPS, disc on LIGGGHTS, whose 2D ``nve/sphere`` has nothing
    else; sphere in the monolayer mode (3D spheres) on either. A LAMMPS scene
    thus has sphere inertia, as before the default depended on the engine, and
    the same hash. An explicit inertia is kept: the engine's refusal
    (:meth:`~shearcell.engines.base.Engine.refuse`) judges it.
    """
    if params.get("inertia") is not None:
        return params
    monolayer = params.get("mode") == "monolayer"
    return {**params, "inertia": "sphere" if monolayer else engines.get(engine).planar_inertias[0]}


def scene_from(study: str, name: str, params: dict[str, Any]) -> Scene:
    """A Scene from a (possibly partial) parameter mapping; missing keys take the schema (and engine) defaults."""
    defaults = with_defaults({"studies": {}})
    params = {**defaults["scene"], **params}
    engine = params.pop("engine", defaults["engine"])
    return Scene(study=study, name=name, engine=engine, **engine_defaults(params, engine))


def check_analysis(analysis: Any) -> None:
    """Refuse analysis overrides (``load_run(..., analysis=...)``) that the config would refuse, in one line.

    Parameters
    ----------
    analysis : mapping
        Analysis keys (``n_bins``, ``transient``, ``snapshot_stride``, ...) and their values.

    Raises
    ------
    ConfigError
        A key that is no analysis key (with a did-you-mean hint), a non-finite
        number, or a value outside the schema's type and range for that key.
    """
    from .scene import ANALYSIS_KEYS

    if not isinstance(analysis, dict):
        raise ConfigError(f"analysis: a {type(analysis).__name__}; expected a mapping of analysis keys "
                          f"({', '.join(ANALYSIS_KEYS)})")
    props = _parsed_schema()["properties"]["scene"]["properties"]
    schema = {"type": "object", "additionalProperties": False,
              "properties": {k: props[k] for k in ANALYSIS_KEYS if k in props}}
    check_values(analysis, ("analysis",))
    _validate(analysis, schema, ("analysis",))


def check(config: dict[str, Any], schema: dict[str, Any] | None = None) -> None:
    """Validate a raw config; raise :class:`ConfigError` with one line on the first problem."""
    schema = schema or load_schema()
    if not isinstance(config, dict):
        raise ConfigError("config: expected a mapping with keys " + ", ".join(schema["properties"]))
    check_values(config)
    _validate(config, schema)
    scene_schema = schema["properties"]["scene"]
    for study, spec in config["studies"].items():
        base = ("studies", study)
        _validate(spec.get("scene", {}), scene_schema, base + ("scene",))
        for key, values in spec.get("vary", {}).items():
            for value in values:
                _validate({key: value}, scene_schema, base + ("vary",))
        for i, run in enumerate(spec.get("runs", [])):
            run = dict(run)
            name = run.pop("name", None)
            if name is not None and not (isinstance(name, str) and RUN_NAME.fullmatch(name)):
                raise ConfigError(
                    f"config key {_key(base + ('runs', i, 'name'))}: {name!r} is not allowed; "
                    f"allowed: names matching {RUN_NAME.pattern}")
            _validate(run, scene_schema, base + ("runs", i))


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def run_name(overrides: dict[str, Any]) -> str:
    """Readable run name from the overrides that define a run, e.g. ``alpha0.81``."""
    if not overrides:
        return "base"
    return "_".join(NAME_PREFIX.get(k, k) + _fmt(v) for k, v in overrides.items())


#: Name suffix of replica k >= 2 of a run (``ref_r2``); replica 1 keeps the run's name.
REPLICA_SUFFIX = "_r{}"
#: Largest seed the engines accept (the schema's limit of scene.seed).
MAX_SEED = 2147483647


def _settings_of(spec: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """A study's runs before replication: (name, overrides) in config order."""
    runs: list[tuple[str, dict[str, Any]]] = []
    vary = spec.get("vary", {})
    if vary:
        keys = list(vary)
        for combo in itertools.product(*(vary[k] for k in keys)):
            over = dict(zip(keys, combo))
            runs.append((run_name(over), over))
    for run in spec.get("runs", []):
        over = dict(run)
        name = over.pop("name", None) or run_name(over)
        runs.append((name, over))
    return runs or [("base", {})]


def _base_seed(config: dict[str, Any], spec: dict[str, Any]) -> int:
    top = config.get("scene", {}).get("seed")
    top = scene_defaults()["seed"] if top is None else top
    return int(spec.get("scene", {}).get("seed", top))


def _replicas(config: dict[str, Any], study: str) -> list[tuple[str, str, dict[str, Any]]]:
    """(setting, run name, overrides) of every run of a study, replicas included.

    A study with ``replicas: n`` runs each setting n times: replica 1 is the
    run as written, replica k >= 2 is named ``<name>_r<k>`` and takes the seed
    ``seed + k - 1`` (independent initial velocities, so independent samples
    of the same steady state once the transient is over).
    """
    spec = config["studies"][study]
    n = int(spec.get("replicas", 1))
    base = _base_seed(config, spec)
    out = []
    for name, over in _settings_of(spec):
        out.append((name, name, over))
        seed = int(over.get("seed", base))
        for k in range(2, n + 1):
            out.append((name, name + REPLICA_SUFFIX.format(k), {**over, "seed": seed + k - 1}))
    return out


def _runs_of(config: dict[str, Any], study: str) -> list[tuple[str, dict[str, Any]]]:
    return [(name, over) for _, name, over in _replicas(config, study)]


def replica_groups(config: dict[str, Any], study: str) -> dict[str, list[str]]:
    """Setting name -> the run names of its replicas (one name when ``replicas`` is 1)."""
    groups: dict[str, list[str]] = {}
    for setting, name, _ in _replicas(config, study):
        groups.setdefault(setting, []).append(name)
    return groups


def _pressure_checks(scene: Scene, where: str) -> None:
    """What the servo on the outer ring needs (``control: pressure``)."""
    if scene.pressure is None:
        raise ConfigError(f"{where}scene.control = pressure needs scene.pressure, the target radial stress on the "
                          "outer ring; allowed: a number of Pa (e.g. 10)")
    if scene.monolayer:
        raise ConfigError(f"{where}scene.control = pressure is built for the planar mode only; allowed: "
                          "mode planar, or control volume")
    squash = MAX_PRESSURE_OVER_E * scene.youngs_modulus
    if scene.pressure > squash:
        raise ConfigError(f"{where}scene.pressure = {scene.pressure:g} Pa against youngs_modulus "
                          f"{scene.youngs_modulus:g} Pa would squash the grains; allowed: pressure <= "
                          f"{MAX_PRESSURE_OVER_E:g} x youngs_modulus = {squash:g} Pa")
    steps = scene.pressure_time / scene.timestep  # t_P in time steps; t_P goes as pressure^-1/2
    if steps * MAX_STEP_OVER_PRESSURE_TIME < 1.0:
        highest = scene.pressure * (steps * MAX_STEP_OVER_PRESSURE_TIME) ** 2
        raise ConfigError(f"{where}scene.pressure = {scene.pressure:g} Pa gives the servo wall a time t_P of "
                          f"{steps:.3g} time steps, too short for its explicit drag; allowed: t_P >= "
                          f"{1 / MAX_STEP_OVER_PRESSURE_TIME:g} steps, pressure <= {highest:.3g} Pa")


def _physics_checks(scene: Scene, where: str) -> None:
    from .packing import check_reachable  # local: packing imports scene

    if scene.gap < MIN_GAP_DIAMETERS * scene.diameter:
        raise ConfigError(
            f"{where}scene.gap = {scene.gap:g} m holds {scene.gap / scene.diameter:.2g} diameters; "
            f"allowed: gap >= {MIN_GAP_DIAMETERS:g} d = {MIN_GAP_DIAMETERS * scene.diameter:g} m")
    largest = scene.diameter_range[1]
    if scene.gap < MIN_GAP_DIAMETERS * largest:
        # a size distribution's largest grains must fit across the gap as the mean one does
        raise ConfigError(
            f"{where}scene.gap = {scene.gap:g} m holds {scene.gap / largest:.2g} of the largest grains "
            f"({scene.size_distribution}, {largest:.3g} m); allowed: gap >= {MIN_GAP_DIAMETERS:g} x the largest "
            f"diameter = {MIN_GAP_DIAMETERS * largest:.3g} m, or a narrower size distribution")
    fixed = scene.transient_method == "fixed"
    if fixed and scene.transient >= scene.time:
        raise ConfigError(
            f"{where}scene.transient = {scene.transient:g} s with transient_method fixed; "
            f"allowed: 0 <= transient < time = {scene.time:g} s")
    end = scene.time if scene.average_until is None else min(scene.time, scene.average_until)
    if fixed and scene.transient >= end:
        raise ConfigError(
            f"{where}scene.average_until = {end:g} s is not after the fixed transient {scene.transient:g} s; "
            f"allowed: average_until > {scene.transient:g} s")
    kept = end - (scene.transient if fixed else 0.0)
    if scene.sample_interval * scene.snapshot_stride > kept / 2:
        raise ConfigError(
            f"{where}scene.sample_interval = {scene.sample_interval:g} s (x snapshot_stride "
            f"{scene.snapshot_stride}) leaves fewer than 2 snapshots to average; allowed: "
            f"sample_interval x snapshot_stride <= {kept / 2:g} s")
    if scene.adaptive and scene.segment_every < MIN_SEGMENT_SNAPSHOTS * scene.sample_every:
        # the snapshot at each segment end is left out of the analysis (shearcell.accuracy)
        raise ConfigError(
            f"{where}scene.segment_time = {scene.segment_time:g} s holds "
            f"{scene.segment_every // scene.sample_every} snapshot interval(s); allowed: segment_time >= "
            f"{MIN_SEGMENT_SNAPSHOTS} x sample_interval = {MIN_SEGMENT_SNAPSHOTS * scene.sample_interval:g} s")
    if scene.adaptive and scene.segment_time > scene.time:
        raise ConfigError(
            f"{where}scene.segment_time = {scene.segment_time:g} s with an accuracy target; allowed: "
            f"segment_time <= time = {scene.time:g} s (the budget)")
    if scene.warmup and not scene.adaptive:
        raise ConfigError(
            f"{where}scene.warmup = {scene.warmup:g} s without an accuracy target; allowed: 0, or a "
            "target_sigma_T or target_torque (a fixed-time run sets its window by transient_method: fixed "
            "and transient)")
    judged = 2 * MSER_BATCH * scene.sample_interval  # two MSER batches of snapshots: the least a decision reads
    if scene.warmup and scene.warmup > scene.time - judged:
        raise ConfigError(
            f"{where}scene.warmup = {scene.warmup:g} s leaves too little of the budget time = {scene.time:g} s "
            f"to judge; allowed: warmup <= time - {judged:g} s")
    if scene.adaptive and scene.min_time > scene.time:
        raise ConfigError(
            f"{where}scene.min_time = {scene.min_time:g} s with an accuracy target; allowed: min_time <= time "
            f"= {scene.time:g} s (time is the budget)")
    if scene.n_steps > MAX_STEPS:
        raise ConfigError(
            f"{where}scene.time = {scene.time:g} s needs {scene.n_steps} steps of {scene.timestep:.3g} s; "
            f"allowed: at most {MAX_STEPS} steps per run (shorten time or lower n_res)")
    if scene.pressure_controlled:
        _pressure_checks(scene, where)
    elif scene.pressure is not None:
        raise ConfigError(f"{where}scene.pressure = {scene.pressure:g} Pa is the target of control pressure; "
                          "allowed: control pressure, or pressure null under control volume")
    refusal = engines.get(scene.engine).refuse(scene)
    if refusal:
        raise ConfigError(f"{where}{refusal}")
    if scene.size_distribution != "monodisperse" and scene.packing != "random":
        raise ConfigError(
            f"{where}scene.packing = {scene.packing} cannot place a {scene.size_distribution} size distribution; "
            "allowed: random")
    if scene.confine and not scene.monolayer:
        raise ConfigError(
            f"{where}scene.confine = true applies to the quasi-2D cell only; allowed: confine false, "
            "or mode monolayer")
    if scene.monolayer:
        if scene.lid <= scene.diameter:
            raise ConfigError(
                f"{where}scene.lid_height = {scene.lid:g} m leaves no room for a particle of d = "
                f"{scene.diameter:g} m; allowed: lid_height > {scene.diameter:g} m")
        if scene.inertia != "sphere":
            raise ConfigError(
                f"{where}scene.inertia = {scene.inertia} is for the 2D mode; spheres in the monolayer "
                "mode have sphere inertia; allowed: sphere")
    try:
        check_reachable(scene)
    except ValueError as err:
        raise ConfigError(f"{where}{err}") from None


def overrides(config: dict[str, Any], study: str) -> dict[str, dict[str, Any]]:
    """Run name -> the parameters a run sets on top of its study's base scene."""
    return dict(_runs_of(config, study))


def expand(config: dict[str, Any]) -> dict[str, list[Scene]]:
    """Validate ``config`` and expand every study into its scenes.

    Parameters
    ----------
    config : dict
        The raw or default-filled configuration.

    Returns
    -------
    dict
        Study name -> list of :class:`~shearcell.scene.Scene`, in config order.

    Raises
    ------
    ConfigError
        One line naming the offending key and the allowed values.
    """
    check(config)
    config = with_defaults(config)
    studies: dict[str, list[Scene]] = {}
    for study, spec in config["studies"].items():
        scenes = []
        seen: set[str] = set()
        for name, over in _runs_of(config, study):
            if name in seen:
                raise ConfigError(f"config key studies.{study}: run name {name!r} appears twice; "
                                  "allowed: unique names (set 'name' in runs)")
            seen.add(name)
            if not RUN_NAME.fullmatch(name):
                raise ConfigError(f"config key studies.{study}: run name {name!r} is not allowed; "
                                  f"allowed: names matching {RUN_NAME.pattern} (set 'name' in runs)")
            if name in layout.STUDY_FILES:
                raise ConfigError(f"config key studies.{study}: run name {name!r} is a file or folder of the study "
                                  f"itself; allowed: any other name (not {', '.join(layout.STUDY_FILES)})")
            params = normalise({**config["scene"], **spec.get("scene", {}), **over})
            if params["seed"] > MAX_SEED:
                raise ConfigError(
                    f"config key studies.{study}.replicas = {spec.get('replicas', 1)}: run {name} would need seed "
                    f"{params['seed']}; allowed: seed + replicas - 1 <= {MAX_SEED}")
            engine = spec.get("engine", config["engine"])
            scene = Scene(study=study, name=name, engine=engine, **engine_defaults(params, engine))
            _physics_checks(scene, f"config key studies.{study} run {name}: ")
            scenes.append(scene)
        _check_reference(config, study)
        studies[study] = scenes
    return studies


def _check_reference(config: dict[str, Any], study: str) -> None:
    """A trade-off study's ``tradeoff_reference`` must name one of its settings."""
    ref = config["studies"][study].get("tradeoff_reference")
    settings = list(replica_groups(config, study))
    if ref is not None and ref not in settings:
        raise ConfigError(f"config key studies.{study}.tradeoff_reference: {ref!r} names no run of the study; "
                          f"allowed: one of {', '.join(settings)}")


RunKey = tuple[str, str]


def reused_simulations(studies: dict[str, list[Scene]]) -> tuple[dict[RunKey, RunKey], dict[RunKey, RunKey]]:
    """Which runs reuse another run's simulation instead of running their own.

    Runs that only differ in analysis keys (bins, cut, weights) have the same
    engine and simulation parameters (the scene hash) and need one simulation.
    The first such run in config order is simulated. Within a study the later
    ones read it through shared.json; in a later study the first such run
    copies the simulation's files into its own folder and that study's other
    ones share it, so that every study folder holds its own data: one can be
    moved, archived or removed without damaging another. Config order
    decides which run is simulated: reordering or removing studies can turn a
    copy into a run of its own (simulated again) or the reverse.

    Returns
    -------
    shared : dict
        (study, run) -> (study, run) of the earlier run of the same study
        whose simulation it reads (shared.json).
    copied : dict
        (study, run) -> (study, run) of the run of an earlier study whose
        simulation files it copies (rule copy_run).
    """
    simulated: dict[tuple[str, str], RunKey] = {}
    in_study: dict[tuple[str, str, str], RunKey] = {}
    shared: dict[RunKey, RunKey] = {}
    copied: dict[RunKey, RunKey] = {}
    for scenes in studies.values():
        for s in scenes:
            key, same = (s.study, s.name), (s.engine, s.hash)
            if (s.study, *same) in in_study:
                shared[key] = in_study[(s.study, *same)]
                continue
            in_study[(s.study, *same)] = key
            if same in simulated:
                copied[key] = simulated[same]
            else:
                simulated[same] = key
    return shared, copied


#: Parameters named in figure subtitles: a format, or a function giving the text (None: say nothing).
_DESCRIBED: tuple[tuple[str, Any], ...] = (
    ("solid_fraction", "alpha = {:g}"), ("friction", "mu = {:g}"), ("omega", "Omega = {:g} rad/s"),
    ("packing", "{}"), ("size_distribution", "{}"), ("mode", "{}"),
    ("confine", lambda v: "confined" if v else None), ("time", "{:g} s"), ("engine", "{}"))


def describe(scenes: list[Scene]) -> str:
    """The parameters every run of a study shares, for figure subtitles.

    Example: ``alpha = 0.81, mu = 0.8, Omega = 10 rad/s, triangular,
    monodisperse, planar, 10 s, lammps`` (keys that vary between the runs are
    left out: the legend names them). One scene gives the subtitle of a
    per-run figure.
    """
    parts = []
    for key, fmt in _DESCRIBED:
        if key == "time" and all(s.adaptive for s in scenes):
            # with an accuracy target the time is the budget: each run stops at its own time
            key, fmt = "time", "at most {:g} s (accuracy targets)"
        values = {getattr(s, key) for s in scenes}
        if len(values) == 1:
            text = fmt(values.pop()) if callable(fmt) else fmt.format(values.pop())
            if text:
                parts.append(text)
    return ", ".join(parts)


#: Legend symbols and units of the parameters a study may vary; any other key is named as it is.
_SYMBOLS: dict[str, tuple[str, str]] = {
    "solid_fraction": ("α", ""), "friction": ("μ", ""), "omega": ("Ω", " rad/s"), "pressure": ("P", " Pa"),
    "diameter": ("d", " m"), "youngs_modulus": ("E", " Pa"), "wall_friction_inner": ("μ_inner", ""),
    "wall_friction_outer": ("μ_outer", ""), "gap": ("H", " m"), "inner_radius": ("R", " m"), "time": ("t", " s"),
}


def legend_labels(scenes: list[Scene], groups: dict[str, list[str]] | None = None) -> dict[str, str]:
    """Run name -> the values that set it apart from the other runs of its study, for figure legends.

    Example: ``{"alpha0.77": "α = 0.77", "mu0.2": "μ = 0.2"}``; two keys that
    vary give ``α = 0.77, μ = 0.2``. A study whose runs differ in no parameter
    (one run) is labelled by run name. With ``groups`` (setting -> its
    replicas, :func:`replica_groups`) the labels set the settings apart (their
    first runs, which carry the setting's name), and a later replica is its
    setting's label with its seed: ``α = 0.77, seed 2``.
    """
    params = {s.name: s.parameters() for s in scenes}
    firsts = {runs[0] for runs in (groups or {}).values()} or set(params)
    settings = {name: p for name, p in params.items() if name in firsts} or params
    first = next(iter(settings.values()), {})
    varied = [k for k in first if len({repr(p.get(k)) for p in settings.values()}) > 1]

    def text(key: str, value: Any) -> str:
        symbol, unit = _SYMBOLS.get(key, (key, ""))
        shown = f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)
        return f"{symbol} = {shown}{unit}"

    labels = {name: ", ".join(text(k, p[k]) for k in varied) or name for name, p in settings.items()}
    for setting, runs in (groups or {}).items():
        for name in runs[1:]:
            if name in params and setting in labels:
                labels[name] = f"{labels[setting]}, seed {params[name]['seed']}"
    return labels


#: The largest config file read [bytes], and the most YAML nodes it may expand to (aliases counted
#: each time they are used): a few nested aliases can stand for billions of values.
MAX_CONFIG_BYTES, MAX_CONFIG_NODES = 1_000_000, 100_000


class _DuplicateKey(yaml.YAMLError):
    """A mapping names one key twice."""


class _StrictLoader(yaml.SafeLoader):
    """The safe loader, refusing a key given twice in one mapping (PyYAML keeps the last silently)."""


def _unique_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # a merge key (<<) may override what it merges: that is its meaning
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        if key in seen:
            raise _DuplicateKey(f"key {key!r} given twice, on lines {seen[key]} and {line}; allowed: each key "
                                "once")
        seen[key] = line
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object's pairs as a dict, refusing a key given twice (json keeps the last silently)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(f"key {key!r} given twice; allowed: each key once")
        out[key] = value
    return out


def _expanded_nodes(node: yaml.Node) -> int:
    """How many nodes the YAML tree holds once every alias is expanded (shared nodes counted per use)."""
    sizes: dict[int, int] = {}

    def size(n: yaml.Node) -> int:
        if id(n) not in sizes:
            sizes[id(n)] = 0  # a recursive alias counts once
            children = ([c for pair in n.value for c in pair] if isinstance(n, yaml.MappingNode)
                        else n.value if isinstance(n, yaml.SequenceNode) else [])
            sizes[id(n)] = min(1 + sum(size(c) for c in children), 10 * MAX_CONFIG_NODES)
        return sizes[id(n)]

    return size(node)


def asked_scene(config: dict[str, Any], study: str, run: str) -> Scene:
    """The scene a config asks for as run ``run`` of study ``study`` (a job checks its run folder against it).

    Raises
    ------
    ConfigError
        If the config has no such run.
    """
    for scene in expand(config).get(study, []):
        if scene.name == run:
            return scene
    raise ConfigError(f"config: no run {run!r} in study {study!r}")


def read(path: str | Path) -> dict[str, Any]:
    """A config file (YAML, or JSON) as a mapping; :class:`ConfigError` naming the file otherwise.

    YAML is read with the safe loader: tags such as ``!!python/object`` are
    refused, never run; so are a key given twice in one mapping (naming the key
    and both lines), a file over :data:`MAX_CONFIG_BYTES` and one whose aliases
    expand to more than :data:`MAX_CONFIG_NODES` values.
    """
    path = Path(path)
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"config file {path}: {path.stat().st_size} bytes; allowed: at most "
                              f"{MAX_CONFIG_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError, RuntimeError) as err:  # RuntimeError: a symlink loop
        raise ConfigError(f"config file {path}: cannot be read ({err.__class__.__name__}: {err})") from None
    if text.lstrip().startswith("{"):  # JSON (Snakemake reads it as JSON first: tabs are fine there)
        try:
            return json.loads(text, object_pairs_hook=_unique_pairs)
        except _DuplicateKey as err:
            raise ConfigError(f"config file {path}: {err}") from None
        except ValueError:
            pass  # a YAML flow mapping: read as YAML below
    try:
        loader = _StrictLoader(text)
        try:
            node = loader.get_single_node()
            if node is not None and (n := _expanded_nodes(node)) > MAX_CONFIG_NODES:
                raise ConfigError(f"config file {path}: its aliases expand to more than {MAX_CONFIG_NODES} "
                                  f"values ({n} or more); allowed: a plain config, aliases used sparingly")
            return loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except _DuplicateKey as err:
        raise ConfigError(f"config file {path}: {err}") from None
    except yaml.YAMLError as err:
        first = " ".join(str(err).split())[:200]
        raise ConfigError(f"config file {path}: not valid YAML ({first}); allowed: plain YAML or JSON, "
                          "no tags") from None


def load(path: str | Path) -> dict[str, list[Scene]]:
    """Read a config file and expand it (see :func:`read` and :func:`expand`)."""
    return expand(read(path))
