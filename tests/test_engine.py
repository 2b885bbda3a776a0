"""Real LAMMPS runs on tiny decks: snapshots, the two stress routes, errors."""

import os
import re
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

from shearcell import contact, engines, load_run
from shearcell.decks import write_run_inputs
from shearcell.engines import resume
from shearcell.engines.dumps import DumpError, read_frames
from shearcell.analysis import SNAPSHOT_COLUMNS, snapshot_table
from shearcell.analysis import analyse

from conftest import TINY, TINY_ANALYSIS, make_scene, record_edits


def test_tiny_run_produces_snapshots(tiny_run):
    run = load_run(tiny_run, TINY_ANALYSIS)
    snaps = list(run.snapshots())
    assert len(snaps) == run.scene.n_steps // run.scene.sample_every + 1
    t, df = snaps[-1]
    assert_allclose(t, run.scene.n_steps * run.scene.timestep)
    assert list(df.columns[: len(SNAPSHOT_COLUMNS)]) == SNAPSHOT_COLUMNS
    assert len(df) == run.record["packing"]["n_particles"]
    # particles carry the sphere mass (thesis), not the disc mass
    assert_allclose(df["mass"], contact.sphere_mass(df["radius"], run.scene.density), rtol=1e-8)
    assert run.meta["engine_version"].startswith("22 Jul 2025")
    assert run.meta["atom_steps_per_s"] > 0


@pytest.fixture(scope="module")
def undamped_run(tmp_path_factory):
    """A tiny run with (almost) no damping, where dump-time contact forces are exact."""
    from conftest import TINY, make_scene, run_scene

    return run_scene(make_scene(**{**TINY, "damping": 0.001}), tmp_path_factory.mktemp("undamped") / "run")


def _route_gap(run_dir):
    run = load_run(run_dir)
    worst, checked = 0.0, 0
    for frame in run.frames():
        m1 = snapshot_table(frame, "contacts")[["mxx", "mxy", "myx", "myy"]].to_numpy()
        m2 = snapshot_table(frame, "engine")[["mxx", "mxy", "myx", "myy"]].to_numpy()
        if not len(frame.contacts):
            continue
        worst = max(worst, np.abs(m1 - m2).max() / np.abs(m1).max())
        checked += int((m1[:, 0] != 0).sum())
    assert checked > 100
    return worst


def test_two_moment_routes_agree_when_forces_do_not_depend_on_velocity(undamped_run):
    """Route 1 (dumped pair contacts) and route 2 (engine virial + torque + rings) are the same sum."""
    assert _route_gap(undamped_run) < 3e-3


def test_damping_makes_dump_time_contact_forces_lag(tiny_run):
    """pair/local re-evaluates damping with end-of-step velocities: a few % per particle."""
    gap = _route_gap(tiny_run)
    assert 1e-3 < gap < 0.1


def test_tiny_run_bins_are_finite(tiny_run):
    bins, ts, summary = analyse(load_run(tiny_run, TINY_ANALYSIS))
    assert np.isfinite(bins[["sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "solid_fraction"]]).all().all()
    assert (bins["sigma_T"] > 0).all()  # compression positive
    assert (ts["n_contacts"] > 0).any()
    # area-weighted bin solid fractions recover the global one
    assert_allclose(np.sum(bins["solid_fraction"] * bins["area"]) / bins["area"].sum(),
                    load_run(tiny_run, TINY_ANALYSIS).record["packing"]["solid_fraction"], rtol=0.01)


@pytest.mark.engine
def test_engine_error_line_is_reported(tmp_path):
    (tmp_path / "deck.lmp").write_text("units si\nfrobnicate now\n")
    with pytest.raises(engines.EngineError, match="ERROR: Unknown command"):
        engines.run("lammps", tmp_path, "deck.lmp", tmp_path / "log", n_steps=1, n_atoms=0)


def test_missing_engine_names_the_install_command(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda *a, **k: None)
    with pytest.raises(engines.EngineError, match=r"pip install 'lammps\[mpi\]'"):
        engines.executable("lammps")


def test_truncated_dump_gives_a_clear_error(tiny_run, tmp_path):
    for name in ("scene.json", "run.json", "contacts.dump"):
        shutil.copy(tiny_run / name, tmp_path / name)
    text = (tiny_run / "atoms.dump").read_text()
    (tmp_path / "atoms.dump").write_text(text[: len(text) - 500])
    with pytest.raises(DumpError, match="truncated or corrupt"):
        list(load_run(tmp_path).frames())
    (tmp_path / "atoms.dump").write_text("garbage\n")
    with pytest.raises(DumpError, match="not a LAMMPS dump"):
        list(load_run(tmp_path).frames())


def test_tiny_run_summary_reports_what_the_issue_asks(tiny_run):
    bins, ts, summary = analyse(load_run(tiny_run, TINY_ANALYSIS))
    scene = load_run(tiny_run, TINY_ANALYSIS).scene
    assert 0 <= summary["steady_state_start"] <= scene.time / 2 + scene.sample_interval
    assert summary["cut"] == pytest.approx(scene.transient)  # TINY uses the fixed cut
    tb = summary["torque_balance"]
    assert tb["balance"] in ("ok", "fails") and isinstance(tb["reasons"], list)
    assert tb["balance"] == "fails"  # 4 snapshots of a 0.01 s run cannot balance
    for col in ("sigma_T_err", "deviatoric_fraction_err", "u_theta_err", "solid_fraction_err",
                "sigma_k_T", "kinetic_fraction", "torque_profile", "shear_rate_local", "sigma_T_no_spikes"):
        assert col in bins.columns, col
    assert set(ts["steady"]) <= {0, 1} and ts["steady"].sum() == bins["n_snapshots"].iloc[0]
    assert (bins["sigma_k_T"] >= 0).all()


def test_two_mpi_ranks_give_the_same_bins(tiny_run, tmp_path):
    """The tiny run on 2 ranks (mpiexec from lammps[mpi]): same snapshots, same bins within error."""
    from conftest import TINY, make_scene
    from shearcell.decks import write_run_inputs

    scene = make_scene(**TINY)
    run_dir = tmp_path / "mpi"
    run_dir.mkdir()
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    meta = engines.run("lammps", run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                       n_atoms=packing.n, mpi="mpiexec", tasks=2, meta_path=run_dir / "run.json")
    assert meta["ranks"] == 2 and "mpiexec" in meta["command"][0]
    assert "2 by 1 by 1 MPI processor grid" in (run_dir / "log.lammps").read_text() or \
        "1 by 2 by 1 MPI processor grid" in (run_dir / "log.lammps").read_text()
    one, two = load_run(tiny_run, TINY_ANALYSIS), load_run(run_dir, TINY_ANALYSIS)
    f1, f2 = next(one.frames()), next(two.frames())
    assert_allclose(f1.atoms[["x", "y", "vx", "vy"]], f2.atoms[["x", "y", "vx", "vy"]])  # step 0: identical
    b1, _, _ = analyse(one)
    b2, _, _ = analyse(two)
    err = np.hypot(b1["sigma_T_err"], b2["sigma_T_err"]).fillna(0) + 1e-6 * b1["sigma_T"].abs().max()
    assert (np.abs(b1["sigma_T"] - b2["sigma_T"]) <= 3 * err).all()
    assert len(next(two.frames()).contacts) == len(next(one.frames()).contacts)


ENGINES = ["lammps", pytest.param("liggghts", marks=pytest.mark.skipif(
    shutil.which("liggghts") is None and not os.environ.get("CI"), reason="LIGGGHTS not installed"))]


def _tiny_inputs(engine: str, run_dir):
    """The tiny deck of ``engine`` rendered in ``run_dir``: (scene, packing)."""
    scene = make_scene(**TINY, engine=engine, inertia="disc" if engine == "liggghts" else "sphere")
    run_dir.mkdir()
    return scene, write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")


@pytest.mark.engine
@pytest.mark.skipif(shutil.which("liggghts") is None and not os.environ.get("CI"), reason="LIGGGHTS not installed")
def test_two_liggghts_ranks_give_the_serial_runs_dumps(tmp_path):
    """mpi=mpiexec on LIGGGHTS starts Debian's OpenMPI: 2 ranks, the serial run's snapshots and ring torques."""
    runs = {}
    for name, mpi, tasks in (("serial", "", 1), ("mpi", "mpiexec", 2)):
        scene, packing = _tiny_inputs("liggghts", tmp_path / name)
        runs[name] = engines.run("liggghts", tmp_path / name, "deck.lmp", tmp_path / name / "simulate.log",
                                 n_steps=scene.n_steps, n_atoms=packing.n, mpi=mpi, tasks=tasks,
                                 meta_path=tmp_path / name / "run.json")
    meta = runs["mpi"]
    assert meta["ranks"] == 2 and meta["command"][0].endswith("mpirun.openmpi")
    assert ("--allow-run-as-root" in meta["command"]) == (os.geteuid() == 0)
    assert re.search(r"^Loop time of \S+ on 2 procs", (tmp_path / "mpi" / "log.liggghts").read_text(), re.M)
    # the trajectory is the serial run's: atom dump (stress/atom included), torque table and the
    # per-particle profiles byte for byte
    for name in ("atoms.dump", "ring_torque.dat", "profile_atoms.dump"):
        assert (tmp_path / "mpi" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes(), name
    # the pair contacts: the same pairs and branch vectors; each rank lists its own pairs, in its own
    # order and orientation, and a pair across the ranks' boundary (x = 0) gets a dump-time force a few
    # per cent off (docs/engines.md#mpi-launchers), so the frames' contact stress sums agree to 1e-2
    one, two = load_run(tmp_path / "serial"), load_run(tmp_path / "mpi")
    frames, same = 0, []
    for f1, f2 in zip(one.frames(), two.frames(), strict=True):
        c1, c2 = _pairs(f1.contacts), _pairs(f2.contacts)
        assert_allclose(c1[["i", "j", "bx", "by"]].to_numpy(), c2[["i", "j", "bx", "by"]].to_numpy(), rtol=0, atol=0)
        sums = [np.array([(c.bx * c.fx).sum(), (c.by * c.fy).sum(), (c.bx * c.fy).sum()]) for c in (c1, c2)]
        assert_allclose(sums[1], sums[0], rtol=0, atol=1e-2 * np.abs(sums[0]).max())
        same += list((c1[["fx", "fy"]] - c2[["fx", "fy"]]).abs().max(axis=1) == 0)
        frames += 1
    assert frames == scene.n_steps // scene.sample_every + 1
    assert np.mean(same) > 0.9  # the boundary pairs are few (measured: 9 of 520)


@pytest.mark.engine
@pytest.mark.skipif(shutil.which("liggghts") is None and not os.environ.get("CI"), reason="LIGGGHTS not installed")
def test_two_liggghts_ranks_move_the_servo_wall_as_the_serial_run(tmp_path):
    """Under pressure control on 2 ranks the wall atom lives on one rank and the cylinder is made again on
    both: the serial run's wall radius, wall pressure and snapshots, byte for byte."""
    scene = make_scene(**{**TINY, "time": 0.02, "engine": "liggghts", "inertia": "disc", "solid_fraction": 0.7,
                          "control": "pressure", "pressure": 10.0})
    for name, mpi, tasks in (("serial", "", 1), ("mpi", "mpiexec", 2)):
        (tmp_path / name).mkdir()
        packing = write_run_inputs(scene, tmp_path / name / "deck.lmp", tmp_path / name / "atoms.data",
                                   tmp_path / name / "scene.json")
        meta = engines.run("liggghts", tmp_path / name, "deck.lmp", tmp_path / name / "simulate.log",
                           n_steps=scene.n_steps, n_atoms=packing.n, mpi=mpi, tasks=tasks,
                           meta_path=tmp_path / name / "run.json")
        assert meta["status"] == "ok" and meta["ranks"] == tasks
    torque = np.loadtxt(tmp_path / "mpi" / "ring_torque.dat", ndmin=2)
    assert torque.shape[1] == 5 and np.ptp(torque[:, 3]) > 0  # the wall moved
    for name in ("atoms.dump", "ring_torque.dat", "profile_atoms.dump"):
        assert (tmp_path / "mpi" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes(), name


def _pairs(contacts):
    """Pair contacts with i < j (the force and branch vector turned with a swap), sorted by (i, j)."""
    c = contacts.copy()
    swap = c["i"] > c["j"]
    c.loc[swap, ["i", "j"]] = c.loc[swap, ["j", "i"]].to_numpy()
    for k in ("fx", "fy", "bx", "by"):
        c.loc[swap, k] = -c.loc[swap, k]
    return c.sort_values(["i", "j"]).reset_index(drop=True)


def _serial_copies(tmp_path) -> str:
    """A launcher of no MPI at all: ``-n N cmd ...`` starts N serial copies of cmd, as a foreign MPI's does."""
    script = tmp_path / "copies"
    script.write_text('#!/bin/sh\nn=$2; shift 2\ni=0\nwhile [ $i -lt $n ]; do "$@" & i=$((i+1)); done\n'
                      'wait\n')
    script.chmod(0o755)
    return str(script)


@pytest.mark.engine
@pytest.mark.parametrize("engine", ENGINES)
def test_a_launcher_that_starts_serial_copies_is_refused(engine, tmp_path):
    """N serial copies (exit 0, the same files written N times) are a failed run, in one line.

    On LIGGGHTS the launcher is the venv's MPICH mpiexec, named by its path (a
    plain ``mpiexec`` would become Debian's OpenMPI); on LAMMPS, which the
    venv's MPICH does start, a script that starts the copies itself.
    """
    import sys
    from pathlib import Path

    mpi = str(Path(sys.executable).parent / "mpiexec") if engine == "liggghts" else _serial_copies(tmp_path)
    scene, packing = _tiny_inputs(engine, tmp_path / "run")
    run_dir = tmp_path / "run"
    with pytest.raises(engines.EngineError) as caught:
        engines.run(engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                    n_atoms=packing.n, mpi=mpi, tasks=2, meta_path=run_dir / "run.json")
    message = str(caught.value)
    assert "\n" not in message
    assert re.search(r"asked for 2 MPI ranks, but its log says 'Loop time of \S+ on 1 procs' \d+ times "
                     r"\(serial copies", message), message
    assert f"launcher: {mpi}" in message
    assert not (run_dir / "run.json").exists()
    assert not resume.restart_files(run_dir, parts=True)  # nothing the next attempt would resume from


@pytest.mark.engine
@pytest.mark.parametrize("engine", ENGINES)
def test_ring_torque_table_holds_the_dumped_contacts_torques(engine, tmp_path):
    """With one torque sample per snapshot, ring_torque.dat must equal the torque of the dumped ring contacts.

    This pins the deck's torque formula (LAMMPS: the contact point of the wall
    fix; LIGGGHTS: R x / (R +- r) on the ring, exact up to the overlap) to the
    one the reader applies to the dump.
    """
    from conftest import TINY, make_scene, run_scene

    kw = {**TINY, "time": 0.004, "transient": 0.0, "engine": engine,
          "inertia": "disc" if engine == "liggghts" else "sphere"}
    kw["sample_interval"] = make_scene(**kw).timestep
    scene = make_scene(**kw)
    assert scene.sample_every == scene.torque_every == 1
    run = load_run(run_scene(scene, tmp_path / "run"))
    table = engines.read_ring_torques(run.path / "ring_torque.dat", scene.timestep).set_index("step")
    assert (np.diff(table.index) == scene.sample_every).all()
    seen = 0
    for frame in run.frames():
        step = round(frame.time / scene.timestep)
        if step == 0:
            continue
        wl = frame.walls
        tz = (wl["cx"] * wl["fy"] - wl["cy"] * wl["fx"]).to_numpy()
        for code, col in ((0, "torque_inner"), (1, "torque_outer")):
            snap = tz[wl["wall"].to_numpy() == code].sum()
            # fix ave/time writes 6 significant digits; LIGGGHTS's contact point is off by the overlap
            assert table.loc[step, col] == pytest.approx(snap, rel=1e-3 if engine == "liggghts" else 1e-5,
                                                         abs=1e-9), (step, col)
            seen += snap != 0
    assert seen > 10  # enough snapshots with a ring contact
    # every third snapshot: the mean of the rows since the previous one
    times = np.array([f.time for f in run.frames()])[::3]
    coarse = run.ring_torques(times)
    assert np.isnan(coarse["torque_inner"].iloc[0])
    steps = np.rint(times / scene.timestep).astype(int)
    rows = table["torque_inner"]
    assert_allclose(coarse["torque_inner"].iloc[1:],
                    [rows[(rows.index > a) & (rows.index <= b)].mean() for a, b in zip(steps[:-1], steps[1:])],
                    rtol=1e-12)
    # the analysis reads them and says so
    _, ts, summary = analyse(run)
    assert summary["torque_balance"]["ring_torques_from"] == "ring_torque.dat"
    assert_allclose(ts["torque_inner"].iloc[1:],
                    [table.loc[round(t / scene.timestep), "torque_inner"] for t in ts["time"].iloc[1:]])


def test_torque_stride_divides_the_snapshot_interval():
    """About one sample per collision time, and the requested snapshot times kept where a divisor allows."""
    from conftest import make_scene

    # requested 0.05 s = 4497, 18736, 2248 and 1790 steps: no divisor of 4497 and 18736
    # between n_res / 2 and n_res, so they become multiples of n_res
    for kw, stride, every in (({"n_res": 12}, 12, 4500), ({"n_res": 50}, 50, 18750), ({"n_res": 6}, 4, 2248),
                              ({"n_res": 12, "youngs_modulus": 6e7}, 10, 1790)):
        scene = make_scene(sample_interval=0.05, **kw)
        assert (scene.torque_every, scene.sample_every) == (stride, every), kw
        assert abs(scene.sample_every - round(0.05 / scene.timestep)) <= scene.n_res / 2
    fine = make_scene(sample_interval=make_scene().timestep * 5)  # closer than a collision: each sampled
    assert (fine.torque_every, fine.sample_every) == (5, 5)


def test_runs_without_a_torque_table_fall_back_to_the_snapshots(tiny_run, tmp_path):
    """Runs of decks before shearcell 0.3.0 have no ring_torque.dat: the snapshots' ring contacts are used."""
    for name in ("scene.json", "run.json", "atoms.dump", "contacts.dump"):
        shutil.copy(tiny_run / name, tmp_path / name)
    run = load_run(tmp_path, TINY_ANALYSIS)
    assert run.ring_torques(np.array([0.0, 1.0])) is None
    _, ts, summary = analyse(run)
    assert summary["torque_balance"]["ring_torques_from"] == "snapshots"
    assert np.isfinite(ts["torque_inner"]).all()
    _, ts_new, new = analyse(load_run(tiny_run, TINY_ANALYSIS))
    assert new["torque_balance"]["ring_torques_from"] == "ring_torque.dat" and np.isnan(ts_new["torque_inner"].iloc[0])
    (tmp_path / "ring_torque.dat").write_text("# header\n10 1.0\n")
    with pytest.raises(DumpError, match="expected 3 to 5 columns"):
        run.ring_torques(np.array([0.0, 1.0]))


def _run_edited(scene, run_dir, edit):
    """Render ``scene``, apply ``edit`` to its deck text and run it with the real engine."""
    run_dir.mkdir(parents=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    deck = run_dir / "deck.lmp"
    deck.write_text(edit(deck.read_text()))
    record_edits(run_dir)
    return engines.run(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                       n_atoms=packing.n, meta_path=run_dir / "run.json")


def test_ring_bands_give_the_run_of_walls_that_see_every_atom(tiny_run, tmp_path):
    """Handing each ring only the atoms of its band changes nothing: same snapshots, ring forces and torques."""
    def everyone(deck):
        # the torque sums stay on the bands: there they tell the two rings' forces apart
        deck, n = re.subn(r"(?m)^(fix +wall_(?:in|out)) ring_(?:in|out) ", r"\1 all ", deck)
        assert n == 2
        return deck

    scene = make_scene(**TINY)
    assert scene.n_steps // engines.get("lammps").band_every(scene) >= 5  # several regroupings
    _run_edited(scene, tmp_path / "all", everyone)
    banded = list(load_run(tiny_run, TINY_ANALYSIS).frames())
    every = list(load_run(tmp_path / "all", TINY_ANALYSIS).frames())
    assert len(banded) == len(every) == scene.n_steps // scene.sample_every + 1
    touching = np.zeros(2, int)
    for a, b in zip(banded, every):
        assert_allclose(a.atoms[["x", "y", "vx", "vy", "omega"]].to_numpy(),
                        b.atoms[["x", "y", "vx", "vy", "omega"]].to_numpy(), rtol=1e-9, atol=1e-12)
        assert_allclose(a.walls[["id", "wall", "fx", "fy"]].to_numpy(), b.walls[["id", "wall", "fx", "fy"]].to_numpy(),
                        rtol=1e-7, atol=1e-12)
        touching += np.bincount(a.walls["wall"].astype(int), minlength=2)[:2]
    assert touching.min() > 0 and touching.sum() >= 10  # both rings touched: the comparison can fail
    torques = [engines.read_ring_torques(path / "ring_torque.dat", scene.timestep) for path in (tiny_run, tmp_path / "all")]
    assert (torques[0]["torque_inner"] != 0).any() and (torques[0]["torque_outer"] != 0).any()
    assert_allclose(torques[0].to_numpy(), torques[1].to_numpy(), rtol=1e-5, atol=1e-12)


def _frame_values(run_dir):
    """Per frame: positions, velocities, spins, the engine-route force moments and the ring forces."""
    out = []
    for frame in load_run(run_dir, TINY_ANALYSIS).frames():
        moments = snapshot_table(frame, "engine")[["mxx", "mxy", "myx", "myy"]].to_numpy()
        out.append((frame.atoms[["x", "y", "vx", "vy", "omega"]].to_numpy(), moments,
                    frame.walls[["id", "wall", "fx", "fy"]].to_numpy()))
    return out


def test_segment_ends_are_steps_of_the_unsegmented_run(tiny_run, tmp_path):
    """Every snapshot ends a ``run ... pre no every n_band`` segment, and the segment ends evaluate nothing.

    The same scene run in one piece (both ring walls over every atom, no
    regrouping, no band alarm) gives the same snapshots: positions,
    velocities, force moments and ring forces. So the snapshot steps are
    ordinary steps of the trajectory (issue 32, item 5). With ``pre yes``
    each segment starts with a set-up force evaluation (full-step velocities,
    contact histories not updated) and the trajectory departs at the first
    step after the first segment end: the comparison can fail.
    """
    def one_piece(deck):
        deck, n = re.subn(r"(?m)^(fix +wall_(?:in|out)) ring_(?:in|out) ", r"\1 all ", deck)
        assert n == 2
        deck, n = re.subn(r"(?m)^fix +bands .*\n", "", deck)
        assert n == 1
        deck, n = re.subn(r"(?m)^(run +\$\{n_steps\}) pre no post no every .*$", r"\1", deck)
        assert n == 1
        return deck

    scene = make_scene(**TINY)
    assert scene.n_steps // engines.get("lammps").band_every(scene) >= 5  # several segment ends
    assert engines.get("lammps").band_every(scene) == scene.sample_every  # each snapshot ends a segment
    _run_edited(scene, tmp_path / "whole", one_piece)
    _run_edited(scene, tmp_path / "pre", lambda deck: deck.replace(" pre no post no every ", " pre yes post no every "))
    segmented, whole, pre = (_frame_values(d) for d in (tiny_run, tmp_path / "whole", tmp_path / "pre"))
    assert len(segmented) == len(whole) == len(pre) == scene.n_steps // scene.sample_every + 1

    def same(a, b):
        return all(x.shape == y.shape and np.allclose(x, y, rtol=1e-9, atol=1e-9 * np.abs(x).max(initial=0.0))
                   for x, y in zip(a, b))

    for k, (a, b) in enumerate(zip(segmented, whole)):
        assert same(a, b), f"frame {k} (step {k * scene.sample_every}) differs from the unsegmented run's"
    assert any(len(a[2]) for a in segmented[1:])  # ring contacts in the frames compared
    assert same(segmented[1], pre[1]) and not all(same(a, b) for a, b in zip(segmented[2:], pre[2:]))


@pytest.mark.engine
def test_dumped_ring_forces_are_the_ring_walls_own(tmp_path):
    """The deck's ring force (total minus the force stored before the rings) equals the walls' contact arrays."""
    def with_contact_arrays(deck):
        deck, n = re.subn(r"(?m)^(fix +wall_(?:in|out) .* region (?:inner|outer))$", r"\1 contacts", deck)
        assert n == 2
        deck, n = re.subn(r"v_fx_ring v_fy_ring ",
                          "v_fx_ring v_fy_ring f_wall_in[2] f_wall_in[3] f_wall_out[2] f_wall_out[3] ", deck)
        assert n == 1
        return deck

    scene = make_scene(**TINY)
    assert _run_edited(scene, tmp_path / "run", with_contact_arrays)["status"] == "ok"
    touching = np.zeros(2, int)
    for _, columns, values in read_frames(tmp_path / "run" / "atoms.dump"):
        col = {c: values[:, columns.index(c)] for c in columns}
        for axis, k in (("x", 2), ("y", 3)):
            assert_allclose(col[f"v_f{axis}_ring"], col[f"f_wall_in[{k}]"] + col[f"f_wall_out[{k}]"],
                            rtol=1e-9, atol=1e-12)
        touching += [(col["f_wall_in[2]"] != 0).sum(), (col["f_wall_out[2]"] != 0).sum()]
    assert touching.min() > 0  # both rings touched: the comparison can fail


@pytest.mark.engine
def test_an_atom_straying_into_a_ring_band_stops_the_run_as_unstable(tmp_path):
    """The band alarm (fix halt) is plumbed through: an alarm radius beyond the band fires at once."""
    scene = make_scene(**TINY)
    wide = scene.inner_radius + 2.0 * engines.get("lammps").band_width(scene)

    def alarm_beyond_band(deck):
        deck, n = re.subn(r"(?m)^(variable R_al_in +equal) \S+", rf"\g<1> {wide}", deck)
        assert n == 1
        return deck

    meta = _run_edited(scene, tmp_path / "run", alarm_beyond_band)
    assert meta["status"] == "unstable"
    assert "ring band" in meta["reason"] and f"step {engines.get('lammps').band_every(scene)} " in meta["reason"]


def test_a_dump_with_both_ring_force_forms_counts_each_ring_contact_once(tmp_path):
    """Stored ring force and the old contact arrays in one dump (a hand-edited deck): read once."""
    cols = ("id type x y v_fx_ring v_fy_ring " + " ".join(f"f_wall_in[{k}]" for k in range(1, 7)) + " "
            + " ".join(f"f_wall_out[{k}]" for k in range(1, 7)))
    # atom 1 touches the inner ring (R = 0.1) at (0.1, 0), atom 2 the outer one (0.25) at (0, 0.25)
    rows = ["1 1 0.102 0 1.5 -0.5 1 1.5 -0.5 0 0.1 0 0 0 0 0 0 0",
            "2 1 0 0.247 0.25 -2 0 0 0 0 0 0 1 0.25 -2 0 0 0.25"]
    (tmp_path / "atoms.dump").write_text("ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\n"
                                         "ITEM: BOX BOUNDS pp pp pp\n-1 1\n-1 1\n-1 1\n"
                                         f"ITEM: ATOMS {cols}\n" + "\n".join(rows) + "\n")
    (frame,) = list(engines.get("lammps").read_frames(tmp_path, 1e-5, (0.1, 0.25)))
    walls = frame.walls.sort_values("id")
    assert list(walls["id"]) == [1, 2] and list(walls["wall"]) == [0, 1]
    assert_allclose(walls[["fx", "fy", "cx", "cy"]].to_numpy(), [[1.5, -0.5, 0.1, 0.0], [0.25, -2.0, 0.0, 0.25]])
    assert_allclose(frame.time, 1e-3)
