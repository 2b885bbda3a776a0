"""Studies through the Slurm profile on a real (single-node) Slurm cluster: a study that succeeds, and the
failure paths (a job cancelled with scancel and retried, a job past its time limit, Ctrl-C).

.ci/run installs Debian's slurm-wlm and munge, starts the cluster with
.ci/slurm-up (no accounting storage: the profile reads job states with squeue)
and sets SHEARCELL_SLURM=1; elsewhere the tests are skipped unless a cluster
answers sinfo. Every test is bounded in time, gives its Slurm jobs a name
prefix of its own (``--slurm-jobname-prefix``) and cancels whatever of them is
left when it ends. The plugin's job logs are
``.snakemake/slurm_logs/rule_<rule>/<study>_<run>/<jobid>.log``.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pandas as pd
import pytest

from conftest import ROOT
from shearcell.engines import resume


def _cluster_up() -> bool:
    if shutil.which("sinfo") is None:
        return False
    try:
        out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired:
        return False
    return out.returncode == 0 and any(s in out.stdout for s in ("idle", "mix", "alloc"))


pytestmark = [pytest.mark.skipif(not os.environ.get("SHEARCELL_SLURM") and not _cluster_up(),
                                 reason="no Slurm cluster (CI starts one with .ci/slurm-up)"),
              pytest.mark.engine]

#: The tests poll Slurm every 5 s after a job ended; the profile keeps the plugin's 40 s, which a real
#: cluster's controller prefers (the interval grows by 10 s per poll that finds nothing finished, to 180 s).
FAST = ["--slurm-init-seconds-before-status-checks", "5", "--seconds-between-status-checks", "5"]
#: Slurm states in which a job still holds or waits for its cores.
ACTIVE = {"PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "SUSPENDED", "REQUEUED", "RESIZING", "SIGNALING",
          "STAGE_OUT", "REQUEUE_HOLD", "REQUEUE_FED"}
#: One run on the smoke cell, long enough to be killed mid-run; it writes a restart file every 10 %.
#: The smoke cell simulates 30 s in 1 to 5 minutes on the 2-core machine, as busy as it is.
SLOW = """\
engine: lammps
results: results
scene:
  inner_radius: 0.05
  gap: 0.06
  time: {time}
  transient: 0.5
  sample_interval: {sample_interval}
  n_bins: 6
  solid_fraction: 0.75
studies:
  slow:
    description: One long run on the smoke cell, for the Slurm failure tests.
    vary:
      solid_fraction: [0.75]
"""
SLOW_RUN = Path("results") / "slow" / "alpha0.75"


def wait_for(condition: Callable[[], object], timeout: float, what: str, interval: float = 1.0) -> object:
    """Poll ``condition`` until it is true (returned) or ``timeout`` seconds have passed (AssertionError)."""
    end = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"no {what} after {timeout:.0f} s")
        time.sleep(interval)


def _hear_sigint() -> None:
    """Give Snakemake SIGINT's default action: a suite started in the background (``nohup ... &``, a
    non-interactive shell's ``&``) hands its children an ignored SIGINT, which Python keeps, so Ctrl-C
    would never reach Snakemake and the interrupt test would wait for nothing."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def scancel(*jobs: str) -> None:
    if jobs:
        subprocess.run(["scancel", *jobs], capture_output=True, timeout=60)


class Workflow:
    """A Snakemake process submitting through the profile in ``workdir``, its output in ``snakemake.out``."""

    def __init__(self, workdir: Path, configfile: Path, args: list[str]):
        self.workdir = workdir
        self.prefix = f"shearcelltest_{uuid.uuid4().hex[:10]}"
        self.out_path = workdir / "snakemake.out"
        cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir),
               "--configfile", str(configfile), "--profile", str(ROOT / "profiles" / "slurm"),
               "--slurm-jobname-prefix", self.prefix, *FAST, *args]
        with open(self.out_path, "w", encoding="utf-8") as out:
            self.proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         preexec_fn=_hear_sigint)
        self.started = time.monotonic()

    def output(self) -> str:
        return self.out_path.read_text(errors="replace")

    def jobs(self) -> list[tuple[str, str, str]]:
        """(job id, state, comment) of every Slurm job of this workflow that squeue still shows."""
        out = subprocess.run(["squeue", "-h", "--states=all", "-o", "%i|%T|%j|%k"],
                             capture_output=True, text=True, timeout=30)
        rows = [line.split("|", 3) for line in out.stdout.splitlines() if line.count("|") >= 3]
        return [(i, state, comment) for i, state, name, comment in rows if name.startswith(self.prefix + "_")]

    def active(self) -> list[str]:
        return [i for i, state, _ in self.jobs() if state in ACTIVE]

    def running(self, rule: str, exclude: set[str] = frozenset()) -> str | None:
        """The id of a RUNNING job of ``rule`` not in ``exclude``, or None."""
        for i, state, comment in self.jobs():
            if state == "RUNNING" and re.match(rf"rule_{rule}(_wildcards_|$)", comment) and i not in exclude:
                return i
        if self.proc.poll() is not None:
            raise AssertionError(f"snakemake ended ({self.proc.returncode}) before a {rule} job ran:\n"
                                 + self.output()[-3000:])
        return None

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"snakemake still running after {timeout:.0f} s (a hang):\n"
                                 + self.output()[-3000:]) from None

    def close(self) -> None:
        """Stop Snakemake if it still runs, cancel this workflow's jobs and wait until they free their cores."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=60)
        scancel(*self.active())
        try:
            wait_for(lambda: not self.active(), 90, "end of the cancelled jobs", interval=2)
        except AssertionError:
            pass  # the next test's own wait says so if they still hold the node


@contextmanager
def workflow(workdir: Path, configfile: Path, *args: str) -> Iterator[Workflow]:
    wf = Workflow(workdir, configfile, list(args))
    try:
        yield wf
    finally:
        wf.close()


def slow_study(tmp_path: Path, seconds: float = 300, sample_interval: float = 0.5) -> Path:
    """The SLOW study file: by default 300 s (10 to 50 minutes, never done within a test)."""
    path = tmp_path / "slow.yaml"
    path.write_text(SLOW.format(time=seconds, sample_interval=sample_interval))
    return path


def engine_commands(run_dir: Path) -> list[str]:
    """The engine command lines (``$ ...``) in a run's simulate.log so far."""
    try:
        text = (run_dir / "logs" / "simulate.log").read_text(errors="replace")
    except OSError:  # not there yet, or being replaced
        return []
    return [line for line in text.splitlines() if line.startswith("$ ")]


def pause_engine(run_dir: Path) -> list[int]:
    """Stop (SIGSTOP) the processes working in ``run_dir`` (the engine runs there): a job that only has to
    outlast its time limit then leaves the cores to the other tests. Slurm's SIGKILL at the limit ends them."""
    stopped = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and Path(os.readlink(proc / "cwd")) == run_dir.resolve():
                os.kill(int(proc.name), signal.SIGSTOP)
                stopped.append(int(proc.name))
        except OSError:  # ended, or not ours to read
            continue
    return stopped


def status_row(tmp_path: Path, study: str = "slow") -> dict:
    return pd.read_csv(tmp_path / "results" / study / "status.csv").iloc[0].to_dict()


def test_smoke_study_through_slurm(tmp_path):
    """The smoke study as Slurm jobs, simulate on 2 MPI ranks launched by srun, every job's log kept."""
    shutil.copy(ROOT / "studies" / "smoke.yaml", tmp_path / "smoke.yaml")
    with workflow(tmp_path, tmp_path / "smoke.yaml", "--slurm-keep-successful-logs",
                  "--set-resources", "simulate:mpi='srun --mpi=pmi2'", "simulate:tasks=2") as wf:
        rc = wf.wait(timeout=900)
        out = wf.output()
        assert rc == 0, out[-3000:]
        assert not wf.active()
    status = pd.read_csv(tmp_path / "results" / "smoke" / "status.csv")
    assert list(status["status"]) == ["ok", "ok"]
    # render, simulate and bin of each run ran as Slurm jobs, one log each; the cheap rules (study
    # table, figures) are localrules and were not submitted
    logs = list((tmp_path / ".snakemake" / "slurm_logs").glob("rule_*/smoke_*/*.log"))
    assert Counter(p.parent.parent.name for p in logs) == {"rule_render_deck": 2, "rule_simulate": 2,
                                                           "rule_bin_run": 2}, logs
    assert re.search(r"has been submitted with SLURM jobid \d+", out)
    # both simulations ran on 2 ranks of one MPI job (srun --mpi=pmi2 speaks the PyPI MPICH's PMI)
    for run in ("alpha0.7", "alpha0.75"):
        log = (tmp_path / "results" / "smoke" / run / "log.lammps").read_text()
        assert re.search(r"Loop time of \S+ on 2 procs", log), run


def _whole_restart(run_dir: Path) -> bool:
    """Whether the run has a restart file known whole: one before the newest, or the newest the engine wrote past."""
    written = resume.restart_files(run_dir, parts=True) if run_dir.exists() else []
    return len(written) >= 2 or bool(written) and resume.written_after(
        run_dir, written[0][0], resume.written_by(run_dir, "deck.lmp"))


def test_a_cancelled_job_is_retried_then_reported_failed(tmp_path):
    """scancel kills the simulation; Snakemake submits it again (retries: 1), the retry resumes from the
    killed run's restart file; a second scancel ends the workflow, failed, and status.csv names the job."""
    run_dir = tmp_path / SLOW_RUN
    # 30 s: the first restart file after 3 s simulated, the retry never done before the second scancel
    with workflow(tmp_path, slow_study(tmp_path, seconds=30, sample_interval=0.05), "--retries", "1") as wf:
        first = wait_for(lambda: wf.running("simulate"), 300, "running simulate job")
        # a restart file the engine has written on past (a kill while it is written would leave it cut)
        wait_for(lambda: _whole_restart(run_dir), 300, "whole restart file", interval=2)
        scancel(first)
        t_cancel = time.monotonic()
        second = wait_for(lambda: wf.running("simulate", exclude={first}), 240, "second simulate job")
        t_retried = time.monotonic() - t_cancel
        # the retry's engine command resumes from the restart file (Snakemake empties the rule's log
        # before each attempt, so the log holds the retry's commands only)
        resumed = wait_for(lambda: [c for c in engine_commands(run_dir) if "resume.lmp" in c], 120,
                           "resumed engine command")
        scancel(second)
        t_cancel = time.monotonic()
        rc = wf.wait(timeout=300)
        t_reported = time.monotonic() - t_cancel
        out = wf.output()
    print(f"retry running {t_retried:.0f} s after the first scancel; snakemake ended {t_reported:.0f} s after "
          f"the second; {time.monotonic() - wf.started:.0f} s in all")
    assert rc != 0, out[-3000:]
    assert "-var restart_file restart." in resumed[0], resumed
    for job in (first, second):
        assert f"SLURM-job '{job}' failed, SLURM status is: 'CANCELLED'" in out, out[-3000:]
    row = status_row(tmp_path)
    assert row["status"] == "failed" and f"Slurm job {second} (rule simulate) CANCELLED" in row["reason"], row
    logs = tmp_path / ".snakemake" / "slurm_logs" / "rule_simulate" / "slow_alpha0.75"
    assert {p.stem for p in logs.glob("*.log")} == {first, second}  # failed jobs keep their logs


def test_a_job_past_its_time_limit_is_reported_failed(tmp_path):
    """A 1-minute runtime for a simulation of 10 minutes or more: Slurm ends it (TIMEOUT), Snakemake reports
    it failed and ends (retries: 0), status.csv says TIMEOUT."""
    with workflow(tmp_path, slow_study(tmp_path), "--retries", "0", "--set-resources", "simulate:runtime=1") as wf:
        job = wait_for(lambda: wf.running("simulate"), 300, "running simulate job")
        t_running = time.monotonic()
        # what the job does until Slurm ends it does not matter: the engine pauses, its core goes to other tests
        wait_for(lambda: pause_engine(tmp_path / SLOW_RUN), 120, "engine process to pause")
        rc = wf.wait(timeout=420)
        t_ended = time.monotonic() - t_running
        out = wf.output()
    print(f"snakemake ended {t_ended:.0f} s after the 1-minute job started running; "
          f"{time.monotonic() - wf.started:.0f} s in all")
    assert rc != 0, out[-3000:]
    assert f"SLURM-job '{job}' failed, SLURM status is: 'TIMEOUT'" in out, out[-3000:]
    row = status_row(tmp_path)
    assert row["status"] == "failed", row
    assert f"Slurm job {job} (rule simulate) TIMEOUT" in row["reason"] and "due to time limit" in row["reason"], row


def test_interrupt_cancels_the_submitted_jobs(tmp_path):
    """Ctrl-C (SIGINT) to Snakemake: it cancels its running Slurm job and ends; none is left in squeue."""
    with workflow(tmp_path, slow_study(tmp_path), "--retries", "0") as wf:
        job = wait_for(lambda: wf.running("simulate"), 300, "running simulate job")
        wf.proc.send_signal(signal.SIGINT)
        t_int = time.monotonic()
        # the plugin's shutdown may wait out its polling sleep (up to 180 s) after cancelling
        rc = wf.wait(timeout=240)
        t_ended = time.monotonic() - t_int
        wait_for(lambda: not wf.active(), 60, "end of the cancelled job")
        t_gone = time.monotonic() - t_int
        states = {i: state for i, state, _ in wf.jobs()}
        out = wf.output()
    print(f"snakemake ended {t_ended:.0f} s after SIGINT, its jobs gone from the queue after {t_gone:.0f} s")
    assert rc != 0, out[-3000:]
    assert states.get(job, "CANCELLED") == "CANCELLED", states
