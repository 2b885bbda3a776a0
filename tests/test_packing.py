"""Initial packings: target solid fraction, no overlaps, inside the gap."""

import numpy as np
import pytest

from shearcell.packing import initial_velocities, max_solid_fraction, pack

from conftest import make_scene


@pytest.mark.parametrize("packing,alpha", [("triangular", 0.73), ("triangular", 0.77),
                                           ("triangular", 0.81), ("circular", 0.75)])
def test_packing_hits_target_without_overlap(packing, alpha):
    scene = make_scene(packing=packing, solid_fraction=alpha)
    p = pack(scene)
    assert abs(p.solid_fraction - alpha) < 0.005
    assert abs(p.n * np.pi * scene.radius**2 / scene.annulus_area - p.solid_fraction) < 1e-12
    d = np.hypot(p.x[:, None] - p.x[None], p.y[:, None] - p.y[None])
    np.fill_diagonal(d, np.inf)
    assert d.min() >= scene.diameter * (1 - 1e-9)
    rho = np.hypot(p.x, p.y)
    assert rho.min() >= scene.inner_radius + scene.radius - 1e-12
    assert rho.max() <= scene.outer_radius - scene.radius + 1e-12


def test_reachable_limits_match_thesis():
    """Thesis 3.4: triangular reaches ~0.85, circular ~0.78."""
    assert 0.82 < max_solid_fraction(make_scene(packing="triangular")) < 0.88
    assert 0.75 < max_solid_fraction(make_scene(packing="circular")) < 0.80


def test_unreachable_target_is_an_error():
    with pytest.raises(ValueError, match="scene.solid_fraction"):
        pack(make_scene(packing="circular", solid_fraction=0.81))


def test_velocities_reproducible_and_momentum_free():
    v1, v2 = initial_velocities(500, 0.1, 7), initial_velocities(500, 0.1, 7)
    assert np.array_equal(v1, v2)
    assert np.abs(v1.mean(axis=0)).max() < 1e-15
    assert 0.09 < v1.std() < 0.11
    assert not np.array_equal(v1, initial_velocities(500, 0.1, 8))


@pytest.mark.parametrize("dist,alpha,seed", [("bimodal", 0.81, 1), ("bimodal", 0.73, 2), ("monodisperse", 0.77, 1)])
def test_random_packing_hits_target_without_overlap(dist, alpha, seed):
    scene = make_scene(packing="random", size_distribution=dist, solid_fraction=alpha, seed=seed)
    p = pack(scene)
    assert abs(p.solid_fraction - alpha) < 0.002
    assert abs(np.sum(np.pi * p.radius**2) / scene.annulus_area - p.solid_fraction) < 1e-12
    small = np.isclose(p.radius, 0.5 * scene.small_diameter)
    if dist == "bimodal":
        assert abs(small.mean() - scene.small_fraction) < 0.01
        assert np.allclose(p.radius[~small], scene.radius)
    # no overlap beyond the tolerance, all inside the gap
    d = np.hypot(p.x[:, None] - p.x[None], p.y[:, None] - p.y[None]) - (p.radius[:, None] + p.radius[None])
    np.fill_diagonal(d, np.inf)
    assert d.min() > -2e-4 * scene.diameter
    rho = np.hypot(p.x, p.y)
    assert (rho - p.radius).min() > scene.inner_radius - 2e-4 * scene.diameter
    assert (rho + p.radius).max() < scene.outer_radius + 2e-4 * scene.diameter
    # isotropic: no preferred direction (a lattice would have six)
    angle = np.arctan2(p.y, p.x)
    assert abs(np.mean(np.cos(angle))) < 0.1 and abs(np.mean(np.sin(angle))) < 0.1


def test_random_packing_reproducible_per_seed():
    scene = make_scene(packing="random", size_distribution="bimodal", solid_fraction=0.6)
    a, b = pack(scene), pack(scene)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.radius, b.radius)
    c = pack(make_scene(packing="random", size_distribution="bimodal", solid_fraction=0.6, seed=9))
    assert not np.array_equal(a.x, c.x)
