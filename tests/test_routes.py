"""The paired comparison of two routes through one trajectory (shearcell.analysis.routes), on constructed series."""

from __future__ import annotations

import numpy as np
import pytest

from shearcell.analysis import routes


def _ar1(rng: np.random.Generator, n: int, phi: float, shape: tuple[int, ...] = ()) -> np.ndarray:
    x = np.zeros((n, *shape))
    e = rng.normal(size=(n, *shape))
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def test_paired_finds_a_known_offset():
    rng = np.random.default_rng(1)
    a = 10 + rng.normal(size=2000)
    b = a - 0.5 + 0.1 * rng.normal(size=2000)  # the same series, shifted by 0.5, with a little noise of its own
    out = routes.paired(a, b)
    assert out["difference"] == pytest.approx(0.5, abs=0.01)
    assert out["error"] == pytest.approx(0.1 / np.sqrt(2000), rel=0.3)
    assert out["z"] > 50


def test_paired_identical_series_has_no_z():
    a = np.arange(50.0)
    assert routes.paired(a, a) == {"difference": 0.0, "error": None, "z": None}


def test_equal_routes_agree_at_the_nominal_rate():
    """Two noisy, correlated routes of one mean: |z| <= 2 in about 95 % of independent trials."""
    rng = np.random.default_rng(7)
    areas = np.array([1.0, 2.0, 3.0])
    agree = []
    for _ in range(200):
        common = _ar1(rng, 400, 0.8, (3,))  # the flow itself, seen by both
        first, second = common + 0.5 * rng.normal(size=(400, 3)), common + 0.5 * _ar1(rng, 400, 0.5, (3,))
        agree.append(routes.compare((first, second), (first, second + 0.0), areas, np.ones(3))["agree"])
    rate = np.mean([a is True for a in agree])
    # two tests at |z| <= 2: about 0.95^2 = 0.90 when the errors are honest (1.0 would mean inflated errors)
    assert 0.85 < rate < 0.97, rate


def test_a_shift_of_the_whole_profile_is_flagged_with_a_reason():
    rng = np.random.default_rng(3)
    areas = np.array([1.0, 1.0, 2.0])
    snaps = 5 + _ar1(rng, 600, 0.5, (3,)) * 0.2
    profs = snaps - 0.3 + 0.05 * rng.normal(size=(600, 3))  # the profiles' route reads 0.3 low in every bin
    torque = (np.ones((600, 3)), np.ones((600, 3)) + 0.01 * rng.normal(size=(600, 3)))
    out = routes.compare((snaps, profs), torque, areas, np.array([1.0, 1.0, 0.0]))
    assert out["n_intervals"] == 600
    assert out["sigma_T"]["difference"] == pytest.approx(0.3, abs=0.01)
    assert abs(out["torque_profile"]["z"]) < 4  # no shift in the torque
    assert out["agree"] is False
    assert "area-mean σ_T" in out["reason"] and "over the same 600 intervals" in out["reason"]
    assert "gap torque" not in out["reason"] or abs(out["torque_profile"]["z"]) > routes.ROUTES_Z


def test_without_weights_the_torque_is_not_compared():
    x = np.random.default_rng(0).normal(size=(100, 2))
    out = routes.compare((x, x + 0.01 * np.random.default_rng(1).normal(size=(100, 2))), None, np.ones(2), None)
    assert out["torque_profile"] == {"difference": None, "error": None, "z": None}
    assert out["agree"] in (True, False) and out["sigma_T"]["z"] is not None
