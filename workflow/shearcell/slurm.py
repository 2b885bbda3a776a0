"""What Slurm said when it ended a run's job: read from the Slurm executor plugin's job logs.

snakemake-executor-plugin-slurm (``profiles/slurm``) sends each job's output to
``.snakemake/slurm_logs/rule_<rule>/<wildcards>/<jobid>.log`` in the working
directory (the wildcards' values joined by ``_``: ``<study>_<run>``), deletes it
when the job succeeds and keeps it when the job fails. When Slurm ends a job,
slurmstepd writes one line into it before it signals the job's processes::

    slurmstepd-node1: error: *** JOB 10 ON node1 CANCELLED AT 2026-12-24T13:15:25 ***
    slurmstepd-node1: error: *** JOB 11 ON node1 CANCELLED AT 2026-12-24T13:10:22 DUE TO TIME LIMIT ***

and, on a cluster that enforces memory with cgroups, ``Detected 1 oom_kill event
in StepId=12.batch`` for a job that ran out of memory. A job killed that way
leaves no error in the rule's own log (the engine and its Python runner die of
SIGTERM or SIGKILL), so :func:`shearcell.study.status.one_run_status` asks
:func:`job_end` here for the reason. Where the log has no such line (a job that
ended on its own just as Slurm ended it, a node that died) Slurm itself is asked,
``squeue`` (for MinJobAge after the job's end) or else ``sacct`` (with accounting).
"""

from __future__ import annotations

import glob
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

#: Where the plugin puts its job logs, relative to Snakemake's working directory (its default ``--slurm-logdir``).
LOG_DIR = Path(".snakemake") / "slurm_logs"

#: slurmstepd's line when Slurm ends a job or step (scancel, the time limit, preemption, a node failure).
_CANCELLED = re.compile(r"\*\*\* (?:JOB|STEP) (?P<job>[\w.+]+) ON (?P<node>\S+) CANCELLED AT (?P<at>\S+)"
                        r"(?: DUE TO (?P<why>[A-Z][A-Z ]*[A-Z]))?")
#: slurmstepd's line when the kernel's OOM killer ended a task of the job (cgroup memory enforcement).
_OOM = re.compile(r"Detected \d+ oom[-_]kill event|Exceeded (?:job|step) memory limit|oom-kill", re.IGNORECASE)
#: Slurm's job state for each ``DUE TO`` of the cancel line.
_STATES = {None: "CANCELLED", "TIME LIMIT": "TIMEOUT", "PREEMPTION": "PREEMPTED", "NODE FAILURE": "NODE_FAIL"}
#: The states in which Slurm, not the job itself, ended a job (FAILED is the job's own error: its rule's log says).
ENDED_BY_SLURM = ("BOOT_FAIL", "CANCELLED", "DEADLINE", "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", "TIMEOUT")
#: How much of a log is read: its head (Snakemake's ``wildcards:`` line) and its tail (the end of the job).
_HEAD, _TAIL = 16_384, 262_144


@dataclass(frozen=True)
class JobEnd:
    """A Slurm job of a run that Slurm ended, as its log says."""

    state: str  #: Slurm's job state: CANCELLED, TIMEOUT, PREEMPTED, NODE_FAIL or OUT_OF_MEMORY
    reason: str  #: one line for status.csv
    log: Path  #: the job's log
    mtime: float  #: when the log was last written

    def __str__(self) -> str:
        return self.reason


def _read(path: Path) -> tuple[str, str]:
    with open(path, "rb") as f:
        head = f.read(_HEAD)
        f.seek(0, 2)
        size = f.tell()
        f.seek(max(size - _TAIL, len(head)))
        tail = f.read()
    return head.decode("utf-8", "replace"), head.decode("utf-8", "replace") + tail.decode("utf-8", "replace")


def _names(head: str, wildcards: dict[str, str]) -> bool:
    """Whether a log whose head is ``head`` is of a job with ``wildcards`` (or names none)."""
    lines = [line.strip() for line in head.splitlines() if line.strip().startswith("wildcards: ")]
    return not lines or "wildcards: " + ", ".join(f"{k}={v}" for k, v in wildcards.items()) in lines


def _belongs(path: Path, wildcards: dict[str, str]) -> bool:
    try:
        with open(path, "rb") as f:
            return _names(f.read(_HEAD).decode("utf-8", "replace"), wildcards)
    except OSError:
        return False


def parse(path: Path, wildcards: dict[str, str] | None = None) -> JobEnd | None:
    """The end Slurm gave the job whose log is ``path``, or None where the log records none.

    Parameters
    ----------
    path : Path
        ``<jobid>.log`` of the plugin's log folder.
    wildcards : dict, optional
        The job's wildcards; a log whose Snakemake ``wildcards:`` line names others
        (two runs whose ``<study>_<run>`` folder names coincide) is not this job's: None.

    Returns
    -------
    JobEnd or None
    """
    try:
        head, text = _read(path)
        mtime = path.stat().st_mtime
    except OSError:
        return None
    if wildcards and not _names(head, wildcards):
        return None
    job = path.stem
    rule = path.parent.parent.name.removeprefix("rule_").removeprefix("group_")
    if _OOM.search(text):
        return JobEnd("OUT_OF_MEMORY", f"Slurm job {job} (rule {rule}) OUT_OF_MEMORY: killed past its mem_mb "
                      f"(log {path})", path, mtime)
    ends = list(_CANCELLED.finditer(text))
    if not ends:
        return None
    m = ends[-1]
    state = _STATES.get(m.group("why"), "CANCELLED")
    due = f" due to {m.group('why').lower()}" if m.group("why") else ""
    return JobEnd(state, f"Slurm job {m.group('job')} (rule {rule}) {state}: cancelled at {m.group('at')}{due} "
                  f"(log {path})", path, mtime)


def job_end(run_dirs: list[Path], log_dir: str | Path | None = None) -> JobEnd | None:
    """The end Slurm gave the newest job of a run, or None where its newest job log records none.

    Looks at every rule's job logs of the runs in ``run_dirs`` (a run and, where
    it reads a sibling's simulation, that sibling), ``<log_dir>/*/<study>_<run>/*.log``;
    only the newest log of them all counts: a job that Slurm ended and that was then
    submitted again (Snakemake's ``retries``) is running or ended otherwise.

    Parameters
    ----------
    run_dirs : list of Path
        ``<results>/<study>/<run>`` folders.
    log_dir : str or Path, optional
        The plugin's log folder; default :data:`LOG_DIR` in the current directory.
    """
    log_dir = Path(log_dir) if log_dir is not None else LOG_DIR
    if not log_dir.is_dir():
        return None
    logs: list[tuple[float, Path, dict[str, str]]] = []
    for run_dir in dict.fromkeys(Path(d) for d in run_dirs):
        study, run = run_dir.parent.name, run_dir.name
        for path in log_dir.glob(f"*/{glob.escape(f'{study}_{run}')}/*.log"):
            try:
                logs.append((path.stat().st_mtime, path, {"study": study, "run": run}))
            except OSError:
                continue
    logs = [item for item in logs if _belongs(item[1], item[2])]
    if not logs:
        return None
    mtime, path, wildcards = max(logs, key=lambda item: item[0])
    end = parse(path, wildcards)
    if end is not None or not re.fullmatch(r"\d+(_\d+)?", path.stem):
        return end
    # no line of Slurm's in the log: a job that ended as Slurm ended it, a node that died, or a job still running
    state = slurm_state(path.stem)
    if state in ENDED_BY_SLURM:
        rule = path.parent.parent.name.removeprefix("rule_").removeprefix("group_")
        end = JobEnd(state, f"Slurm job {path.stem} (rule {rule}) {state}, as Slurm says (its log has no line of "
                     f"Slurm's; log {path})", path, mtime)
    return end


def slurm_state(job: str) -> str | None:
    """Slurm's state of job ``job`` (``TIMEOUT``, ...), from squeue or else sacct; None where neither knows it."""
    for cmd in (["squeue", "-h", "--states=all", "-j", job, "-o", "%T"],
                ["sacct", "-X", "-n", "-P", "-j", job, "-o", "State"]):
        if shutil.which(cmd[0]) is None:
            continue
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=15)
        except (OSError, subprocess.SubprocessError):
            continue
        words = out.stdout.split()
        if out.returncode == 0 and words:
            return words[0]  # sacct: "CANCELLED by 0"
    return None
