"""Initial packings: target solid fraction, no overlaps, inside the gap."""

import numpy as np
import pytest

from shearcell import config as sc_config
from shearcell.config import ConfigError
from shearcell.errors import PackingError
from shearcell.packing import (RANDOM_BULK, RANDOM_MAX, RANDOM_WALL_LOSS, initial_velocities, max_solid_fraction,
                               pack, random_packing)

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


#: The highest solid fraction random_packing's own loop reached, max over seeds 1-3 (bisection to 0.004), by
#: (size mix, gap / d, inner radius / d): the measurements behind packing.RANDOM_BULK and RANDOM_WALL_LOSS.
REACHED = [
    ({}, 3, 10, 0.7844), ({}, 3, 5, 0.7886), ({}, 3, 20, 0.7844), ({}, 4, 10, 0.7844), ({}, 5, 10, 0.7928),
    ({}, 6, 10, 0.797), ({}, 8, 10, 0.8181), ({}, 10, 10, 0.8266),
    ({"size_distribution": "bimodal"}, 3, 10, 0.7548), ({"size_distribution": "bimodal"}, 4, 10, 0.7886),
    ({"size_distribution": "bimodal"}, 5, 10, 0.8013), ({"size_distribution": "bimodal"}, 5, 5, 0.8013),
    ({"size_distribution": "bimodal"}, 6, 10, 0.8055), ({"size_distribution": "bimodal"}, 10, 10, 0.8181),
    ({"size_distribution": "uniform", "size_spread": 0.2}, 3, 10, 0.7717),
    ({"size_distribution": "uniform", "size_spread": 0.2}, 6, 10, 0.8013),
    ({"size_distribution": "uniform", "size_spread": 0.4}, 5, 10, 0.8013),
    ({"size_distribution": "uniform", "size_spread": 0.4}, 6, 10, 0.8097),
    ({"size_distribution": "lognormal", "size_spread": 0.2}, 5, 10, 0.7928),
]


@pytest.mark.parametrize("mix, gap, inner, reached", REACHED)
def test_the_random_limit_is_above_what_the_placement_reached(mix, gap, inner, reached):
    """The narrow-gap limit refuses no placement that was made: an upper envelope of the measurements (the
    cap RANDOM_MAX, older and lower from about 5 d up, stays the limit there)."""
    scene = make_scene(packing="random", gap=gap * 0.01, inner_radius=inner * 0.01, **mix)
    envelope = RANDOM_BULK - RANDOM_WALL_LOSS / gap
    assert envelope >= reached - 1e-9
    assert max_solid_fraction(scene) == pytest.approx(min(RANDOM_MAX, envelope))


def test_a_random_target_above_the_narrow_gap_limit_cannot_be_placed():
    """Just above the limit in a 3 d gap (where the monodisperse placement reaches most), the placement's own
    loop fails: the start-up refusal refuses nothing that could run."""
    cell = dict(packing="random", gap=0.03, inner_radius=0.05)  # the smoke cell's ring: fewer grains, quicker
    limit = max_solid_fraction(make_scene(**cell))
    assert 0.78 < limit < 0.795
    with pytest.raises(PackingError, match="kept overlaps"):  # seed 3 reached the most there (0.789)
        random_packing(make_scene(**cell, solid_fraction=round(limit + 0.006, 4), seed=3))


@pytest.mark.parametrize("over, diameters, limit", [
    ({"size_distribution": "bimodal", "solid_fraction": 0.81}, 3, "0.789"),
    ({"size_distribution": "monodisperse", "solid_fraction": 0.80}, 3, "0.789"),
    ({"size_distribution": "uniform", "size_spread": 0.2, "solid_fraction": 0.81}, 4, "0.802")])
def test_a_random_target_a_narrow_gap_cannot_hold_is_refused_at_start_up(over, diameters, limit):
    """Bimodal discs at 0.81 in a 3 d gap (issue 31) and the like: one line naming scene.solid_fraction, the
    gap in diameters and the limit, before anything runs."""
    cfg = {"scene": {"gap": diameters * 0.01, "packing": "random", **over},
           "studies": {"s": {"vary": {"seed": [1]}}}}
    with pytest.raises(ConfigError) as info:
        sc_config.expand(sc_config.with_defaults(cfg))
    message = str(info.value)
    assert message.startswith(f"config key studies.s run seed1: scene.solid_fraction = {over['solid_fraction']:g} "
                              f"is above what a random packing reaches in a gap of {diameters} diameters")
    assert f"allowed: solid_fraction <= {limit}, or a wider gap" in message and "\n" not in message
    # a wider gap holds it
    sc_config.expand(sc_config.with_defaults({**cfg, "scene": {**cfg["scene"], "gap": 0.15}}))
