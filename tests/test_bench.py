"""The benchmarks take the rendered decks apart: their edits must still match the templates."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from shearcell.decks import render_deck

from conftest import make_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import deck_pieces  # noqa: E402
import servo_history  # noqa: E402


@pytest.mark.parametrize("engine", ["lammps", "liggghts"])
def test_deck_pieces_removes_each_optional_piece(engine):
    """Each step of bench/deck_pieces.py removes its piece and nothing the run needs."""
    scene = make_scene(engine=engine, inertia="disc" if engine == "liggghts" else "sphere")
    decks = deck_pieces.variants(engine, render_deck(scene), render_deck(scene, "none"))
    circle = ["-circle"] if engine == "lammps" else []
    assert list(decks) == ["pipeline", "-profiles", *circle, "-torque", "-contacts", "-stress", "bare"]
    if engine == "liggghts":
        assert "profile_atoms.dump" in decks["pipeline"] and "profile_atoms" not in decks["-profiles"]
        assert not re.search(r"(?m)^(variable +(p_|n_pr)|fix +p_(ave|cache)|run +0 )", decks["-profiles"])
    if circle:
        assert "profiles.dat" in decks["pipeline"] and "profiles.dat" not in decks["-profiles"]
        assert not re.search(r"(?m)^(variable +p_|fix +p_cache|fix +profiles)", decks["-profiles"])
        assert "circle_torque.dat" in decks["-profiles"]
        assert "circle_torque.dat" in decks["pipeline"] and "circle_torque.dat" not in decks["-circle"]
        assert not re.search(r"(?m)^(compute +chunk_|variable +tz_axis)", decks["-circle"])
        assert "ring_torque" in decks["-circle"]
    assert "ring_torque" in decks["pipeline"] and "ring_torque" not in decks["-torque"]
    ring_forces = r"store/force|v_f[xy]_ring" if engine == "lammps" else r"store_force yes|f_force_wall"
    assert re.search(ring_forces, decks["-torque"]) and not re.search(ring_forces, decks["-contacts"])
    assert "stress/atom" in decks["-contacts"]
    for piece in ("stress/atom", "pair_f", "contacts.dump", "c_stress"):
        assert piece not in decks["-stress"], piece
    for deck in decks.values():  # the physics stays: pair style, both rings, integration, the run
        for needed in ("pair_style", "fix             wall_in", "fix             wall_out", "nve/sphere", "run "):
            assert needed in deck, needed


import numpy as np  # noqa: E402

import replica_coverage  # noqa: E402


def test_replica_coverage_honest_range_is_the_chi_quantiles():
    lo, hi = replica_coverage.honest_range(6)
    # sqrt(chi2_5 quantiles / 5): 0.831 and 12.833
    assert lo == pytest.approx(np.sqrt(0.8312 / 5), rel=1e-3) and hi == pytest.approx(np.sqrt(12.8325 / 5), rel=1e-3)


def test_replica_coverage_bin_z_is_one_for_honest_errors_and_scales_with_them():
    rng = np.random.default_rng(2)
    x = rng.normal(0.0, 0.5, size=(6, 4000))
    assert replica_coverage.rms_bin_z(x, np.full_like(x, 0.5)) == pytest.approx(1.0, abs=0.02)
    assert replica_coverage.rms_bin_z(x, np.full_like(x, 0.25)) == pytest.approx(2.0, abs=0.04)
    e = np.full_like(x, 0.5)
    e[:, :2000] = np.nan  # bins without an error are left out
    assert replica_coverage.rms_bin_z(x, e) == pytest.approx(1.0, abs=0.03)


def test_replica_coverage_replay_stops_past_its_warmup_and_on_the_late_level():
    # a fixed-time record of 60 s whose first 25 s sit 25 % above the level that follows: accuracy on demand
    # replayed without a warm-up stops inside the high part; with a warm-up of 25 s it reports the late level
    import pandas as pd
    from shearcell import steady

    rng = np.random.default_rng(11)
    t = np.arange(1200) * 0.05
    level = np.where(t < 25.0, 1.25, 1.0)
    ts = pd.DataFrame({"time": t, **{k: level * (1 + 0.2 * rng.standard_normal(t.size))
                                     for k in steady.OBSERVABLES}})
    run = type("Run", (), {"timeseries": ts})()
    early, late = replica_coverage.replay(run, 0.0), replica_coverage.replay(run, 25.0)
    assert early["because"] == late["because"] == "targets met"
    assert early["stopped"] < 25.0 and early["torque_inner"][0] == pytest.approx(1.25, rel=0.03)
    assert late["start"] >= 25.0 and late["stopped"] > 25.0
    assert late["torque_inner"][0] == pytest.approx(1.0, abs=3 * late["torque_inner"][1])


def test_servo_history_remakes_the_fixed_ring_as_the_servo_deck_does():
    """bench/servo_history.py's deck: the volume deck whose run makes the same ring again every K steps."""
    scene = make_scene(engine="liggghts", inertia="disc")
    deck = render_deck(scene)
    wall = re.search(r"(?m)^fix +wall_out .*$", deck).group(0)
    remade = servo_history.remade_every(deck, 7)
    run = [l for l in remade.splitlines() if l.startswith("run ") and "${n_steps}" in l]
    assert len(run) == 1 and f'every 7 "echo none" "unfix wall_out" "{wall}" ' in run[0]
    assert run[0].endswith('"unfix plane" "fix plane all enforce2d"')
    # the rest of the deck as rendered
    assert [l for l in remade.splitlines() if not l.startswith("run ")] == \
        [l for l in deck.splitlines() if not l.startswith("run ")]
    # under pressure control (or from a changed template) there is no plain run line to edit
    with pytest.raises(SystemExit, match="run"):
        servo_history.remade_every(render_deck(make_scene(engine="liggghts", inertia="disc", control="pressure",
                                                          pressure=10.0)), 7)


import state_lifetime  # noqa: E402


def test_state_lifetime_windows_see_states_that_outlast_them():
    """White noise plus a telegraph of states 0.6 noise sd apart, dwelling 10 s (200 samples) on average."""
    rng = np.random.default_rng(3)
    n = 400_000
    noise = rng.normal(size=n)
    state = np.where(np.cumsum(rng.random(n) < 1 / 200) % 2 == 0, 1.0, -1.0)
    x = noise + 0.3 * state
    short, long = state_lifetime.windows(x, 0.05, 5), state_lifetime.windows(x, 0.05, 400)
    assert short["windows"] == 4000 and short["R"] > 2.0  # 5 s runs sit in one state each
    assert long["R"] < 1.3 and long["slow_share"] > 0.9  # 400 s runs average 40 states; the guard sees them
    assert state_lifetime.windows(noise, 0.05, 5)["R"] == pytest.approx(1.0, abs=0.08)
    assert 2.0 < state_lifetime.lifetime(x, 0.05)["tau_int_s"] < 8.0
    curve = state_lifetime.blocking(x, 0.05)
    assert curve[-1]["error"] > 2 * curve[0]["error"] and curve[-1]["blocks"] >= 8


import hexatic_order  # noqa: E402


def test_hexatic_order_bench_splits_the_gap_in_radial_thirds():
    xy = np.array([[0.11, 0.0], [0.0, 0.16], [-0.24, 0.0]])
    assert hexatic_order.thirds(xy, 0.1, 0.15).tolist() == [0, 1, 2]


import startup  # noqa: E402


def test_startup_names_each_process_by_its_script():
    assert startup.script_name("/w/.snakemake/scripts/tmpab_3x9q.bin_run.py") == "bin_run"
    assert startup.script_name("/v/lib/python3.11/site-packages/snakemake/__main__.py") == "snakemake"
    assert startup.script_name("/v/bin/lmp") == "lmp"


def test_startup_reads_the_modules_own_line():
    assert startup.import_time("colorsys") > 0  # found its line (a missing one raises)
    with pytest.raises(subprocess.CalledProcessError):
        startup.import_time("no_such_module_here")
