"""Lätzel weights: analytic cases."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from shearcell import binning

EDGES = np.array([0.10, 0.12, 0.14, 0.16])


@pytest.mark.parametrize("method", ["exact", "chord"])
def test_particle_inside_one_bin_has_weight_one(method):
    w = binning.weights(np.array([0.13]), np.array([0.005]), EDGES, method)
    assert_allclose(w, [[0.0, 1.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("method", ["exact", "chord"])
def test_particle_straddling_two_bins_sums_to_one(method):
    w = binning.weights(np.array([0.12 + 0.002]), np.array([0.005]), EDGES, method)
    assert_allclose(w.sum(), 1.0, rtol=1e-12)
    assert w[0, 0] > 0 and w[0, 1] > w[0, 0] and w[0, 2] == 0
    # chord: the share beyond a line at distance h is the circular-segment fraction
    if method == "chord":
        x = 0.002 / 0.005
        seg = (np.arccos(x) - x * np.sqrt(1 - x * x)) / np.pi
        assert_allclose(w[0, 0], seg, rtol=1e-12)


def test_exact_and_chord_agree_for_small_particle():
    r = np.array([0.1201, 0.1299, 0.1395])
    a = np.full(3, 1e-4)
    edges = np.array([0.10, 0.12, 0.14, 0.16]) + np.array([0, 1e-4, 0, 0])  # cut the first particle
    we = binning.weights(r, a, edges, "exact")
    wc = binning.weights(r, a, edges, "chord")
    assert_allclose(we, wc, atol=2e-4)


def test_exact_area_against_grid_integration():
    c, a, big = 0.1, 0.01, 0.104
    n = 2001
    xs = np.linspace(c - a, c + a, n)
    X, Y = np.meshgrid(xs, np.linspace(-a, a, n))
    cell = (xs[1] - xs[0]) ** 2
    grid = np.sum(((X - c) ** 2 + Y**2 <= a * a) & (X**2 + Y**2 < big**2)) * cell
    assert_allclose(binning.disc_in_circle(np.array([c]), np.array([a]), big), [grid], rtol=3e-3)


def test_particle_cut_by_the_inner_ring():
    """A particle pressed into the inner ring: its sliver in the wall is renormalised away."""
    a = 0.005
    r = np.array([0.10 + 0.004])  # 1 mm overlap with the wall at r = 0.10
    raw = binning.raw_areas(r, np.array([a]), EDGES, "exact")
    inside = np.pi * a * a - binning.disc_in_circle(r, np.array([a]), 0.10)
    assert_allclose(raw.sum(), inside, rtol=1e-12)
    assert raw.sum() < np.pi * a * a
    w = binning.weights(r, np.array([a]), EDGES)
    assert_allclose(w, [[1.0, 0.0, 0.0]], atol=1e-12)


def test_bin_areas_tile_the_annulus():
    edges = binning.bin_edges(0.1, 0.25, 13)
    assert_allclose(binning.bin_areas(edges).sum(), np.pi * (0.25**2 - 0.1**2))
