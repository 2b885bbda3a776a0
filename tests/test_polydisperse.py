"""Continuous size distributions (issue 21, item 2): their moments, the packing, a real run."""

import numpy as np
import pytest

from shearcell import config as sc_config
from shearcell.config import ConfigError
from shearcell.packing import pack, sample_diameters

from conftest import TINY, make_scene, run_scene


@pytest.mark.parametrize("dist,spread", [("uniform", 0.2), ("uniform", 0.5), ("lognormal", 0.15), ("lognormal", 0.4)])
def test_the_moments_are_those_of_the_sampled_diameters(dist, spread):
    s = make_scene(size_distribution=dist, size_spread=spread, packing="random")
    d = sample_diameters(s, 400_000, np.random.default_rng(0))
    lo, hi = s.diameter_range
    assert d.min() >= lo * (1 - 1e-12) and d.max() <= hi * (1 + 1e-12)
    for k in (1, 2, 3):
        assert np.mean(d**k) == pytest.approx(s.diameter_moment(k), rel=3e-3)
    assert s.small_diameter == pytest.approx(lo)
    assert s.mean_particle_area == pytest.approx(np.pi / 4 * np.mean(d**2), rel=3e-3)


def test_a_random_packing_of_uniform_sizes_reaches_its_solid_fraction_without_overlaps():
    s = make_scene(size_distribution="uniform", size_spread=0.3, packing="random", solid_fraction=0.78)
    p = pack(s)
    assert p.solid_fraction == pytest.approx(0.78, abs=1e-3)  # to one particle
    lo, hi = s.diameter_range
    assert 2 * p.radius.min() >= lo and 2 * p.radius.max() <= hi
    assert np.ptp(2 * p.radius) > 0.95 * (hi - lo)  # the sizes spread over the range
    dx = p.x[:, None] - p.x[None, :]
    dy = p.y[:, None] - p.y[None, :]
    gap = np.hypot(dx, dy) - (p.radius[:, None] + p.radius[None, :])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > -1e-3 * s.diameter


def test_the_time_step_follows_the_smallest_particle_and_other_scenes_keep_their_hash():
    wide = make_scene(size_distribution="uniform", size_spread=0.5, packing="random")
    mono = make_scene()
    assert wide.timestep == pytest.approx(mono.timestep * 0.5, rel=1e-9)  # t_c grows with the radius
    assert "size_spread" not in mono.simulation_parameters()
    assert "size_spread" in wide.simulation_parameters()
    # the default study's alpha = 0.77 at 10 s, as rendered before size_spread existed (main bbe2f8c)
    assert make_scene(solid_fraction=0.77, time=10).hash == sc_config.scene_from(
        "test", "r", {"solid_fraction": 0.77, "time": 10}).hash


def test_a_continuous_distribution_on_a_lattice_is_refused_in_one_line():
    cfg = {"studies": {"s": {"scene": {"size_distribution": "lognormal"}, "vary": {"solid_fraction": [0.8]}}}}
    with pytest.raises(ConfigError) as err:
        sc_config.expand(cfg)
    assert "scene.packing" in str(err.value) and "lognormal" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.engine
def test_a_polydisperse_run_is_analysed(tmp_path):
    from shearcell import load_run
    from shearcell.analysis import analyse

    scene = make_scene(**{**TINY, "size_distribution": "lognormal", "size_spread": 0.2, "packing": "random",
                          "solid_fraction": 0.7})
    run_dir = run_scene(scene, tmp_path / "run")
    bins, ts, summary = analyse(load_run(run_dir, scene.analysis_parameters()))
    assert summary["status"] == "ok" and np.isfinite(bins["sigma_T"]).all()
    frame = next(iter(load_run(run_dir, scene.analysis_parameters()).frames()))
    lo, hi = scene.diameter_range
    d = 2 * frame.atoms["radius"].to_numpy()
    assert d.min() >= lo * (1 - 1e-9) and d.max() <= hi * (1 + 1e-9) and np.ptp(d) > 0.5 * (hi - lo)
