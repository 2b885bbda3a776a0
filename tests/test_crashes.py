"""Crashes, resumes and concurrency: nothing lost, nothing spliced (issue 18).

Real LAMMPS runs of a tiny cell (0.3 s, 30 snapshots, a restart file every 3):
killed at several points, their partial dumps and torque table cut or damaged
before the resume, two processes on one run directory, rendered files edited.
Each case ends in its expected one-line error or in a run whose snapshot steps
and torque rows are the plan's and whose frames before the resume step are
those of the uninterrupted run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from shearcell import engines, lock
from shearcell.engines import resume
from shearcell.engines.readers import complete_blocks
from shearcell.decks import write_run_inputs
from shearcell.engines import EngineError
from shearcell.engines.dumps import complete_frames, read_frames
from shearcell.atomic import sha256
from shearcell.engines.runner import recorded_inputs

from conftest import TINY, make_scene

SCENE = make_scene(**{**TINY, "time": 0.3, "transient": 0.02, "sample_interval": 0.01})
K = SCENE.sample_every
PLAN = list(range(0, SCENE.n_steps + 1, K))
#: What a child process runs: the simulate step (resume deck, plan from scene.json), errors as one line.
CHILD = """
import sys
from pathlib import Path
from shearcell import engines
d = Path(sys.argv[1])
try:
    engines.run('lammps', d, 'deck.lmp', d / 'simulate.log', n_steps=int(sys.argv[2]), n_atoms=int(sys.argv[3]),
                resume_deck='resume.lmp', meta_path=d / 'run.json', wait=sys.argv[4] == 'wait')
except engines.EngineError as exc:
    sys.stderr.write(f'shearcell simulate: {exc}\\n')
    sys.exit(1)
"""


def _inputs(run_dir: Path, scene=SCENE) -> dict:
    run_dir.mkdir(parents=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                               resume_path=run_dir / "resume.lmp")
    return dict(n_steps=scene.n_steps, n_atoms=packing.n, resume_deck="resume.lmp")


def _run(run_dir: Path, kw: dict, **more) -> dict:
    return engines.run("lammps", run_dir, "deck.lmp", run_dir / "simulate.log", meta_path=run_dir / "run.json",
                       **kw, **more)


def _spawn(run_dir: Path, kw: dict, mode: str = "stop") -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", CHILD, str(run_dir), str(kw["n_steps"]), str(kw["n_atoms"]), mode],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait_for(what: Callable[[], bool], proc: subprocess.Popen | None = None, limit: float = 60) -> None:
    deadline = time.time() + limit
    while not what():
        assert time.time() < deadline, "timed out"
        assert proc is None or proc.poll() is None, "the run ended before it could be killed"
        time.sleep(0.002)


def _kill(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)  # the job and the engine, as a scheduler would
    proc.wait()


def _n_restarts(run_dir: Path) -> int:
    return len(resume.restart_files(run_dir, parts=True))  # every one the engine has begun


def _steps(path: Path) -> list[int]:
    return [s for s, _, _ in read_frames(path)]


def _torques(run_dir: Path) -> np.ndarray:
    return np.loadtxt(run_dir / "ring_torque.dat", ndmin=2)


def _assert_finished_as_planned(run_dir: Path, whole: Path, meta: dict) -> None:
    """The run holds the plan's frames and rows, and those before its resume step are the uninterrupted run's."""
    start = meta["resumed_from_step"]
    assert meta["status"] == "ok"
    for name in ("atoms.dump", "contacts.dump"):
        assert _steps(run_dir / name) == PLAN, name
        for (s, _, a), (_, _, b) in zip(read_frames(whole / name), read_frames(run_dir / name)):
            if s < start:
                assert np.array_equal(a, b), (name, s)
    t, t0 = _torques(run_dir), _torques(whole)
    assert list(t[:, 0]) == PLAN[1:]
    before = t0[:, 0] <= start
    assert np.array_equal(t[before], t0[before])
    c, c0 = (complete_blocks((d / "circle_torque.dat").read_text())[1] for d in (run_dir, whole))
    assert [s for s, _ in c] == PLAN[1:]
    assert [b for s, b in c if s <= start] == [b for s, b in c0 if s <= start]
    # nothing half-written or stale is left
    left = sorted(p.name for p in run_dir.iterdir())
    assert not [n for n in left if n.endswith(".part") or n.startswith(("restart.", "log.lammps.part", "."))], left
    assert resume.DIGEST_FILE not in left


@pytest.fixture(scope="module")
def whole(tmp_path_factory) -> Path:
    """The uninterrupted run."""
    run_dir = tmp_path_factory.mktemp("whole") / "r"
    meta = _run(run_dir, _inputs(run_dir))
    assert meta["status"] == "ok" and meta["resumed_from_step"] == 0
    return run_dir


# ---- kills at several points ---------------------------------------------------------

KILLS = {
    # the dumps have frames, no restart file yet: the resume starts over
    "before the first restart": lambda d: _n_restarts(d) == 0 and len(complete_frames(d / "atoms.dump.part")) >= 2,
    "after one restart": lambda d: _n_restarts(d) >= 1,
    "in the middle": lambda d: _n_restarts(d) >= 5,
    # the tenth restart file is written at the last step
    "during the last segment": lambda d: _n_restarts(d) >= 9,
}


@pytest.mark.parametrize("when", KILLS)
def test_a_killed_run_resumes_to_the_planned_output(when, whole, tmp_path):
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir)
    proc = _spawn(run_dir, kw)
    _wait_for(lambda: KILLS[when](run_dir), proc)
    _kill(proc)
    assert not (run_dir / "run.json").exists() and not (run_dir / "atoms.dump").exists()
    restarts = [s for s, _ in resume.restart_files(run_dir, parts=True)]  # newest first
    meta = _run(run_dir, kw)
    if when == "before the first restart":
        assert restarts == [] and meta["resumed_from_step"] == 0
    else:
        # the newest restart file, or the one before if the kill cut it
        assert meta["resumed_from_step"] in (restarts + [0])[:2]
    _assert_finished_as_planned(run_dir, whole, meta)


# ---- partial files cut or damaged before the resume ----------------------------------

def _killed(tmp_path_factory) -> tuple[Path, dict, list[int]]:
    run_dir = tmp_path_factory.mktemp("killed") / "r"
    kw = _inputs(run_dir)
    proc = _spawn(run_dir, kw)
    _wait_for(lambda: _n_restarts(run_dir) >= 6, proc)
    _kill(proc)
    # the newest restart file may be cut by the kill: drop it, so that the
    # restarts left are all whole and each case's expected step is exact
    resume.restart_files(run_dir, parts=True)[0][1].unlink()
    return run_dir, kw, sorted(s for s, _ in resume.restart_files(run_dir, parts=True))


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    return _killed(tmp_path_factory)


def _frame_span(path: Path, step: int) -> tuple[int, int]:
    """Start and end offset of the frame at ``step`` in a dump."""
    start = 0
    for s, end in complete_frames(path):
        if s == step:
            return start, end
        start = end
    raise AssertionError(f"no frame at {step}")


def _cut_before_frame(name: str, step: Callable[[list[int]], int]) -> Callable[[Path, list[int]], None]:
    """Cut a dump by whole frames: keep those before ``step``."""
    def cut(d: Path, r: list[int]) -> None:
        p = d / f"{name}.part"
        p.write_text(p.read_text()[: _frame_span(p, step(r))[0]])
    return cut


def _cut_in_frame(name: str, step: Callable[[list[int]], int], where: float = 0.5) -> Callable[[Path, list[int]], None]:
    """Cut a dump mid-frame (mid-line) inside the frame at ``step``: a kill while the frame was written."""
    def cut(d: Path, r: list[int]) -> None:
        p = d / f"{name}.part"
        a, b = _frame_span(p, step(r))
        p.write_text(p.read_text()[: a + int((b - a) * where) + 3])
    return cut


def _edit_frame(name: str, step: Callable[[list[int]], int], edit: Callable[[str], str]) -> Callable:
    def cut(d: Path, r: list[int]) -> None:
        p = d / f"{name}.part"
        text = p.read_text()
        a, b = _frame_span(p, step(r))
        p.write_text(text[:a] + edit(text[a:b]) + text[b:])
    return cut


def _torque_rows(keep: Callable[[int, list[int]], bool], half_row_at: Callable[[list[int]], int] | None = None):
    def cut(d: Path, r: list[int]) -> None:
        p = d / "ring_torque.dat.part"
        lines = p.read_text().splitlines(keepends=True)
        out = []
        for line in lines:
            if line.startswith("#") or keep(int(line.split()[0]), r):
                out.append(line)
            elif half_row_at is not None and int(line.split()[0]) == half_row_at(r):
                out.append(line[: len(line) // 2])
                break
            else:
                break
        p.write_text("".join(out))
    return cut


def _circle_blocks(keep: Callable[[int, list[int]], bool], half_block_at: Callable[[list[int]], int] | None = None):
    def cut(d: Path, r: list[int]) -> None:
        p = d / "circle_torque.dat.part"
        head, blocks = complete_blocks(p.read_text())
        out = [head]
        for step, block in blocks:
            if keep(step, r):
                out.append(block)
            else:
                if half_block_at is not None and step == half_block_at(r):
                    out.append(block[: len(block) // 2])
                break
        p.write_text("".join(out))
    return cut


def _append(name: str, data: bytes) -> Callable[[Path, list[int]], None]:
    def cut(d: Path, r: list[int]) -> None:
        with open(d / name, "ab") as f:
            f.write(data)
    return cut


def _drop_last_value(frame: str) -> str:
    """A frame whose first row lacks its last value."""
    lines = frame.split("\n")
    lines[9] = lines[9].rstrip().rsplit(" ", 1)[0]
    return "\n".join(lines)


newest, second, third, oldest = (lambda r: r[-1]), (lambda r: r[-2]), (lambda r: r[-3]), (lambda r: r[0])
# (what was done to the killed run's parts, the restart step the resume must take)
DAMAGE = {
    "nothing": (lambda d, r: None, newest),
    "atoms cut by whole frames, the last before the newest restart gone":
        (_cut_before_frame("atoms.dump", lambda r: r[-1] - K), second),
    "atoms cut by whole frames right after the newest restart's": (_cut_before_frame("atoms.dump", newest), newest),
    "atoms cut mid-frame in the last frame the newest restart needs":
        (_cut_in_frame("atoms.dump", lambda r: r[-1] - K), second),
    "atoms cut mid-frame after the newest restart": (_cut_in_frame("atoms.dump", lambda r: r[-1]), newest),
    "atoms cut a few bytes into a frame header": (_cut_in_frame("atoms.dump", lambda r: r[-2] - K, 0.0), third),
    "contacts cut mid-frame before the second-newest restart":
        (_cut_in_frame("contacts.dump", lambda r: r[-2] - K), third),
    "contacts cut mid-frame after the newest restart": (_cut_in_frame("contacts.dump", newest, 0.9), newest),
    "atoms frame at the first snapshot interval lost":
        (_edit_frame("atoms.dump", lambda r: K, lambda t: ""), lambda r: 0),
    "atoms frame at step 0 missing a value": (_edit_frame("atoms.dump", lambda r: 0, _drop_last_value), lambda r: 0),
    # the oldest restart (3 snapshots in) needs only the frames before the repeated one
    "atoms frame at 2 intervals repeated": (_edit_frame("atoms.dump", lambda r: 2 * K, lambda t: t + t), oldest),
    "atoms frame at 3 intervals repeated": (_edit_frame("atoms.dump", lambda r: 3 * K, lambda t: t + t), oldest),
    "atoms dump deleted": (lambda d, r: (d / "atoms.dump.part").unlink(), lambda r: 0),
    "a cut step number appended to atoms (once spliced in)":
        (_append("atoms.dump.part", b"ITEM: TIMESTEP\n1"), newest),
    "binary garbage appended to contacts": (_append("contacts.dump.part", bytes(range(256)) * 8), newest),
    "torque rows from the newest restart's on lost": (_torque_rows(lambda s, r: s < r[-1]), second),
    "torque row of the newest restart half-written": (_torque_rows(lambda s, r: s < r[-1], newest), second),
    "torque rows after the newest restart lost": (_torque_rows(lambda s, r: s <= r[-1]), newest),
    "torque table deleted": (lambda d, r: (d / "ring_torque.dat.part").unlink(), lambda r: 0),
    "circle blocks from the newest restart's on lost": (_circle_blocks(lambda s, r: s < r[-1]), second),
    "circle block of the newest restart half-written": (_circle_blocks(lambda s, r: s < r[-1], newest), second),
    "circle blocks after the newest restart lost": (_circle_blocks(lambda s, r: s <= r[-1]), newest),
    "circle table deleted": (lambda d, r: (d / "circle_torque.dat.part").unlink(), lambda r: 0),
}


@pytest.mark.parametrize("case", DAMAGE)
def test_a_damaged_partial_run_resumes_only_from_what_it_holds(case, killed, whole, tmp_path):
    source, kw, restarts = killed
    assert len(restarts) >= 4
    run_dir = tmp_path / "r"
    shutil.copytree(source, run_dir)
    damage, expected = DAMAGE[case]
    damage(run_dir, restarts)
    meta = _run(run_dir, kw)
    assert meta["resumed_from_step"] == expected(restarts)
    _assert_finished_as_planned(run_dir, whole, meta)
    log = (run_dir / "simulate.log").read_text()
    skipped = [s for s in restarts if s > expected(restarts)]
    for s in skipped:
        assert f"cannot resume from restart.{s}.bin: " in log
    assert log.count("cannot resume") == len(skipped)


# ---- the plan checked when a run ends ----------------------------------------------

EDITS = {
    # deck edits that make the engine end well with too few frames or rows (the plan comes from scene.json)
    "atoms dump every other snapshot": ("dump            atoms all custom ${n_sample}",
                                        "dump            atoms all custom $(2*v_n_sample)", "atoms.dump.part"),
    "contacts dump every other snapshot": ("dump            contacts all local ${n_sample}",
                                           "dump            contacts all local $(2*v_n_sample)", "contacts.dump.part"),
    "torque table every other snapshot": ("${n_tq_rep} ${n_sample}", "${n_tq_rep} $(2*v_n_sample)",
                                          "ring_torque.dat.part"),
    "circle table every other snapshot": ("${n_sample} v_tz_axis", "$(2*v_n_sample) v_tz_axis",
                                          "circle_torque.dat.part"),
    "run stops short": ("run             ${n_steps}", "run             $(v_n_steps-v_n_sample)", "atoms.dump.part"),
}


@pytest.mark.engine
@pytest.mark.parametrize("case", EDITS)
def test_a_run_without_its_planned_frames_is_not_called_finished(case, tmp_path):
    scene = make_scene(**TINY)
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir, scene)
    old, new, name = EDITS[case]
    deck = run_dir / "deck.lmp"
    assert old in deck.read_text()
    deck.write_text(deck.read_text().replace(old, new))
    with pytest.raises(EngineError) as err:
        _run(run_dir, kw)
    msg = str(err.value)
    assert "\n" not in msg and f"{name} holds " in msg and "planned " in msg
    assert not (run_dir / "run.json").exists() and not (run_dir / "atoms.dump").exists()


# ---- edited rendered files -------------------------------------------------------------

def _edit_text(name: str, edit: Callable[[str], str]) -> Callable[[Path], None]:
    def do(d: Path) -> None:
        (d / name).write_text(edit((d / name).read_text()))
    return do


def _scene_record(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def do(d: Path) -> None:
        record = json.loads((d / "scene.json").read_text())
        edit(record)
        (d / "scene.json").write_text(json.dumps(record))
    return do


EDITED = {
    "deck: a comment added": (_edit_text("deck.lmp", lambda t: t + "# tuned by hand\n"), "deck.lmp: edited"),
    "deck: friction changed": (_edit_text("deck.lmp", lambda t: t.replace("variable mu        equal",
                                                                          "variable mu        equal 0.9 #")),
                               "deck.lmp: edited"),
    "resume deck edited": (_edit_text("resume.lmp", lambda t: t.replace("read_restart", "read_restart  ")),
                           "resume.lmp: edited"),
    "data file: a diameter edited": (_edit_text("atoms.data", lambda t: t.replace("\n1 1 ", "\n1 1 0", 1)),
                                      "atoms.data: edited"),
    "data file deleted": (lambda d: (d / "atoms.data").unlink(), "atoms.data: missing"),
    "scene.json without the hashes (an older render)": (_scene_record(lambda r: r.pop("rendered")),
                                                        "scene.json: records no hash of its rendered deck"),
    "scene.json: the deck's hash of another deck": (_scene_record(lambda r: r["rendered"].update({"deck.lmp": "0" * 64})),
                                                    "deck.lmp: edited"),
    "scene.json: garbage": (lambda d: (d / "scene.json").write_text("{"), "scene.json: cannot read it"),
}


@pytest.mark.parametrize("case", EDITED)
def test_an_edited_rendered_file_is_refused_before_the_engine_starts(case, tmp_path):
    scene = make_scene(**TINY)
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir, scene)
    # a killed run's parts: the refusal must leave them for a resume once the edit is undone
    (run_dir / "atoms.dump.part").write_text("partial\n")
    (run_dir / "restart.100.bin").write_text("restart\n")
    edit, message = EDITED[case]
    edit(run_dir)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    with pytest.raises(EngineError) as err:
        _run(run_dir, kw, rendered=recorded_inputs(run_dir / "scene.json"))
    msg = str(err.value)
    assert "\n" not in msg and message in msg and str(run_dir) in msg
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before  # nothing touched, no engine log


@pytest.mark.engine
def test_run_json_records_the_hashes_of_what_ran(tmp_path):
    scene = make_scene(**TINY)
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir, scene)
    rendered = recorded_inputs(run_dir / "scene.json")
    meta = _run(run_dir, kw, rendered=rendered)
    run_json = json.loads((run_dir / "run.json").read_text())
    assert run_json["deck_sha256"] == sha256(run_dir / "deck.lmp") == rendered["deck.lmp"] == meta["deck_sha256"]
    assert run_json["data_sha256"] == sha256(run_dir / "atoms.data") == rendered["atoms.data"]
    assert run_json["resume_deck_sha256"] is None  # not resumed


# ---- two processes on one run directory ---------------------------------------------

def test_a_second_run_of_a_busy_directory_stops_and_the_first_is_unharmed(whole, tmp_path):
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir)
    first = _spawn(run_dir, kw)
    # the second starts once the first has restart files it could "resume" from
    _wait_for(lambda: _n_restarts(run_dir) >= 2, first)
    second = _spawn(run_dir, kw)
    _, err = second.communicate(timeout=30)
    assert first.poll() is None, "the first run ended before the second was refused"
    assert second.returncode == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    assert f"{run_dir} is being simulated by pid {first.pid} on " in lines[0]
    _, err = first.communicate(timeout=60)
    assert first.returncode == 0, err
    meta = json.loads((run_dir / "run.json").read_text())
    assert meta["resumed_from_step"] == 0
    _assert_finished_as_planned(run_dir, whole, meta)
    for name in ("atoms.dump", "contacts.dump", "ring_torque.dat"):
        assert (run_dir / name).read_bytes() == (whole / name).read_bytes(), name  # as if alone


def test_a_waiting_second_run_starts_when_the_first_has_ended(whole, tmp_path):
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir)
    first = _spawn(run_dir, kw)
    _wait_for(lambda: _n_restarts(run_dir) >= 1, first)
    second = _spawn(run_dir, kw, mode="wait")
    _, err1 = first.communicate(timeout=60)
    _, err2 = second.communicate(timeout=60)
    assert first.returncode == 0 and second.returncode == 0, (err1, err2)
    assert "is being simulated by pid" in err2 and "waiting for it" in err2
    meta = json.loads((run_dir / "run.json").read_text())
    assert meta["resumed_from_step"] == 0  # a finished run leaves nothing to resume: the second ran it again
    _assert_finished_as_planned(run_dir, whole, meta)
    for name in ("atoms.dump", "contacts.dump", "ring_torque.dat"):
        assert (run_dir / name).read_bytes() == (whole / name).read_bytes(), name


def test_the_lock_is_exclusive_and_dies_with_its_holder(tmp_path):
    with lock.run_lock(tmp_path) as path:
        assert path.exists() and f"pid {os.getpid()} " in path.read_text()
        with pytest.raises(lock.RunLocked, match=rf"^{re.escape(str(tmp_path))} is being simulated by pid {os.getpid()} on "):
            with lock.run_lock(tmp_path):
                pass
    assert not path.exists()  # released: nothing left in the run directory
    # a holder killed with SIGKILL leaves its lock file, but no lock
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from shearcell import lock\n"
                               "with lock.run_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
                               str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(lock.RunLocked, match=f"pid {holder.pid} "):
        with lock.run_lock(tmp_path):
            pass
    holder.kill()
    holder.wait()
    assert path.exists()
    with lock.run_lock(tmp_path):
        pass
    assert not path.exists()


def test_a_run_being_simulated_is_not_re_rendered(tmp_path):
    """Rendering takes the run directory's lock too: another invocation cannot rewrite the inputs of a
    running simulation; the refusal is one line naming the run directory, and nothing is written."""
    run_dir = tmp_path / "r"
    _inputs(run_dir)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    with lock.run_lock(run_dir):  # as the runner holds it while the engine runs
        with pytest.raises(lock.RunLocked, match=rf"^{re.escape(str(run_dir))} is being simulated by pid "
                                                 rf"{os.getpid()} on ") as err:
            write_run_inputs(SCENE, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                             resume_path=run_dir / "resume.lmp")
        assert "\n" not in str(err.value)
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before
