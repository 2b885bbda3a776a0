"""Numerical trouble is detected and flagged; a sound run is left alone."""

import pandas as pd
import pytest

from shearcell import engines, load_run, stability
from shearcell.engines import alarms
from shearcell.decks import write_run_inputs
from shearcell.engines import Frame
from shearcell.analysis import BIN_COLUMNS, analyse

from conftest import TINY, TINY_ANALYSIS, analysis_of, make_scene


@pytest.mark.engine
def test_time_step_far_above_the_bound_is_flagged_unstable(tmp_path):
    scene = make_scene(**{**TINY, "n_res": 0.3})
    packing = write_run_inputs(scene, tmp_path / "deck.lmp", tmp_path / "atoms.data", tmp_path / "scene.json")
    meta = engines.run("lammps", tmp_path, "deck.lmp", tmp_path / "simulate.log", n_steps=scene.n_steps,
                       n_atoms=packing.n, meta_path=tmp_path / "run.json")
    assert meta["status"] == "unstable"
    assert "Lost atoms" in meta["reason"]
    bins, ts, summary = analyse(load_run(tmp_path, analysis_of(scene)))
    assert summary["status"] == "unstable" and "Lost atoms" in summary["reason"]
    assert bins["sigma_T"].isna().all() and (bins["n_snapshots"] == 0).all()  # not averaged
    assert list(bins.columns) == list(BIN_COLUMNS)


def test_stable_run_is_left_alone(tiny_run):
    run = load_run(tiny_run, TINY_ANALYSIS)
    assert run.meta["status"] == "ok" and run.meta["reason"] is None
    monitor = stability.Monitor(run.scene)
    for frame in run.frames():
        monitor.update(frame)
    assert monitor.reasons() == []
    assert 0 < monitor.worst_overlap < stability.MAX_OVERLAP
    bins, _, summary = analyse(run)
    assert summary["status"] == "ok"
    assert list(bins.columns) == list(BIN_COLUMNS)


def _frame(v=0.1, overlap=1e-5, n=2):
    r = 0.005
    atoms = pd.DataFrame({"id": [1, 2], "radius": r, "mass": 1e-3, "x": [0.1, 0.1 + 2 * r - overlap],
                          "y": 0.0, "vx": [v, -v], "vy": 0.0, "omega": 0.0})
    contacts = pd.DataFrame({"i": [1], "j": [2], "fx": [-1.0], "fy": [0.0], "bx": [-(2 * r - overlap)], "by": [0.0]})
    walls = pd.DataFrame({k: pd.Series(dtype=float) for k in ("id", "wall", "fx", "fy", "cx", "cy")})
    return Frame(0.0, atoms.iloc[:n], contacts, walls)


@pytest.mark.parametrize("frame,n_res,text", [
    (_frame(overlap=0.002), 12, "maximum overlap"),
    (_frame(v=300.0), 4, "time step"),   # t_c(300 m/s) / 3 = 1.4e-5 s < dt = 3.3e-5 s
    (_frame(v=float("nan")), 12, "non-finite"),
])
def test_constructed_trouble_is_named(frame, n_res, text):
    monitor = stability.Monitor(make_scene(n_res=n_res, omega=10))
    monitor.update(frame)
    assert any(text in r for r in monitor.reasons()), monitor.reasons()


def test_kinetic_energy_blow_up_and_lost_atoms():
    monitor = stability.Monitor(make_scene())
    monitor.update(_frame(v=0.1))
    monitor.update(_frame(v=0.1, n=1))
    assert any("atoms lost" in r for r in monitor.reasons())
    hot = stability.Monitor(make_scene(youngs_modulus=6e12))  # stiff: dt bound stays fine at 20 m/s
    hot.update(_frame(v=20.0))
    assert any("kinetic energy blow-up" in r for r in hot.reasons())


def test_engine_and_thermo_reasons():
    assert alarms.engine_reason(["ERROR: Lost atoms: original 288 current 23 (src/thermo.cpp:494)"])
    assert alarms.engine_reason(["ERROR: Unknown command: frobnicate"]) is None
    assert alarms.thermo_reason("100 0.001 nan 5\n") is not None
    assert alarms.thermo_reason("100 0.001 0.5 5\n") is None
