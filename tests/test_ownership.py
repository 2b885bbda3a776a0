"""One owner at a time: a run re-rendered by another invocation between this one's render and its
simulation is refused before the engine starts, never simulated with the other config's parameters; an
invocation holds its runs until it ends, so that a second one asking for them stops at its start-up; two
configs started together on one results folder never mix."""

from __future__ import annotations

import json
import os
import types

import pandas as pd
import pytest

from shearcell import atomic, engines, layout, lock
from shearcell import config as sc_config
from shearcell.decks import write_run_inputs
from shearcell.engines.runner import recorded_inputs
from shearcell.errors import RunDirError
from shearcell.study import reconcile

from conftest import TINY, make_scene


def test_a_scene_of_another_invocation_is_refused_before_the_engine_starts(tmp_path):
    ours, theirs = make_scene(**TINY), make_scene(**{**TINY, "friction": 0.3})
    assert ours.hash != theirs.hash
    # the other invocation rendered last: the folder holds its deck and scene.json
    write_run_inputs(theirs, tmp_path / layout.DECK, tmp_path / layout.DATA, tmp_path / layout.SCENE,
                     resume_path=tmp_path / layout.RESUME_DECK)
    with pytest.raises(engines.EngineError) as info:
        engines.run("lammps", tmp_path, layout.DECK, tmp_path / "simulate.log", n_steps=ours.n_steps, n_atoms=1,
                    rendered=recorded_inputs(tmp_path / layout.SCENE), scene_hash=ours.hash)
    message = str(info.value)
    assert f"records simulation {theirs.hash!r}, this invocation asked for {ours.hash!r}" in message
    assert "\n" not in message
    assert not (tmp_path / layout.ENGINE_LOGS["lammps"]).exists() and not (tmp_path / layout.META).exists()
    assert json.loads((tmp_path / layout.SCENE).read_text())["hash"] == theirs.hash  # nothing touched


# ---- one invocation per run at a time -----------------------------------------------------------
def test_an_invocation_holds_its_runs_until_it_ends(tmp_path):
    """lock.claim: a second claim of a run (another process) is one line naming the run and the holder;
    the locks are released with the process, however it ends, and its children do not hold them."""
    import subprocess
    import sys
    import time

    runs = [tmp_path / "s" / "a", tmp_path / "s" / "b"]
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from shearcell import lock; "
                               "lock.claim(sys.argv[1:]); print('held', flush=True); time.sleep(60)",
                               *map(str, runs)], stdout=subprocess.PIPE, text=True, encoding="utf-8")
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(lock.RunLocked) as info:
            lock.claim([tmp_path / "s" / "c", runs[1]])
        message = str(info.value)
        assert message.startswith(f"{runs[1]} is in use by another snakemake invocation (pid {holder.pid} on ")
        assert message.endswith("; wait for it to end, then run again") and "\n" not in message
        # the lock of s/c taken before the refusal was given back
        os.close(lock.claim([tmp_path / "s" / "c"])[0])
    finally:
        holder.kill()
        holder.wait()
    deadline = time.time() + 10
    while True:  # the kernel drops a killed holder's locks
        try:
            held = lock.claim(runs)
            break
        except lock.RunLocked:
            assert time.time() < deadline
            time.sleep(0.05)
    # a job started by the invocation (a child process, alive after the invocation let go) holds nothing
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        for fd in held:
            os.close(fd)
        for fd in lock.claim(runs):
            os.close(fd)
    finally:
        child.kill()
        child.wait()


def _records(run_dir, scene_hash, summary_hash=None):
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic.write_json(run_dir / layout.SCENE, {"hash": scene_hash})
    if summary_hash is not None:
        atomic.write_json(run_dir / layout.SUMMARY, {"hash": summary_hash})


def test_a_study_table_of_another_configs_run_is_refused(tmp_path):
    """reconcile.check_owned: every run's scene.json and summary.json record the simulation the config asks for."""
    def run(name, scene_hash, summary_hash):
        return types.SimpleNamespace(path=tmp_path / name, scene=types.SimpleNamespace(hash=scene_hash),
                                     summary={"hash": summary_hash})

    reconcile.check_owned([run("a", "h1", "h1"), run("b", "h2", "h2")], {"a": "h1", "b": "h2"})
    for scene_hash, summary_hash, name in (("x", "h2", layout.SCENE), ("h2", "x", layout.SUMMARY)):
        with pytest.raises(RunDirError) as info:
            reconcile.check_owned([run("a", "h1", "h1"), run("b", scene_hash, summary_hash)], {"a": "h1", "b": "h2"})
        assert str(info.value) == (f"{tmp_path / 'b' / name}: records simulation 'x', this invocation asked for "
                                   "'h2': another invocation of another config re-did the run while this one ran; "
                                   "run snakemake again")


def test_records_another_config_wrote_during_an_invocation_are_found(tmp_path):
    """reconcile.changed_by_another: only records written since the invocation started count."""
    import time

    scenes = [types.SimpleNamespace(name="a", hash="h1"), types.SimpleNamespace(name="b", hash="h2")]
    _records(tmp_path / "a", "old", "old")  # another config's, from before: this invocation did not target it
    since = time.time() + 1
    for p in (tmp_path / "a").iterdir():
        os.utime(p, (since - 10, since - 10))
    assert reconcile.changed_by_another(scenes, tmp_path, since) == []
    _records(tmp_path / "b", "h2", "x")
    pd.DataFrame({"run": ["a", "b"], "hash": ["h1", "x"]}).to_csv(tmp_path / layout.STUDY_SUMMARY, index=False)
    for p in [*(tmp_path / "b").iterdir(), tmp_path / layout.STUDY_SUMMARY]:
        os.utime(p, (since + 5, since + 5))
    assert reconcile.changed_by_another(scenes, tmp_path, since) == [
        f"{tmp_path / 'b' / layout.SUMMARY}: records simulation 'x', this invocation asked for 'h2'",
        f"{tmp_path / layout.STUDY_SUMMARY}: run b records simulation 'x', this invocation asked for 'h2'"]


def _friction_of(run_dir):
    return json.loads((run_dir / layout.SCENE).read_text(encoding="utf-8"))["parameters"]["friction"]


@pytest.mark.engine
def test_two_configs_started_together_on_one_results_folder_never_mix(tmp_path):
    """Two invocations of configs that differ in friction, from two working directories, on one absolute results
    folder, the second started 0.2 s after the first (issue 31): each either completes its own run or stops in
    one line; the one that ends 0 has its own friction in every record and table it leaves."""
    import shutil
    import subprocess
    import sys
    import time

    import yaml

    from conftest import ROOT

    results = tmp_path / "shared" / "results"
    frictions = {"a": 0.8, "b": 0.3}
    hashes = {}
    for name, mu in frictions.items():
        cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text(encoding="utf-8"))
        cfg["results"] = str(results)
        cfg["scene"].update(friction=mu, time=0.02, transient=0.005, sample_interval=0.0025)
        cfg["studies"]["smoke"].update(rheology=False, vary={"solid_fraction": [0.75]})
        (tmp_path / name).mkdir()
        (tmp_path / name / "c.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
        hashes[name] = sc_config.expand(sc_config.with_defaults(cfg))["smoke"][0].hash
    assert hashes["a"] != hashes["b"]
    procs, ended = {}, {}
    for name in frictions:
        err = open(tmp_path / name / "stderr.txt", "w", encoding="utf-8")  # noqa: SIM115 (closed below)
        procs[name] = (subprocess.Popen([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"),
                                         "-d", str(tmp_path / name), "--configfile", str(tmp_path / name / "c.yaml"),
                                         "--cores", "1"], stdout=subprocess.DEVNULL, stderr=err), err)
        time.sleep(0.2)
    deadline = time.time() + 600
    while len(ended) < len(procs):
        assert time.time() < deadline
        for name, (proc, err) in procs.items():
            if name not in ended and proc.poll() is not None:
                ended[name] = (proc.returncode, time.time())
                err.close()
                if proc.returncode == 0:
                    # what the folder held as this invocation ended: only one that ended 0 is read, and
                    # the other, stopped at its start-up, no longer writes (a copy while it did could
                    # meet a temporary file that is gone by the time it is copied)
                    shutil.copytree(results, tmp_path / f"as_{name}_ended", dirs_exist_ok=True,
                                    ignore=shutil.ignore_patterns("*.dump", "*.dat", "*.png", "*.data", "*.lmp",
                                                                  "*.part*", "*.tmp"))
        time.sleep(0.02)
    codes = {name: rc for name, (rc, _) in ended.items()}
    assert sorted(codes.values()) == [0, 1], codes
    for name, rc in codes.items():
        stderr = (tmp_path / name / "stderr.txt").read_text(encoding="utf-8")
        assert "Traceback" not in stderr and "MissingOutputException" not in stderr, stderr[-3000:]
        if rc == 1:  # stopped at its start-up, in one line naming the run and the invocation that holds it
            last = stderr.strip().splitlines()[-1]
            # (the study folder, whose tables both would write, is claimed first)
            assert last.startswith(f"shearcell: {results / 'smoke'} is in use by another snakemake "
                                   "invocation (pid "), stderr[-3000:]
            continue
        # ended 0: the records and tables it left are its own config's
        seen = tmp_path / f"as_{name}_ended" / "smoke"
        assert _friction_of(seen / "alpha0.75") == frictions[name]
        assert json.loads((seen / "alpha0.75" / layout.SUMMARY).read_text(encoding="utf-8"))["hash"] == hashes[name]
        table = pd.read_csv(seen / layout.STUDY_SUMMARY, dtype={"hash": str})
        assert table["hash"].tolist() == [hashes[name]] and table["friction"].tolist() == [frictions[name]]
        assert pd.read_csv(seen / layout.STATUS)["status"].tolist() == ["ok"]
    # and the folder as both left it: one config's run, whole
    winner = next(name for name, rc in codes.items() if rc == 0)
    run = results / "smoke" / "alpha0.75"
    assert _friction_of(run) == frictions[winner]
    assert json.loads((run / layout.SUMMARY).read_text(encoding="utf-8"))["hash"] == hashes[winner]


@pytest.mark.engine
def test_a_study_folder_another_invocation_holds_stops_a_config_with_other_runs(tmp_path):
    """Two configs with one study name but different runs would overwrite each other's study tables: while
    another process holds the study folder (lock.claim, as an invocation does), snakemake stops at start-up
    in one line naming it, and leaves the folder's tables alone."""
    import subprocess
    import sys

    import yaml

    from conftest import ROOT

    results = tmp_path / "results"
    (results / "smoke").mkdir(parents=True)
    (results / "smoke" / layout.STUDY_SUMMARY).write_text("run\nalpha0.7\n", encoding="utf-8")
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text(encoding="utf-8"))
    cfg["results"] = str(results)
    cfg["studies"]["smoke"]["vary"] = {"solid_fraction": [0.75]}  # another run than the holder's alpha0.7
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from shearcell import lock; "
                               "lock.claim([sys.argv[1]]); print('held', flush=True); time.sleep(120)",
                               str(results / "smoke")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        out = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path),
                              "--configfile", str(tmp_path / "c.yaml"), "--cores", "1"],
                             capture_output=True, text=True, timeout=120)
    finally:
        holder.kill()
        holder.wait()
    assert out.returncode == 1
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith(f"shearcell: {results / 'smoke'} is in use by another snakemake invocation (pid "), \
        out.stderr[-2000:]
    assert (results / "smoke" / layout.STUDY_SUMMARY).read_text(encoding="utf-8") == "run\nalpha0.7\n"
    assert not (results / "smoke" / "alpha0.75" / layout.SCENE).exists()
