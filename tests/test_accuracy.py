"""Accuracy on demand: the segment decisions on constructed series, and adaptive runs of the real engine."""

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml

from shearcell import accuracy, config as sc_config, engines, load_run, steady, stopping
from shearcell.engines import resume
from shearcell.analysis import RunAnalysis
from shearcell.decks import render_deck, write_run_inputs
from shearcell.config import ConfigError

from conftest import ROOT, TINY, make_scene


# ---------------------------------------------------------------- decisions on constructed series
def _ar1(n, tau, rng, mean=10.0, rel_sd=0.5):
    """AR(1) around ``mean`` with integrated autocorrelation time ``tau`` (samples) and the given relative sd."""
    phi = (2 * tau - 1) / (2 * tau + 1)
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0]
    for i in range(1, n):
        x[i] = phi * x[i - 1] + np.sqrt(1 - phi**2) * e[i]
    return mean * (1 + rel_sd * x)


def _series(n, rng, relax=0.0, T=1.0):
    t = np.arange(n) * 0.05
    shape = 1 + relax * np.exp(-t / T)
    # the angular momentum drawn last, so that the other observables keep the series of their seeds
    drawn = {k: _ar1(n, 0.8, rng) * shape for k in sorted(steady.OBSERVABLES, key=lambda k: k == "angular_momentum")}
    return t, {k: drawn[k] for k in steady.OBSERVABLES}


def test_a_steady_series_meets_its_targets_with_the_stopping_rules_numbers():
    rng = np.random.default_rng(3)
    t, series = _series(600, rng)
    ends = np.arange(20, 600, 20)
    ev = accuracy.evaluate(t, series, ends, {"sigma_T": 0.05, "torque_inner": 0.05})
    assert not ev["late"] and not ev["drifting"] and not ev["untested"]
    i0 = round(ev["start"] / 0.05)
    for name in ("sigma_T", "torque_inner"):
        got = ev["targets"][name]
        expected = steady.stopping_rule(series[name][i0:], ends - i0, 0.05)
        assert got["rel_error"] == pytest.approx(expected.rel_error, rel=1e-12)
        # relative sd 0.5 per sample over ~600 samples of tau 0.8: about 0.5 * sqrt(1.6 / 600) = 2.6 %
        assert 0.015 < got["rel_error"] < 0.04 and got["met"]
    d = accuracy.decide(12000, 30.0, ev, min_reached=True, budget_reached=False)
    assert d.stop and d.because == accuracy.TARGETS_MET
    assert "sigma_T 2." in d.detail or "sigma_T 3." in d.detail


def test_min_time_and_a_tight_target_keep_the_run_going_and_the_budget_stops_it():
    rng = np.random.default_rng(4)
    t, series = _series(600, rng)
    ends = np.arange(20, 600, 20)
    ev = accuracy.evaluate(t, series, ends, {"sigma_T": 0.05})
    d = accuracy.decide(100, 30.0, ev, min_reached=False, budget_reached=False)
    assert not d.stop and d.because == "min_time"
    tight = accuracy.evaluate(t, series, ends, {"sigma_T": 0.005})
    d = accuracy.decide(100, 30.0, tight, min_reached=True, budget_reached=False)
    assert not d.stop and d.because == "above target"
    d = accuracy.decide(100, 30.0, tight, min_reached=True, budget_reached=True)
    assert d.stop and d.because == accuracy.MAX_TIME


def test_a_relaxing_series_is_not_steady_where_its_targets_would_be_met():
    # all four observables relax by half their mean over T = 10 s within a 30 s record: the errors are
    # small, but the flow is not steady
    rng = np.random.default_rng(5)
    t, series = _series(600, rng, relax=3.0, T=10.0)
    ev = accuracy.evaluate(t, series, np.arange(20, 600, 20), {"sigma_T": 0.2})
    assert ev["late"] or ev["drifting"]
    d = accuracy.decide(100, 30.0, ev, min_reached=True, budget_reached=False)
    assert not d.stop and d.because in ("not yet steady", "drifting")


def test_trouble_in_the_snapshots_stops_the_run():
    rng = np.random.default_rng(6)
    t, series = _series(100, rng)
    ev = accuracy.evaluate(t, series, np.arange(20, 100, 20), {"sigma_T": 0.05})
    d = accuracy.decide(100, 5.0, ev, min_reached=True, budget_reached=False, unstable="an atom left the cell")
    assert d.stop and d.because == accuracy.UNSTABLE and d.record["unstable"] == "an atom left the cell"


def test_a_warmup_is_never_judged_and_late_counts_from_its_end():
    # 900 snapshots of a steady series whose first 600 (30 s) sit 20 % high: a warm-up of 30 s leaves
    # them out, the start lies after it, and a start just after the warm-up is not "late" although it
    # lies at 2/3 of the record
    rng = np.random.default_rng(8)
    t, series = _series(900, rng)
    for k in series:
        series[k][:600] *= 1.2
    ends = np.arange(20, 900, 20)
    ev = accuracy.evaluate(t, series, ends, {"sigma_T": 0.05}, warmup=30.0)
    assert ev["start"] >= 30.0 - 1e-9 and not ev["late"] and "warming_up" not in ev
    i0 = int(round(ev["start"] / 0.05))
    expected = steady.stopping_rule(series["sigma_T"][i0:], ends[ends > i0] - i0, 0.05)
    assert ev["targets"]["sigma_T"]["mean"] == pytest.approx(expected.mean, rel=1e-12)
    assert ev["targets"]["sigma_T"]["mean"] == pytest.approx(10.0, rel=0.05)  # the plateau's, not the warm-up's
    d = accuracy.decide(36000, 45.0, ev, min_reached=True, budget_reached=False)
    assert d.stop and d.because == accuracy.TARGETS_MET
    # without the warm-up the same record is judged from the start the five MSERs find, and late counts
    # from the first snapshot: the high part is the part the warm-up exists for
    assert steady.late_start(600, t) and not steady.late_start(600, t, warmup=30.0)


def test_a_run_still_warming_up_goes_on_until_the_budget():
    rng = np.random.default_rng(9)
    t, series = _series(400, rng)
    ev = accuracy.evaluate(t, series, np.arange(20, 400, 20), {"sigma_T": 0.05}, warmup=19.8)  # 4 snapshots left
    assert ev["warming_up"] == 19.8 and ev["targets"] == {}
    d = accuracy.decide(8000, 20.0, ev, min_reached=True, budget_reached=False)
    assert not d.stop and d.because == "warming up" and "warming up until 19.8 s" in d.detail
    d = accuracy.decide(8000, 20.0, ev, min_reached=True, budget_reached=True)
    assert d.stop and d.because == accuracy.MAX_TIME
    # the segment controller's entry point hands the scene's warm-up on
    scene = make_scene(**{**TINY, "time": 30.0, "sample_interval": 0.05, "target_sigma_T": 0.05,
                          "warmup": 19.8})
    steps = np.rint(t / scene.timestep).astype(int)
    d = stopping.at_segment_end(scene, int(steps[-1]) + 1, steps, series)
    assert d.because == "warming up"
    assert steady.warmup_skip(t, 0.0) == 1 and steady.warmup_skip(t, 19.8) == 396


# ---------------------------------------------------------------- the scene and the config
def test_a_fixed_time_run_keeps_its_parameters_and_hash():
    fixed = make_scene(**TINY)
    assert not fixed.adaptive
    params = fixed.simulation_parameters()
    assert not {"target_sigma_T", "target_torque", "min_time", "segment_time"} & set(params)
    # the default study's alpha = 0.77 run of 10 s, as rendered before the accuracy keys existed (main bbe2f8c)
    cfg = {"scene": {"diameter": 0.01, "density": 964, "youngs_modulus": 6.0e8, "poisson_ratio": 0.35,
                     "friction": 0.8, "wall_friction_inner": 1.0, "wall_friction_outer": 1.0, "damping": 0.12,
                     "inner_radius": 0.1, "gap": 0.15, "omega": 10, "packing": "triangular", "agitation": 0.1,
                     "seed": 1, "n_res": 12, "time": 10, "transient": 2, "sample_interval": 0.05, "n_bins": 13},
           "studies": {"solid_fraction": {"vary": {"solid_fraction": [0.77]}}}}
    assert sc_config.expand(cfg)["solid_fraction"][0].hash == "660f31a3b9cb"


def test_a_warmup_is_a_simulation_key_only_where_it_is_set():
    adaptive = dict(TINY, target_sigma_T=0.1)
    none, some = make_scene(**adaptive), make_scene(**adaptive, warmup=0.004)
    # an adaptive run of before the key keeps its hash; a warm-up changes the decisions, so the run
    assert "warmup" not in none.simulation_parameters() and some.simulation_parameters()["warmup"] == 0.004
    assert none.hash != some.hash


def test_the_budget_is_a_whole_number_of_segments_and_the_deck_runs_them():
    s = make_scene(**{**TINY, "time": 0.5, "sample_interval": 0.005, "target_sigma_T": 0.1, "segment_time": 0.05})
    assert s.adaptive and s.segment_every % s.sample_every == 0
    # segments of whole snapshot intervals (0.0506 s here): as many as fit in the budget
    assert s.n_steps % s.segment_every == 0 and s.n_steps // s.segment_every == 9
    assert s.n_steps * s.timestep <= s.time
    assert s.min_steps == s.n_steps  # min_time 2 s is beyond this budget: at most the budget
    deck = render_deck(s)
    assert "variable n_until   index ${n_steps}" in deck and "run             ${n_until} upto" in deck
    assert f"variable n_restart equal {s.segment_every}" in deck
    fixed = render_deck(make_scene(**TINY))
    assert "n_until" not in fixed


@pytest.mark.parametrize("over, key", [
    ({"target_sigma_T": 0.05, "min_time": 20, "time": 10}, "scene.min_time"),
    ({"target_sigma_T": 0.0}, "target_sigma_T"),
    ({"target_torque": 0.9}, "target_torque"),
    ({"segment_time": -1}, "segment_time"),
    ({"target_sigma_T": 0.05, "segment_time": 0.1}, "scene.segment_time"),   # 2 snapshot intervals
    ({"target_sigma_T": 0.05, "segment_time": 20, "time": 10}, "scene.segment_time"),
    ({"warmup": 5}, "scene.warmup"),                                 # without a target
    ({"target_sigma_T": 0.05, "warmup": 9.8, "time": 10}, "scene.warmup"),  # 4 snapshots left to judge
    ({"target_sigma_T": 0.05, "warmup": -1}, "warmup"),
])
def test_bad_accuracy_keys_are_refused_in_one_line(over, key):
    cfg = {"studies": {"s": {"scene": over, "vary": {"solid_fraction": [0.8]}}}}
    with pytest.raises(ConfigError) as err:
        sc_config.expand(cfg)
    msg = str(err.value)
    assert key in msg and "\n" not in msg


# ---------------------------------------------------------------- adaptive runs of the real engine
ADAPTIVE = {**TINY, "time": 0.5, "transient_method": "mser", "sample_interval": 0.002, "segment_time": 0.05,
            "target_sigma_T": 0.05, "target_torque": 0.05, "min_time": 0.1}


def _render(run_dir, scene):
    run_dir.mkdir(parents=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                               resume_path=run_dir / "resume.lmp")
    return packing.n


_RUN = ("import sys, json; from pathlib import Path; from shearcell import engines, accuracy; "
        "from shearcell.rundir import read_scene; d = Path(sys.argv[1]); "
        "rec = read_scene(d / 'scene.json'); "
        "engines.run(rec['parameters']['engine'], d, 'deck.lmp', d / 'simulate.log', "
        "n_steps=rec['derived']['n_steps'], "
        "n_atoms=rec['packing']['n_particles'], meta_path=d / 'run.json', resume_deck='resume.lmp', "
        "control=accuracy.Controller.for_run(rec, d, 'test'))")


def _run(run_dir):
    return subprocess.run([sys.executable, "-c", _RUN, str(run_dir)], capture_output=True, text=True, timeout=600)


ENGINES = ["lammps", pytest.param("liggghts", marks=pytest.mark.skipif(
    shutil.which("liggghts") is None and not os.environ.get("CI"), reason="LIGGGHTS not installed"))]


@pytest.fixture(scope="module", params=ENGINES)
def adaptive_runs(request, tmp_path_factory):
    engine = request.param
    base = tmp_path_factory.mktemp(f"adaptive_{engine}")
    scene = make_scene(**ADAPTIVE, engine=engine, inertia="disc" if engine == "liggghts" else "sphere")
    whole, killed = base / "whole", base / "killed"
    _render(whole, scene)
    out = _run(whole)
    assert out.returncode == 0, out.stderr[-2000:]
    _render(killed, scene)
    proc = subprocess.Popen([sys.executable, "-c", _RUN, str(killed)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and len(resume.restart_files(killed, parts=True)) < 4:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(resume.restart_files(killed, parts=True)) >= 4, "the run ended before it could be killed"
    assert not (killed / "run.json").exists()
    resumed = _run(killed)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    return scene, whole, killed, out.stderr, resumed.stderr


def test_an_adaptive_run_goes_in_segments_and_logs_each_decision(adaptive_runs):
    scene, whole, _, stderr, _ = adaptive_runs
    meta = json.loads((whole / "run.json").read_text())
    acc = meta["accuracy"]
    segments = acc["segments"]
    # 5 % on sigma_T cannot be met by this tiny cell within 0.5 s: it runs its whole budget
    assert acc["stopped_because"] == "max_time" and meta["n_steps"] == scene.n_steps
    assert [s["step"] for s in segments] == list(range(scene.segment_every, scene.n_steps + 1, scene.segment_every))
    assert all(not s["stop"] for s in segments[:-1]) and segments[-1]["stop"]
    assert meta["restart_frames"] == [s["step"] for s in segments[:-1]]
    assert stderr.count("[test] segment ") == len(segments)
    assert not resume.restart_files(whole, parts=True) and (whole / "atoms.dump").exists()


def test_the_analysis_leaves_out_the_segment_ends_and_reports_the_last_decisions_numbers(adaptive_runs):
    scene, whole, _, _, _ = adaptive_runs
    a = RunAnalysis(load_run(whole, scene.analysis_parameters())).run()
    steps = np.rint(a.timeseries["time"].to_numpy() / scene.timestep).astype(int)
    assert not np.any((steps > 0) & (steps % scene.segment_every == 0))
    n_frames = scene.n_steps // scene.sample_every + 1
    assert len(steps) == n_frames - scene.n_steps // scene.segment_every
    acc = a.summary.accuracy
    last = json.loads((whole / "run.json").read_text())["accuracy"]["segments"][-1]
    assert acc["stopped_because"] == "max_time" and acc["n_segments"] == scene.n_steps // scene.segment_every
    for name in ("sigma_T", "torque_inner"):
        assert acc["achieved"][name] == last["targets"][name]["rel_error"]
        # the final analysis, on its own, finds the numbers the controller decided with
        assert acc["achieved_analysis"][name] == pytest.approx(last["targets"][name]["rel_error"], rel=1e-9)
    assert a.summary.steady_state_start == pytest.approx(last["start"])
    assert acc["simulated_time"] == pytest.approx(scene.n_steps * scene.timestep)
    # σ_T's target judged the σ_T the run reports, the profiles' per interval, not the snapshots'
    assert a.summary.profiles_from == ("profile_atoms.dump" if scene.engine == "liggghts" else "profiles.dat")
    i0 = int(np.searchsorted(a.timeseries["time"].to_numpy(), last["start"] - 1e-12))
    reported = a.summary.sigma_T_mean
    snapshots = a.timeseries["sigma_T"].to_numpy()[i0:].mean()
    judged = last["targets"]["sigma_T"]["mean"]
    assert abs(judged - reported) < abs(snapshots - reported) and judged != pytest.approx(snapshots, rel=1e-6)


def test_the_analysis_of_a_run_with_a_warmup_averages_nothing_before_it(adaptive_runs, tmp_path):
    # the same snapshots read as a run whose scene had a warm-up of 0.2 s (of its 0.5 s): every window starts after it
    scene, whole, _, _, _ = adaptive_runs
    if scene.engine != "lammps":
        pytest.skip("the window is the analysis's, the same for both engines: one engine's run tests it")
    copy = tmp_path / "warm"
    shutil.copytree(whole, copy)
    rec = json.loads((copy / "scene.json").read_text(encoding="utf-8"))
    rec["parameters"]["warmup"] = 0.2
    rec["hash"] = dataclasses.replace(scene, warmup=0.2).hash
    (copy / "scene.json").write_text(json.dumps(rec), encoding="utf-8")
    a = RunAnalysis(load_run(copy, scene.analysis_parameters())).run()
    t = a.timeseries["time"].to_numpy()
    assert a.summary.steady_state_start >= 0.2 - 1e-9 and a.summary.steady["start"] >= 0.2 - 1e-9
    assert a.summary.n_steady == int(np.sum(t >= a.summary.steady_state_start - 1e-12))
    assert a.timeseries["steady"].to_numpy()[t < 0.2 - 1e-9].sum() == 0
    assert a.summary.accuracy["achieved_analysis"]["sigma_T"] is not None


def test_a_killed_adaptive_run_ends_with_the_same_segments_and_tables(adaptive_runs):
    scene, whole, killed, _, resumed_err = adaptive_runs
    mw, mk = (json.loads((d / "run.json").read_text()) for d in (whole, killed))
    assert mk["resumed_from_step"] > 0
    assert mk["accuracy"] == mw["accuracy"]
    assert mk["restart_frames"] == mw["restart_frames"] and mk["n_steps"] == mw["n_steps"]
    # the resumed process made the decisions before its restart again, from the parts
    assert resumed_err.count("[test] segment ") == len(mw["accuracy"]["segments"])
    tables = [RunAnalysis(load_run(d, scene.analysis_parameters())).run() for d in (whole, killed)]
    pd.testing.assert_frame_equal(tables[0].bins, tables[1].bins)
    pd.testing.assert_frame_equal(tables[0].timeseries, tables[1].timeseries)
    assert tables[0].summary.to_json()["accuracy"] == tables[1].summary.to_json()["accuracy"]


@pytest.mark.engine
def test_an_adaptive_study_through_the_workflow(tmp_path):
    cfg = tmp_path / "adaptive.yaml"
    cfg.write_text(yaml.safe_dump({
        "engine": "lammps", "results": "results",
        "scene": {**{k: v for k, v in TINY.items() if k != "transient_method"}, "time": 0.11,
                  "sample_interval": 0.002, "segment_time": 0.025, "target_sigma_T": 0.05, "min_time": 0.05},
        "studies": {"adaptive": {"vary": {"solid_fraction": [0.75]}}}}))
    out = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path),
                          "--configfile", str(cfg), "--cores", "2"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    study = tmp_path / "results" / "adaptive"
    row = pd.read_csv(study / "summary.csv").iloc[0]
    assert row["stopped_because"] == "max_time" and row["n_segments"] == 4
    summary = json.loads((study / "alpha0.75" / "summary.json").read_text())["accuracy"]
    assert row["simulated_time"] == pytest.approx(summary["simulated_time"])
    assert 0.1 <= row["simulated_time"] <= 0.11  # 4 segments of whole snapshot intervals within the budget
    achieved = summary["achieved"]["sigma_T"]
    assert (pd.isna(row["sigma_T_rel_err"]) if achieved is None else row["sigma_T_rel_err"] == pytest.approx(achieved))
    log = (study / "alpha0.75" / "logs" / "simulate.log").read_text()
    assert log.count("segment ") >= 4 and "stopped after 4 segments" in log
