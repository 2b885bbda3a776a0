"""Where every run of a study stands (``status.csv``), from the files as they are now.

Readable even when some runs failed or their files are damaged: a run's row
never raises, it says what is wrong.
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from .. import columns, layout, lock, slurm
from ..errors import ShearcellError
from ..rundir import read_meta, simulation_path
from ..runs import Run

#: A record written by :func:`shearcell.smk.logged` (``asctime LEVEL message``).
_RECORD = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ (INFO|WARNING|ERROR|CRITICAL) ")
#: The last line of a logged traceback: ``SomeError: message``.
_EXCEPTION = re.compile(r"^(?:[A-Za-z_][\w.]*\.)?([A-Za-z_]\w*(?:Error|Exception)): (.*)$")
#: What the engine's own output lines of a file look like when they are errors.
_ENGINE_ERROR = re.compile(r"^ERROR")
#: The simulation's outputs: summary.json older than any of them describes another simulation.
_SIMULATION_OUTPUTS = tuple(f for k, f in layout.ENGINE_OUTPUTS.items() if k != "meta") + (layout.PROFILE_ATOMS,)


def last_failure(log_path: Path) -> str | None:
    """The error that ended the newest attempt in a simulate log, or None if it did not end in one.

    An attempt starts at the runner's command line (``$ lmp ...``). It ended
    in an error when, after that line, the last record of
    :func:`shearcell.smk.logged` is an ERROR (its traceback's final line is the
    reason, an :class:`~shearcell.engines.EngineError` quoting the engine's
    ERROR line), or, without any record, the engine printed an ERROR line (a
    runner called outside Snakemake). A success record (INFO) after the
    command line means the attempt finished.

    Parameters
    ----------
    log_path : Path
        ``logs/simulate.log`` of the run's simulation folder.

    Returns
    -------
    str or None
        The error line.
    """
    try:
        lines = log_path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return None
    # a failure before the engine starts (a refused deck, a lock) comes after the
    # previous attempt's command line: look at the records after the last one
    start = max((i for i, line in enumerate(lines) if line.startswith("$ ")), default=-1)
    tail = lines[start + 1:]
    records = [(i, m.group(1)) for i, line in enumerate(tail) if (m := _RECORD.match(line))]
    if records:
        i, level = records[-1]
        if level not in ("ERROR", "CRITICAL"):
            return None
        after = [m.group(2).strip() for line in tail[i:] if (m := _EXCEPTION.match(line))]
        reason = after[-1] if after else (_RECORD.sub("", tail[i]).strip() or "the simulate rule failed (see its log)")
        # another invocation held the run: its attempt, not this one's, decides the state
        return None if lock.BUSY in reason else reason
    errors = [line.strip() for line in tail if _ENGINE_ERROR.match(line)]
    return errors[-1] if errors else None


def _mtime(path: Path) -> float | None:
    try:
        return path.stat().st_mtime
    except OSError:
        return None


def one_run_status(run_dir: str | Path, slurm_logs: str | Path | None = None) -> tuple[str, str | None]:
    """The status and reason of one run, from its files as they are now.

    The rule, in order (S = the run's summary.json, M = run.json, D = the
    simulation's outputs atoms.dump, contacts.dump, ring_torque.dat, circle_torque.dat, L =
    logs/simulate.log, or logs/copy_run.log where that is newer (a run that copies an
    earlier study's simulation); M, D and L in the simulation folder, which is the
    shared run's for a run with shared.json; "newer" compares modification times):

    1. ``damaged``: shared.json, run.json or S cannot be read or is
       inconsistent (the reason is the file's one-line error).
    2. ``failed``: Slurm ended the run's newest job (a cluster run,
       :func:`shearcell.slurm.job_end`: cancelled, past its time limit, out of
       memory, preempted, a node failure) and that job's log is newer than S,
       M and L. The reason names the Slurm job, its rule and state, and its log.
    3. ``failed``: L's newest attempt ended in an error (:func:`last_failure`)
       and M is missing or older than L. The reason is the error line. An old
       summary.json does not hide it. Also ``failed``: the analysis of M (the
       run's ``logs/bin_run.log``, newer than M) ended in an error and S is
       missing or older than that log (a full disk, a damaged dump).
    4. With S:

       - ``stale``: M is missing (the simulation S was made from is gone:
         a rerun is pending, running or was killed), or a file of D is newer
         than both S and M (the dumps changed after the engine finished, or a
         run is writing them); S no longer describes the simulation.
       - ``simulated``: M is newer than S (simulated again, not analysed yet).
       - else S's status (``ok`` or ``unstable``) and reason.
    5. Without S: ``simulated`` with M (``unstable`` runs too, until analysed),
       else ``pending``.

    Parameters
    ----------
    run_dir : str or Path
        The run directory.
    slurm_logs : str or Path, optional
        The Slurm executor plugin's job logs (default ``.snakemake/slurm_logs``
        in the current directory, Snakemake's working directory).

    Returns
    -------
    status : str
        ``ok``, ``unstable``, ``simulated``, ``stale``, ``failed``, ``damaged`` or ``pending``.
    reason : str or None
        Why, where there is something to say.
    """
    run_dir = Path(run_dir)
    try:
        d = simulation_path(run_dir)
    except ShearcellError as exc:
        return "damaged", str(exc)
    summary_path, meta_path = run_dir / layout.SUMMARY, d / layout.META
    t_summary, t_meta = _mtime(summary_path), _mtime(meta_path)
    # the engine's log, or copy_run's for a run that copies an earlier study's simulation, or the run's
    # own render_deck log (a placement that cannot be made): the newest
    logs = [log for rule in ("simulate", "copy_run") if (log := layout.log_file(d, rule)).exists()]
    logs += [log for log in (layout.log_file(run_dir, "render_deck"),) if log.exists()]
    log = max(logs, key=lambda p: _mtime(p) or 0.0) if logs else layout.log_file(d, "simulate")
    # a job that Slurm ended left no error in L (its processes died of a signal): the job's log says
    ended = slurm.job_end([run_dir, d], slurm_logs)
    if ended is not None and all(t is None or t < ended.mtime for t in (t_summary, t_meta, _mtime(log))):
        return "failed", ended.reason
    failure = last_failure(log) if log.exists() else None
    if failure is not None and (t_meta is None or t_meta < (_mtime(log) or 0.0)):
        return "failed", failure
    if t_meta is not None:
        try:
            read_meta(meta_path)
        except ShearcellError as exc:
            return "damaged", str(exc)
        # the analysis of this simulation ended in an error (a full disk, a damaged dump) and was not redone
        # since: failed with that reason, not "simulated" as if it were still to come
        analysis = layout.log_file(run_dir, "bin_run")
        t_analysis = _mtime(analysis)
        if t_analysis is not None and t_analysis > t_meta and (t_summary is None or t_summary < t_analysis) \
                and (failure := last_failure(analysis)) is not None:
            return "failed", failure
    if t_summary is None:
        return ("simulated", None) if t_meta is not None else ("pending", None)
    if t_meta is None:
        return "stale", (f"{summary_path} is from an earlier simulation: {meta_path} is missing "
                         "(simulation pending, running or interrupted)")
    newer = [name for name in _SIMULATION_OUTPUTS
             if (t := _mtime(d / name)) is not None and t > t_summary and t > t_meta]
    if newer:
        return "stale", (f"{d / newer[0]} is newer than {summary_path} and {meta_path} "
                         "(changed after the engine finished, or being written)")
    if t_meta > t_summary:
        return "simulated", f"{meta_path} is newer than {summary_path}: simulated again, not analysed yet"
    try:
        summary = Run(run_dir).summary
    except ShearcellError as exc:
        return "damaged", str(exc)
    return summary["status"], summary["reason"]


def run_status(run_dirs: list[str], slurm_logs: str | Path | None = None) -> pd.DataFrame:
    """Where every run of a study stands, readable even when some runs failed.

    Columns: ``run``, ``status``, ``reason``, ``verdict`` and ``verdict_reason``
    (:func:`run_verdict`), by the rule of
    :func:`one_run_status`: ``ok`` or ``unstable`` once analysed (and the
    analysis is of the simulation that is there now), ``simulated`` before the
    analysis, ``stale`` when summary.json describes a simulation that is gone
    or changed, ``failed`` when the newest engine attempt, or the analysis
    of its simulation, stopped with an error (its error line), ``damaged`` when a run file cannot be
    read (its one-line error), ``pending`` when not run yet. A run that shares
    another's simulation (shared.json) reports that simulation's engine state
    until it is analysed. A run whose newest job Slurm ended (cancelled, timed
    out, out of memory) is ``failed`` with the Slurm state (``slurm_logs``: the
    Slurm executor plugin's job logs, :func:`one_run_status`).
    """
    rows = []
    for run_dir in map(Path, run_dirs):
        status, reason = one_run_status(run_dir, slurm_logs)
        rows.append({"run": run_dir.name, "status": status, "reason": reason, **run_verdict(run_dir, status)})
    return pd.DataFrame(rows, columns=list(columns.names(columns.STATUS)))


def run_verdict(run_dir: str | Path, status: str) -> dict[str, str | None]:
    """status.csv's ``verdict`` and ``verdict_reason`` of a run whose status is ``status``.

    Only an analysed run (``ok`` or ``unstable``, its summary.json describing
    the simulation that is there) has a verdict; the others have none yet.
    """
    if status not in ("ok", "unstable"):
        return {"verdict": None, "verdict_reason": None}
    try:
        summary = Run(run_dir).summary
    except ShearcellError:  # changed since one_run_status read it: the next status says so
        return {"verdict": None, "verdict_reason": None}
    return {"verdict": summary["verdict"], "verdict_reason": summary["verdict_reason"]}
