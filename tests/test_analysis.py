"""Analysis pieces on constructed cases: kinetic stress, shear rates, shear band, torque balance."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from shearcell import binning, stats, steady
from shearcell.analysis.fields import (angular_momentum, bin_sums, kinetic_stress, local_shear_rate,
                                      shear_band_width)
from shearcell.analysis.torque import gap_torque, torque_balance

from conftest import make_scene


def test_rigid_rotation_has_zero_local_shear_rate():
    r = np.linspace(0.1, 0.25, 13)
    assert_allclose(local_shear_rate(r, 3.0 * r), 0.0, atol=1e-12)


def test_local_shear_rate_of_couette_profile():
    """u = C/r (Newtonian Couette, no rigid part): |du/dr - u/r| / 2 = C / r^2."""
    r = np.linspace(0.1, 0.25, 2001)
    gamma = local_shear_rate(r, 0.02 / r)
    assert_allclose(gamma[5:-5], 0.02 / r[5:-5] ** 2, rtol=1e-5)


def test_shear_band_width_of_exponential_profile():
    x = np.arange(13) + 0.5
    assert_allclose(shear_band_width(x, 0.3 * np.exp(-x / 2.5)), 2.5, rtol=1e-9)
    assert np.isnan(shear_band_width(x, np.full(13, 1e-4)))


def test_angular_momentum_of_a_rigid_rotation():
    """Discs turning with the cell as one body at w: L = w sum (m r^2 + I), I = m a^2 / 2 (sphere 2/5)."""
    rng = np.random.default_rng(3)
    n, w = 50, 2.5
    r, phi = rng.uniform(0.05, 0.11, n), rng.uniform(0, 2 * np.pi, n)
    a, m = rng.uniform(0.002, 0.004, n), rng.uniform(1e-3, 2e-3, n)
    x, y = r * np.cos(phi), r * np.sin(phi)
    atoms = pd.DataFrame({"x": x, "y": y, "vx": -w * y, "vy": w * x, "omega": np.full(n, w), "mass": m, "radius": a})
    for inertia, k in (("disc", 0.5), ("sphere", 0.4)):
        assert_allclose(angular_momentum(atoms, inertia), w * np.sum(m * r ** 2 + k * m * a ** 2), rtol=1e-12)
    # an outward flow carries none; a counter-rotation flips the sign
    assert angular_momentum(atoms.assign(vx=w * x, vy=w * y, omega=0.0), "disc") == pytest.approx(0, abs=1e-18)
    flipped = atoms.assign(vx=w * y, vy=-w * x, omega=-w)
    assert_allclose(angular_momentum(flipped, "disc"), -angular_momentum(atoms, "disc"), rtol=1e-12)


def test_kinetic_stress_of_velocity_fluctuations():
    """Particles on one circle, u_theta = 0.5 m/s +- 0.1 m/s: sigma^k_tt = sum m dv^2 / (A h)."""
    scene = make_scene(inner_radius=0.1, gap=0.15, n_bins=3)
    edges = binning.bin_edges(0.1, 0.25, 3)
    n = 40
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rho = 0.175  # middle of the middle bin: each disc lies wholly in it
    dv = np.where(np.arange(n) % 2 == 0, 0.1, -0.1)
    vt = 0.5 + dv
    df = pd.DataFrame({"id": np.arange(1, n + 1), "radius": 0.005, "mass": 2e-3,
                       "x": rho * np.cos(phi), "y": rho * np.sin(phi),
                       "vx": -vt * np.sin(phi), "vy": vt * np.cos(phi),
                       "mxx": 0.0, "mxy": 0.0, "myx": 0.0, "myy": 0.0})
    kin = bin_sums(df, scene, edges)["kin"][None]
    k = kinetic_stress(kin, binning.bin_areas(edges), 0.01)
    expected = n * 2e-3 * 0.1**2 / (binning.bin_areas(edges)[1] * 0.01)
    assert_allclose(k["tt"][0], [0.0, expected, 0.0], atol=1e-12)
    assert_allclose(k["rr"][0], 0.0, atol=1e-12)
    assert_allclose(k["rt"][0], 0.0, atol=1e-12)


def _me(values, errors):
    values = np.asarray(values, float)
    return stats.MeanError(values, np.asarray(errors, float), np.full(values.shape, 100.0),
                           np.ones(values.shape, int))


def test_torque_balance_passes_a_flat_profile_and_fails_a_step():
    rng = np.random.default_rng(1)
    flat = 1.0 + 0.05 * rng.normal(size=13)
    ok = torque_balance(_me(flat, np.full(13, 0.05)), _me(1.0, 0.05), _me(-1.0, 0.05), False)
    assert ok["balance"] == "ok" and not ok["reasons"]
    assert_allclose(ok["inner_over_outer"], 1.0)
    step = np.where(np.arange(13) < 6, 1.0, 2.0)
    bad = torque_balance(_me(step, np.full(13, 0.05)), _me(1.0, 0.05), _me(-2.0, 0.05), True)
    assert bad["balance"] == "fails"
    text = " ".join(bad["reasons"])
    assert "not constant" in text and "ring torques do not cancel" in text and "not yet steady" in text
    # with floor friction the base torque closes the ring balance
    based = torque_balance(_me(flat, np.full(13, 0.05)), _me(1.0, 0.05), _me(-0.7, 0.05), False,
                           _me(-0.3, 0.02))
    assert based["balance"] == "ok" and based["torque_base"] == -0.3
    unbased = torque_balance(_me(flat, np.full(13, 0.05)), _me(1.0, 0.05), _me(-0.7, 0.05), False)
    assert "ring torques do not cancel" in " ".join(unbased["reasons"])
    few = torque_balance(stats.MeanError(flat, np.full(13, 0.05), np.full(13, 3.0), np.ones(13, int)),
                         _me(1.0, 0.05), _me(-1.0, 0.05), False)
    assert "too few independent samples" in " ".join(few["reasons"])


def test_angular_momentum_rate_names_a_spin_down():
    """A flow losing angular momentum at the rate the rings fail to cancel by: the reason says so."""
    rng = np.random.default_rng(4)
    t = np.linspace(2.0, 10.0, 161)
    noise = 2e-6
    L = 1e-4 - 1.6e-6 * t + noise * rng.normal(size=t.size)  # spinning down at 1.6 uN m
    tr = steady.trend(t, L)
    rate, err = tr.rate, tr.error
    assert_allclose(err, np.sqrt(2) * noise / 8.0, rtol=0.2)
    assert abs(rate + 1.6e-6) < 3 * err
    assert tr.z == -rate / err and tr.z > 2  # first minus last, as the drift test's
    flat = np.full(13, 9e-6)
    out = torque_balance(_me(flat, np.full(13, 3e-7)), _me(9e-6, 2e-7), _me(-7.4e-6, 2e-7), False,
                         spin=(rate, err))
    assert out["angular_momentum_rate"] == rate and out["angular_momentum_rate_err"] == err
    (why,) = out["reasons"]
    assert why.startswith("ring torques do not cancel") and "angular momentum changes at -1.6e-06" in why
    assert np.isnan(steady.trend(t[:2], L[:2]).z)  # too few snapshots
    assert steady.trend(t, np.ones_like(t)).z == 0  # a constant window has not changed


def test_gap_torque_keeps_the_correlation_between_bins():
    rng = np.random.default_rng(2)
    n, nb = 4000, 13
    common = 1.0 + 0.2 * rng.normal(size=(n, 1))
    # every bin sees the same fluctuation (one force chain spanning the gap): no gain from 13 bins
    same = np.repeat(common, nb, axis=1)
    gap = gap_torque(same, stats.block_mean(same))
    assert_allclose(gap.mean, common.mean(), rtol=1e-12)
    assert_allclose(gap.error, 0.2 / np.sqrt(n), rtol=0.1)
    # independent bins: the error of the mean over bins is sqrt(13) times smaller
    indep = 1.0 + 0.2 * rng.normal(size=(n, nb))
    gap = gap_torque(indep, stats.block_mean(indep))
    assert_allclose(gap.error, 0.2 / np.sqrt(n * nb), rtol=0.1)
    # and the balance reports that error, not the independent-bin one
    tb = torque_balance(stats.block_mean(same), _me(1.0, 0.05), _me(-1.0, 0.05), False,
                        gap=gap_torque(same, stats.block_mean(same)))
    assert_allclose(tb["profile_mean_err"], 0.2 / np.sqrt(n), rtol=0.1)
