"""A run killed with SIGKILL resumes from its latest restart file and ends as an uninterrupted one."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from shearcell import engines, layout, load_run
from shearcell.engines import resume
from shearcell.decks import write_run_inputs
from shearcell.engines.dumps import read_frames
from shearcell.analysis import analyse

from conftest import TINY, analysis_of, make_scene

def scene_for(engine="lammps"):
    """The resume scene; engine ``pressure`` (``liggghts-pressure``): on LAMMPS (LIGGGHTS) under pressure control."""
    pressure = engine in ("pressure", "liggghts-pressure")
    extra = dict(control="pressure", pressure=10.0, solid_fraction=0.7) if pressure else {}
    engine = {"pressure": "lammps", "liggghts-pressure": "liggghts"}.get(engine, engine)
    return make_scene(**{**TINY, "time": 0.2, "transient": 0.02, "sample_interval": 0.01, "engine": engine,
                         "inertia": "disc" if engine == "liggghts" else "sphere", **extra})


SCENE = scene_for()


def _inputs(run_dir, scene=SCENE):
    run_dir.mkdir(parents=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                               resume_path=run_dir / "resume.lmp")
    return dict(n_steps=scene.n_steps, n_atoms=packing.n, resume_deck="resume.lmp")


def _run(run_dir, kw, engine="lammps"):
    return engines.run(engine, run_dir, "deck.lmp", run_dir / "simulate.log",
                       meta_path=run_dir / "run.json", **kw)


NO_LIGGGHTS = pytest.mark.skipif(shutil.which("liggghts") is None and not os.environ.get("CI"),
                                 reason="LIGGGHTS not installed")
ENGINES = ["lammps", "pressure", pytest.param("liggghts", marks=NO_LIGGGHTS),
           pytest.param("liggghts-pressure", marks=NO_LIGGGHTS)]


@pytest.fixture(scope="module", params=ENGINES)
def killed_and_resumed(request, tmp_path_factory):
    scene = scene_for(request.param)
    engine = scene.engine
    base = tmp_path_factory.mktemp(f"resume_{engine}")
    whole, killed = base / "whole", base / "killed"
    kw = _inputs(whole, scene)
    _run(whole, kw, engine)
    kw = _inputs(killed, scene)
    code = ("import sys; from pathlib import Path; from shearcell import engines; "
            f"engines.run('{engine}', Path(sys.argv[1]), 'deck.lmp', Path(sys.argv[1]) / 'simulate.log', "
            f"n_steps={kw['n_steps']}, n_atoms={kw['n_atoms']}, resume_deck='resume.lmp')")
    proc = subprocess.Popen([sys.executable, "-c", code, str(killed)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(resume.restart_files(killed, parts=True)) < 3:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the job and the engine, as a scheduler would
    proc.wait()
    assert len(resume.restart_files(killed, parts=True)) >= 3, "the run ended before it could be killed"
    assert not (killed / "atoms.dump").exists() and (killed / "atoms.dump.part").exists()
    killed_at, newest = resume.restart_files(killed, parts=True)[0]
    assert newest.name == f"restart.{killed_at}.bin.part"  # the engine never ended: none is known whole
    # as a kill while the newest restart file was written leaves it: the file cut and nothing
    # written after its step, so that every run of this test takes the fall-back to the one before
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    for name in resume.written_by(killed, "deck.lmp"):
        part = killed / (name + resume.PART)
        if name in resume.TABLES:
            resume.truncate_table(part, killed_at, name)
        else:
            resume.truncate_dump(part, killed_at + 1)
    meta = _run(killed, kw, engine)
    log = (killed / "simulate.log").read_text()
    # the cut file is never given to the engine (LIGGGHTS 3.8 can hang on one, or run on from garbage)
    assert log.count(f"restart.{killed_at}.bin.part may be cut") == 1 and "cannot resume" not in log
    assert f"-var restart_file restart.{killed_at}.bin" not in log
    return whole, killed, killed_at, meta, scene


def test_resumed_run_continues_from_its_restart(killed_and_resumed):
    whole, killed, killed_at, meta, _ = killed_and_resumed
    assert 0 < meta["resumed_from_step"] < killed_at  # from the restart before the cut one
    steps = [s for s, _, _ in read_frames(killed / "atoms.dump")]
    assert steps == [s for s, _, _ in read_frames(whole / "atoms.dump")]  # no frame lost or repeated
    assert [s for s, _, _ in read_frames(killed / "contacts.dump")] == steps
    assert not resume.restart_files(killed, parts=True) and not (killed / "atoms.dump.part").exists()
    # the ring-torque table: one row per snapshot interval, none lost or repeated,
    # those before the restart as in the uninterrupted run
    t_whole, t_killed = (np.loadtxt(d / layout.TORQUE, ndmin=2) for d in (whole, killed))
    assert_array_equal(t_killed[:, 0], t_whole[:, 0])
    assert_array_equal(t_whole[:, 0], steps[1:])
    before = t_whole[:, 0] <= meta["resumed_from_step"]
    assert before.sum() >= 2 and np.array_equal(t_killed[before], t_whole[before])
    assert not list(killed.glob("ring_torque*.part"))
    log = killed / engines.get(meta["engine"]).log_name  # named for the engine: log.lammps, log.liggghts
    banners = [l for l in log.read_text().splitlines()
               if l.startswith(("LAMMPS (", "LIGGGHTS ("))]
    assert len(banners) >= 2  # one per segment


def test_the_restart_frame_is_left_out_of_the_analysis(killed_and_resumed):
    """The frame a resumed segment writes first is not reproduced (docs/engines.md): run.json names it,
    and the analysis reads every other frame."""
    whole, killed, _, meta, scene = killed_and_resumed
    start = meta["resumed_from_step"]
    assert meta["restart_frames"] == [start]
    assert json.loads((whole / "run.json").read_text())["restart_frames"] == []
    dt = scene.timestep
    steps = [round(f.time / dt) for f in load_run(killed, analysis_of(scene)).frames()]
    every = [round(f.time / dt) for f in load_run(whole, analysis_of(scene)).frames()]
    assert start in every and steps == [s for s in every if s != start]


def test_frames_before_the_restart_are_identical(killed_and_resumed):
    whole, killed, _, meta, _ = killed_and_resumed
    start = meta["resumed_from_step"]
    for (s1, _, a), (_, _, b) in zip(read_frames(whole / "atoms.dump"), read_frames(killed / "atoms.dump")):
        if s1 < start:
            assert np.array_equal(a, b)


def test_the_profiles_of_a_resumed_run_lose_no_interval(killed_and_resumed):
    """One profile block (or frame of particle means) per snapshot interval, none lost, none repeated, none
    empty; up to the restart the uninterrupted run's exactly. LIGGGHTS's resumed segment writes its first
    frame before it has averaged anything (fix ave/atom starts from zero): the run's own frame is kept."""
    whole, killed, _, meta, scene = killed_and_resumed
    start = meta["resumed_from_step"]
    runs = [load_run(d, analysis_of(scene)) for d in (whole, killed)]
    source = runs[0].profiles_source
    assert source == runs[1].profiles_source == (layout.PROFILE_ATOMS if scene.engine == "liggghts"
                                                 else layout.PROFILES)
    snapshots = [s for s, _, _ in read_frames(whole / "atoms.dump")]
    times = np.array(snapshots) * scene.timestep
    (t1, m1), (t2, m2) = (run.profiles(times) for run in runs)
    assert t1.steps.tolist() == t2.steps.tolist() == snapshots[1:]
    n = json.loads((whole / "run.json").read_text())["n_atoms"]
    assert (t2.count.sum(axis=1) > 0.9 * n).all()  # every interval holds its particles
    before = t1.steps <= start
    assert before.sum() >= 2 and np.array_equal(t1.values["mrr"][before], t2.values["mrr"][before])
    if source == layout.PROFILE_ATOMS:
        frames = {d: [(s, v) for s, _, v in read_frames(d / layout.PROFILE_ATOMS)] for d in (whole, killed)}
        assert [s for s, _ in frames[killed]] == [s for s, _ in frames[whole]] == snapshots
        assert all(np.array_equal(a, b) for (s, a), (_, b) in zip(frames[whole], frames[killed]) if s <= start)
        assert not list(killed.glob(layout.PROFILE_ATOMS + "*.part"))


def test_resumed_results_agree_with_the_uninterrupted_run(killed_and_resumed):
    whole, killed, _, _, scene = killed_and_resumed
    b1, _, _ = analyse(load_run(whole, analysis_of(scene)))
    b2, _, _ = analyse(load_run(killed, analysis_of(scene)))
    # (u_theta decorrelates too slowly for a 0.2 s run to have error bars)
    for col in ("sigma_T", "sigma_rr", "solid_fraction"):
        err = np.hypot(b1[f"{col}_err"], b2[f"{col}_err"])
        known = np.isfinite(err)  # bins where the run is long enough to have an error bar
        assert known.any(), col
        assert (np.abs(b1[col] - b2[col])[known] <= 3 * err[known]).all(), col


@pytest.mark.engine
def test_a_changed_deck_starts_over(tmp_path):
    kw = _inputs(tmp_path / "r")
    run_dir = tmp_path / "r"
    (run_dir / "restart.100.bin").write_text("stale")
    (run_dir / resume.DIGEST_FILE).write_text("another deck\n")
    meta = _run(run_dir, kw)
    assert meta["resumed_from_step"] == 0


@pytest.mark.engine
def test_unreadable_restart_falls_back(tmp_path):
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir)
    (run_dir / resume.DIGEST_FILE).write_text(resume.deck_digest(run_dir, "deck.lmp") + "\n")
    (run_dir / "restart.100.bin").write_text("not a restart file")
    meta = _run(run_dir, kw)
    assert meta["resumed_from_step"] == 0
    assert "cannot resume from restart.100.bin" in (run_dir / "simulate.log").read_text()


def test_torque_table_of_a_resumed_segment_is_joined_and_cut(tmp_path):
    """Rows up to the restart step stay; a resumed segment's rows are appended, its header dropped."""
    head = "# Time-averaged data for fix ring_torque\n# TimeStep c_ring_torque[1] c_ring_torque[2]\n"
    part = tmp_path / (layout.TORQUE + resume.PART)
    resumed = tmp_path / (layout.TORQUE + resume.RESUMED + resume.PART)
    part.write_text(head + "10 1 -1\n20 2 -2\n30 3 -3\n")
    resumed.write_text(head + "40 4 -4\n50 5 -5\n")
    resume.prepare_resume(tmp_path, 40)  # a second kill: resume again from step 40
    assert not resumed.exists()
    assert part.read_text() == head + "10 1 -1\n20 2 -2\n30 3 -3\n40 4 -4\n"
    resumed.write_text(head + "50 5 -5\n")
    resume.finish(tmp_path)
    assert (tmp_path / layout.TORQUE).read_text() == head + "".join(f"{k}0 {k} -{k}\n" for k in range(1, 6))
    assert not part.exists() and not resumed.exists()


def _means_frame(step: int, value: float) -> str:
    """A frame of a dump of interval means (two particles)."""
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n0 1\n0 1\n0 1\n"
            f"ITEM: ATOMS id f_p_ave[1]\n1 {value:g}\n2 {value:g}\n")


def test_the_means_dump_of_a_twice_killed_run_keeps_the_runs_own_frames(tmp_path):
    """LIGGGHTS's profile_atoms.dump: each resumed segment's first frame (nothing averaged: zeros) gives way
    to the run's own, a frame cut by a kill goes, and a second resume may start from a restart written
    in the first resumed segment (the parts then reach it)."""
    name = layout.PROFILE_ATOMS
    part, resumed = tmp_path / (name + resume.PART), tmp_path / (name + resume.RESUMED + resume.PART)
    cut = _means_frame(30, 3.0)[:-5]
    part.write_text("".join(_means_frame(s, s / 10) for s in (0, 10, 20)) + cut)  # killed in frame 30
    resume.prepare_resume(tmp_path, 20)
    assert part.read_text() == "".join(_means_frame(s, s / 10) for s in (0, 10, 20))
    # the resumed segment: its own frame 20 (zeros), 30, 40, killed in 50
    resumed.write_text(_means_frame(20, 0) + _means_frame(30, 3) + _means_frame(40, 4) + _means_frame(50, 5)[:-3])
    assert resume.table_rows(tmp_path, name) == [10, 20, 30, 40]
    assert resume.usable(tmp_path, 40, 10, (name,)) is None  # the newer restart, not the first resume's
    resume.prepare_resume(tmp_path, 40)
    assert not resumed.exists()
    assert part.read_text() == "".join(_means_frame(s, s / 10) for s in (0, 10, 20, 30, 40))
    resumed.write_text(_means_frame(40, 0) + _means_frame(50, 5))
    resume.continue_at(tmp_path, 50)  # a segment end: joined, nothing to cut
    assert part.read_text() == "".join(_means_frame(s, s / 10) for s in (0, 10, 20, 30, 40, 50))
    assert resume.missing(tmp_path, 50, 10, (name,)) is None
    assert "holds 5 complete frames, planned 6" in resume.missing(tmp_path, 60, 10, (name,))
    resume.finish(tmp_path)
    assert (tmp_path / name).read_text() == "".join(_means_frame(s, s / 10) for s in (0, 10, 20, 30, 40, 50))


@pytest.mark.engine
@pytest.mark.parametrize("engine", ["lammps", pytest.param("liggghts", marks=NO_LIGGGHTS)])
def test_a_resume_that_fails_after_it_read_its_restart_keeps_it(engine, tmp_path):
    """Only a resumed segment that fails before its time loop blames its restart file (removed, an older
    one tried); one that fails later is the run's failure, and the restart stays for the next attempt.
    LIGGGHTS 3.8 prints "Setting up run", not LAMMPS's "Setting up Verlet run": its failures once fell
    back from every restart in turn to step 0, and its ERROR line was lost with its buffered output."""
    scene = scene_for(engine)
    run_dir = tmp_path / "r"
    kw = _inputs(run_dir, scene)
    # the whole run by hand: every restart file, whole (the engine exited), and the parts
    subprocess.run(engines.command(engine, "deck.lmp", log="log.first"), cwd=run_dir, capture_output=True,
                   env=engines.engine_environment(), timeout=300)
    resume.seal_restarts(run_dir)
    restarts = resume.restart_files(run_dir)
    assert len(restarts) >= 3, sorted(p.name for p in run_dir.iterdir())
    restarts[0][1].unlink()  # the one at the last step: resume from the one before
    step = restarts[1][0]
    (run_dir / resume.DIGEST_FILE).write_text(resume.deck_digest(run_dir, "deck.lmp") + "\n")
    deck = run_dir / "resume.lmp"
    deck.write_text(deck.read_text() + "print ${no_such_variable}\n")  # fails once the run is done
    with pytest.raises(engines.EngineError) as caught:
        _run(run_dir, kw, engine)
    msg = str(caught.value)
    assert f"{engine} run in {run_dir} failed: " in msg and "\n" not in msg
    # LIGGGHTS 3.8 ends this one in an MPI abort: its ERROR line reaches the runner only line-buffered
    assert "Substitution for illegal variable" in msg
    log = (run_dir / "simulate.log").read_text()
    assert f"-var restart_file {resume.restart_name(step)}" in log and "cannot resume" not in log
    assert log.count("$ ") == 1  # no other attempt, from an older restart or from the start
    assert (run_dir / resume.restart_name(step)).exists()


def test_a_restart_part_is_used_only_when_the_engine_wrote_on_past_it(tmp_path):
    """Killed while a restart file was written, the engine leaves nothing after its step: that file may be
    cut and is removed unread; one the parts reach past (a later table row, any byte of a dump after its
    frame) gets its final name; a normal exit seals every part; a resume drops those after its step."""
    head = "# Time-averaged data for fix ring_torque\n# TimeStep c_ring_torque[1] c_ring_torque[2]\n"
    atoms, torque = tmp_path / (layout.ATOMS_DUMP + resume.PART), tmp_path / (layout.TORQUE + resume.PART)
    deck = tmp_path / "deck.lmp"
    deck.write_text(f"dump a all custom 10 {atoms.name}\nfix t all ave/time 1 10 10 c_t file {torque.name}\n")
    (tmp_path / resume.DIGEST_FILE).write_text(resume.deck_digest(tmp_path, "deck.lmp") + "\n")
    names = resume.written_by(tmp_path, "deck.lmp")
    assert names == (layout.ATOMS_DUMP, layout.TORQUE)
    atoms.write_text("".join(_means_frame(s, 0) for s in (0, 10, 20)))
    torque.write_text(head + "10 1 -1\n20 2 -2\n")
    for step in (10, 20):
        (tmp_path / (resume.restart_name(step) + resume.PART)).write_bytes(b"\0" * 64)
    # the parts end with step 20's frame and row: the restart of 20 may have been cut as it was written
    assert resume.written_after(tmp_path, 10, names) and not resume.written_after(tmp_path, 20, names)
    found, dropped = resume.candidates(tmp_path, "deck.lmp")
    assert found == [(10, tmp_path / "restart.10.bin")]
    assert dropped == ["restart.20.bin.part may be cut (the engine wrote nothing after it before it stopped): "
                       "removed, not read"]
    assert sorted(p.name for p in tmp_path.glob("restart.*")) == ["restart.10.bin", "restart.deck.sha256"]
    # two bytes of the next frame, or a later table row, show the engine went on past step 20
    for evidence in (lambda: atoms.write_text(atoms.read_text() + "IT"),
                     lambda: torque.write_text(torque.read_text() + "30 3 -3\n")):
        atoms.write_text("".join(_means_frame(s, 0) for s in (0, 10, 20)))
        torque.write_text(head + "10 1 -1\n20 2 -2\n")
        evidence()
        assert resume.written_after(tmp_path, 20, names)
    # a normal exit: every part is whole
    for step in (20, 30):
        (tmp_path / (resume.restart_name(step) + resume.PART)).write_bytes(b"\0")
    resume.seal_restarts(tmp_path)
    assert [s for s, _ in resume.restart_files(tmp_path)] == [30, 20, 10]
    assert resume.restart_files(tmp_path) == resume.restart_files(tmp_path, parts=True)
    # resuming from 10: the later ones are written again, any part goes
    (tmp_path / (resume.restart_name(40) + resume.PART)).write_bytes(b"\0")
    resume.prepare_resume(tmp_path, 10)
    assert resume.restart_files(tmp_path, parts=True) == [(10, tmp_path / "restart.10.bin")]
    resume.finish(tmp_path)
    assert not list(tmp_path.glob("restart.*"))


def test_the_servo_wall_resumes_where_it_was(killed_and_resumed):
    """Under pressure control the wall's radius and velocity come back from the restart file (no jump)."""
    whole, killed, _, meta, scene = killed_and_resumed
    if not scene.pressure_controlled:
        pytest.skip("volume control has no servo wall")
    t_whole, t_killed = (np.loadtxt(d / layout.TORQUE, ndmin=2) for d in (whole, killed))
    after = t_whole[:, 0] > meta["resumed_from_step"]
    first = int(np.argmax(after))
    # the wall's mean radius over the first interval after the restart: as if never stopped (the
    # restart frame's forces differ, so not to the last digit); a wall reset to its start would be further off
    assert abs(t_killed[first, 3] - t_whole[first, 3]) < 1e-3 * scene.diameter
    assert abs(t_whole[first, 3] - (scene.inner_radius + scene.gap)) > 3e-3 * scene.diameter
