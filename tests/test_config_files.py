"""Config files read strictly: duplicate keys, alias bombs, oversized files and symlink loops are one line."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from shearcell import config as sc_config
from shearcell.config import ConfigError

from conftest import ROOT

STUDY = "studies:\n  s:\n    vary:\n      omega: [1, 2]\n"


@pytest.mark.parametrize("text, key, lines", [
    ("scene:\n  friction: 0.2\nscene:\n  omega: 3\n" + STUDY, "scene", (1, 3)),
    (STUDY + "studies:\n  t:\n    vary:\n      omega: [1]\n", "studies", (1, 5)),
    ("scene: {friction: 0.2, friction: 0.8}\n" + STUDY, "friction", (1, 1)),
    ("scene:\n  friction: 0.2\n  omega: 2\n  friction: 0.8\n" + STUDY, "friction", (2, 4)),
], ids=["scene twice", "studies twice", "flow mapping", "nested"])
def test_a_key_given_twice_is_refused_with_both_lines(tmp_path, text, key, lines):
    path = tmp_path / "c.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        sc_config.read(path)
    assert str(info.value) == (f"config file {path}: key {key!r} given twice, on lines {lines[0]} and "
                               f"{lines[1]}; allowed: each key once")


def test_a_merge_key_may_override_what_it_merges(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("base: &b {friction: 0.2, omega: 3}\nscene:\n  <<: *b\n  friction: 0.8\n" + STUDY)
    assert sc_config.read(path)["scene"] == {"friction": 0.8, "omega": 3}


def _bomb(levels: int) -> str:
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for k in range(1, levels):
        lines.append(f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]")
    return "\n".join(lines) + "\n" + STUDY


def test_nested_aliases_are_refused_before_they_expand(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(_bomb(9))  # 10^9 values in under a kilobyte
    assert path.stat().st_size < 1000
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"aliases expand to more than 100000 values"):
        sc_config.read(path)
    assert time.perf_counter() - start < 5  # a bound on a hang, not a speed target
    path.write_text(_bomb(3))  # a thousand values: a config may use aliases
    assert sc_config.read(path)["a2"][0][0] == [1] * 10


def test_an_oversized_file_is_refused(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(STUDY + "#" * (sc_config.MAX_CONFIG_BYTES + 1) + "\n")
    with pytest.raises(ConfigError, match=r"bytes; allowed: at most 1000000 bytes"):
        sc_config.read(path)


def test_a_symlink_loop_is_one_line(tmp_path):
    loop = tmp_path / "loop.yaml"
    loop.symlink_to(tmp_path / "loop.yaml")
    with pytest.raises(ConfigError, match=r"^config file .*loop.yaml: cannot be read"):
        sc_config.read(loop)


@pytest.mark.engine
def test_snakemake_refuses_a_duplicated_key_at_start_up(tmp_path):
    """Snakemake's own loader keeps the last value; the workflow reads its config files again, strictly."""
    (tmp_path / "c.yaml").write_text("scene:\n  time: 0.01\nscene:\n  time: 0.02\n" + STUDY)
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "1", "-s", str(ROOT / "Snakefile"),
                          "--configfile", "c.yaml"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert out.stderr.strip().splitlines()[-1] == (f"invalid config: config file {tmp_path / 'c.yaml'}: key "
                                                   "'scene' given twice, on lines 1 and 3; allowed: each key once")
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("analysis, words", [
    ({"n_bins": 0}, "analysis.n_bins: 0 is not allowed"), ({"n_bins": 6.5}, "analysis.n_bins: 6.5"),
    ({"average_until": float("nan")}, "analysis.average_until: nan"),
    ({"average_until": -1}, "analysis.average_until: -1"), ({"transient": -1}, "analysis.transient: -1"),
    ({"snapshot_stride": 0}, "analysis.snapshot_stride: 0"),
    ({"n_bin": 4}, "unknown key 'n_bin' (did you mean `n_bins`?)"), ([4], "expected a mapping of analysis keys"),
])
def test_analysis_overrides_get_the_configs_one_line_errors(analysis, words):
    """load_run(..., analysis=...) validates its overrides as the config does (shearcell.config.check_analysis)."""
    with pytest.raises(ConfigError) as info:
        sc_config.check_analysis(analysis)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_valid_analysis_overrides_pass():
    sc_config.check_analysis({"n_bins": 6, "transient": 0.5, "snapshot_stride": 2, "average_until": None})


def _studies(study: str, run: str):
    return {study: [sc_config.scene_from(study, run, {})]}


def test_study_and_run_folders_stay_out_of_the_project(tmp_path):
    """A results folder that holds the checkout is allowed, but no study or run folder may be or hold it."""
    project = tmp_path / "checkout"
    (project / "workflow").mkdir(parents=True)
    sc_config.confine_runs(tmp_path, _studies("other", "workflow"), project)  # fine: tmp/other/workflow
    with pytest.raises(ConfigError, match=r"^config key studies.checkout: its folder .*checkout would be or hold "
                                          r"the project"):
        sc_config.confine_runs(tmp_path / "x" / "..", _studies("checkout", "workflow"), project)
    with pytest.raises(ConfigError, match=r"^config key studies.s run r: .* would be or hold the project"):
        (tmp_path / "s").mkdir()
        (tmp_path / "s" / "r").symlink_to(project / "workflow")  # a link counts where it points
        sc_config.confine_runs(tmp_path, _studies("s", "r"), project)
    # the usual layout, results inside the checkout (not in its source folders), is fine
    sc_config.confine_runs(project / "results", _studies("s", "r"), project)


def test_a_study_folder_may_not_be_another_configs_results_folder(tmp_path):
    outer = tmp_path / "results"
    inner = outer / "s"
    inner.mkdir(parents=True)
    (outer / sc_config.RESULTS_MARKER).touch()
    # a results folder beside the outer one's studies is fine (results/quick beside results/solid_fraction)
    sc_config.confine_runs(inner, _studies("t", "r"), tmp_path / "project")
    (inner / sc_config.RESULTS_MARKER).touch()
    with pytest.raises(ConfigError, match=r"^config key studies.s: its folder .* is another config's results"):
        sc_config.confine_runs(outer, _studies("s", "r"), tmp_path / "project")


@pytest.mark.parametrize("study_file", ["config.yaml", *sorted(p.relative_to(ROOT).as_posix()
                                                             for p in (ROOT / "studies").glob("*.yaml")
                                                             if p.name != "accuracy.yaml")])
def test_the_shipped_studies_run_from_the_checkout(study_file, tmp_path):
    """README command 1 runs in the checkout with results/ inside it: every shipped study file's folders pass the
    confinement, also after another has marked results/ as its results folder (thesis_quick uses results/quick)."""
    cfg = sc_config.read(ROOT / study_file)
    project = tmp_path / "checkout"
    (project / "workflow").mkdir(parents=True)
    (project / "results").mkdir()
    (project / "results" / sc_config.RESULTS_MARKER).touch()
    folder = sc_config.results_folder(cfg["results"], project, project)
    sc_config.confine_runs(folder, sc_config.expand(sc_config.with_defaults(cfg)), project)


def test_a_json_config_with_tabs_is_read_and_its_duplicate_keys_refused(tmp_path):
    path = tmp_path / "c.json"
    path.write_text('{\n\t"scene": {"friction": 0.2},\n\t"studies": {"s": {"vary": {"omega": [1, 2]}}}\n}\n')
    assert sc_config.read(path)["scene"] == {"friction": 0.2}
    path.write_text('{"scene": {"friction": 0.2, "friction": 0.8}, "studies": {}}')
    with pytest.raises(ConfigError, match=r"key 'friction' given twice; allowed: each key once"):
        sc_config.read(path)


@pytest.mark.parametrize("link", ["loop", "pair", "below"])
def test_a_results_folder_that_is_a_symlink_loop_is_one_line(tmp_path, link):
    """A link to itself, two links to each other, a folder below a loop: one line naming ``results``."""
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    results = {"loop": "loop", "pair": str(tmp_path / "a"), "below": "loop/results"}[link]
    with pytest.raises(ConfigError) as info:
        sc_config.results_folder(results, tmp_path, tmp_path / "project")
    message = str(info.value)
    assert message.startswith("config key results: its folder ") and "symbolic link loop" in message
    assert "\n" not in message


def test_a_study_or_run_folder_that_is_a_symlink_loop_or_leads_out_is_one_line(tmp_path):
    results, project = tmp_path / "results", tmp_path / "project"
    (results / "s").mkdir(parents=True)
    (results / "s" / "r").symlink_to(results / "s" / "r")
    with pytest.raises(ConfigError, match=r"^config key studies.s run r: its folder .* cannot be resolved .* "
                                          r"symbolic link loop$"):
        sc_config.confine_runs(results, _studies("s", "r"), project)
    (results / "s" / "r").unlink()
    (results / "s" / "r").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ConfigError, match=r"^config key studies.s run r: .* is a symbolic link to .*elsewhere, out "
                                          r"of the results folder"):
        sc_config.confine_runs(results, _studies("s", "r"), project)
    (results / "s" / "r").unlink()
    (results / "t").symlink_to(results / "s")  # two studies, one folder: each would overwrite the other's tables
    studies = {**_studies("s", "r"), **_studies("t", "r")}
    with pytest.raises(ConfigError, match=r"^config key studies.t: .* is a symbolic link to .*/s, the folder of "
                                          r"studies.s; allowed: a folder of its own"):
        sc_config.confine_runs(results, studies, project)
    # a link that stays inside the results folder and is no other run's folder is fine; so is results as a link
    (results / "t").unlink()
    (results / "elsewhere").mkdir()
    (results / "s" / "r").symlink_to(results / "elsewhere")
    sc_config.confine_runs(results, _studies("s", "r"), project)
    (tmp_path / "scratch").symlink_to(results)
    sc_config.confine_runs(tmp_path / "scratch", _studies("s", "r"), project)


@pytest.mark.engine
def test_snakemake_refuses_a_results_symlink_loop_at_start_up(tmp_path):
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "c.yaml").write_text("results: loop\n" + STUDY)
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--cores", "1", "-s", str(ROOT / "Snakefile"),
                          "--configfile", "c.yaml"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("invalid config: config key results: its folder ") and "symbolic link loop" in last
    assert "Traceback" not in out.stderr and "RuntimeError" not in out.stderr.replace("(RuntimeError: ", "")
