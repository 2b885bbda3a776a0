"""The quasi-2D monolayer mode on real engine runs: floor load, confinement, floor torque, stress routes."""

import os
import shutil

import numpy as np
import pytest

from shearcell import load_run, stats
from shearcell.analysis import snapshot_table
from shearcell.analysis import RunAnalysis, analyse

from conftest import TINY, make_scene, run_scene

MONO = {**TINY, "mode": "monolayer", "time": 0.02, "transient": 0.006, "floor_friction": 0.5}


ENGINES = ["lammps", pytest.param("liggghts", marks=pytest.mark.skipif(
    shutil.which("liggghts") is None and not os.environ.get("CI"),
    reason="LIGGGHTS not installed (apt-get install liggghts); CI installs it"))]


@pytest.fixture(scope="module", params=ENGINES)
def mono_runs(request, tmp_path_factory):
    """Free and confined bimodal monolayers (random packing), and an undamped free one, per engine."""
    base = {**MONO, "size_distribution": "bimodal", "packing": "random", "size_ratio": 0.7,
            "engine": request.param}
    root = tmp_path_factory.mktemp(f"mono_{request.param}")
    return {name: run_scene(make_scene(**{**base, **over}), root / name)
            for name, over in (("free", {}), ("confined", {"confine": True}),
                               ("undamped", {"damping": 0.001}))}


def _weight(frame):
    return float((frame.atoms["mass"] * 9.81).sum())


def test_floor_carries_the_weight(mono_runs):
    """Vertical momentum balance: floor minus lid load = total weight m g on time average."""
    run = load_run(mono_runs["free"])
    ratios = []
    for frame in list(run.frames())[1:]:
        base = frame.walls[frame.walls["wall"] == 2]
        ratios.append(base["fz"].sum() / _weight(frame))
    # nine snapshots of a bouncing, climbing bimodal layer scatter by ~15 % each
    assert abs(np.mean(ratios) - 1.0) < 0.1


def test_confinement_holds_every_centre_at_its_resting_height(mono_runs):
    run = load_run(mono_runs["confined"])
    frames = list(run.frames())
    z0 = frames[0].atoms["z"].to_numpy()
    for frame in frames:
        assert np.abs(frame.atoms["z"].to_numpy() - z0).max() < 1e-12
        assert np.abs(frame.atoms["vz"].to_numpy()).max() < 1e-12
        base = frame.walls[frame.walls["wall"] == 2]
        # the floor load stays exactly the weight (Hertz at the resting overlap)
        assert abs(base["fz"].sum() / _weight(frame) - 1.0) < 1e-6


def test_floor_friction_resists_the_drive_within_the_coulomb_bound(mono_runs):
    """Floor torque on the particles opposes the ring (< 0) and |T| <= mu_f W R_out."""
    for name in ("free", "confined"):
        run = load_run(mono_runs[name])
        bins, ts, summary = analyse(run)
        later = ts["time"] > 0.004
        base = ts.loc[later, "torque_base"].to_numpy()
        weight = _weight(next(iter(run.frames())))
        assert base.mean() < 0 and (base < 0).mean() > 0.75, name
        assert np.abs(base).max() <= run.scene.floor_friction * weight * run.scene.outer_radius, name
        assert "torque_base" in summary["torque_balance"]
        # what the floor took inside r grows outwards from ~0 at the inner ring
        inside = bins["torque_base_inside"].to_numpy()
        assert inside[-1] > inside[0] > 0
        assert np.isfinite(bins["sigma_T"]).all()


def _routes(run_dir):
    run = load_run(run_dir)
    worst, total, tilted = 0.0, 0.0, 0
    for frame in run.frames():
        if not len(frame.contacts):
            continue
        tilted += int((np.abs(frame.contacts["bz"]) > 1e-3 * run.scene.diameter).sum())
        m1 = snapshot_table(frame, "contacts")[["mxx", "mxy", "myx", "myy"]].to_numpy()
        m2 = snapshot_table(frame, "engine")[["mxx", "mxy", "myx", "myy"]].to_numpy()
        worst = max(worst, np.abs(m1 - m2).max() / np.abs(m1).max())
        total = max(total, np.abs(m1.sum(axis=0) - m2.sum(axis=0)).max() / np.abs(m1).sum(axis=0).max())
    return worst, total, tilted


def test_two_moment_routes_agree_in_3d(mono_runs, tmp_path):
    """Equal spheres on a floor: both routes give the same per-particle in-plane moments."""
    engine = load_run(mono_runs["free"]).scene.engine
    worst, _, _ = _routes(run_scene(make_scene(**{**MONO, "damping": 0.001, "engine": engine}), tmp_path / "mono"))
    assert worst < 3e-3


def test_bimodal_contacts_have_a_z_lever_and_the_routes_share_their_total(mono_runs):
    """Unequal spheres: contact normals tilt out of the plane; the engine's virial splits each
    lever half-way (not at the contact point), so only the total over particles agrees,
    and the default route for unequal radii is the contact sum."""
    worst, total, tilted = _routes(mono_runs["undamped"])
    assert tilted > 10
    assert total < 3e-3
    assert worst > 10 * total
    frame = next(iter(load_run(mono_runs["undamped"]).frames()))
    assert np.array_equal(snapshot_table(frame)[["mxx", "myx"]].to_numpy(),
                          snapshot_table(frame, "contacts")[["mxx", "myx"]].to_numpy())


def test_circle_torque_sampled_with_the_floor_on_lammps_only(mono_runs):
    """The monolayer deck samples the circles (LAMMPS, radial chunks of a z cylinder), floor torque included."""
    run = load_run(mono_runs["free"])
    a = RunAnalysis(run).run()
    bins, cg, summary = a.bins, a.bins_cg, a.summary.to_json()
    tb = summary["torque_balance"]
    assert summary["profiles_from"] == "snapshots"  # no time-averaged profiles in the monolayer mode
    if run.scene.engine == "lammps":
        assert np.isfinite(bins["torque_sampled"]).all() and tb["measure"] == "torque_sampled"
        # two samplings of the same exact torque: within their errors where both have one
        err = np.hypot(bins["torque_sampled_err"], bins["torque_circle_err"])
        known = np.isfinite(err)
        assert (np.abs(bins["torque_sampled"] - bins["torque_circle"])[known] <= 3 * err[known]).all()
        # the kernel torque from the same samples (kinetic part from the snapshots here), floor included:
        # both carry the inner ring's torque, so their difference is judged against its own error
        kernel, circle = (a.torque_profiles[k][0] for k in ("cg_sampled", "sampled"))
        diff = stats.block_mean(kernel - circle)
        assert np.isfinite(cg["torque_sampled"]).all() and "cg_sampled_chi2_dof" in tb
        assert (np.abs(diff.mean) <= 3.5 * diff.error).all(), (diff.mean / diff.error)
    else:
        assert np.isnan(bins["torque_sampled"]).all() and tb["measure"] == "torque_profile"
        assert np.isnan(cg["torque_sampled"]).all() and "cg_sampled_mean" not in tb and "cg_mean" in tb
