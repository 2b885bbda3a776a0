"""Careless and hostile configs: every one ends in one line naming the key, or in a sound scene.

Table-driven: the number fuzz runs every numeric key of the schema through
non-finite, extreme and mistyped values in each place a study can set it; the
corpus below adds names, study keys, output folders and file formats.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from shearcell import config as sc_config
from shearcell import engines
from shearcell.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SMOKE = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
STUDY = next(iter(SMOKE["studies"]))
SCENE_PROPS = sc_config.load_schema()["properties"]["scene"]["properties"]
NUMERIC_KEYS = sorted(k for k, v in SCENE_PROPS.items()
                      if {"number", "integer"} & set(v["type"] if isinstance(v["type"], list) else [v["type"]]))
FUZZ = {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf"), "-0.0": -0.0, "1e308": 1e308,
        "1e-308": 1e-308, "10^400": 10**400, "true": True, "2.0": 2.0}
PLACES = ("scene", "study scene", "vary", "runs")


def _with(place: str, key: str, value) -> dict:
    cfg = copy.deepcopy(SMOKE)
    spec = cfg["studies"][STUDY]
    if place == "scene":
        cfg.setdefault("scene", {})[key] = value
    elif place == "study scene":
        spec.setdefault("scene", {})[key] = value
    elif place == "vary":
        spec.pop("runs", None)
        spec["vary"] = {key: [value]}
    else:
        spec.pop("vary", None)
        spec["runs"] = [{"name": "fuzz", key: value}]
    return cfg


def _one_line(err: Exception, *words: str) -> None:
    text = str(err)
    assert "\n" not in text and text.strip() == text, text
    for w in words:
        assert w in text, (w, text)


def test_the_fuzz_covers_every_numeric_key():
    assert len(NUMERIC_KEYS) >= 25
    assert {"seed", "n_bins", "omega", "solid_fraction", "youngs_modulus", "n_res"} <= set(NUMERIC_KEYS)


@pytest.mark.parametrize("place", PLACES)
@pytest.mark.parametrize("label", list(FUZZ))
@pytest.mark.parametrize("key", NUMERIC_KEYS)
def test_number_fuzz(key, label, place):
    """Refused in one line naming the key, or accepted as a finite value of the right type."""
    value = FUZZ[label]
    try:
        studies = sc_config.expand(_with(place, key, value))
    except ConfigError as err:
        # a benign value may still make another limit fail (a radius of 2 m, a seed of 2 is fine):
        # one line all the same; anything else must name its key
        _one_line(err, *(() if label in ("2.0", "-0.0") else (key,)))
        return
    for scene in studies[STUDY]:
        got = getattr(scene, key)
        if got is None:
            continue
        assert not isinstance(got, bool), (key, got)
        assert math.isfinite(got) and (got == 0 or abs(got) >= sys.float_info.min), (key, got)
        if SCENE_PROPS[key]["type"] == "integer":
            assert isinstance(got, int), (key, got)
        derived = scene.derived(engines.derived(scene))
        for v in derived.values():  # nothing derived overflows or vanishes either
            assert isinstance(v, (int, float)) and math.isfinite(v), (key, label, derived)
    # only the benign ones may pass: an integral float, a negative zero
    assert label in ("2.0", "-0.0"), (key, label)


def _study(**spec) -> dict:
    return {"studies": {"s": spec}}


#: (case, config, words the one-line error must hold).
CORPUS = [
    ("not a mapping", ["a", "list"], ["config"]),
    ("no studies", {"engine": "lammps"}, ["studies"]),
    ("unknown top key", {**_study(), "resluts": "x"}, ["resluts"]),
    ("unknown scene key", {"scene": {"omgea": 1}, **_study()}, ["omgea"]),
    ("unknown study key", _study(varry={}), ["varry"]),
    ("study key true (YAML on)", {"studies": {True: {}}}, ["studies", "True", "quotes"]),
    ("study key null", {"studies": {None: {}}}, ["studies", "None"]),
    ("study key number", {"studies": {1: {}}}, ["studies", "1"]),
    ("scene key number", {"scene": {1: 2}, **_study()}, ["scene"]),
    ("study name with newline", {"studies": {"s\n": {}}}, ["control"]),
    ("study name with tab", {"studies": {"s\tt": {}}}, ["control"]),
    ("study name with escape", {"studies": {"s\x1b[31m": {}}}, ["control"]),
    ("study name slash", {"studies": {"a/b": {}}}, ["a/b"]),
    ("study name dots", {"studies": {"..": {}}}, [".."]),
    ("run name with newline", _study(runs=[{"name": "r\n"}]), ["r\\n"]),
    ("run name with NUL", _study(runs=[{"name": "r\x00"}]), ["runs"]),
    ("run name path", _study(runs=[{"name": "../r"}]), ["../r"]),
    ("run name empty", _study(runs=[{"name": ""}]), ["name"]),
    ("run name number", _study(runs=[{"name": 5}]), ["name"]),
    ("run name status.csv", _study(runs=[{"name": "status.csv"}]), ["status.csv", "study itself"]),
    ("run name bins.csv", _study(runs=[{"name": "bins.csv"}]), ["bins.csv"]),
    ("run name summary.csv", _study(runs=[{"name": "summary.csv"}]), ["summary.csv"]),
    ("run name logs", _study(runs=[{"name": "logs"}]), ["logs"]),
    ("run name pareto.png", _study(runs=[{"name": "pareto.png"}]), ["pareto.png"]),
    ("run name twice", _study(runs=[{"name": "a"}, {"name": "a"}]), ["twice"]),
    ("tradeoff reference unknown", _study(runs=[{"name": "a"}], tradeoff_reference="b"), ["tradeoff_reference", "'b'"]),
    ("tradeoff reference newline", _study(runs=[{"name": "a"}], tradeoff_reference="a\n"), ["tradeoff_reference"]),
    ("tradeoff reference a replica", _study(runs=[{"name": "a"}], replicas=2, tradeoff_reference="a_r2"),
     ["tradeoff_reference"]),
    ("engine unknown", {"engine": "gromacs", **_study()}, ["engine"]),
    ("engine with newline", {"engine": "lammps\n", **_study()}, ["engine"]),
    ("results with newline", {"results": "results\n", **_study()}, ["results"]),
    ("results empty", {"results": "", **_study()}, ["results"]),
    ("results with space", {"results": "my results", **_study()}, ["results"]),
    ("description with NUL", _study(description="a\x00b"), ["description"]),
    ("thesis figure with newline", _study(thesis_figures={"velocity": "4.1\n"}), ["velocity"]),
    ("thesis figure shell", _study(thesis_figures={"velocity": "$(rm -rf /)"}), ["velocity"]),
    ("vary not a list", _study(vary={"omega": 3}), ["vary"]),
    ("vary unknown key", _study(vary={"omgea": [1]}), ["omgea"]),
    ("runs not a list", _study(runs={"name": "a"}), ["runs"]),
    ("run not a mapping", _study(runs=["a"]), ["runs"]),
    ("replicas zero", _study(replicas=0), ["replicas"]),
    ("replicas float", _study(replicas=2.5), ["replicas"]),
    ("replicas huge", _study(replicas=10**9), ["replicas"]),
    ("seed plus replicas overflow", {"scene": {"seed": 2147483647}, **_study(replicas=2)}, ["seed"]),
    ("YAML date", {"scene": {"time": __import__("datetime").date(2024, 1, 1)}, **_study()}, ["time"]),
    ("solid fraction below the lattice", {"scene": {"solid_fraction": 0.1}, **_study()},
     ["solid_fraction", "loosest"]),
    ("solid fraction below any packing", {"scene": {"solid_fraction": 0.01, "packing": "random"}, **_study()},
     ["solid_fraction"]),
    ("solid fraction above the lattice", {"scene": {"solid_fraction": 0.9}, **_study()}, ["solid_fraction"]),
    ("gap of one diameter", {"scene": {"gap": 0.01}, **_study()}, ["gap"]),
    ("transient after the end", {"scene": {"transient": 20, "transient_method": "fixed"}, **_study()},
     ["transient"]),
    ("sampling leaves one snapshot", {"scene": {"sample_interval": 6}, **_study()}, ["sample_interval"]),
    ("too many steps", {"scene": {"time": 1e5, "n_res": 1000}, **_study()}, ["time"]),
    ("stiffness far too high", {"scene": {"youngs_modulus": 1e14}, **_study()}, ["youngs_modulus"]),
    ("omega far too slow", {"scene": {"omega": 1e-6}, **_study()}, ["omega"]),
    ("radius far too small", {"scene": {"inner_radius": 1e-9}, **_study()}, ["inner_radius"]),
    ("diameter far too small", {"scene": {"diameter": 1e-9}, **_study()}, ["diameter"]),
    ("liggghts with sphere inertia", {"engine": "liggghts", "scene": {"inertia": "sphere"}, **_study()},
     ["inertia", "allowed: disc"]),
    ("bimodal on a lattice", {"scene": {"size_distribution": "bimodal"}, **_study()}, ["packing"]),
    ("confine in 2D", {"scene": {"confine": True}, **_study()}, ["confine"]),
    ("lid below a particle", {"scene": {"mode": "monolayer", "lid_height": 0.005}, **_study()}, ["lid_height"]),
]


@pytest.mark.parametrize("case, cfg, words", CORPUS, ids=[c[0] for c in CORPUS])
def test_bad_config_is_one_line(case, cfg, words):
    with pytest.raises(ConfigError) as err:
        sc_config.expand(cfg)
    _one_line(err.value, *words)


def test_benign_spellings_are_accepted_as_integers():
    cfg = _with("scene", "seed", 2.0)
    cfg["scene"]["n_bins"] = 6.0
    cfg["studies"][STUDY]["replicas"] = 2
    (a, b) = sc_config.expand(cfg)[STUDY][:2]
    assert (a.seed, a.n_bins, b.seed) == (2, 6, 3) and isinstance(a.n_bins, int)
    # the same run written with an int seed has the same hash: one simulation, not two
    assert a.hash == sc_config.expand(_with("scene", "seed", 2))[STUDY][0].hash


RESULTS = [
    ("/", False), ("/etc/shearcell", False), ("/usr/local/results", False), ("/proc/x", False),
    ("results/../../escape", False), ("../results", False), ("a/../../b", False), (".", False),
    ("workflow/out", False), ("decks", False), (".git/x", False), ("tests/tmp", False),
    ("results", True), ("out/deeper", True), ("a/../b", True),
]


@pytest.mark.parametrize("results, ok", RESULTS, ids=[r for r, _ in RESULTS])
def test_results_folder_is_confined(tmp_path, results, ok):
    project = tmp_path / "project"
    project.mkdir()
    if ok:
        assert sc_config.results_folder(results, project, project).is_relative_to(project)
    else:
        with pytest.raises(ConfigError) as err:
            sc_config.results_folder(results, project, project)
        _one_line(err.value, "results")


def test_absolute_results_outside_the_project_are_allowed(tmp_path):
    project = tmp_path / "project"
    project.mkdir()
    assert sc_config.results_folder(str(tmp_path / "elsewhere"), project, project) == tmp_path / "elsewhere"


FILES = [
    ("python tag", "results: !!python/object/apply:os.system ['echo pwned']\nstudies: {s: {}}\n"),
    ("unknown tag", "results: !custom x\nstudies: {s: {}}\n"),
    ("tabs", "studies:\n\ts: {}\n"),
    ("unclosed", "studies: {s: {\n"),
    ("binary", "\x00\x01\x02"),
]


@pytest.mark.parametrize("case, text", FILES, ids=[c for c, _ in FILES])
def test_unreadable_config_file_is_one_line(tmp_path, case, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        sc_config.load(path)
    _one_line(err.value, str(path))


WORKFLOW = [
    ("nan", "scene: {omega: .nan}\nstudies: {s: {}}\n", "omega"),
    ("study key on", "studies: {on: {}}\n", "True"),
    ("escape", "results: results/../../escape\nstudies: {s: {}}\n", "results"),
    ("root", "results: /\nstudies: {s: {}}\n", "results"),
    ("reference", "studies: {s: {runs: [{name: a}], tradeoff_reference: b}}\n", "tradeoff_reference"),
    ("collision", "studies: {s: {runs: [{name: status.csv}]}}\n", "status.csv"),
]


@pytest.mark.engine
@pytest.mark.parametrize("case, text, word", WORKFLOW, ids=[c for c, _, _ in WORKFLOW])
def test_snakemake_refuses_at_start_up(tmp_path, case, text, word):
    """Through the workflow: a one-line 'invalid config' before any job, no traceback, nothing written."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "-s", str(ROOT / "Snakefile"),
                          "--configfile", str(path)], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode != 0
    lines = [line for line in (out.stdout + out.stderr).splitlines() if "invalid config" in line]
    assert len(lines) == 1 and word in lines[0], out.stdout + out.stderr
    assert "Traceback" not in out.stdout + out.stderr
    assert 'File "' not in out.stdout + out.stderr  # no traceback line of common.smk either
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != ".snakemake") == ["bad.yaml"]


@pytest.mark.engine
def test_snakemake_prints_the_one_line_and_nothing_else(tmp_path):
    """A misspelt key through the workflow: its one line with the hint is all the user sees, exit status 1."""
    path = tmp_path / "bad.yaml"
    path.write_text("studies:\n  s:\n    vary:\n      solid_fractoin: [0.7]\n")
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "1", "-s", str(ROOT / "Snakefile"),
                          "--configfile", str(path)], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 1
    keys = ", ".join(SCENE_PROPS)
    assert out.stderr.splitlines() == [
        "invalid config: config key studies.s.vary.solid_fractoin: unknown key 'solid_fractoin' "
        f"(did you mean `solid_fraction`?); allowed keys: {keys}"], out.stderr
    assert 'File "' not in out.stderr and not out.stdout.strip(), out.stdout


def test_a_results_link_to_another_disk_is_allowed(tmp_path):
    """The usual cluster setup: results/ is a link to a scratch disk; climbing is read from the path as written."""
    project, scratch = tmp_path / "project", tmp_path / "scratch"
    project.mkdir()
    scratch.mkdir()
    (project / "results").symlink_to(scratch)
    assert sc_config.results_folder("results", project, project) == scratch
    assert sc_config.results_folder("/var/tmp/shearcell", project, project) == Path("/var/tmp/shearcell").resolve()
    with pytest.raises(ConfigError):
        sc_config.results_folder("/var/lib/shearcell", project, project)
