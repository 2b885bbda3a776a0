"""Running an engine on a rendered deck: the command line, progress, resume from restarts, run.json.

Everything engine-specific comes from the engine's adapter (:func:`shearcell.engines.get`).
"""

from __future__ import annotations

import os
import platform
import re
import shlex
import subprocess
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TextIO

from .. import atomic, layout, lock, rundir
from .._version import __version__
from ..errors import RunDirError
from . import alarms, resume
from .base import Engine, EngineError
from .cores import Share
from .alarms import GAS_SPEED_RATIO, SERVO_LIMIT
from .lammps import Lammps
from .liggghts import Liggghts

#: The adapters, by the config's ``engine`` value.
ENGINES: dict[str, Engine] = {e.name: e for e in (Lammps(), Liggghts())}
_ERROR_LINE = re.compile(r"^(ERROR|Last command).*")
#: The one comment line of a stress run's profiles.dat where its deck does not average profiles.
PROFILES_NOT_SAMPLED = ("not sampled: decks in the monolayer mode average no radial profiles in the engine "
                        "(docs/engines.md); the bins come from the snapshots")
#: The same where the deck averages them per particle, into another file.
PROFILES_PER_ATOM = (f"sampled per particle: {layout.PROFILE_ATOMS} (LIGGGHTS 3.8.0 has no compute chunk/atom; "
                     "shearcell puts the particles into these chunks as it reads the run, docs/engines.md)")


def get(engine: str) -> Engine:
    """The adapter of an engine; ValueError naming the allowed engines otherwise."""
    try:
        return ENGINES[engine]
    except KeyError:
        raise ValueError(f"engine {engine!r} is not allowed; allowed: {', '.join(ENGINES)}") from None


def executable(engine: str) -> str:
    """Path of the engine's executable; :class:`EngineError` with the install command if missing."""
    return get(engine).executable()


def command(engine: str, deck: str, mpi: str = "", tasks: int = 1, log: str | None = None,
            variables: dict[str, str] | None = None) -> list[str]:
    """The command line that runs ``deck`` (serial, or ``mpi -n tasks`` when mpi is set).

    ``variables`` become ``-var NAME VALUE`` (names and values chosen by the
    runner, never taken from a config). ``log`` defaults to the engine's log name.
    """
    adapter = get(engine)
    cmd = adapter.program() + ["-in", deck, "-log", log or adapter.log_name]
    for name, value in (variables or {}).items():
        cmd += ["-var", name, value]
    if mpi and tasks > 1:
        cmd = adapter.launcher(mpi) + ["-n", str(int(tasks))] + cmd
    return cmd


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@dataclass
class _Progress:
    """What the progress lines have shown (the last percentage), and the wall time and step of the engine's first line."""

    shown: int = -10
    t0: float = field(default_factory=_time.perf_counter)
    first_step: int | None = None
    #: The time step [s] where known: the simulated time is then step x dt (LIGGGHTS's thermo ``time``
    #: counts from the start of each resumed segment).
    timestep: float | None = None
    #: An adaptive run: the steps are its budget, which it may stop well short of.
    budget: bool = False


def _progress(line: str, n_steps: int, label: str, state: _Progress, err: TextIO) -> None:
    """Every 10 % of the steps, a line with the simulated time, kinetic energy and wall time left.

    The time left is extrapolated from the pace since the engine's first
    progress line (a resumed run starts at its restart step); the engine's own
    ``cpuremain`` covers only one ``run ... every`` segment of the LAMMPS deck.
    """
    parts = line.split()
    if len(parts) != 4 or not parts[0].isdigit():
        return
    step = int(parts[0])
    if state.first_step is None:
        state.first_step, state.t0 = step, _time.perf_counter()
    pct = int(100 * step / max(n_steps, 1))
    if pct >= state.shown + 10 or (step == n_steps and state.shown < 100):
        state.shown = pct - pct % 10
        done = step - state.first_step
        left = (f"  ~{(_time.perf_counter() - state.t0) * (n_steps - step) / done:.0f} s "
                f"{'to the budget' if state.budget else 'left'}" if done > 0 else "")
        t = step * state.timestep if state.timestep else float(parts[1])
        err.write(f"[{label}] {pct:3d}%  t = {t:.4g} s  KE = {float(parts[2]):.3g} J{left}\n")
        err.flush()


@dataclass
class _Segment:
    rc: int
    errors: list[str]
    version: str | None
    started: bool  # the engine reached its time loop
    #: The ``Loop time of ... on N procs`` lines, as (N, those words): one per time loop of each engine
    #: process (N serial copies print N lines ``on 1 procs`` for each loop).
    loops: list[tuple[int, str]] = field(default_factory=list)


def engine_environment() -> dict[str, str]:
    """The environment the engines run in: this one, with the venv's ``lib/`` on ``LD_LIBRARY_PATH``.

    That folder holds the MPI and LAMMPS shared libraries of ``lammps[mpi]``,
    which the bundled binary needs when it is called without the ``lmp``
    console script.
    """
    env = dict(os.environ)
    lib = Path(sys.executable).parent.parent / "lib"
    env["LD_LIBRARY_PATH"] = f"{lib}:{env['LD_LIBRARY_PATH']}" if env.get("LD_LIBRARY_PATH") else str(lib)
    return env


def _stream(cmd: list[str], run_dir: Path, log_path: str | Path, n_steps: int, label: str,
            adapter: Engine, progress: _Progress | None = None) -> _Segment:
    """Run one engine command, its output into the log; progress lines on the way (``progress``: what they showed)."""
    env = engine_environment()
    version, errors, started = None, [], False
    loops: list[tuple[int, str]] = []
    # the simulated time from the step where the scene is known: a LIGGGHTS deck's guard run (run 0)
    # prints a thermo line in the default style, whose second column is the atom count
    if progress is None:
        progress = _Progress(timestep=rundir.derived_value(run_dir, "timestep", float))
    with open(log_path, "a", encoding="utf-8", errors="replace") as log:
        log.write("$ " + " ".join(shlex.quote(c) for c in cmd) + "\n")
        log.flush()
        proc = subprocess.Popen(cmd, cwd=run_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, encoding="utf-8", errors="replace", env=env, stdin=subprocess.DEVNULL)
        assert proc.stdout is not None
        for line in proc.stdout:
            log.write(line)
            if version is None and (m := adapter.version_line.match(line)):
                version = m.group(1)
            if (loop := adapter.ranks_run(line)) is not None:
                loops.append(loop)
            if line.startswith(adapter.setup_line):
                started = True
            if _ERROR_LINE.match(line):
                errors.append(line.strip())
            _progress(line, n_steps, label, progress, sys.stderr)
        rc = proc.wait()
    if rc == 0:
        # an engine that exited normally has closed every file: its restart files are whole
        resume.seal_restarts(run_dir)
    return _Segment(rc, errors, version, started, loops)


def _set_up(seg: _Segment, engine_log: Path, adapter: Engine) -> bool:
    """Whether a segment's engine set up a time loop (so had read its restart file).

    From its output, or else from its own log (``engine_log``), which the decks
    flush at every thermo line: LIGGGHTS 3.8 block-buffers its output to a pipe
    and loses what it holds when it aborts, so that a resumed segment that
    failed late could look as if it never read its restart file.
    """
    if seg.started:
        return True
    text = engine_log.read_text(encoding="utf-8", errors="replace") if engine_log.exists() else ""
    return any(line.startswith(adapter.setup_line) for line in text.splitlines())


def _failed(seg: _Segment) -> bool:
    return seg.rc != 0 or any(e.startswith("ERROR") for e in seg.errors)


def _ranks(mpi: str, tasks: int) -> int:
    """The MPI ranks a run asks for: ``tasks`` with a launcher, else 1 (serial; :func:`command`)."""
    return int(tasks) if mpi and tasks > 1 else 1


def _check_ranks(engine: str, run_dir: Path, seg: _Segment, cmd: list[str], ranks: int, start: int) -> None:
    """Refuse a segment whose engine log says its time loops ran on other than ``ranks`` MPI ranks.

    A launcher of another MPI than the engine's starts serial copies of the
    engine (each ``Loop time of ... on 1 procs``, exit status 0, all writing
    the same files). Every loop line must say ``on <ranks> procs``, and a
    segment on more than 1 rank that ended well must have printed one (one
    that failed is checked on the lines it printed). On a refusal the restart
    files written after ``start`` are removed, so that the next attempt does
    not resume from them.

    Raises
    ------
    EngineError
        One line naming the launcher, the ranks asked for and what the log says.
    """
    wrong = [(n, line) for n, line in seg.loops if n != ranks]
    if not wrong and (ranks == 1 or seg.loops or _failed(seg)):
        return
    resume.drop_restarts_after(run_dir, start)
    launcher = shlex.join(cmd[:cmd.index("-n")]) if "-n" in cmd[:-1] else "no launcher"
    if not wrong:
        said = "no 'Loop time of ... on N procs' line"
    else:
        n, line = wrong[0]
        said = f"'{line}'" + (f" {len(wrong)} times" if len(wrong) > 1 else "")
    copies = " (serial copies of the engine: a launcher of another MPI than the engine's)" if \
        wrong and all(n == 1 for n, _ in wrong) else ""
    raise EngineError(f"{engine} run in {run_dir} asked for {ranks} MPI ranks, but its log says {said}{copies}; "
                      f"launcher: {launcher} (docs/running.md#mpi)")


class SegmentControl(Protocol):
    """What the runner asks between the segments of an adaptive run (:class:`shearcell.accuracy.Controller`)."""

    def until(self, start: int) -> int:
        """The last step of the segment that starts at ``start``."""

    def decide(self, step: int) -> Any:
        """The decision at the segment end ``step`` (an object with ``stop``), from the parts before it."""

    def record(self) -> dict[str, Any]:
        """The plan and the decisions, for run.json."""


def _attempt_until_done(engine: str, run_dir: Path, deck: str, log_path: str | Path, n_steps: int, label: str,
                        mpi: str, tasks: int, resume_deck: str | None, sample_every: int | None,
                        control: SegmentControl | None = None, progress: _Progress | None = None,
                        share: Share | None = None) -> tuple[_Segment | None, list[str], int]:
    """Run from the newest usable restart file (or from the start) until a segment ends; its step 0 or restart.

    With ``sample_every`` a restart file is used only when the partial dumps and
    torque table reach it (:func:`shearcell.engines.resume.usable`); the others are
    passed over with a line in the log. With ``control`` (an adaptive run) the
    segment ends at ``control.until(start)``, and a run resumed at a segment end
    first asks for the decision there: where it is to stop, nothing runs and the
    segment returned is None. With ``share``, the ranks are what it gives now
    (:mod:`shearcell.engines.cores`).
    """
    adapter = get(engine)
    attempts: list[tuple[int, Path] | None] = []
    if resume_deck:
        found, dropped = resume.candidates(run_dir, deck)
        attempts.extend(found)
        if dropped:
            with open(log_path, "a", encoding="utf-8", errors="replace") as log:
                log.writelines(f"shearcell: {line}\n" for line in dropped)
    else:
        resume.clear(run_dir)
    if sample_every and attempts:
        names = resume.written_by(run_dir, deck)
        kept: list[tuple[int, Path] | None] = []
        for step, restart_file in attempts:  # type: ignore[misc]
            why = resume.usable(run_dir, step, sample_every, names)
            if why is None:
                kept.append((step, restart_file))
                continue
            with open(log_path, "a", encoding="utf-8", errors="replace") as log:
                log.write(f"shearcell: cannot resume from {restart_file.name}: {why}; trying an older restart\n")
        attempts = kept
    attempts.append(None)  # finally: from the start
    for attempt in attempts:
        if attempt is None:
            start = 0
            resume.prepare_resume(run_dir, 0)
            if share is not None:
                mpi, tasks = share.launch(start)
            cmd = command(engine, deck, mpi=mpi, tasks=tasks, log=f"{adapter.log_name}.part0",
                          variables=_until(control, 0))
        else:
            start, restart_file = attempt
            if control is not None and control.decide(start).stop:
                # the run had reached its end here when it was stopped
                return None, [], start
            resume.prepare_resume(run_dir, start)
            if share is not None:
                mpi, tasks = share.launch(start)
            cmd = command(engine, resume_deck, mpi=mpi, tasks=tasks, log=f"{adapter.log_name}.part{start}",
                          variables={"restart_file": restart_file.name, **_until(control, start)})
        seg = _stream(cmd, run_dir, log_path, n_steps, label, adapter, progress)
        _check_ranks(engine, run_dir, seg, cmd, _ranks(mpi, tasks), start)
        if not _failed(seg) or adapter.numerical_reason(seg.errors):
            return seg, cmd, start
        if attempt is not None and not _set_up(seg, run_dir / f"{adapter.log_name}.part{start}", adapter):
            with open(log_path, "a", encoding="utf-8", errors="replace") as log:
                log.write(f"shearcell: cannot resume from {attempt[1].name}; trying an older restart\n")
            attempt[1].unlink()
            continue
        detail = "; ".join(seg.errors) if seg.errors else f"exit status {seg.rc}, no ERROR line (see {log_path})"
        raise EngineError(f"{engine} run in {run_dir} failed: {detail}")
    raise AssertionError("unreachable: the last attempt starts from step 0 and returns or raises")


def _until(control: SegmentControl | None, start: int) -> dict[str, str]:
    """The ``-var`` that ends an adaptive run's segment starting at ``start`` (none for a fixed run)."""
    return {} if control is None else {"n_until": str(int(control.until(start)))}


def _run_segments(engine: str, run_dir: Path, deck: str, log_path: str | Path, n_steps: int, label: str,
                  mpi: str, tasks: int, resume_deck: str, sample_every: int | None,
                  control: SegmentControl, share: Share | None = None) -> tuple[_Segment | None, list[str], int, int]:
    """An adaptive run: segment after segment, each resumed from the last one's restart file, until told to stop.

    Returns the last segment (None where a resumed run was to stop at once),
    its command, the step the run (re)started at in this process and the last step.
    """
    adapter = get(engine)
    # one series of progress lines over the budget, not one per segment
    progress = _Progress(timestep=rundir.derived_value(run_dir, "timestep", float), budget=True)
    seg, cmd, first = _attempt_until_done(engine, run_dir, deck, log_path, n_steps, label, mpi, tasks,
                                          resume_deck, sample_every, control, progress, share)
    start = first
    while seg is not None:
        end = control.until(start)
        if _failed(seg) and adapter.numerical_reason(seg.errors):
            return seg, cmd, first, end  # unstable: the runner marks it
        resume.join_tables(run_dir)
        if control.decide(end).stop or end >= n_steps:
            return seg, cmd, first, end
        # the parts end with this segment: cut its last frame (the next writes it again) and go on from there
        try:
            resume.continue_at(run_dir, end)
        except ValueError as exc:
            raise EngineError(f"{engine} run in {run_dir}: {exc}; the parts are kept for a resume") from None
        restart_file = run_dir / resume.restart_name(end)
        if not restart_file.exists():
            raise EngineError(f"{engine} run in {run_dir}: the segment that ended at step {end} wrote no "
                              f"{restart_file.name}; expected one at every segment end")
        if share is not None:
            mpi, tasks = share.launch(end)
        cmd = command(engine, resume_deck, mpi=mpi, tasks=tasks, log=f"{adapter.log_name}.part{end}",
                      variables={"restart_file": restart_file.name, **_until(control, end)})
        seg = _stream(cmd, run_dir, log_path, n_steps, label, adapter, progress)
        _check_ranks(engine, run_dir, seg, cmd, _ranks(mpi, tasks), end)
        if _failed(seg) and not adapter.numerical_reason(seg.errors):
            detail = "; ".join(seg.errors) if seg.errors else f"exit status {seg.rc}, no ERROR line (see {log_path})"
            raise EngineError(f"{engine} run in {run_dir} failed: {detail}")
        start = end
    # resumed at an end where the run was to stop: the parts hold what it had written up to there
    for name in layout.DUMPS:
        resume.truncate_dump(run_dir / (name + resume.PART), start + 1)
    resume.join_tables(run_dir)
    for name in resume.TABLES:
        resume.truncate_table(run_dir / (name + resume.PART), start, name)
    return None, cmd, first, start


def recorded_inputs(scene_path: str | Path) -> dict[str, str]:
    """The SHA-256 of the rendered deck, resume deck and data file, by file name, as ``scene.json`` records them.

    Raises
    ------
    EngineError
        If ``scene.json`` records none (rendered by shearcell before 0.4.2, or
        written by hand): one line asking to render the run again.
    """
    scene_path = Path(scene_path)
    try:
        record = rundir.read_json(scene_path)
    except RunDirError as exc:
        raise EngineError(f"{scene_path}: cannot read it ({_what(exc, scene_path)}); render the run again") from None
    rendered = record.get("rendered")
    if not isinstance(rendered, dict) or not all(isinstance(v, str) for v in rendered.values()) or \
            layout.DECK not in rendered:
        raise EngineError(f"{scene_path}: records no hash of its rendered deck (rendered by an older shearcell "
                          f"or by hand); delete {layout.DECK} and render the run again")
    return dict(rendered)


def check_scene_hash(scene_path: Path, asked: str) -> None:
    """Refuse a run folder whose scene.json records another simulation than the one asked for (the simulate
    step, under the run's lock, and the analysis both ask).

    Raises
    ------
    EngineError
        One line naming scene.json, both hashes and what to do.
    """
    try:
        got = rundir.read_json(Path(scene_path)).get("hash")
    except RunDirError as exc:
        raise EngineError(f"{scene_path}: cannot be read ({_what(exc, scene_path)}); expected the scene this run "
                          "rendered") from None
    if got != asked:
        raise EngineError(f"{scene_path}: records simulation {got!r}, this invocation asked for {asked!r}: "
                          "another invocation re-rendered the run; run snakemake again")


def check_inputs(run_dir: Path, rendered: dict[str, str], digests: dict[str, str]) -> None:
    """Refuse inputs that are not the ones rendered: each file of ``digests`` (name -> its SHA-256 now,
    None when missing) must have the SHA-256 ``rendered`` records.

    Raises
    ------
    EngineError
        One line naming the first file that is missing, unrecorded or edited.
    """
    for name, digest in digests.items():
        path = run_dir / name
        if digest is None:
            raise EngineError(f"{path}: missing; render the run again")
        if name not in rendered:
            raise EngineError(f"{path}: {layout.SCENE} records no hash of it; render the run again")
        if digest != rendered[name]:
            raise EngineError(f"{path}: edited after rendering (sha256 {digest[:12]}, {layout.SCENE} records "
                              f"{rendered[name][:12]}); change the config, not the rendered files: delete "
                              f"{name} and render the run again")


def _what(exc: RunDirError, path: Path) -> str:
    """What a record's error says is wrong, without the file name it starts with (the message names it once)."""
    return str(exc).removeprefix(f"{path}: ")


def _plan_from_scene(run_dir: Path) -> int | None:
    """The snapshot interval in steps from the run directory's ``scene.json`` (None without one)."""
    return rundir.derived_value(run_dir, "sample_every")


def _unstable_reason(adapter: Engine, seg: _Segment, run_dir: Path) -> str | None:
    """Why a finished run is numerically unstable (its error line, or a non-finite thermo line), or None."""
    reason = adapter.numerical_reason(seg.errors) if _failed(seg) else None
    ratio = rundir.derived_value(run_dir, "speed_ratio", float)
    if reason is not None and ratio is not None and reason.startswith(SERVO_LIMIT):
        reason = (f"{SERVO_LIMIT} (speed ratio Omega R_in / sqrt(P h / rho_2) = {ratio:.3g}; above about "
                  f"{GAS_SPEED_RATIO:g} the ring drives a granular gas, docs/rheology.md){reason[len(SERVO_LIMIT):]}")
    if reason is None:
        # the log segments, before resume.finish joins them into the engine's log
        text = resume.engine_log(run_dir)
        if text is not None:
            reason = alarms.thermo_reason(text)
    return reason


def run(engine: str, run_dir: str | Path, deck: str, log_path: str | Path, *, n_steps: int,
        n_atoms: int, label: str = "", mpi: str = "", tasks: int = 1,
        meta_path: str | Path | None = None, resume_deck: str | None = None,
        sample_every: int | None = None, rendered: dict[str, str] | None = None,
        wait: bool = False, control: SegmentControl | None = None,
        scene_hash: str | None = None, share: Share | None = None) -> dict[str, Any]:
    """Run a rendered deck in ``run_dir``; stream the engine's output to ``log_path``.

    Progress (percentage, simulated time, kinetic energy, time left) is written
    to stderr every 10 %. With ``resume_deck``, a run that was killed resumes
    from its newest restart file that its partial dumps and torque table reach
    (see :mod:`shearcell.engines.resume`); a restart file the engine cannot read is
    skipped for the one before it. On success the run's metadata (engine
    version, command, wall time, atom-steps/s, resumed segments, the SHA-256 of
    the deck and data file run, package version, git commit) is written to
    ``meta_path`` and returned.

    The whole run holds the run directory's lock (:mod:`shearcell.lock`): a
    second run of the same directory stops at once with one line naming the
    first (or, with ``wait``, waits for it).

    A run that stops on numerical trouble (lost atoms, non-finite output; see
    :mod:`shearcell.engines.alarms`) is not an error: its metadata says
    ``status: unstable`` with the engine's line as ``reason``.

    Parameters
    ----------
    sample_every : int, optional
        Steps between snapshots; by default from the run directory's
        ``scene.json``. With it, a restart is used only when the parts reach it,
        and a run that has ended must hold every planned frame and torque row.
        Without either (an ad-hoc deck) neither is checked.
    rendered : dict, optional
        The SHA-256 of the rendered files by name (``scene.json``'s
        ``rendered``, :func:`recorded_inputs`): the deck, the resume deck and
        the data file must match before the engine starts.
    scene_hash : str, optional
        The simulation hash the invocation asked for: checked against
        ``scene.json`` once the lock is held, so that a run re-rendered by
        another invocation (another config on the same results folder) between
        this one's render and its simulation is refused, not run.
    control : SegmentControl, optional
        An adaptive run (:class:`shearcell.accuracy.Controller`; needs
        ``resume_deck``): it goes in segments, each resumed from the restart
        file at the last one's end, until ``control`` says stop or ``n_steps``
        (the budget) is reached. run.json then records the steps simulated as
        ``n_steps``, and ``accuracy`` (the plan and every decision).
    share : Share, optional
        Idle cores as MPI ranks (:mod:`shearcell.engines.cores`; in place of
        ``mpi`` and ``tasks``): the ranks are chosen at each segment start, and
        run.json records them as ``ranks_by_segment``.

    Raises
    ------
    EngineError
        If the engine is missing, or exits non-zero or prints an ERROR line for
        any other reason (the message carries the engine's error line); if
        another process runs the same directory; if a rendered file was
        edited; if the ended run lacks planned frames or rows; if a run on
        ``tasks`` > 1 ranks ran on another count by its log (serial copies
        started by a launcher of another MPI; :func:`_check_ranks`).
    """
    run_dir = Path(run_dir)
    try:
        with lock.run_lock(run_dir, wait=wait):
            if scene_hash is not None:
                check_scene_hash(run_dir / layout.SCENE, scene_hash)
            try:
                return _run_locked(engine, run_dir, deck, log_path, n_steps=n_steps, n_atoms=n_atoms, label=label,
                                   mpi=mpi, tasks=tasks, meta_path=meta_path, resume_deck=resume_deck,
                                   sample_every=sample_every, rendered=rendered, control=control, share=share)
            finally:
                if share is not None:
                    share.end()
    except lock.RunLocked as exc:
        raise EngineError(str(exc)) from None


def _run_locked(engine: str, run_dir: Path, deck: str, log_path: str | Path, *, n_steps: int,
                n_atoms: int, label: str, mpi: str, tasks: int, meta_path: str | Path | None,
                resume_deck: str | None, sample_every: int | None,
                rendered: dict[str, str] | None, control: SegmentControl | None = None,
                share: Share | None = None) -> dict[str, Any]:
    inputs = (deck,) + ((resume_deck,) if resume_deck else ()) + ((layout.DATA,) if (run_dir / layout.DATA).exists()
                                                                 or rendered else ())
    # each input hashed once: checked against scene.json, and recorded in run.json
    digests = {name: atomic.sha256(run_dir / name) if (run_dir / name).exists() else None for name in inputs}
    if rendered is not None:
        # before anything is touched: an edited deck must not run, nor clear a resumable run's parts
        check_inputs(run_dir, rendered, digests)
    sample_every = sample_every or _plan_from_scene(run_dir)
    t0 = _time.time()
    if control is not None:
        if not resume_deck:
            raise ValueError("an adaptive run (control) needs a resume deck")
        seg, cmd, start, n_steps = _run_segments(engine, run_dir, deck, log_path, n_steps, label, mpi, tasks,
                                                 resume_deck, sample_every, control, share)
    else:
        seg, cmd, start = _attempt_until_done(engine, run_dir, deck, log_path, n_steps, label, mpi, tasks,
                                              resume_deck, sample_every, share=share)
    wall = _time.time() - t0
    if seg is not None:
        reason = _unstable_reason(get(engine), seg, run_dir)
    else:  # resumed where it was to stop: the log of the segments that ran
        reason = alarms.thermo_reason(resume.engine_log(run_dir) or "")
    if reason is None and control is not None:
        # the controller stopped on trouble in the snapshots: a result, as the engine's own alarms are
        reason = _stopped_unstable(control)
    if reason is None and sample_every:
        resume.join_tables(run_dir)
        if (lack := resume.missing(run_dir, n_steps, sample_every, resume.written_by(run_dir, deck))):
            # the parts and restart files stay: the next attempt resumes from what they hold
            raise EngineError(f"{engine} run in {run_dir} ended without its planned output: {lack}")
    restart_frames = resume.finish(run_dir, get(engine).log_name)
    written = resume.written_by(run_dir, deck)
    if layout.TORQUE in written and layout.CIRCLE not in written:
        # a stress run's output; where the engine does not sample the circles, the file says why
        atomic.write_text(run_dir / layout.CIRCLE, f"# {get(engine).no_circle_sums}\n")
    if layout.TORQUE in written and layout.PROFILES not in written:
        per_atom = layout.PROFILE_ATOMS in written
        atomic.write_text(run_dir / layout.PROFILES, f"# {PROFILES_PER_ATOM if per_atom else PROFILES_NOT_SAMPLED}\n")
    if layout.PROFILE_ATOMS not in written:
        # one an earlier run of this folder wrote (on the other engine) describes another simulation
        (run_dir / layout.PROFILE_ATOMS).unlink(missing_ok=True)
    if reason is not None:
        # numerical trouble is a result, not a failure: the run is marked and
        # left out of averages, and the rest of the study goes on
        for name in layout.DUMPS + resume.TABLES + (get(engine).log_name,):
            if name in layout.ENGINE_OUTPUTS.values() or name in written or name == get(engine).log_name:
                (run_dir / name).touch()
        sys.stderr.write(f"[{label}] unstable: {reason}\n")
    meta = {
        "engine": engine,
        "status": "unstable" if reason else "ok",
        "reason": reason,
        "engine_version": seg.version if seg is not None else _logged_version(get(engine), run_dir),
        "command": cmd,
        "ranks": max(n for _, n in share.segments) if share and share.segments else _ranks(mpi, tasks),
        "n_atoms": n_atoms,
        "n_steps": n_steps,
        "resumed_from_step": start,
        # frames the analysis leaves out: written as a resumed segment started (not reproduced)
        "restart_frames": restart_frames,
        "deck_sha256": digests.get(deck),
        "data_sha256": digests.get(layout.DATA),
        "resume_deck_sha256": digests.get(resume_deck) if start and resume_deck else None,
        "wall_time_s": wall,
        "atom_steps_per_s": n_atoms * (n_steps - start) / wall if wall > 0 else None,
        "shearcell_version": __version__,
        "git_commit": _git_commit(),
        "host": platform.node(),
        "python": platform.python_version(),
        "finished": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if share is not None:
        # the trajectory depends on the ranks: each segment's, as [first step, ranks]
        meta["ranks_by_segment"] = [list(s) for s in share.segments]
    if control is not None:
        meta["accuracy"] = control.record()
        if reason is not None:
            meta["accuracy"]["stopped_because"] = "unstable"
    if meta_path is not None:
        rundir.write_meta(meta_path, meta)
    return meta


def _stopped_unstable(control: SegmentControl) -> str | None:
    """The reason the controller's last decision gave for stopping on numerical trouble, else None."""
    segments = control.record().get("segments") or []
    last = segments[-1] if segments else {}
    return last.get("unstable") if last.get("stop") and last.get("because") == "unstable" else None


def _logged_version(adapter: Engine, run_dir: Path) -> str | None:
    """The engine version in the run's log (a run that only had to finish ran no engine in this process)."""
    log = run_dir / adapter.log_name
    text = log.read_text(encoding="utf-8", errors="replace") if log.exists() else ""
    for line in text.splitlines():
        if m := adapter.version_line.match(line):
            return m.group(1)
    return None
