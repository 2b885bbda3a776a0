"""The kernel coarse-graining (analysis.cg) on constructed snapshots, and on a real run.

Constructed cases fix the answer: the kernels integrate to 1; a regular packing
with identical contact forces has a known homogeneous stress, which the kernel
CG gives back away from the edges; the integral of each field over r is its
total (sum over the contacts of f . b, of the antisymmetric moment, of m v_r^2,
of the particle areas); a random packing in static equilibrium carries the
inner ring's torque through every radius, within the kernel's smoothing.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from shearcell import columns
from shearcell.analysis import RunAnalysis
from shearcell.analysis.cg import GAUSS_POINTS, Kernel, KernelCG, branch_lines, contact_sums, gauss_points
from shearcell.analysis.snapshot import Snapshot
from shearcell.runs import load_run

from conftest import TINY_ANALYSIS, make_scene
from test_circle_torque import _equilibrium_packing, _frame

KERNELS = [("lucy", 1.0), ("lucy", 0.5), ("lucy", 2.0), ("gaussian", 0.5), ("gaussian", 1.0)]


def _sums(frame, scene, radii, kernel, renormalise=True) -> KernelCG:
    cg = KernelCG(scene, np.asarray(radii, float), kernel, renormalise)
    cg.accumulate(Snapshot.of(frame))
    return cg


# ---- the kernels ----------------------------------------------------------------------
@pytest.mark.parametrize("name,width", KERNELS)
def test_kernels_integrate_to_one_and_their_cdf_is_their_integral(name, width):
    k = Kernel(name, width * 0.01)
    s = np.linspace(-1.2 * k.support, 1.2 * k.support, 200001)
    w = k(s)
    assert_allclose(np.trapezoid(w, s), 1.0, rtol=1e-6)
    assert (w >= 0).all() and w[np.abs(s) > k.support].max() == 0.0
    assert_allclose(k(s), k(-s), rtol=0, atol=0)  # symmetric: a uniform field comes back exactly
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(s))])
    assert_allclose(k.cdf(s), cum, atol=1e-6)
    assert k.cdf(-k.support) == 0.0 and k.cdf(k.support) == pytest.approx(1.0, abs=1e-15)


def test_kernel_keys_are_checked_and_only_rebin():
    with pytest.raises(ValueError, match="cg_kernel 'box' is not allowed"):
        Kernel("box", 0.01)
    with pytest.raises(ValueError, match="positive"):
        Kernel("lucy", 0.0)
    # analysis keys: the simulation (and its hash) does not change with them
    assert make_scene(cg_kernel="gaussian", cg_width=2.0).hash == make_scene().hash
    assert make_scene().analysis_parameters()["cg_kernel"] == "lucy"
    assert gauss_points(Kernel("lucy", 0.01), 0.01) == GAUSS_POINTS
    assert gauss_points(Kernel("lucy", 0.005), 0.01) == 2 * GAUSS_POINTS


# ---- a regular packing with identical contact forces: a known homogeneous stress -------
def _lattice(scene, f_n=(1.0, 1.0, 1.0), f_t=0.0):
    """A triangular lattice of touching discs over the annulus; the bond along lattice direction k
    carries ``f_n[k]`` along b and ``f_t`` at +90 degrees to it (force on i, b = x_i - x_j)."""
    d = scene.diameter
    n = int(scene.outer_radius / d) + 2
    ii, jj = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    pts = np.stack([(ii + 0.5 * (jj % 2)) * d, jj * d * np.sqrt(3) / 2], -1).reshape(-1, 2)
    r = np.hypot(pts[:, 0], pts[:, 1])
    pts = pts[(r > scene.inner_radius + 0.5 * d) & (r < scene.outer_radius - 0.5 * d)]
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    i, j = np.nonzero(np.triu(dist < 1.01 * d, 1))
    b = pts[i] - pts[j]
    bhat = b / np.linalg.norm(b, axis=1)[:, None]
    k = np.round(np.mod(np.arctan2(bhat[:, 1], bhat[:, 0]), np.pi) / (np.pi / 3)).astype(int) % 3
    that = np.stack([-bhat[:, 1], bhat[:, 0]], 1)
    force = np.asarray(f_n)[k, None] * bhat + f_t * that
    frame = _frame(pts[:, 0], pts[:, 1], np.full(len(pts), 0.5 * d), np.stack([i, j], 1), force)
    # per particle: 3 bonds of length d over the area sqrt(3)/2 d^2
    scale = d / (np.sqrt(3) / 2 * d**2 * scene.cell_thickness)
    return frame, scale


@pytest.mark.parametrize("name,width", [("lucy", 2.0), ("gaussian", 1.0)])
def test_uniform_stress_of_a_regular_packing_comes_back(name, width):
    scene = make_scene(inner_radius=0.1, gap=0.15)
    d = scene.diameter
    f_n, f_t = np.array([1.0, 2.0, 4.0]), 0.5
    frame, scale = _lattice(scene, f_n, f_t)
    radii = np.linspace(scene.inner_radius + 4 * d, scene.outer_radius - 4 * d, 9)
    cg = _sums(frame, scene, radii, Kernel(name, width * d))
    st = {k: v[0] for k, v in cg.stress().items()}
    # sum over the 3 directions of f (x) b = d (sum_k f_n,k bb + f_t R90 bb) = d (3/2) (mean f_n I + f_t R90);
    # azimuthally averaged in polar components: isotropic trace, symmetric shear 0, sigma_tr = f_t part
    iso = 1.5 * scale * f_n.mean()
    assert_allclose(st["sigma_rr"], iso, rtol=2e-3)
    assert_allclose(st["sigma_tt"], iso, rtol=2e-3)
    assert_allclose(st["sigma_rt"], 0.0, atol=2e-3 * iso)
    assert_allclose(st["sigma_tr"], 1.5 * scale * f_t, rtol=5e-3)
    phi = cg.stack("area")[0] / cg.areas
    assert_allclose(phi, np.pi / (2 * np.sqrt(3)), rtol=2e-3)  # the triangular lattice's packing fraction


# ---- the integral over r is the total ------------------------------------------------------
@pytest.mark.parametrize("name,width", KERNELS)
def test_integral_over_r_recovers_the_total_moment(name, width):
    frame, R, R_out, _ = _equilibrium_packing()
    scene = make_scene(inner_radius=R, gap=R_out - R)
    rng = np.random.default_rng(1)
    frame.atoms["vx"], frame.atoms["vy"] = rng.normal(0, 0.1, (2, len(frame.atoms)))
    k = Kernel(name, width * scene.diameter)
    # Gauss-Legendre in R over pieces shorter than the kernel: exact to round-off for the smooth Lucy
    nodes, wts = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(R - k.support - 0.01, R_out + k.support + 0.01, 801)
    half = 0.5 * np.diff(edges)
    radii = ((edges[:-1] + edges[1:]) / 2)[:, None] + half[:, None] * nodes
    dr = (half[:, None] * wts).ravel()
    cg = _sums(frame, scene, radii.ravel(), k, renormalise=False)
    vol = 2 * np.pi * cg.radii * scene.cell_thickness * dr
    st = {key: v[0] for key, v in cg.stress().items()}
    start, end, force = branch_lines(Snapshot.of(frame))
    b = end - start
    fb = np.einsum("la,lb->ab", force, b)
    lucy = name == "lucy"
    tol = dict(rtol=1e-6) if lucy else dict(rtol=2e-3)  # the Gaussian's jump at its cut
    # trace and antisymmetric part are invariant under the rotation into each point's polar frame
    assert_allclose(vol @ st["sigma_T"], np.trace(fb), **tol)
    # (zero in the packing at rest: every particle's torques balance; a lattice with tangential forces has one)
    lattice, _ = _lattice(scene, (1.0, 2.0, 3.0), 0.7)
    for fr in (frame, lattice):
        start, end, force = branch_lines(Snapshot.of(fr))
        fb = np.einsum("la,lb->ab", force, end - start)
        st = {key: v[0] for key, v in _sums(fr, scene, radii.ravel(), k, renormalise=False).stress().items()}
        sigma_rt_polar = 2 * st["sigma_rt"] - st["sigma_tr"]
        assert_allclose(vol @ (st["sigma_tr"] - sigma_rt_polar), fb[1, 0] - fb[0, 1],
                        atol=(1e-9 if lucy else 1e-5) * np.abs(fb).max(), **tol)
    # kinetic and area sums: every particle's whole mass once
    kin = cg.kinetic()
    df = frame.atoms
    r = np.hypot(df["x"], df["y"])
    v_r = (df["x"] * df["vx"] + df["y"] * df["vy"]) / r
    assert_allclose(vol @ kin["rr"][0], np.sum(df["mass"] * v_r**2), **tol)
    assert_allclose((cg.stack("area")[0] / cg.areas) @ (2 * np.pi * cg.radii * dr),
                    np.sum(np.pi * df["radius"] ** 2), **tol)


def test_four_gauss_points_integrate_a_diameter_wide_lucy_kernel_to_1e_3():
    frame, R, R_out, _ = _equilibrium_packing()
    start, end, force = branch_lines(Snapshot.of(frame))
    radii = np.linspace(R + 0.002, R_out - 0.002, 41)
    k = Kernel("lucy", 0.01)
    ref = contact_sums(start, end, force, radii, k, 256)
    err = np.abs(contact_sums(start, end, force, radii, k, GAUSS_POINTS) - ref).max() / np.abs(ref).max()
    assert err < 1e-3


# ---- a static packing under a known ring torque --------------------------------------------
@pytest.mark.parametrize("name,width", [("lucy", 1.0), ("gaussian", 0.5)])
def test_static_packing_carries_the_ring_torque_within_the_smoothing(name, width):
    frame, R, R_out, torque = _equilibrium_packing()
    scene = make_scene(inner_radius=R, gap=R_out - R)
    radii = np.linspace(R + 0.2 * scene.diameter, R_out - 0.2 * scene.diameter, 25)
    cg = _sums(frame, scene, radii, Kernel(name, width * scene.diameter))
    profile, base = cg.torque()
    assert_allclose(base, 0.0, atol=0.0)
    # the theta traction carries it (to 2 % next to a ring: the kernel averages sigma, not r^2 sigma);
    # the symmetric shear does not (a hoop-heavy frictional packing: 10-30 % off)
    assert_allclose(profile[0], torque, rtol=0.03)
    sym = 2 * np.pi * radii**2 * scene.cell_thickness * cg.stress()["sigma_rt"][0]
    assert np.abs(sym / torque - 1).max() > 0.05


# ---- the torque profile from the engine's circle sums ------------------------------------------
@pytest.mark.parametrize("name,width,rtol", [("lucy", 1.0, 1e-5), ("lucy", 0.5, 1e-5), ("gaussian", 1.0, 1e-3)])
def test_the_kernel_torque_of_the_lines_is_the_kernel_mean_of_the_circle_torque(name, width, rtol):
    """Central forces: the branch lines' kernel torque equals the kernel mean of the circle torque built
    from each particle's torque about the axis (Newton's law), what sampled_torque takes from the engine."""
    scene = make_scene()
    R, R_out, d = scene.inner_radius, scene.outer_radius, scene.diameter
    rng = np.random.default_rng(7)
    n = 120
    r, th = rng.uniform(R + 0.5 * d, R_out - 0.5 * d, n), rng.uniform(0.0, 0.5, n)
    x = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    # near neighbours: their lines stay inside the gap
    i, j = np.nonzero(np.triu(np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1)) < 2 * d, 1))
    b = x[i] - x[j]
    force = rng.normal(size=i.size)[:, None] * b / np.hypot(b[:, 0], b[:, 1])[:, None]  # f on i, along b
    lever = 0.5 * (x[i] + x[j])  # any point of the line: a central force's torque is the same along it
    torque = lever[:, 0] * force[:, 1] - lever[:, 1] * force[:, 0]
    tau = np.zeros(n)
    np.add.at(tau, i, torque)
    np.add.at(tau, j, -torque)
    kernel = Kernel(name, width * d)
    radii = np.linspace(R + 0.3 * d, R_out - 0.3 * d, 31)
    cg = KernelCG(scene, radii, kernel)
    lines = radii / cg.mass * contact_sums(x[j], x[i], force, radii, kernel, 64)[:, 1, 0]
    # each particle as its own chunk (r_lo = r_hi = r): no chunk smoothing, no ring, no motion
    sampled = cg.sampled_torque(np.zeros(1), tau[None, :], r, r, np.zeros((1, n, 6)))[0]
    assert np.abs(lines).max() > 0
    assert_allclose(sampled, lines, rtol=0, atol=rtol * np.abs(lines).max())


def test_a_constant_circle_torque_comes_back_within_the_kernel_weighting():
    """T(ρ) = T_in everywhere (no particle torque): the kernel mean (R/N) ∫ w T/ρ dρ, by quadrature."""
    from scipy.integrate import quad

    scene = make_scene()
    R, R_out, d = scene.inner_radius, scene.outer_radius, scene.diameter
    kernel = Kernel("lucy", d)
    radii = np.array([R + 0.2 * d, R + 3 * d, 0.5 * (R + R_out), R_out - 0.2 * d])
    cg = KernelCG(scene, radii, kernel)
    got = cg.sampled_torque(np.array([2.0]), np.zeros((1, 1)), np.array([R]), np.array([R]),
                            np.zeros((1, 1, 6)))[0]
    want = [2.0 * Rk / m * quad(lambda rho: kernel(rho - Rk) / rho, R, R_out, points=[Rk - d, Rk, Rk + d])[0]
            for Rk, m in zip(radii, cg.mass)]
    assert_allclose(got, want, rtol=1e-5)
    # away from the rings within (d/R)^2 of T_in; next to a ring the kernel's mean radius lies beyond R
    assert abs(got[2] / 2.0 - 1) < (d / radii[2]) ** 2 and got[0] < 2.0


def test_the_kinetic_part_from_chunk_moments_is_the_kernel_kinetic_stress():
    """Particles at their chunks' middles: the chunks' velocity moments give the kernel sums of the particles,
    so the sampled torque's kinetic part is 2 pi R^2 h sigma^k_rt of the particles themselves."""
    from shearcell.analysis.fields import kinetic_stress

    scene = make_scene()
    R, R_out, d = scene.inner_radius, scene.outer_radius, scene.diameter
    edges = np.arange(R, R_out + 1e-12, 0.1 * d)
    lo, hi = edges[:-1], edges[1:]
    rng = np.random.default_rng(11)
    n_int, n_p = 3, 400
    chunk = rng.integers(0, lo.size, size=(n_int, n_p))
    m, v_r, v_t = rng.uniform(1, 2, (n_int, n_p)), rng.normal(0, 0.1, (n_int, n_p)), rng.normal(0.2, 0.1, (n_int, n_p))
    moments = np.stack([m, m * v_r, m * v_t, m * v_r**2, m * v_r * v_t, m * v_t**2], axis=-1)
    kin = np.zeros((n_int, lo.size, 6))
    for k in range(n_int):
        np.add.at(kin[k], chunk[k], moments[k])
    radii = np.linspace(R + 0.5 * d, R_out - 0.5 * d, 9)
    cg = KernelCG(scene, radii)
    got = cg.sampled_torque(np.zeros(n_int), np.zeros((n_int, lo.size)), lo, hi, kin)
    w = cg.kernel(0.5 * (lo + hi)[chunk][..., None] - radii)  # (n_int, n_p, n_radii), at the particles
    per_particle = np.einsum("npq,npr->nrq", moments, w)
    want = 2 * np.pi * radii**2 * scene.cell_thickness * kinetic_stress(per_particle, cg.areas,
                                                                        scene.cell_thickness)["rt"]
    assert np.abs(want).max() > 0
    assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


# ---- a real run -----------------------------------------------------------------------------
def test_tiny_run_gives_finite_cg_columns(tiny_run):
    a = RunAnalysis(load_run(tiny_run, TINY_ANALYSIS)).run()
    cg, bins = a.bins_cg, a.bins
    assert tuple(cg.columns) == columns.names(columns.BINS_CG)
    assert_allclose(cg["r_mid"], bins["r_mid"], rtol=0, atol=0)
    assert (cg["n_snapshots"] == bins["n_snapshots"]).all() and (cg["t_from"] == bins["t_from"]).all()
    values = [c for c in columns.names(columns.BIN_CG_VALUES) if not c.endswith("_err")]
    assert np.isfinite(cg[values].to_numpy()).all(), cg[values]
    # errors where the Lätzel bins have them (same window, same block rule)
    assert (np.isfinite(cg["torque_profile_err"]) == np.isfinite(bins["torque_profile_err"])).all()
    assert (cg["kernel_mass"] > 0.5).all() and (cg["kernel_mass"] <= 1.0).all()
