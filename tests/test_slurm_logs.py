"""What Slurm said when it ended a run's job (shearcell.slurm), and how status.csv reports it.

The logs are written here as the Slurm executor plugin and slurmstepd write
them (the lines are copied from real jobs on CI's single-node cluster,
tests/test_slurm.py); no cluster is needed.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from shearcell import slurm
from shearcell.study.status import one_run_status, run_status

T0 = 1_700_000_000

HEAD = """
SNAKEMAKE
=========
  Command: .../snakemake/__main__.py --snakefile Snakefile --target-jobs simulate:study={study},run={run} ...

rule simulate:
    log: results/{study}/{run}/logs/simulate.log
    jobid: 0
    wildcards: study={study}, run={run}
    resources: tmpdir=<TBD>, mem_mb=500, runtime=12, tasks=1, mpi=
"""
CANCELLED = "slurmstepd-vm: error: *** JOB {job} ON vm CANCELLED AT 2026-12-24T13:15:25{due} ***\n"
DIED = """RuleException:
CalledProcessError in file "workflow/rules/simulate.smk", line 26:
Command 'set -euo pipefail;  python .snakemake/scripts/tmpvjmc5aio.simulate.py' died with <Signals.SIGTERM: 15>.
"""
OOM = ("slurmstepd-vm: error: Detected 1 oom_kill event in StepId=12.batch. "
       "Some of the step tasks have been OOM Killed.\n")


@pytest.fixture(autouse=True)
def no_cluster(monkeypatch):
    """Slurm knows none of these jobs (a test asks it where it says so): no squeue or sacct call."""
    monkeypatch.setattr(slurm, "slurm_state", lambda job: None)


def write_log(log_dir: Path, job: int, text: str, rule: str = "simulate", study: str = "s", run: str = "r",
              mtime: float = T0 + 100) -> Path:
    path = log_dir / f"rule_{rule}" / f"{study}_{run}" / f"{job}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEAD.format(study=study, run=run) + text)
    os.utime(path, (mtime, mtime))
    return path


@pytest.mark.parametrize("due, state", [("", "CANCELLED"), (" DUE TO TIME LIMIT", "TIMEOUT"),
                                        (" DUE TO PREEMPTION", "PREEMPTED"), (" DUE TO NODE FAILURE", "NODE_FAIL")])
def test_the_cancel_line_names_the_slurm_state(tmp_path, due, state):
    path = write_log(tmp_path, 10, "[progress]  10%\n" + CANCELLED.format(job=10, due=due) + DIED)
    end = slurm.parse(path, {"study": "s", "run": "r"})
    assert end is not None and end.state == state and end.log == path
    assert end.reason.startswith(f"Slurm job 10 (rule simulate) {state}: cancelled at 2026-12-24T13:15:25"), end
    assert (due.lower().strip() in end.reason) and str(path) in end.reason and "\n" not in end.reason


def test_out_of_memory(tmp_path):
    path = write_log(tmp_path, 12, OOM + DIED)
    end = slurm.parse(path)
    assert end is not None and end.state == "OUT_OF_MEMORY" and "mem_mb" in end.reason


@pytest.mark.parametrize("text", ["", DIED, "ERROR: Lost atoms: original 270 current 269\n"])
def test_a_job_that_slurm_did_not_end_has_no_slurm_reason(tmp_path, text):
    """An engine error or a job that is still running: the rule's own log tells, not Slurm's."""
    assert slurm.parse(write_log(tmp_path, 13, text)) is None


def test_a_log_of_other_wildcards_is_not_the_runs(tmp_path):
    """Study a_b, run c and study a, run b_c share the folder a_b_c: the wildcards line tells them apart."""
    path = write_log(tmp_path, 14, CANCELLED.format(job=14, due=""), study="a_b", run="c")
    assert slurm.parse(path, {"study": "a_b", "run": "c"}) is not None
    assert slurm.parse(path, {"study": "a", "run": "b_c"}) is None


def _pending_run(root: Path, study: str = "s", run: str = "r") -> Path:
    """A run whose simulation started and was killed: its inputs, a simulate.log without an error, no run.json."""
    d = root / "results" / study / run
    (d / "logs").mkdir(parents=True)
    (d / "scene.json").write_text("{}")
    (d / "logs" / "simulate.log").write_text("$ lmp -in deck.lmp -log log.lammps.part0\nLAMMPS (22 Jul 2025)\n")
    os.utime(d / "logs" / "simulate.log", (T0, T0))
    return d


def test_status_of_a_run_whose_job_slurm_ended(tmp_path):
    d, logs = _pending_run(tmp_path), tmp_path / ".snakemake" / "slurm_logs"
    assert one_run_status(d, logs) == ("pending", None)
    path = write_log(logs, 11, CANCELLED.format(job=11, due=" DUE TO TIME LIMIT") + DIED)
    status, reason = one_run_status(d, logs)
    assert status == "failed" and "Slurm job 11 (rule simulate) TIMEOUT" in reason and str(path) in reason
    assert run_status([str(d)], logs).loc[0, "status"] == "failed"
    # submitted again (retries): the newest job is running, so the run is not failed
    write_log(logs, 15, "[s/r]  10%\n", mtime=T0 + 200)
    assert one_run_status(d, logs) == ("pending", None)
    # ... and when it succeeds, the plugin deletes its log; the run's run.json is newer than the old job's
    (logs / "rule_simulate" / "s_r" / "15.log").unlink()
    (d / "run.json").write_text(json.dumps({"status": "ok"}))
    os.utime(d / "run.json", (T0 + 300, T0 + 300))
    assert one_run_status(d, logs)[0] != "failed"


def test_a_later_attempt_outside_slurm_tells_its_own_story(tmp_path):
    """A simulate.log newer than the Slurm job's log (a later local run failed) gives the engine's error."""
    d, logs = _pending_run(tmp_path), tmp_path / "slurm_logs"
    write_log(logs, 11, CANCELLED.format(job=11, due=""))
    with open(d / "logs" / "simulate.log", "a") as f:
        f.write("$ lmp -in deck.lmp\nERROR: Lost atoms: original 270 current 269\n")
    os.utime(d / "logs" / "simulate.log", (T0 + 500, T0 + 500))
    assert one_run_status(d, logs) == ("failed", "ERROR: Lost atoms: original 270 current 269")


def test_a_shared_run_reports_its_sources_job(tmp_path):
    src = _pending_run(tmp_path, run="a")
    d = src.parent / "b"
    d.mkdir()
    (d / "shared.json").write_text(json.dumps({"source": "s/a"}))
    logs = tmp_path / "slurm_logs"
    write_log(logs, 21, CANCELLED.format(job=21, due=""), run="a")
    status, reason = one_run_status(d, logs)
    assert status == "failed" and "Slurm job 21 (rule simulate) CANCELLED" in reason


@pytest.mark.parametrize("state, failed", [("TIMEOUT", True), ("OUT_OF_MEMORY", True), ("NODE_FAIL", True),
                                           ("RUNNING", False), ("FAILED", False), (None, False)])
def test_slurm_is_asked_where_the_log_has_no_line_of_its(tmp_path, monkeypatch, state, failed):
    """A job that ended on its own just as its time ran out (or whose node died) has no slurmstepd line:
    Slurm's own state decides; a job still running, or one that failed by itself, is not Slurm's doing."""
    d, logs = _pending_run(tmp_path), tmp_path / "slurm_logs"
    write_log(logs, 55, "[s/r] 100%  t = 30 s\nFinished jobid: 0 (Rule: simulate)\n")
    asked = []
    monkeypatch.setattr(slurm, "slurm_state", lambda job: asked.append(job) or state)
    status, reason = one_run_status(d, logs)
    assert asked == ["55"]
    if failed:
        assert status == "failed" and reason.startswith(f"Slurm job 55 (rule simulate) {state}, as Slurm says")
    else:
        assert (status, reason) == ("pending", None)


def test_no_slurm_logs(tmp_path):
    assert slurm.job_end([tmp_path / "results" / "s" / "r"], tmp_path / "nowhere") is None
