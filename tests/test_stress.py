"""Force moments, polar rotation and invariants against analytic results."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from shearcell import stress
from shearcell.analysis.fields import bin_stress


def _frames(x, y, radius, pairs, forces):
    atoms = pd.DataFrame({"id": np.arange(1, len(x) + 1), "radius": radius, "x": x, "y": y})
    i, j = pairs[:, 0], pairs[:, 1]
    contacts = pd.DataFrame({"i": i + 1, "j": j + 1, "fx": forces[:, 0], "fy": forces[:, 1],
                             "bx": x[i] - x[j], "by": y[i] - y[j]})
    walls = pd.DataFrame({k: [] for k in ("id", "wall", "fx", "fy", "cx", "cy")})
    return atoms, contacts, walls


def test_single_contact_with_tangential_force():
    a, overlap, F, T = 0.005, 1e-4, 2.0, 0.5
    x = np.array([0.0, 2 * a - overlap])
    y = np.zeros(2)
    # force on particle 0: repulsion -F along x, tangential +T along y
    atoms, contacts, walls = _frames(x, y, np.full(2, a), np.array([[0, 1]]), np.array([[-F, T]]))
    m = stress.force_moments(atoms, contacts, walls)
    lever = a - overlap / 2
    assert_allclose(m[0], [[-F * lever, 0.0], [T * lever, 0.0]], atol=1e-15)
    assert_allclose(m[1], [[-F * lever, 0.0], [T * lever, 0.0]], atol=1e-15)


def test_hexagonal_lattice_under_uniform_compression():
    """Every contact carries normal force F: M = -3/2 F s I, sigma = sqrt(3) F / (s h)."""
    a, s, F, h = 0.005, 0.0099, 3.0, 0.01
    pts = [(i + 0.5 * (j % 2), j * np.sqrt(3) / 2) for j in range(-6, 7) for i in range(-6, 7)]
    x, y = (np.array(p) * s for p in zip(*pts))
    d = np.hypot(x[:, None] - x[None], y[:, None] - y[None])
    i, j = np.nonzero(np.triu(d < 2 * a, k=1))
    n = np.stack([x[i] - x[j], y[i] - y[j]], 1) / d[i, j][:, None]
    atoms, contacts, walls = _frames(x, y, np.full(x.size, a), np.stack([i, j], 1), F * n)
    m = stress.force_moments(atoms, contacts, walls)
    interior = np.bincount(np.concatenate([i, j]), minlength=x.size) == 6
    assert interior.sum() > 50
    assert_allclose(m[interior], np.broadcast_to(-1.5 * F * s * np.eye(2), m[interior].shape), atol=1e-14)
    # a "bin" made of the interior particles, each owning its Voronoi cell
    polar = stress.to_polar(m[interior], x[interior], y[interior]).sum(axis=0)
    area = interior.sum() * np.sqrt(3) / 2 * s * s
    out = bin_stress(polar[None], np.array([area]), h)
    p = np.sqrt(3) * F / (s * h)
    assert_allclose([out["sigma_rr"][0], out["sigma_tt"][0]], [p, p], rtol=1e-12)
    assert_allclose(out["sigma_T"][0], 2 * p, rtol=1e-12)
    assert out["sigma_D"][0] < 1e-9 * p
    assert_allclose(out["deviatoric_fraction_3d"][0], 1 / (2 * np.sqrt(3)), rtol=1e-12)


def test_polar_rotation_of_known_tensors():
    m = np.array([[[1.0, 0.0], [0.0, 2.0]]])
    # at phi = 90 deg, e_r = y and e_theta = -x
    assert_allclose(stress.to_polar(m, np.array([0.0]), np.array([1.0]))[0], [[2.0, 0.0], [0.0, 1.0]], atol=1e-15)
    # pure radial tensor n (x) n at 30 deg is rr-only
    phi = np.pi / 6
    nvec = np.array([np.cos(phi), np.sin(phi)])
    out = stress.to_polar(np.outer(nvec, nvec)[None], np.array([np.cos(phi)]), np.array([np.sin(phi)]))
    assert_allclose(out[0], [[1.0, 0.0], [0.0, 0.0]], atol=1e-15)
    # a non-symmetric tensor keeps its rotation-invariant trace and antisymmetric part
    m = np.array([[[0.3, -1.2], [0.7, 2.0]]])
    out = stress.to_polar(m, np.array([0.4]), np.array([-0.9]))[0]
    assert_allclose(np.trace(out), 2.3)
    assert_allclose(out[0, 1] - out[1, 0], m[0, 0, 1] - m[0, 1, 0])


@pytest.mark.parametrize("tau", [1.0, 37.5])
def test_invariants_of_pure_shear_and_isotropic_states(tau):
    assert_allclose(stress.deviatoric(0.0, 0.0, tau), tau)
    assert_allclose(stress.trace(0.0, 0.0), 0.0)
    assert_allclose(stress.deviatoric(2 * tau, 0.0, 0.0), tau)
    assert_allclose(stress.deviatoric_3d(tau, tau, 0.0), tau / np.sqrt(3))
