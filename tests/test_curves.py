"""Shear-rate curve fits on constructed data."""

import math

import numpy as np
import pandas as pd
from numpy.testing import assert_allclose

from shearcell.study import curves


def test_t_quantiles_match_tables():
    # two-sided 95 %: t(0.975, dof)
    for dof, table in ((1, 12.706), (2, 4.303), (3, 3.182), (5, 2.571), (10, 2.228), (30, 2.042)):
        assert_allclose(curves.t_quantile(0.975, dof), table, rtol=0.01)
    assert_allclose(curves.t_quantile(0.975, math.inf), 1.959964, rtol=1e-6)  # the normal limit


def test_power_law_slope_and_interval():
    rng = np.random.default_rng(2)
    x = np.logspace(-1, 2, 12)
    hits = 0
    for _ in range(200):
        y = 3.0 * x**1.7 * np.exp(0.1 * rng.normal(size=x.size))
        fit = curves.power_law_fit(x, y)
        hits += fit["n_lo"] <= 1.7 <= fit["n_hi"]
    assert 0.90 <= hits / 200 <= 0.99  # a 95 % interval covers the true slope ~95 % of the time
    exact = curves.power_law_fit(x, 2 * x**2)
    assert_allclose([exact["n"], exact["A"]], [2.0, 2.0], rtol=1e-9)
    assert math.isnan(curves.power_law_fit(x[:2], x[:2])["n_lo"])
    # one shear rate only (replicas at one Omega): no slope, rather than a rank-deficient fit
    assert math.isnan(curves.power_law_fit(np.full(4, 2.0), np.arange(1.0, 5))["n"])


def test_power_law_interval_by_hand():
    """The interval written out: residual variance over m - 2, the slope's standard error, t(0.975, m - 2)."""
    rng = np.random.default_rng(6)
    x = np.logspace(0, 2, 7)
    y = 0.5 * x**1.2 * np.exp(0.2 * rng.normal(size=x.size))
    lx, ly = np.log(x), np.log(y)
    n, c = np.polyfit(lx, ly, 1)
    se = np.sqrt(np.sum((ly - n * lx - c) ** 2) / 5 / np.sum((lx - lx.mean()) ** 2))
    fit = curves.power_law_fit(x, y)
    assert_allclose([fit["n"], fit["A"], fit["n_hi"] - fit["n"]], [n, np.exp(c), 2.570582 * se], rtol=1e-6)


def test_mu_of_i_recovers_its_parameters():
    i_num = np.logspace(-3, 0, 15)
    mu = 0.3 + (0.7 - 0.3) / (0.05 / i_num + 1)
    fit = curves.mu_of_i_fit(i_num, mu)
    assert_allclose([fit["mu_s"], fit["mu_2"], fit["I_0"]], [0.3, 0.7, 0.05], rtol=0.02)
    assert curves.mu_of_i_fit(i_num[:3], mu[:3]) is None  # too few points


def test_curve_table_scaling_and_unstable_runs_left_out():
    summary = pd.DataFrame({"run": ["a", "b"], "status": ["ok", "unstable"], "solid_fraction": [0.8, 0.8],
                            "omega": [10, 20], "shear_rate_tardos": [6.0, 12.0], "shear_rate_local_mean": [1.0, 2.0],
                            "sigma_D_mean": [20.0, None], "sigma_T_mean": [200.0, None]})
    t = curves.curve_table(summary, diameter=0.01, density=964.0)
    assert list(t["run"]) == ["a"]
    assert_allclose(t["inertial_number_tardos"], 6.0 * 0.01 * math.sqrt(964.0 / 100.0))
    assert_allclose(t["mu_eff"], 0.2)
    assert_allclose(t["gravity_rate_tardos"], 6.0 * math.sqrt(0.01 / 9.81))


def test_slopes_per_range_find_a_change_of_regime():
    """tau ~ gamma^0.5 below Omega = 10 and ~ gamma^2 above: the low and high fits see each."""
    omega = np.array([1.0, 3.0, 10.0, 30.0, 100.0])
    rate = omega * 0.1 / 0.15
    tau = np.where(omega <= 10, rate**0.5, rate**2 / rate[2] ** 1.5)
    table = pd.DataFrame({"solid_fraction": 0.77, "omega": omega, "shear_rate_tardos": rate,
                          "shear_rate_local": rate, "tau": tau, "inertial_number_tardos": rate, "mu_eff": 0.3})
    fits = {(f["range"], f["shear_rate"]): f for f in curves.fits(table)["slopes"]}
    assert_allclose(fits[("low", "tardos")]["n"], 0.5, rtol=1e-9)
    assert_allclose(fits[("high", "tardos")]["n"], 2.0, rtol=1e-9)
    assert fits[("low", "tardos")]["omega_max"] == 10 and fits[("high", "tardos")]["omega_min"] == 10
    assert 0.5 < fits[("all", "tardos")]["n"] < 2.0
