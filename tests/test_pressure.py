"""Pressure control: the servo wall holds the outer ring's time-mean radial stress, on real runs of both engines."""

import json
import math

import numpy as np
import pytest

from shearcell import accuracy, columns, engines, layout, load_run
from shearcell import config as sc_config
from shearcell.analysis import analyse
from shearcell.config import ConfigError
from shearcell.decks import render_deck, write_run_inputs
from shearcell.engines.dumps import read_frames
from shearcell.rundir import read_scene

from conftest import make_scene, run_scene

#: A small loose polydisperse cell (about 265 grains) that the servo compresses; 2 s, the second half averaged.
CELL = dict(inner_radius=0.05, gap=0.06, solid_fraction=0.70, time=2.0, sample_interval=0.01, n_bins=6,
            packing="random", size_distribution="uniform", size_spread=0.2, transient=1.0,
            transient_method="fixed", control="pressure")
#: The standard pressure of these tests [Pa] (I about 0.1-1 at the ring at omega 10 on this cell).
STANDARD = 10.0
#: A snapshot interval [s] whose 900 steps give LIGGGHTS an interval for its cylinder's moves at 10 x STANDARD
#: (25 steps; the 979 steps of 0.01 s have none there: Liggghts.servo_every).
HIGH_PRESSURE_INTERVAL = 0.0092


def pressure_scene(**over):
    return make_scene(**{**CELL, "pressure": STANDARD, **over})


def study_config(engine: str, scene: dict) -> dict:
    """A config of one study of ``scene`` (scene keys, ``engine`` left out) on ``engine``."""
    return {"engine": engine, "results": "results", "scene": {k: v for k, v in scene.items() if k != "engine"},
            "studies": {"p": {"description": "pressure control", "vary": {"omega": [1.0]}}}}


@pytest.mark.parametrize("over, key", [
    (dict(pressure=None), "scene.pressure"),
    (dict(control="volume", pressure=10.0), "scene.pressure"),
    (dict(mode="monolayer"), "scene.control"),
    (dict(pressure=float("nan")), "pressure"),
    (dict(pressure=0.0), "pressure"),
    (dict(control="servo"), "control"),
    (dict(pressure=1e7, youngs_modulus=6e5), "scene.pressure"),
])
def test_bad_pressure_settings_are_refused_in_one_line(over, key):
    scene = {**CELL, "pressure": STANDARD, "target_sigma_T": None, "target_torque": None, **over}
    with pytest.raises(ConfigError) as err:
        sc_config.expand(study_config(over.get("engine", "lammps"), scene))
    message = str(err.value)
    assert key in message and "\n" not in message


def test_volume_control_keeps_its_parameters_and_deck():
    volume = make_scene(**{**CELL, "control": "volume"})
    assert "control" not in volume.parameters() and "pressure" not in volume.parameters()
    assert volume.hash == make_scene(**{k: v for k, v in CELL.items() if k != "control"}).hash
    deck = render_deck(volume)
    assert "servo" not in deck and "v_R_wall" not in deck and "create_atoms" not in deck


def test_servo_wall_follows_the_stated_rule():
    s = pressure_scene()
    d = s.mean_diameter
    grain = s.density * np.pi / 6 * s.diameter_moment(3)
    assert s.wall_mass == pytest.approx(2 * np.pi * (s.inner_radius + s.gap) / d * grain)
    t_p = d * np.sqrt(s.grain_areal_density / (s.pressure * s.cell_thickness))
    assert s.pressure_time == pytest.approx(t_p)
    assert s.wall_drag == pytest.approx(s.wall_mass / t_p)
    assert s.max_outer_radius == pytest.approx(s.inner_radius + 2 * s.gap)
    assert s.speed_ratio == pytest.approx(s.omega * s.inner_radius / np.sqrt(s.pressure * s.cell_thickness
                                                                           / s.grain_areal_density))
    assert s.to_json(engines.derived(s))["derived"]["speed_ratio"] == s.speed_ratio
    deck = render_deck(s)
    assert "fix             servo wall addforce v_F_wall 0.0 0.0" in deck
    assert "neigh_modify    delay 0 exclude type 1 2" in deck


def test_liggghts_moves_its_cylinder_to_the_wall_often_enough():
    """LIGGGHTS's outer cylinder is made again at the wall's radius every n_servo steps: a divisor of the
    snapshot interval, at least 50 times per pressure time, prime to the torque samples' steps (which also
    sample the push), the profile samples' phases at most half a collision time apart; the largest such."""
    liggghts = engines.get("liggghts")
    for over in (dict(pressure=STANDARD), dict(pressure=10 * STANDARD, sample_interval=HIGH_PRESSURE_INTERVAL)):
        s = pressure_scene(engine="liggghts", **over)
        k = liggghts.servo_every(s)

        def fits(d):
            return (s.sample_every % d == 0 and 5 <= d and d * s.timestep <= s.pressure_time / 50
                    and math.gcd(d, s.torque_every) == 1 and math.gcd(d, s.profile_every) <= s.torque_every // 2)

        assert fits(k) and not any(fits(d) for d in range(k + 1, s.sample_every + 1)), (over, k)
        deck = render_deck(s)
        assert f"variable n_servo   equal {k}" in deck and "every ${n_servo}" in deck
        assert "neigh_modify    delay 0 exclude type 1 3" in deck
        assert "zcylinder ${R_ring} 0 0 store_force yes" in deck
    assert "n_servo" not in render_deck(make_scene(**{**CELL, "control": "volume", "engine": "liggghts"}))
    # where the snapshot interval has no such divisor, start-up says so in one line
    scene = {**CELL, "pressure": 10 * STANDARD, "target_sigma_T": None, "target_torque": None, "inertia": "disc"}
    with pytest.raises(ConfigError, match=r"scene.pressure = 100 with engine liggghts: the snapshot interval "
                                          r"of \d+ steps has no divisor from 5 to \d+ .*sample_interval") as err:
        sc_config.expand(study_config("liggghts", scene))
    assert "\n" not in str(err.value)


@pytest.fixture(scope="module")
def standard_runs(tmp_path_factory):
    """The standard pressure-controlled run per engine, made when a test first asks for it."""
    made = {}

    def run(engine):
        if engine not in made:
            scene = pressure_scene(engine=engine)
            run_dir = run_scene(scene, tmp_path_factory.mktemp(f"pressure_{engine}") / "run")
            made[engine] = scene, run_dir, analyse(load_run(run_dir, scene.analysis_parameters()))
        return made[engine]

    return run


@pytest.fixture(scope="module", params=["lammps", "liggghts"])
def standard_run(request, standard_runs):
    return standard_runs(request.param)


def test_the_servo_holds_the_time_mean_pressure(standard_run):
    """The wall's force balance: its time-mean pressure is the target plus the drag on its net motion."""
    scene, run_dir, (bins, ts, summary) = standard_run
    assert summary["status"] == "ok"
    pc = summary["pressure_control"]
    assert tuple(pc) == columns.names(columns.PRESSURE_CONTROL)
    assert pc["target"] == STANDARD and pc["held"]
    window = ts[ts["time"] > scene.transient].dropna(subset=["wall_pressure"])
    t, radius = window["time"].to_numpy(), window["outer_radius"].to_numpy()
    drag = scene.wall_drag * (radius[-1] - radius[0]) / (t[-1] - t[0])
    expected = STANDARD + drag / (2 * np.pi * radius.mean() * scene.cell_thickness)
    assert abs(pc["mean"] - expected) <= 3 * pc["mean_err"] and pc["mean_err"] < 0.08 * STANDARD
    # the wall moved, and now moves by a fraction of a diameter
    assert pc["radius_max"] - pc["radius_min"] > 0.1 * scene.diameter
    assert pc["radius_std"] < 0.2 * scene.diameter
    # the bins span the wall's late mean radius
    assert bins["r_hi"].iloc[-1] == pytest.approx(pc["binned_radius"])
    assert tuple(ts.columns) == columns.timeseries_names(True)
    assert tuple(summary) == columns.summary_names(True)


def test_the_engines_agree_under_pressure_control(standard_runs):
    """The same scene under the same servo on both engines: wall pressure, packing and stresses within errors
    (the engines differ in tangential damping and in the rings' curvature, docs/engines.md)."""
    (_, _, (b1, _, s1)), (_, _, (b2, _, s2)) = standard_runs("lammps"), standard_runs("liggghts")
    p1, p2 = s1["pressure_control"], s2["pressure_control"]
    assert abs(p1["mean"] - p2["mean"]) <= 3 * np.hypot(p1["mean_err"], p2["mean_err"])
    # the wall settles at the same radius, to a fraction of its own wander
    assert abs(p1["radius_mean"] - p2["radius_mean"]) < 2 * max(p1["radius_std"], p2["radius_std"])
    for col in ("sigma_T", "solid_fraction"):
        err = np.hypot(b1[f"{col}_err"], b2[f"{col}_err"]).to_numpy()
        # a bin without a block error is left out: the wall's slow breathing can make the packing's
        # correlation time longer than a third of the window (fewer than two blocks)
        known = np.isfinite(err)
        assert known.sum() >= len(err) // 2, col
        assert (np.abs(b1[col] - b2[col]).to_numpy()[known] <= 3 * err[known]).all(), (col, b1[col].tolist(),
                                                                                         b2[col].tolist())


def test_no_particle_is_lost_and_the_wall_is_never_dumped(standard_run):
    scene, run_dir, _ = standard_run
    n = json.loads((run_dir / layout.SCENE).read_text())["packing"]["n_particles"]
    counts = {a.shape[0] for _, _, a in read_frames(run_dir / layout.ATOMS_DUMP)}
    assert counts == {n}


def test_written_tables_load_back(standard_run, tmp_path):
    scene, run_dir, (bins, ts, summary) = standard_run
    bins.to_csv(run_dir / layout.BINS, index=False)
    ts.to_csv(run_dir / layout.TIMESERIES, index=False)
    (run_dir / layout.SUMMARY).write_text(json.dumps(summary))
    run = load_run(run_dir)
    assert run.scene.wall_radius == pytest.approx(summary["pressure_control"]["binned_radius"])
    assert list(run.timeseries.columns)[-2:] == ["outer_radius", "wall_pressure"]
    assert run.summary["pressure_control"]["held"]


@pytest.mark.engine
@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_accuracy_on_demand_under_pressure_control(engine, tmp_path):
    """An adaptive pressure-controlled run goes in segments and reports both blocks."""
    # LIGGGHTS in fewer, longer segments: each starts the engine again (about 1 s) and makes its cylinder anew
    time, segment = (1.0, 0.1) if engine == "lammps" else (0.6, 0.2)
    scene = pressure_scene(time=time, target_sigma_T=0.3, target_torque=0.5, min_time=0.2, segment_time=segment,
                           transient_method="mser", engine=engine)
    assert scene.adaptive and "n_until" in render_deck(scene)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json",
                               resume_path=run_dir / "resume.lmp")
    control = accuracy.Controller.for_run(read_scene(run_dir / "scene.json"), run_dir, "test")
    engines.run(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                n_atoms=packing.n, meta_path=run_dir / "run.json", resume_deck="resume.lmp", control=control)
    meta = json.loads((run_dir / layout.META).read_text())
    assert meta["status"] == "ok" and meta["accuracy"]["segments"]
    _, ts, summary = analyse(load_run(run_dir, scene.analysis_parameters()))
    assert summary["accuracy"]["stopped_because"] in ("targets met", "max_time")
    assert summary["accuracy"]["n_segments"] == len(meta["accuracy"]["segments"])
    assert summary["pressure_control"]["target"] == STANDARD
    assert np.isfinite(ts["wall_pressure"].to_numpy()[1:]).all()


# The extremes: 10 x and 0.1 x the standard pressure, omega 0.1 and 100 rad/s. Where the sheared
# gas's own pressure exceeds the target at the box's largest radius (low pressure, fast ring), the
# run stops as unstable with that reason, without losing a particle.
@pytest.mark.engine
@pytest.mark.parametrize("engine, pressure, omega, agitation, expected", [
    ("lammps", 10 * STANDARD, 0.1, 0.1, "held"),
    ("lammps", 10 * STANDARD, 100.0, 0.1, "held"),
    ("lammps", STANDARD, 0.1, 0.1, "held"),
    ("lammps", 0.1 * STANDARD, 0.1, 0.01, "held"),
    ("lammps", 0.1 * STANDARD, 100.0, 0.1, "unstable"),
    ("liggghts", 10 * STANDARD, 100.0, 0.1, "held"),  # at HIGH_PRESSURE_INTERVAL
    ("liggghts", 0.1 * STANDARD, 100.0, 0.1, "unstable"),
])
def test_extremes(engine, pressure, omega, agitation, expected, tmp_path):
    high = engine == "liggghts" and pressure > STANDARD
    scene = pressure_scene(pressure=pressure, omega=omega, agitation=agitation, engine=engine,
                           **({"sample_interval": HIGH_PRESSURE_INTERVAL} if high else {}))
    run_dir = run_scene(scene, tmp_path / "run")
    _, _, summary = analyse(load_run(run_dir, scene.analysis_parameters()))
    if expected == "unstable":
        assert summary["status"] == "unstable"
        assert "servo wall grew to the largest outer radius" in summary["reason"]
        # with the number that sorts held from gas runs (held up to 20.3, gas from 25.4 on this cell)
        assert scene.speed_ratio > 100 and f"= {scene.speed_ratio:.3g}; above about 25" in summary["reason"]
        return
    assert summary["status"] == "ok", summary["reason"]
    pc = summary["pressure_control"]
    assert pc["held"], pc
    assert pc["radius_max"] < scene.max_outer_radius
    n = json.loads((run_dir / layout.SCENE).read_text())["packing"]["n_particles"]
    assert {a.shape[0] for _, _, a in read_frames(run_dir / layout.ATOMS_DUMP)} == {n}
