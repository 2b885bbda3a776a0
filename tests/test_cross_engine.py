"""LAMMPS and LIGGGHTS on the same scenes: same force moments, same profiles within error.

LIGGGHTS comes from Debian (apt-get install liggghts); .ci/run installs it, so
in CI these tests run for real. Elsewhere they are skipped when it is missing.
"""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from shearcell import contact, engines, load_run
from shearcell.decks import render_data, write_run_inputs
from shearcell.packing import Packing
from shearcell.analysis import snapshot_table
from shearcell.analysis import analyse

from conftest import TINY, make_scene, record_edits

pytestmark = pytest.mark.skipif(
    shutil.which("liggghts") is None and not os.environ.get("CI"),
    reason="LIGGGHTS not installed (apt-get install liggghts); CI installs it")

ENGINES = ("lammps", "liggghts")


def _run(scene, run_dir: Path, packing: Packing | None = None) -> Path:
    run_dir.mkdir(parents=True)
    p = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    if packing is not None:
        (run_dir / "atoms.data").write_text(render_data(scene, packing, np.zeros((packing.n, 2))))
        record_edits(run_dir)
        p = packing
    meta = engines.run(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                       n_atoms=p.n, meta_path=run_dir / "run.json")
    assert meta["status"] == "ok", meta["reason"]
    return run_dir


def _compressed_hex_patch(scene, spacing_d=0.99, rows=2):
    """A hexagonal patch at 1 % overlap, centred in the gap, far from both rings."""
    s = spacing_d * scene.diameter
    pts = [((i + 0.5 * (j % 2)) * s, j * s * np.sqrt(3) / 2) for j in range(-rows, rows + 1)
           for i in range(-rows, rows + 1) if abs(i + 0.5 * (j % 2)) <= rows - abs(j) / 2]
    x, y = (np.array(v) for v in zip(*pts))
    x = x + scene.inner_radius + scene.gap / 2
    return Packing(x=x, y=y, radius=np.full(x.size, scene.radius), spacing=s,
                   solid_fraction=x.size * np.pi * scene.radius**2 / scene.annulus_area)


@pytest.mark.engine
def test_static_compressed_hexagonal_packing_gives_the_same_moments(tmp_path):
    moments = {}
    for engine in ENGINES:
        scene = make_scene(**{**TINY, "engine": engine, "inertia": "disc", "agitation": 0.0,
                              "time": 0.002, "transient": 0.0})
        run = load_run(_run(scene, tmp_path / engine, _compressed_hex_patch(scene)), scene.analysis_parameters())
        frame = next(run.frames())
        assert frame.time == 0.0 and len(frame.contacts) >= 30
        # both engines carry the sphere's mass (LIGGGHTS through the converted density)
        np.testing.assert_allclose(frame.atoms["mass"], contact.sphere_mass(scene.radius, scene.density), rtol=1e-6)
        moments[engine] = snapshot_table(frame)[["mxx", "mxy", "myx", "myy"]].to_numpy()
    scale = np.abs(moments["lammps"]).max()
    assert scale > 0
    assert np.abs(moments["lammps"] - moments["liggghts"]).max() < 0.01 * scale


@pytest.mark.engine
def test_short_sheared_run_profiles_agree_within_error(tmp_path):
    out = {}
    for engine in ENGINES:
        # alpha = 0.70: at 0.75 the small cell's touching lattice jams, and rare
        # force-chain bursts make seed-to-seed scatter larger than the error bars
        scene = make_scene(**{**TINY, "solid_fraction": 0.70, "engine": engine, "inertia": "disc", "time": 0.4,
                              "transient": 0.1, "sample_interval": 0.005, "n_bins": 3})
        out[engine] = analyse(load_run(_run(scene, tmp_path / engine), scene.analysis_parameters()))
    (b1, _, s1), (b2, _, s2) = out["lammps"], out["liggghts"]
    for col in ("deviatoric_fraction", "sigma_T"):
        err = np.hypot(b1[f"{col}_err"], b2[f"{col}_err"])
        known = np.isfinite(err)
        assert known.any(), col
        assert (np.abs(b1[col] - b2[col])[known] <= 3 * err[known]).all(), (col, b1[col].tolist(), b2[col].tolist())
    t1, t2 = s1["torque_balance"], s2["torque_balance"]
    assert abs(t1["profile_mean"] - t2["profile_mean"]) <= 3 * np.hypot(t1["profile_mean_err"], t2["profile_mean_err"])
    # the torque of the inner ring itself, from the ring contacts
    assert abs(t1["torque_inner"] - t2["torque_inner"]) <= 3 * np.hypot(t1["torque_inner_err"], t2["torque_inner_err"])
    # the circle torque from the snapshots on both; sampled in the engine on LAMMPS only, which then judges
    assert np.isfinite(b1["torque_circle"]).all() and np.isfinite(b2["torque_circle"]).all()
    assert np.isfinite(b1["torque_sampled"]).all() and np.isnan(b2["torque_sampled"]).all()
    assert (t1["measure"], t2["measure"]) == ("torque_sampled", "torque_profile") and "sampled_mean" not in t2
    assert "cg_sampled_mean" in t1 and "cg_sampled_mean" not in t2 and "cg_mean" in t2
    assert (tmp_path / "liggghts" / "circle_torque.dat").read_text().startswith("# not sampled: LIGGGHTS")
    # the bins: from the engine's time-averaged profiles on both, in chunks (LAMMPS) or per particle (LIGGGHTS)
    assert (s1["profiles_from"], s2["profiles_from"]) == ("profiles.dat", "profile_atoms.dump")
    assert (tmp_path / "liggghts" / "profiles.dat").read_text().startswith("# sampled per particle")
    assert not (tmp_path / "lammps" / "profile_atoms.dump").exists()
    # each run folder's engine log is named for its engine, and is that engine's
    for engine, banner in (("lammps", "LAMMPS ("), ("liggghts", "LIGGGHTS (")):
        logs = sorted(p.name for p in (tmp_path / engine).glob("log.*"))
        assert logs == [f"log.{engine}"], logs
        assert banner in (tmp_path / engine / logs[0]).read_text()
    assert abs(t1["sampled_mean"] - t2["circle_mean"]) <= 3 * np.hypot(t1["sampled_mean_err"], t2["circle_mean_err"])
