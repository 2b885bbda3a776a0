"""Idle cores as MPI ranks (shearcell.engines.cores): the share each simulation takes, the notes it reads,
when it is off; on the real engine an adaptive run whose segments alternate between 1 and 2 ranks, and a
one-run study through Snakemake that takes both of its 2 cores."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, TINY, make_scene
from shearcell import accuracy
from shearcell.decks import write_run_inputs
from shearcell.engines import cores
from shearcell.engines import run as run_engine
from shearcell.rundir import read_scene


@pytest.mark.parametrize("n_cores, others, n_atoms, expected", [
    (2, [], 1704, 2),          # alone on 2 cores: both
    (2, [1], 1704, 1),         # beside one serial run: its own core
    (2, [2], 1704, 1),         # beside a run that holds both: still one rank, never none
    (4, [1], 1704, 2),         # fair share of 4 between 2 runs
    (4, [3], 6800, 1),         # what the other leaves
    (4, [], 6800, 4),
    (4, [], 1704, 2),          # at most one rank per 600 particles
    (2, [], 1199, 1),          # the smoke cell and other small ones stay serial
    (8, [1, 1, 1], 20000, 2),
])
def test_the_share_is_fair_leaves_the_others_their_cores_and_keeps_enough_particles_per_rank(
        n_cores, others, n_atoms, expected):
    assert cores.fair_ranks(n_cores, others, n_atoms) == expected


def _note(run_dir: Path, pid: int, ranks: int) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / cores.NOTE).write_text(json.dumps({"pid": pid, "ranks": ranks}), encoding="utf-8")


def test_a_share_counts_the_live_simulations_of_its_results_folder_only(tmp_path):
    results = tmp_path / "results"
    me = results / "study" / "a"
    me.mkdir(parents=True)
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    _note(results / "study" / "b", os.getpid(), 1)            # alive (this process)
    _note(results / "other" / "c", int(gone.stdout), 2)         # a process that has ended
    _note(tmp_path / "elsewhere" / "study" / "d", os.getpid(), 1)  # another results folder
    (results / "study" / "e").mkdir()
    (results / "study" / "e" / cores.NOTE).write_text("{not json", encoding="utf-8")  # being written
    share = cores.Share(me, cores=2, n_atoms=1704, settle_s=0.0)
    assert share.launch(0) == ("", 1)  # beside b
    (results / "study" / "b" / cores.NOTE).unlink()
    assert share.launch(90000) == ("", 1)  # alone now: the first look that finds room waits for a second
    assert share.launch(180000) == (cores.LAUNCHER, 2)
    assert json.loads((me / cores.NOTE).read_text(encoding="utf-8")) == {"pid": os.getpid(), "ranks": 2}
    _note(results / "study" / "b", os.getpid(), 1)  # another starts: fewer at once
    assert share.launch(270000) == ("", 1)
    assert share.segments == [(0, 1), (90000, 1), (180000, 2), (270000, 1)]
    share.end()
    assert not (me / cores.NOTE).exists()


def test_a_core_idle_for_one_look_is_not_taken(tmp_path):
    """Between one run's end and the next job's start a core is idle for a moment: a single look finding
    room (between two that do not) leaves the ranks as they are; at the first segment two looks settle it."""
    results = tmp_path / "results"
    me, other = results / "s" / "a", results / "s" / "b"
    me.mkdir(parents=True)
    share = cores.Share(me, cores=2, n_atoms=1704, settle_s=0.0)
    assert share.launch(0) == (cores.LAUNCHER, 2)  # alone from the start (a one-run study): both looks agree
    _note(other, os.getpid(), 1)
    assert share.launch(1) == ("", 1)
    (other / cores.NOTE).unlink()  # the gap: the other's analysis runs, the next simulation has not started
    assert share.launch(2) == ("", 1)
    _note(other, os.getpid(), 1)
    assert share.launch(3) == ("", 1)


@pytest.mark.parametrize("env, kw, on", [
    ({cores.ENV: "2", cores.ENV_JOB: ""}, {}, True),
    ({cores.ENV: "2", cores.ENV_JOB: ""}, {"enabled": False}, False),           # idle_cores: false (the default)
    ({cores.ENV: "2", cores.ENV_JOB: ""}, {"mpi": "mpiexec", "tasks": 2}, False),  # the ranks the user chose
    ({cores.ENV: "1", cores.ENV_JOB: ""}, {}, False),                           # --cores 1
    ({}, {}, False),                                                              # not under Snakemake
    ({cores.ENV: "8", cores.ENV_JOB: "", "SLURM_JOB_ID": "42"}, {}, False),     # a job Slurm started
    ({cores.ENV: "8", cores.ENV_JOB: "42", "SLURM_JOB_ID": "42"}, {}, True),    # snakemake inside salloc
])
def test_a_job_shares_only_on_a_local_invocation_that_leaves_it_the_ranks(monkeypatch, tmp_path, env, kw, on):
    for name in (cores.ENV, cores.ENV_JOB, "SLURM_JOB_ID"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    share = cores.Share.for_job(tmp_path, 1704, **{"enabled": True, "mpi": "", "tasks": 1, **kw})
    assert (share is not None) == on


# ---------------------------------------------------------------- the real engine
class Alternating(cores.Share):
    """A share that gives 1, 2, 1, 2, ... ranks, segment after segment, whatever runs beside it."""

    def ranks(self) -> int:
        return 1 + len(self.segments) % 2


@pytest.mark.engine
def test_an_adaptive_run_resumes_each_segment_on_the_ranks_it_is_given(tmp_path):
    scene = make_scene(**{**TINY, "time": 0.3, "transient_method": "mser", "segment_time": 0.05,
                          "target_sigma_T": 0.001, "target_torque": 0.001, "min_time": 0.1})
    run_dir = tmp_path / "results" / "test" / "r"
    run_dir.mkdir(parents=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                               resume_path=run_dir / "resume.lmp")
    record = read_scene(run_dir / "scene.json")
    share = Alternating(run_dir, cores=2, n_atoms=packing.n)
    meta = run_engine(scene.engine, run_dir, "deck.lmp", tmp_path / "simulate.log",
                      n_steps=record["derived"]["n_steps"], n_atoms=packing.n, meta_path=run_dir / "run.json",
                      resume_deck="resume.lmp", share=share,
                      control=accuracy.Controller.for_run(record, run_dir, "test"))
    segments = meta["accuracy"]["segments"]
    assert meta["accuracy"]["stopped_because"] == "max_time" and len(segments) == 6, meta["accuracy"]
    # one entry per segment: its first step (0, then each decision's step but the last) and its ranks
    starts = [0] + [s["step"] for s in segments[:-1]]
    assert meta["ranks_by_segment"] == [[step, 1 + i % 2] for i, step in enumerate(starts)]
    assert meta["ranks"] == 2 and not (run_dir / cores.NOTE).exists()
    # each segment's loops ran on its ranks (the runner checks the log; here, what the log says): the
    # segments' engine commands, each followed by its output
    log = (tmp_path / "simulate.log").read_text(encoding="utf-8", errors="replace")
    segments_out = re.split(r"^\$ .*$", log, flags=re.M)[1:]
    assert len(segments_out) == 6, log[-2000:]
    for i, out in enumerate(segments_out):
        assert set(re.findall(r"Loop time of \S+ on (\d+) procs", out)) == {str(1 + i % 2)}, (i, out[-1500:])
    assert ["mpiexec -n 2 " in line for line in re.findall(r"^\$ .*$", log, flags=re.M)] == [False, True] * 3
    # and the segments joined into one run: every planned frame and torque row (the runner checks that too)
    assert meta["n_steps"] == segments[-1]["step"]


ONE_RUN = """\
engine: lammps
results: results
idle_cores: {idle}
scene:
  time: 0.03
  transient: 0.01
  sample_interval: 0.01
studies:
  one:
    description: One run of the standard cell (1704 particles), alone on 2 cores.
    vary:
      solid_fraction: [0.77]
"""


@pytest.mark.engine
@pytest.mark.parametrize("idle, ranks", [("true", 2), (None, 1)])
def test_a_one_run_study_takes_both_cores_when_told_to(tmp_path, idle, ranks):
    cfg = tmp_path / "one.yaml"
    text = ONE_RUN.format(idle=idle)
    cfg.write_text(text if idle else text.replace("idle_cores: None\n", ""), encoding="utf-8")  # the default
    target = "results/one/alpha0.77/run.json"
    out = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path),
                          "--configfile", str(cfg), "--cores", "2", target],
                         capture_output=True, text=True, encoding="utf-8", timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    meta = json.loads((tmp_path / target).read_text(encoding="utf-8"))
    assert meta["ranks"] == ranks and meta["n_atoms"] >= 2 * cores.MIN_PARTICLES_PER_RANK
    assert meta.get("ranks_by_segment") == ([[0, 2]] if idle else None)
    log = (tmp_path / "results/one/alpha0.77/log.lammps").read_text(encoding="utf-8", errors="replace")
    assert set(re.findall(r"Loop time of \S+ on (\d+) procs", log)) == {str(ranks)}
    assert not (tmp_path / "results/one/alpha0.77" / cores.NOTE).exists()
