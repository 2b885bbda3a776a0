"""The engine's time-averaged radial profiles (profiles.dat) and the bins made from them (bins.csv).

Three kinds of check: the chunk-to-bin mapping on constructed tables with a
known answer; the deck's per-particle formulas against the snapshot route on
the same steps (a run whose every snapshot is one sample of the profiles, so the
two must agree to round-off for equal sizes); and, on a real sheared run, the
two routes agree within their errors while the sampled one has the smaller.
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from shearcell import binning, layout, load_run, stats, stress
from shearcell.analysis import RunAnalysis
from shearcell.analysis.profiles import KINETIC, SampledBins, chunk_weights
from shearcell.engines import ChunkProfiles, DumpError, read_atom_profiles, read_profiles
from shearcell.engines.readers import PROFILE_VALUES

from conftest import make_scene, run_scene


def _table(n_chunks: int, lo: float, width: float, n_rows: int = 3, **values) -> tuple[ChunkProfiles, dict]:
    edges = lo + width * np.arange(n_chunks + 1)
    shape = (n_rows, n_chunks)
    full = {short: np.zeros(shape) for short in PROFILE_VALUES.values()}
    full.update({k: np.broadcast_to(v, shape).astype(float) for k, v in values.items()})
    count = full.pop("count", np.ones(shape))
    table = ChunkProfiles(np.arange(1, n_rows + 1), edges[:-1], edges[1:], count, full)
    means = {"count": count.copy(), **{k: v.copy() for k, v in full.items()}}
    for v in means.values():
        v[0] = np.nan  # the first snapshot has no interval
    return table, means


# ---- the mapping, on constructed tables ----------------------------------------------
def test_a_chunk_wholly_inside_a_bin_gives_it_all_its_weight():
    table, means = _table(40, 0.1, 0.001, radius=0.0001)
    w = chunk_weights(table, means["count"], means["radius"], np.array([0.1, 0.12, 0.14]), "exact", 0.0001)
    assert_allclose(w.sum(axis=1), 1.0)
    assert_allclose(w[:19, 0], 1.0)
    assert_allclose(w[21:, 1], 1.0)


def test_chunk_weights_take_each_chunks_mean_radius():
    """A chunk straddling a bin edge splits by the disc of its mean radius."""
    table, means = _table(2, 0.1, 0.002, count=2.0, radius=np.array([0.002, 0.006]))  # mean radii 1 and 3 mm
    w = chunk_weights(table, means["count"], means["radius"], np.array([0.1, 0.1015, 0.2]), "exact", 0.001)
    expect = binning.weights(np.array([0.101, 0.103]), np.array([0.001, 0.003]), np.array([0.1, 0.1015, 0.2]))
    assert_allclose(w, expect, rtol=1e-5)


def test_a_uniform_field_comes_back_in_every_bin():
    """Chunks holding moments and areas in proportion to their area give each bin the same stress and fraction."""
    lo, width, n = 0.11, 0.001, 80  # the gap 0.11-0.19, in chunks of 1 mm
    r_mid = lo + width * (np.arange(n) + 0.5)
    area = 2 * np.pi * r_mid * width  # the chunks' areas, filled to solid fraction 0.8 at stress -M/(A h)
    sigma, h, phi = 50.0, 0.01, 0.8
    table, means = _table(n, lo, width, count=phi * area / (np.pi * 1e-6), radius=phi * area / (np.pi * 1e-6) * 1e-3,
                          mrr=-sigma * area * h, mtt=-2 * sigma * area * h, mrt=-0.5 * sigma * area * h,
                          area=phi * area, v_t=3.0 * phi * area / (np.pi * 1e-6))
    edges = binning.bin_edges(0.11, 0.19, 8)
    sb = SampledBins(table, means, edges, "exact", 1e-3)
    areas = binning.bin_areas(edges)
    m = sb.stack("m", sb.valid)
    assert_allclose(-m[..., 0, 0] / (areas * h), sigma, rtol=2e-3)
    assert_allclose(-m[..., 1, 1] / (areas * h), 2 * sigma, rtol=2e-3)
    assert_allclose(-m[..., 0, 1] / (areas * h), 0.5 * sigma, rtol=2e-3)
    assert_allclose(sb.stack("area", sb.valid) / areas, phi, rtol=2e-3)
    assert_allclose(sb.stack("wu", sb.valid) / sb.stack("w", sb.valid), 3.0, rtol=1e-12)
    assert sb.valid.tolist() == [1, 2]


def test_kinetic_moments_keep_their_order():
    table, means = _table(4, 0.1, 0.01, radius=1e-3, **{k: float(i + 1) for i, k in enumerate(KINETIC)})
    kin = SampledBins(table, means, np.array([0.1, 0.14]), "exact", 1e-3).stack("kin", [1])
    assert_allclose(kin[0, 0], 4.0 * np.arange(1, 7))


# ---- the reader ------------------------------------------------------------------------
HEADER = ("# Chunk-averaged data for fix profiles and group all\n# Timestep Number-of-chunks Total-count\n"
          "# Chunk Coord1 Ncount " + " ".join(PROFILE_VALUES) + "\n")


def _block(step: int, n: int) -> str:
    rows = "".join(f"  {k + 1} {0.105 + k * 0.01:g} 2 " + " ".join(str(float(j)) for j in range(len(PROFILE_VALUES)))
                   + "\n" for k in range(n))
    return f"{step} {n} {2 * n}\n" + rows


def test_the_reader_takes_every_value_by_its_name(tmp_path):
    path = tmp_path / "profiles.dat"
    path.write_text(HEADER + _block(10, 3) + _block(20, 3))
    t = read_profiles(path, 0.1, 0.01)
    assert t.steps.tolist() == [10, 20] and t.count.shape == (2, 3)
    assert_allclose(t.values["mtt"], 2.0)
    assert_allclose(t.values["m_vt2"], 11.0)
    assert_allclose(t.r_lo, [0.1, 0.11, 0.12])


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    (HEADER + _block(10, 3)[:-9], "damaged after block 0"),
    (HEADER.replace(" v_p_mvt2", "") + _block(10, 3).replace(" 11.0\n", "\n"), "no column v_p_mvt2"),
    (HEADER + _block(20, 3) + _block(10, 3), "step 10 follows step 20"),
    (HEADER + _block(10, 3) + _block(20, 4), r"blocks of \[3, 4\] chunks"),
    (HEADER + _block(10, 3).replace("  2 0.115 ", "  2 0.12 "), "chunk radii up to 0.005 m off"),
])
def test_a_damaged_profile_table_is_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / "profiles.dat"
    path.write_text(text)
    with pytest.raises(DumpError, match=message) as err:
        read_profiles(path, 0.1, 0.01)
    assert "profiles.dat" in str(err.value) and "\n" not in str(err.value)


ATOM_COLUMNS = "id radius mass " + " ".join(f"f_p_ave[{k}]" for k in range(1, 10))


def _atoms_frame(step: int, rows: list[tuple[float, ...]], columns: str = ATOM_COLUMNS) -> str:
    """A frame of profile_atoms.dump: per particle id, radius, mass and the nine interval means."""
    body = "".join(" ".join(f"{v:g}" for v in row) + "\n" for row in rows)
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\nITEM: BOX BOUNDS ff ff pp\n"
            f"-1 1\n-1 1\n-1 1\nITEM: ATOMS {columns}\n{body}")


def test_the_particles_go_whole_into_the_chunk_of_their_mean_radius(tmp_path):
    """Per interval: counts, sums of radii, areas, moments, mass-weighted velocity moments by chunk; a particle
    outside the chunks is left out; the frame at step 0 (nothing averaged) is skipped."""
    a, m = 1e-3, 2.0
    #       id radius mass  <r>    mrr mrt mtt v_r v_t v_r2 v_rvt v_t2
    p1 = (1, a, m, 0.1015, 1.0, 2.0, 3.0, 0.5, 4.0, 0.25, 2.0, 16.0)  # chunk 0
    p2 = (2, 2 * a, m, 0.1019, 1.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0, 4.0)  # chunk 0
    p3 = (3, a, m, 0.1035, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)  # chunk 1
    p4 = (4, a, m, 0.2, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0)  # outside the chunks
    zero = [(k, a, m) + (0.0,) * 9 for k in range(1, 5)]
    path = tmp_path / layout.PROFILE_ATOMS
    path.write_text(_atoms_frame(0, zero) + _atoms_frame(10, [p1, p2, p3, p4]))
    t = read_atom_profiles(path, 0.1, 0.002, 3)
    assert t.steps.tolist() == [10]
    assert_allclose(t.count[0], [2, 1, 0])
    assert_allclose(t.values["radius"][0], [3 * a, a, 0])
    assert_allclose(t.values["area"][0], [np.pi * 5 * a * a, np.pi * a * a, 0])
    assert_allclose(t.values["mrr"][0], [2.0, -1.0, 0])
    assert_allclose(t.values["mrt"][0], [2.0, 0.0, 0])
    assert_allclose(t.values["v_t"][0], [6.0, 1.0, 0])
    assert_allclose(t.values["mass"][0], [2 * m, m, 0])
    assert_allclose(t.values["m_vr"][0], [m * 0.5, 0, 0])
    assert_allclose(t.values["m_vt2"][0], [m * 20.0, m * 1.0, 0])
    assert_allclose(t.r_lo, [0.1, 0.102, 0.104])
    # an unstable run's placeholder: no interval
    path.write_text("")
    assert read_atom_profiles(path, 0.1, 0.002, 3).count.shape == (0, 3)


@pytest.mark.parametrize("damage, message", [
    (lambda f: f[:-7], "truncated or corrupt"),
    (lambda f: f.replace("f_p_ave[9]", "f_p_ave[10]"), r"column 'f_p_ave\[9\]' missing"),
    (lambda f: f + _atoms_frame(20, [(1, 1e-3, 2.0) + (0.0,) * 9]), "mean radius 0"),
])
def test_a_damaged_dump_of_particle_means_is_one_line_naming_it(tmp_path, damage, message):
    path = tmp_path / layout.PROFILE_ATOMS
    path.write_text(damage(_atoms_frame(10, [(1, 1e-3, 2.0, 0.101) + (1.0,) * 8])))
    with pytest.raises(DumpError, match=message) as err:
        read_atom_profiles(path, 0.1, 0.002, 3)
    assert layout.PROFILE_ATOMS in str(err.value) and "\n" not in str(err.value)


# ---- the deck's formulas against the snapshots, on the same steps ------------------------
#: LAMMPS sums the profiles in chunks in the engine; LIGGGHTS (no chunks) averages them per particle.
ENGINES = ["lammps", pytest.param("liggghts", marks=pytest.mark.skipif(
    shutil.which("liggghts") is None and not os.environ.get("CI"), reason="LIGGGHTS not installed"))]


@pytest.fixture(scope="module", params=ENGINES)
def every_step_run(request, tmp_path_factory):
    """A short sheared run with a snapshot at every profile sample (one sample per interval)."""
    scene = make_scene(inner_radius=0.05, gap=0.06, solid_fraction=0.75, time=0.006, sample_interval=1e-9,
                       transient=0.003, transient_method="fixed", n_bins=6, omega=10.0, engine=request.param,
                       inertia="disc" if request.param == "liggghts" else "sphere")
    assert scene.sample_every == scene.torque_every == scene.profile_every
    return scene, run_scene(scene, tmp_path_factory.mktemp("profiles") / "run")


def test_each_chunk_sums_what_the_snapshot_holds(every_step_run):
    """Per chunk and snapshot: the polar moments (pair and ring), areas, velocity moments, to round-off.

    On LIGGGHTS the deck's per-particle means of one sample each, put into the chunks by shearcell."""
    scene, run_dir = every_step_run
    run = load_run(run_dir)
    if scene.engine == "liggghts":
        assert run.profiles_source == layout.PROFILE_ATOMS
        table = read_atom_profiles(run_dir / layout.PROFILE_ATOMS, scene.circle_chunk_lo, scene.circle_chunk_width,
                                   scene.circle_chunks)
    else:
        table = read_profiles(run_dir / layout.PROFILES, scene.circle_chunk_lo, scene.circle_chunk_width)
    by_step = {int(s): k for k, s in enumerate(table.steps)}
    n_chunks = table.count.shape[1]
    checked = 0
    for t, df in run.snapshots():
        step = round(t / scene.timestep)
        if step == 0:
            continue  # the set-up step: the stored ring forces are not yet those of a step
        k = by_step[step]
        x, y = df["x"].to_numpy(), df["y"].to_numpy()
        r = np.hypot(x, y)
        chunk = np.floor((r - scene.circle_chunk_lo) / scene.circle_chunk_width).astype(int)
        keep = (chunk >= 0) & (chunk < n_chunks)
        m = stress.to_polar(df[["mxx", "mxy", "myx", "myy"]].to_numpy().reshape(-1, 2, 2), x, y)
        v_r, v_t = (x * df["vx"] + y * df["vy"]) / r, (x * df["vy"] - y * df["vx"]) / r
        mass = df["mass"].to_numpy()
        per_particle = {"mrr": m[:, 0, 0], "mtt": m[:, 1, 1], "mrt": 0.5 * (m[:, 0, 1] + m[:, 1, 0]),
                        "area": np.pi * df["radius"] ** 2, "v_t": v_t, "m_vt": mass * v_t, "m_vr2": mass * v_r**2}
        for name, value in per_particle.items():
            expect = np.bincount(chunk[keep], np.asarray(value)[keep], minlength=n_chunks)
            scale = np.abs(expect).max()
            assert_allclose(table.values[name][k], expect, rtol=0, atol=1e-6 * scale, err_msg=f"{name} at {step}")
        assert_allclose(table.count[k], np.bincount(chunk[keep], minlength=n_chunks))
        checked += 1
    assert checked >= 20


# ---- a sheared run: the two routes agree, the sampled one with smaller errors -------------
@pytest.fixture(scope="module", params=ENGINES)
def sheared_run(request, tmp_path_factory):
    """A dense disordered flow: about 265 grains of sizes uniform within +-20 %, sheared 2 s, 1 s averaged.

    On LAMMPS at 10 Pa (pressure control), on LIGGGHTS at a solid fraction of
    0.70 (volume control: LIGGGHTS's outer ring is fixed; at 0.76 the cell
    jams intermittently, and neither engine's profiles then shrink the errors
    of the snapshots, measured).
    Unequal sizes: the pair moment's even split (the engine's) and the
    contact-point split (the snapshots') differ particle by particle, not in a
    bin's time mean beyond its errors.
    """
    control = (dict(control="pressure", pressure=10.0, solid_fraction=0.70) if request.param == "lammps"
               else dict(engine="liggghts", inertia="disc", solid_fraction=0.70))
    scene = make_scene(inner_radius=0.05, gap=0.06, time=2.0, sample_interval=0.01, n_bins=6,
                       packing="random", size_distribution="uniform", size_spread=0.2, transient=1.0,
                       transient_method="fixed", omega=10.0, **control)
    run_dir = run_scene(scene, tmp_path_factory.mktemp("profiles") / "sheared")
    return RunAnalysis(load_run(run_dir, scene.analysis_parameters())).run()


@pytest.mark.parametrize("column", ["sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "solid_fraction", "u_theta"])
def test_the_routes_agree_within_their_errors(sheared_run, column):
    """Within 3.5 combined standard errors, plus 1 % for the mapping (a centre up to d/20 from its chunk's middle).

    The 1 % matters only where a bin does not move (a jammed outer bin: no error bar).
    """
    snap, samp = sheared_run.bins_snapshots, sheared_run.bins
    err = np.hypot(snap[f"{column}_err"].fillna(0), samp[f"{column}_err"].fillna(0)).to_numpy()
    z = np.abs(snap[column] - samp[column]).to_numpy() / (err + 0.01 * np.abs(snap[column]).to_numpy() / 3.5)
    assert np.isfinite(samp[column]).all()
    assert (z < 3.5).all(), (column, z)


def test_the_sampled_route_has_the_smaller_error_bars(sheared_run):
    """A sample every few collision times against one per snapshot: the shear stress's error shrinks severalfold."""
    snap, samp = sheared_run.bins_snapshots, sheared_run.bins
    ratio = (snap["sigma_rt_err"] / samp["sigma_rt_err"]).to_numpy()
    assert np.nanmedian(ratio) > 2.0, ratio
    assert np.nanmedian((snap["sigma_T_err"] / samp["sigma_T_err"]).to_numpy()) > 1.2


def _per_atom(analysed) -> bool:
    """Whether the run's profiles are LIGGGHTS's, per particle (which has no engine-sampled circle torque)."""
    return analysed.summary.profiles_from == layout.PROFILE_ATOMS


def test_the_sampled_table_has_the_bin_tables_columns(sheared_run):
    assert sheared_run.summary.profiles_from in ("profiles.dat", "profile_atoms.dump")
    assert not sheared_run.bins["sigma_T"].equals(sheared_run.bins_snapshots["sigma_T"])
    assert list(sheared_run.bins.columns) == list(sheared_run.bins_snapshots.columns)
    assert (sheared_run.bins["n_snapshots"] == sheared_run.bins_snapshots["n_snapshots"]).all()
    assert_allclose(sheared_run.bins["torque_sampled"], sheared_run.bins_snapshots["torque_sampled"])


def test_the_sampled_torque_profile_closes_the_balance(sheared_run):
    """2 pi r^2 h (sigma_rt + sigma^k_rt) from the profiles is flat and equals the engine's circle torque
    (LIGGGHTS, which samples no circles: the inner ring's torque)."""
    samp = sheared_run.bins
    if _per_atom(sheared_run):
        tb = sheared_run.summary.torque_balance
        assert np.isnan(samp["torque_sampled"]).all() and tb["measure"] == "torque_profile", tb
        z = (samp["torque_profile"] - tb["torque_inner"]) / np.hypot(samp["torque_profile_err"],
                                                                       tb["torque_inner_err"])
        assert tb["balance"] == "ok", tb
    else:
        z = (samp["torque_profile"] - samp["torque_sampled"]) / np.hypot(samp["torque_profile_err"],
                                                                          samp["torque_sampled_err"])
    assert (np.abs(z) < 3).all(), z.to_numpy()
    spread = samp["torque_profile"].std() / samp["torque_profile"].mean()
    assert spread < 0.1, spread


def test_the_kernel_torque_from_the_engine_closes_the_balance(sheared_run):
    """bins_cg.csv's torque from the engine's samples follows the sampled circle torque bin by bin, and
    passes the balance where the kernel CG of the snapshots has error bars several times wider."""
    if _per_atom(sheared_run):
        pytest.skip("LIGGGHTS samples no circle torque (no compute chunk/atom)")
    cg, bins = sheared_run.bins_cg, sheared_run.bins
    tb = sheared_run.summary.torque_balance
    # both carry the inner ring's torque: their difference, interval by interval, against its own error
    kernel, circle = (sheared_run.torque_profiles[k][0] for k in ("cg_sampled", "sampled"))
    assert kernel.shape == circle.shape
    diff = stats.block_mean(kernel - circle)
    z = diff.mean / diff.error
    assert np.isfinite(cg["torque_sampled"]).all() and (np.abs(z) < 3.5).all(), z
    assert tb["cg_sampled_chi2_dof"] < 1 + 3 * np.sqrt(2 / tb["dof"]), tb
    assert abs(tb["cg_sampled_mean"] - tb["torque_inner"]) < 3 * np.hypot(tb["cg_sampled_mean_err"],
                                                                          tb["torque_inner_err"]), tb
    assert np.nanmedian(cg["torque_profile_err"] / cg["torque_sampled_err"]) > 2


def test_the_routes_are_paired_over_the_same_intervals(sheared_run):
    """summary.json ``routes``: the paired difference of the area means is exactly the difference of the two
    tables' area means where every averaged snapshot has its interval, and the routes agree on this flow."""
    s, snap, samp = sheared_run.summary, sheared_run.bins_snapshots, sheared_run.bins
    r = s.routes
    assert r["n_intervals"] == s.n_steady == int(samp["n_snapshots"].iloc[0])
    a = samp["area"].to_numpy()
    expect = np.sum((snap["sigma_T"] - samp["sigma_T"]).to_numpy() * a) / a.sum()
    assert r["sigma_T"]["difference"] == pytest.approx(expect, rel=1e-9, abs=1e-12)
    assert r["sigma_T"]["error"] > 0 and r["torque_profile"]["error"] > 0
    assert r["agree"] is True and r["reason"] is None, r
    assert "note" not in sheared_run.summary.to_json()["verdict_reason"]


def test_the_area_mean_error_lies_between_independent_and_locked_bins(sheared_run):
    """sigma_T_mean_err, the block error of the area mean's own series: at most the area-weighted sum of the
    bins' errors (bins moving together) and at least their quadrature sum (bins independent), within the
    block estimates' own scatter."""
    s, samp = sheared_run.summary, sheared_run.bins
    a, e = samp["area"].to_numpy() / samp["area"].sum(), samp["sigma_T_err"].to_numpy()
    assert np.isfinite(e).all()
    assert 0.7 * np.sqrt(np.sum((a * e) ** 2)) < s.sigma_T_mean_err < 1.3 * np.sum(a * e), (s.sigma_T_mean_err, e)
