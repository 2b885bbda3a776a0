"""The torque through a circle (analysis.circle) on constructed snapshots, and on a real run.

Constructed cases fix the answer: two discs straddling a circle carry exactly
the moment of their contact force; a rigidly rotating ring of particles with
hoop forces carries nothing but its ring contacts' torque; a random packing in
static equilibrium carries the inner ring's torque through every circle to
machine precision.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from shearcell.analysis import RunAnalysis, analyse
from shearcell.analysis.circle import CircleTorque, branch_segments, sampled_contact, shell_step
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine
from shearcell.engines.dumps import read_frames as read_dump
from shearcell.analysis.snapshot import Snapshot
from shearcell.engines import Frame, Wall
from shearcell.runs import load_run

from conftest import TINY, TINY_ANALYSIS, analysis_of, make_scene, record_edits, run_scene

SCENE = make_scene(inner_radius=0.1, gap=0.15, n_bins=13)
WALL_COLUMNS = ("id", "wall", "fx", "fy", "cx", "cy")


def _frame(x, y, radius, pairs=(), forces=(), walls=None, v=None, omega=None, mass=1e-3) -> Frame:
    """A Frame with atoms at (x, y), pair contacts (rows of ``pairs``, force on the first) and wall rows."""
    x, y, radius = (np.asarray(a, float) for a in (x, y, radius))
    n = x.size
    v = np.zeros((n, 2)) if v is None else np.asarray(v, float)
    atoms = pd.DataFrame({"id": np.arange(1, n + 1), "type": 1, "radius": radius, "mass": mass, "x": x, "y": y,
                          "vx": v[:, 0], "vy": v[:, 1], "omega": np.zeros(n) if omega is None else omega})
    pairs, forces = np.asarray(pairs, int).reshape(-1, 2), np.asarray(forces, float).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    contacts = pd.DataFrame({"i": i + 1, "j": j + 1, "fx": forces[:, 0], "fy": forces[:, 1],
                             "bx": x[i] - x[j], "by": y[i] - y[j]})
    wl = pd.DataFrame({k: [] for k in WALL_COLUMNS}) if walls is None else pd.DataFrame(walls)
    return Frame(0.0, atoms, contacts, wl)


def _circle(frame: Frame, radii, half_width: float) -> dict[str, np.ndarray]:
    red = CircleTorque(SCENE, np.asarray(radii, float), half_width)
    red.accumulate(Snapshot.of(frame))
    return {**{k: v[0] for k, v in red.parts().items()}, "total": red.torque()[0]}


# ---- (a) two discs straddling a circle -----------------------------------------------
@pytest.mark.parametrize("swap", [False, True], ids=["inner_is_i", "outer_is_i"])
def test_two_discs_carry_the_moment_of_their_contact_force(swap):
    """The circle torque is (c x f)_z of the force on the outer disc, at the middle of the overlap; 0 elsewhere."""
    a1, a2, overlap = 0.005, 0.004, 2e-4
    p1 = np.array([0.14, 0.05])
    n = np.array([np.cos(0.4), np.sin(0.4)])  # from disc 1 to disc 2: outward and sideways
    p2 = p1 + (a1 + a2 - overlap) * n
    f_on_2 = np.array([1.5, -0.7])  # repulsion plus a tangential part
    c = p1 + (a1 - overlap / 2) * n  # middle of the overlap
    expected = c[0] * f_on_2[1] - c[1] * f_on_2[0]
    r1, r2 = np.hypot(*p1), np.hypot(*p2)
    assert r1 < r2
    pair, force = ([[1, 0]], [f_on_2]) if swap else ([[0, 1]], [-f_on_2])
    frame = _frame([p1[0], p2[0]], [p1[1], p2[1]], [a1, a2], pair, force)
    delta = 1e-5
    crossed = np.linspace(r1 + 2 * delta, r2 - 2 * delta, 5)
    outside = [r1 - 0.01, r1 - 2 * delta, r2 + 2 * delta, r2 + 0.02]
    got = _circle(frame, np.concatenate([crossed, outside]), delta)
    assert_allclose(got["contact"][:5], expected, rtol=1e-13)
    assert_allclose(got["contact"][5:], 0.0, atol=0.0)
    assert_allclose(got["kinetic"], 0.0, atol=0.0)  # at rest
    assert_allclose(got["total"], got["contact"], rtol=0, atol=0)
    # a shell that reaches past an end of the branch line takes the part of it that the line spans
    wide = _circle(frame, [r1], 0.5 * (r2 - r1))
    assert_allclose(wide["contact"], 0.5 * expected, rtol=1e-12)


def test_floor_and_lid_torque_counts_inside():
    """Monolayer mode: minus the base torque of the particles inside, as torque_base_inside."""
    x, tz = np.array([0.12, 0.2]), np.array([-0.3, -0.5])
    # a base contact on the particle's axis at (x, 0) with force (0, fy): torque x fy
    walls = {"id": [1, 2], "wall": [Wall.BASE, Wall.BASE], "fx": [0.0, 0.0], "fy": tz / x,
             "cx": x, "cy": [0.0, 0.0]}
    got = _circle(_frame(x, [0.0, 0.0], [0.005, 0.005], walls=walls), [0.11, 0.15, 0.24], 1e-4)
    assert_allclose(got["base"], [0.0, 0.3, 0.8], rtol=1e-13)
    assert_allclose(got["contact"], 0.0, atol=0.0)


# ---- (b) a rigidly rotating ring of particles ------------------------------------------
def _ring(n: int = 48, a: float = 0.005, omega0: float = 7.0, drive: float = 0.02):
    """n touching discs on one circle rotating rigidly, pressed between two rings by hoop and ring forces.

    Each disc takes a tangential force ``drive`` from the inner ring (on its surface, at R = rho0 - a) and
    gives it back to the outer ring (R_out = rho0 + a) with the torque balanced; neighbours push along their
    line of centres (hoop compression) and shear along it.
    """
    phi = 2 * np.pi * np.arange(n) / n
    half = np.pi / n
    rho0 = (a - 1e-5) / np.sin(half)  # neighbours overlap by 2e-5 m
    x, y = rho0 * np.cos(phi), rho0 * np.sin(phi)
    e_r, e_t = np.stack([np.cos(phi), np.sin(phi)], 1), np.stack([-np.sin(phi), np.cos(phi)], 1)
    v = omega0 * rho0 * e_t
    r_in, r_out = rho0 - a, rho0 + a
    f_in = drive * e_t + 0.3 * e_r  # inner ring: drive plus a push outward
    f_out = -drive * (r_in / r_out) * e_t - 0.3 * e_r
    walls = {"id": np.concatenate([np.arange(1, n + 1)] * 2),
             "wall": [Wall.INNER] * n + [Wall.OUTER] * n,
             "fx": np.concatenate([f_in[:, 0], f_out[:, 0]]), "fy": np.concatenate([f_in[:, 1], f_out[:, 1]]),
             "cx": np.concatenate([r_in * e_r[:, 0], r_out * e_r[:, 0]]),
             "cy": np.concatenate([r_in * e_r[:, 1], r_out * e_r[:, 1]])}
    pairs = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)
    b = np.stack([x[pairs[:, 0]] - x[pairs[:, 1]], y[pairs[:, 0]] - y[pairs[:, 1]]], 1)
    nb = b / np.linalg.norm(b, axis=1)[:, None]
    shear = np.stack([-nb[:, 1], nb[:, 0]], 1)
    forces = 2.0 * nb + 0.4 * shear  # on i: pushed away from j, and sheared
    frame = _frame(x, y, np.full(n, a), pairs, forces, walls, v=v, omega=np.full(n, omega0))
    return frame, rho0, r_in, r_out, n * drive * r_in


def test_rigidly_rotating_ring_carries_only_its_ring_torque():
    frame, rho0, r_in, r_out, torque = _ring()
    delta = 1e-4
    inside = np.linspace(r_in + 2 * delta, rho0 - 2 * delta, 4)
    beyond = np.linspace(rho0 + 2 * delta, r_out - 2 * delta, 4)
    got = _circle(frame, np.concatenate([inside, beyond]), delta)
    # hoop forces join centres on one circle: however far their branch lines dip inside it, they cross
    # no circle net, and the rigid rotation streams nothing across one (v_r = 0)
    assert_allclose(got["contact"], torque, rtol=1e-12)
    assert_allclose(got["kinetic"], 0.0, atol=1e-15)
    # the shell over the ring of centres holds the whole ring and still sees the same torque
    assert_allclose(_circle(frame, [rho0], 0.5 * (rho0 - r_in))["total"], torque, rtol=1e-12)
    # and no branch line's moment is lost on the way: each pair contributes nothing net
    lo, hi, _ = branch_segments(Snapshot.of(frame))
    assert np.sum(hi - lo < 1e-12) == 48


def test_streaming_flux_of_angular_momentum():
    """Particles on one circle moving out and in, each carrying more angular momentum outward than in."""
    n, rho0, m, a = 40, 0.17, 2e-3, 0.005
    phi = 2 * np.pi * np.arange(n) / n
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    v_r, v_t, w = 0.3 * sign, 0.5 + 0.1 * sign, 2.0 + 4.0 * sign
    v = np.stack([v_r * np.cos(phi) - v_t * np.sin(phi), v_r * np.sin(phi) + v_t * np.cos(phi)], 1)
    frame = _frame(rho0 * np.cos(phi), rho0 * np.sin(phi), np.full(n, a), v=v, omega=w, mass=m)
    delta = 0.002
    got = _circle(frame, [rho0 - 0.01, rho0, rho0 + 0.01], delta)
    inertia = 0.4 * m * a**2  # the scene's inertia: sphere
    # relative to the shell's mean u = 0.5 m/s and spin 2 rad/s: m v_r r (v_t - u) + I v_r (w - w_bar)
    expected = n * (m * 0.3 * rho0 * 0.1 + inertia * 0.3 * 4.0) / (2 * delta)
    assert_allclose(got["kinetic"], [0.0, expected, 0.0], rtol=1e-12, atol=1e-15)


# ---- (c) a random packing in static equilibrium ------------------------------------------
def _equilibrium_packing(seed: int = 3, drive: float = 0.05):
    """A jittered, slightly polydisperse packing between two rings, with contact forces that balance it.

    Each particle touching the inner ring takes the tangential force ``drive`` from it (its normal part is
    free); the pair forces and the outer ring's forces follow from the force and torque balance of every
    particle, solved by least squares (the system is underdetermined, so an exact solution exists where
    every particle has contacts enough; the residual is checked).
    """
    rng = np.random.default_rng(seed)
    a0, R, R_out = 0.005, 0.05, 0.09
    s = 1.95 * a0
    ii, jj = np.meshgrid(np.arange(-20, 21), np.arange(-20, 21))
    pts = np.stack([(ii + 0.5 * (jj % 2)) * s, jj * s * np.sqrt(3) / 2], -1).reshape(-1, 2)
    pts = pts + rng.uniform(-0.03, 0.03, pts.shape) * a0
    radius = a0 * rng.uniform(0.98, 1.02, len(pts))
    r = np.hypot(pts[:, 0], pts[:, 1])
    keep = (r > R + 0.75 * a0) & (r < R_out - 0.75 * a0)
    pts, radius, r = pts[keep], radius[keep], r[keep]
    n = len(pts)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    i, j = np.nonzero(np.triu(d < radius[:, None] + radius[None], 1))
    b = pts[i] - pts[j]
    dist = np.linalg.norm(b, axis=1)
    nhat = b / dist[:, None]
    c_pair = pts[i] - nhat * (radius[i] - 0.5 * (radius[i] + radius[j] - dist))[:, None]
    inn, out = np.flatnonzero(r - radius < R), np.flatnonzero(r + radius > R_out)
    e_in, e_out = pts[inn] / r[inn, None], pts[out] / r[out, None]
    c_in, c_out = R * e_in, R_out * e_out
    t_in = np.stack([-e_in[:, 1], e_in[:, 0]], 1)
    # unknowns: pair forces on i (2 each), outer ring forces (2 each), inner ring normal forces (1 each)
    n_u = 2 * len(i) + 2 * len(out) + len(inn)
    A, rhs = np.zeros((3 * n, n_u)), np.zeros(3 * n)

    def add(p, col, direction, point):
        # a unit force along `direction` at `point` on particle p, scaled by unknown `col`
        A[3 * p, col] += direction[0]
        A[3 * p + 1, col] += direction[1]
        lever = point - pts[p]
        A[3 * p + 2, col] += lever[0] * direction[1] - lever[1] * direction[0]

    for k in range(len(i)):
        for comp in range(2):
            e = np.eye(2)[comp]
            add(i[k], 2 * k + comp, e, c_pair[k])
            add(j[k], 2 * k + comp, -e, c_pair[k])
    base = 2 * len(i)
    for k, p in enumerate(out):
        for comp in range(2):
            add(p, base + 2 * k + comp, np.eye(2)[comp], c_out[k])
    base += 2 * len(out)
    for k, p in enumerate(inn):
        add(p, base + k, e_in[k], c_in[k])
        lever = c_in[k] - pts[p]
        moment = lever[0] * t_in[k, 1] - lever[1] * t_in[k, 0]
        rhs[3 * p:3 * p + 3] -= drive * np.array([t_in[k, 0], t_in[k, 1], moment])
    sol = np.linalg.lstsq(A, rhs, rcond=None)[0]
    assert np.max(np.abs(A @ sol - rhs)) < 1e-12 * drive, "the constructed packing is not in equilibrium"
    f_pair = sol[:2 * len(i)].reshape(-1, 2)
    f_out = sol[2 * len(i):2 * len(i) + 2 * len(out)].reshape(-1, 2)
    f_in = drive * t_in + sol[2 * len(i) + 2 * len(out):, None] * e_in
    walls = {"id": np.concatenate([inn, out]) + 1, "wall": [Wall.INNER] * len(inn) + [Wall.OUTER] * len(out),
             "fx": np.concatenate([f_in[:, 0], f_out[:, 0]]), "fy": np.concatenate([f_in[:, 1], f_out[:, 1]]),
             "cx": np.concatenate([c_in[:, 0], c_out[:, 0]]), "cy": np.concatenate([c_in[:, 1], c_out[:, 1]])}
    frame = _frame(pts[:, 0], pts[:, 1], radius, np.stack([i, j], 1), f_pair, walls)
    return frame, R, R_out, len(inn) * drive * R


def test_static_packing_carries_the_ring_torque_through_every_circle():
    frame, R, R_out, torque = _equilibrium_packing()
    assert torque > 0 and len(frame.contacts) > 2 * len(frame.atoms)
    radii = np.linspace(R + 1e-4, R_out - 1e-4, 157)
    for delta in (1e-6, 0.002):  # the exact circles, and shells of 0.4 d
        rho = radii[(radii - delta > R) & (radii + delta < R_out)]
        got = _circle(frame, rho, delta)
        assert_allclose(got["contact"], torque, rtol=1e-11)
        assert_allclose(got["total"], torque, rtol=1e-11)
    # the torque the inner ring puts in is the one the outer ring takes out
    snap = Snapshot.of(frame)
    assert_allclose(snap.wall_torque_sum(Wall.INNER), torque, rtol=1e-13)
    assert_allclose(-snap.wall_torque_sum(Wall.OUTER), torque, rtol=1e-11)


def test_shell_must_have_a_width():
    with pytest.raises(ValueError, match="half-width"):
        CircleTorque(SCENE, np.array([0.15]), 0.0)
    # by default half a diameter, less for a circle nearer a ring than that (each circle its own)
    assert CircleTorque(SCENE, np.array([0.15])).delta == pytest.approx([0.5 * SCENE.diameter])
    assert CircleTorque(SCENE, np.array([0.102, 0.2])).delta == pytest.approx([0.002, 0.5 * SCENE.diameter])


# ---- a real run ---------------------------------------------------------------------------
def test_tiny_run_has_finite_circle_torques(tiny_run):
    bins, _, summary = analyse(load_run(tiny_run, TINY_ANALYSIS))
    cols = list(bins.columns)
    assert cols[cols.index("torque_profile_err") + 1:][:5] == ["r_circle", "torque_circle", "torque_circle_err",
                                                               "torque_sampled", "torque_sampled_err"]
    assert np.isfinite(bins["torque_circle"]).all() and np.isfinite(bins["torque_sampled"]).all()
    # each circle on a chunk edge within d/20 of its bin's middle
    scene = load_run(tiny_run, TINY_ANALYSIS).scene
    k = (bins["r_circle"] - scene.circle_chunk_lo) / scene.circle_chunk_width
    assert_allclose(k, np.round(k), atol=1e-9)
    assert (abs(bins["r_circle"] - bins["r_mid"]) <= 0.05 * scene.diameter + 1e-12).all()
    # an error wherever the Lätzel profile has one (same steady window, same block rule)
    assert (np.isfinite(bins["torque_circle_err"]) == np.isfinite(bins["torque_profile_err"])).all()
    tb = summary["torque_balance"]
    # the circle's mean and chi^2 where the profile's are computed (4 snapshots: too few blocks for errors)
    for key in ("mean", "mean_err", "chi2_dof"):
        assert (f"circle_{key}" in tb) == ("chi2_dof" in tb)
        assert f"circle_{key}" not in tb or np.isfinite(tb[f"circle_{key}"])
        assert (f"sampled_{key}" in tb) == ("chi2_dof" in tb)
    # the engine samples the circles, so the verdict is on them
    assert tb["measure"] == "torque_sampled"


@pytest.mark.engine
@pytest.mark.parametrize("monolayer", [False, True], ids=["2d", "monolayer"])
def test_angular_momentum_changes_by_the_wall_torques(tmp_path, monolayer):
    """dL/dt = torque_inner + torque_outer (+ torque_base): the walls are the only outside torques.

    A snapshot and a ring-torque sample at every step of a real run: velocity
    Verlet advances L from step k-1 to k by dt (T_{k-1} + T_k) / 2, so the
    trapezoid of the sampled torques must give L(t) - L(0). Checks the
    angular momentum (orbital plus spin; without the spin it fails), the
    torques' signs and contact points, and that contacts between particles
    leave L unchanged. What is left, 2e-4 of the change, is the contact points
    taken on the wall's surface rather than inside the overlap.
    """
    dt = make_scene(**TINY).timestep
    over = dict(TINY, time=300 * dt, sample_interval=dt, transient=10 * dt)
    if monolayer:
        over.update(mode="monolayer", floor_friction=0.5)
    scene = make_scene(**over)
    run = run_scene(scene, tmp_path / "run")
    ts = RunAnalysis(load_run(run, analysis_of(scene))).run().timeseries
    t, L = ts["time"].to_numpy(), ts["angular_momentum"].to_numpy()
    torque = np.nan_to_num((ts["torque_inner"] + ts["torque_outer"] + ts["torque_base"]).to_numpy())
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (torque[:-1] + torque[1:]) * np.diff(t))])
    change = L - L[0]
    assert np.abs(change).max() > 1e-6  # the inner ring has spun the grains up
    assert np.abs(change - integral).max() < 1e-3 * np.abs(change).max()


@pytest.mark.engine
def test_sampled_contact_is_the_snapshots_at_the_snapshot_steps(tmp_path):
    """Sampled at the snapshot steps only, the engine's chunk sums give the circle torque of the dumped forces.

    Newton's law for the particles inside a circle: the inner ring's torque
    less the torque every particle inside takes from all forces on it (summed
    by the engine in chunks, weighted by the shell-averaged step at the
    chunk's middle in the analysis) is what the contacts carry through the
    circle. The same sum over the dumped per-particle forces, each particle
    weighted at its chunk's middle, must give it to the file's ten digits: that
    pins the chunks' geometry, the per-chunk torque (about the chunk's centre
    of mass, plus x_cm x F, plus the particles' own) and the alignment of the
    samples with the snapshots. With each particle weighted at its own radius
    the difference is bounded by the chunk width over the shell width. The
    snapshots' own branch-line sums agree within a few per cent only: LAMMPS's
    ``pair/local`` recomputes each contact's force after the step (its
    tangential history already updated), 1-3 % off the forces the integrator used.
    """
    scene = make_scene(**TINY)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    deck = run_dir / "deck.lmp"
    text = re.sub(r"variable n_torque  equal \d+", f"variable n_torque  equal {scene.sample_every}", deck.read_text())
    text = re.sub(r"variable n_tq_rep  equal \d+", "variable n_tq_rep  equal 1", text)
    deck.write_text(text.replace("v_fx_ring v_fy_ring ", "v_fx_ring v_fy_ring fx fy ", 1))
    record_edits(run_dir)
    run_engine(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
               n_atoms=packing.n, meta_path=run_dir / "run.json")
    a = RunAnalysis(load_run(run_dir, TINY_ANALYSIS)).run()
    times = a.timeseries["time"].to_numpy()
    table, tz = a.run_dir.circle_sums(times)
    inner = a.run_dir.ring_torques(times)["torque_inner"].to_numpy()
    rho, delta = a.circle.radii, a.circle.delta
    sampled = inner[1:, None] - sampled_contact(tz[1:], table.r_lo, table.r_hi, rho, delta)
    width = table.r_hi[0] - table.r_lo[0]
    at_middle, at_radius, spread = [], [], []
    for _, names, v in list(read_dump(run_dir / "atoms.dump"))[1:]:
        col = {n: v[:, names.index(n)] for n in ("x", "y", "fx", "fy", "tqz")}
        tau = col["x"] * col["fy"] - col["y"] * col["fx"] + col["tqz"]
        r = np.hypot(col["x"], col["y"])
        middle = table.r_lo[0] + (np.floor((r - table.r_lo[0]) / width) + 0.5) * width
        at_middle.append(tau @ shell_step(rho[None, :] - middle[:, None], delta[None, :]))
        at_radius.append(tau @ shell_step(rho[None, :] - r[:, None], delta[None, :]))
        spread.append(np.abs(tau) @ ((np.abs(rho[None, :] - r[:, None]) < delta[None, :] + width) * width
                                     / (4 * delta[None, :])))
    scale = np.abs(inner[1:]).max()
    expected = inner[1:, None] - np.array(at_middle)
    assert scale > 0 and np.abs(expected).max() > 0.1 * scale
    assert_allclose(sampled, expected, rtol=0, atol=1e-8 * scale)
    # each particle at its own radius: within the chunk-width bound
    exact = inner[1:, None] - np.array(at_radius)
    assert (np.abs(sampled - exact) <= np.array(spread) + 1e-8 * scale).all()
    branch = a.circle.parts()
    assert_allclose(exact, (branch["contact"] + branch["base"])[1:], rtol=0, atol=0.05 * scale)
