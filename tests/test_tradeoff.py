"""The trade-off table: error measures on constructed profiles, and a tiny study end to end."""

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from numpy.testing import assert_allclose

from shearcell.tradeoff import (_changed, difference_pvalues, paired_difference, paired_l2, paired_ratio,
                                pareto_front, profile_l2, ratio_error)

from conftest import ROOT
from test_workflow import _smk


def test_profile_l2_of_a_uniform_offset_and_of_pure_noise():
    x = np.linspace(0, 14, 13)
    ref = 0.3 + 0.1 * np.exp(-x / 3)
    l2, noise = profile_l2(x, 1.05 * ref, np.zeros(13), x, ref, np.zeros(13))
    assert_allclose(l2, 0.05, rtol=1e-12)  # a 5 % scale error is a 5 % L2 error
    assert noise == 0
    # the reference interpolated onto other bins: a linear profile is recovered exactly
    xs = np.linspace(0, 14, 6)
    l2, _ = profile_l2(xs, 1 + 0.1 * xs, np.zeros(6), x, 1 + 0.1 * x, np.zeros(13))
    assert l2 < 1e-12
    # pure noise: the L2 distance of two noisy copies matches the noise norm on average
    rng = np.random.default_rng(3)
    err = np.full(13, 0.01)
    got = [profile_l2(x, ref + rng.normal(0, 0.01, 13), err, x, ref + rng.normal(0, 0.01, 13), err)
           for _ in range(400)]
    l2s, noises = np.array(got).T
    assert_allclose(np.sqrt(np.mean(l2s**2)), noises[0], rtol=0.05)


def test_paired_differences_cancel_the_noise_two_analyses_share():
    rng = np.random.default_rng(5)
    x = np.linspace(0, 14, 13)
    ref = 0.3 + 0.1 * np.exp(-x / 3) + rng.normal(0, 0.05, (5, 13))  # five seeds, large run-to-run noise
    # the same runs analysed another way: 5 % higher everywhere, plus a small analysis noise
    other = 1.05 * ref + rng.normal(0, 0.001, (5, 13))
    l2, noise = paired_l2(x, other, x, ref)
    assert_allclose(l2, 0.05, rtol=0.05)
    assert noise < 0.005  # the seeds' own noise (~0.05 / 0.31 / sqrt 5 ~ 7 %) cancels
    indep_noise = profile_l2(x, other.mean(0), np.full(13, 0.05 / np.sqrt(5)), x, ref.mean(0),
                             np.full(13, 0.05 / np.sqrt(5)))[1]
    assert indep_noise > 10 * noise
    # bin by bin: the 5 % offset (0.05 x the reference's mean); of the seeds' noise only 5 % of it stays
    # (0.05 x 0.05 / sqrt 5 = 0.0011, with the analysis noise 0.0012), against 0.032 for independent seeds
    diff, diff_err = paired_difference(x, other, x, ref)
    assert_allclose(diff, 0.05 * ref.mean(axis=0), atol=0.002)
    assert (diff_err < 0.0025).all() and diff_err.mean() > 0.0005
    rel, err = paired_ratio(1.05 * ref.mean(axis=1), ref.mean(axis=1))
    assert_allclose(rel, 0.05, rtol=1e-12)
    assert_allclose(err, 0.0, atol=1e-12)
    rel, err = paired_ratio(np.array([2.0, 2.2, 1.8]), np.array([1.0, 1.0, 1.0]))
    assert_allclose([rel, err], [1.0, 0.2 / np.sqrt(3)])


def _fake_setting(rng, n, x, trace=10.0, shape=1.0):
    """A setting's per-seed values as the table keeps them (Setting.each), seeds scattering 10 %."""
    amp = 1 + 0.1 * rng.normal(size=(n, 1))
    profile = amp * shape * (0.1 + 0.3 * np.exp(-x / 2))
    each = {"deviatoric_fraction": profile, "u_theta_norm": amp * np.exp(-x / 3), "trace": trace * amp[:, 0],
            "torque": amp[:, 0], "gap": amp[:, 0]}
    return SimpleNamespace(runs=[None] * n, x=x, each=each)


def test_difference_pvalues_find_a_shifted_trace_and_only_it():
    rng = np.random.default_rng(2)
    x = np.linspace(0.5, 14.5, 13)
    ref = _fake_setting(rng, 10, x)
    # a setting whose sigma_T is 50 % higher (5 standard errors of the difference), the rest the same
    p = difference_pvalues(_fake_setting(rng, 10, x, trace=15.0), ref, 1.0, paired=False)
    assert p["sigma_T"] < 1e-3 and p["sigma_T_scaled"] < 1e-3
    assert all(p[k] > 0.01 for k in ("profile", "velocity", "torque", "torque_gap"))
    # the same setting at a stiffness 1.5 times lower: in scaled units the traces agree
    assert difference_pvalues(_fake_setting(rng, 10, x, trace=15.0), ref, 1 / 1.5, False)["sigma_T_scaled"] > 0.01
    # a profile 30 % higher on other bins (7 instead of 13, the reference interpolated)
    xs = np.linspace(0.5, 14.5, 7)
    assert difference_pvalues(_fake_setting(rng, 5, xs, shape=1.3), ref, 1.0, False)["profile"] < 0.01
    # too few seeds for a test: no p-values
    assert np.isnan(list(difference_pvalues(_fake_setting(rng, 2, x), ref, 1.0, False).values())).all()


def test_ratio_error_and_pareto_front():
    rel, err = ratio_error(1.1, 0.011, 1.0, 0.0)
    assert_allclose([rel, err], [0.1, 0.011])
    cost = np.array([1.0, 2.0, 3.0, 4.0])
    error = np.array([0.5, 0.2, 0.3, 0.1])
    assert list(pareto_front(cost, error)) == [True, True, False, True]


@pytest.fixture(scope="module")
def tiny_tradeoff(tmp_path_factory):
    work = tmp_path_factory.mktemp("tradeoff")
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["time"] = 0.03
    cfg["studies"] = {"trade": {"tradeoff_reference": "ref", "replicas": 2, "runs": [
        {"name": "ref", "n_res": 24}, {"name": "coarse", "n_res": 12},
        {"name": "soft", "youngs_modulus": 6.0e+6}, {"name": "every2", "n_res": 24, "snapshot_stride": 2},
        {"name": "half", "n_res": 24, "average_until": 0.02}, {"name": "bins3", "n_res": 24, "n_bins": 3}]}}
    path = work / "trade.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = _smk(work, path)
    assert out.returncode == 0, out.stderr[-3000:]
    return work / "results" / "trade"


def test_tradeoff_table_against_the_reference(tiny_tradeoff):
    table = pd.read_csv(tiny_tradeoff / "tradeoff.csv").set_index("run")
    assert (tiny_tradeoff / "pareto.png").stat().st_size > 0
    ref = table.loc["ref"]
    assert ref["l2_profile"] == 0 and ref["sigma_T_rel"] == 0 and ref["speedup"] == 1
    assert ref["cost_basis"] == "measured" and ref["l2_profile_noise"] > 0
    assert table.loc["coarse", "cost_basis"] == "measured" and table.loc["coarse", "cost_s"] > 0
    # softer particles (E/100): the trace drops, but by less than the stiffness
    # (between the quasi-static limit, sigma ~ E, and the collisional one, independent of E)
    soft = table.loc["soft"]
    assert -0.99 < soft["sigma_T_rel"] < 0
    assert_allclose(1 + soft["sigma_T_scaled_rel"], 100 * (1 + soft["sigma_T_rel"]), rtol=1e-9)
    # re-analysed from the reference's simulation: same engine run, its cost scaled for a shorter time
    assert table.loc["every2", "cost_basis"] == "shared" and table.loc["every2", "speedup"] == 1
    assert table.loc["half", "cost_basis"] == "until"
    assert_allclose(table.loc["half", "speedup"], 0.03 / 0.02, rtol=1e-9)
    assert_allclose(table.loc["half", "speedup_steps"], 0.03 / 0.02, rtol=1e-9)
    # twice the collision resolution, twice the steps
    assert_allclose(table.loc["coarse", "speedup_steps"], 2.0, rtol=0.02)
    assert table.loc["soft", "speedup_steps"] > 5  # dt ~ E^(-2/5): E/100 gives 6.3x fewer steps
    assert table.loc["bins3", "n_steady"] == ref["n_steady"]
    assert table.loc["every2", "n_steady"] < ref["n_steady"]
    assert "changed" in table and table.loc["coarse", "changed"] == "n_res=12"
    assert _changed({}) == "(study scene)"  # not "(reference)": the reference may set keys


def test_tradeoff_profiles_say_where_each_setting_differs(tiny_tradeoff):
    profiles = pd.read_csv(tiny_tradeoff / "tradeoff_profiles.csv")
    assert (tiny_tradeoff / "tradeoff_profiles.png").stat().st_size > 0
    bins = pd.read_csv(tiny_tradeoff / "ref" / "bins.csv")
    assert list(profiles.groupby("setting", sort=False).size().items()) == [
        ("ref", len(bins)), ("coarse", len(bins)), ("soft", len(bins)), ("every2", len(bins)), ("half", len(bins)),
        ("bins3", 3)]
    ref = profiles[profiles["setting"] == "ref"].set_index("bin")
    coarse = profiles[profiles["setting"] == "coarse"].set_index("bin")
    for col in ("deviatoric_fraction", "u_theta_norm"):
        # the reference's mean is the mean of its two seeds' profiles (10 digits in the CSV files)
        seeds = [pd.read_csv(tiny_tradeoff / run / "bins.csv")[col] for run in ("ref", "ref_r2")]
        assert_allclose(ref[col], (seeds[0] + seeds[1]) / 2, rtol=1e-8)
        assert (ref["d_" + col] == 0).all()
        assert_allclose(ref["d_" + col + "_err"], ref[col + "_err"])
        # another setting on the same bins: the plain difference, both errors combined
        assert_allclose(coarse["d_" + col], coarse[col] - ref[col], rtol=1e-8, atol=1e-9)
        assert_allclose(coarse["d_" + col + "_err"], np.hypot(coarse[col + "_err"], ref[col + "_err"]), rtol=1e-8)


def test_tradeoff_table_averages_independent_replicas(tiny_tradeoff):
    table = pd.read_csv(tiny_tradeoff / "tradeoff.csv").set_index("run")
    # one row per setting, each the average of its two seeds
    assert list(table.index) == ["ref", "coarse", "soft", "every2", "half", "bins3"]
    assert (table["n_replicas"] == 2).all()
    one = json.loads((tiny_tradeoff / "ref" / "summary.json").read_text())
    two = json.loads((tiny_tradeoff / "ref_r2" / "summary.json").read_text())
    assert one["hash"] != two["hash"]  # another seed, another simulation
    assert one["sigma_T_mean"] != two["sigma_T_mean"]
    # the setting counts both replicas' snapshots; its own error comes from both
    assert table.loc["ref", "n_steady"] == one["n_steady"] + two["n_steady"]
    assert table.loc["ref", "sigma_T_err_scatter"] > 0  # two seeds, two values
    assert (table["noise_basis"] == "block errors").all()  # two seeds: too few for a scatter
    assert table["p_profile"].isna().all()  # and for a permutation test: resolved by the noise
    assert table[[c for c in table if c.startswith("q_")]].isna().all().all() and "q_torque_gap" in table
    by_noise = (table["torque_gap_rel"].abs() > 2 * table["torque_gap_rel_err"]) & (table.index != "ref")
    assert (table["resolved_torque_gap"] == by_noise).all()
    # analysis-only settings re-analyse the replica with the same seed, not the first one
    shared = json.loads((tiny_tradeoff / "every2_r2" / "shared.json").read_text())
    assert shared["source"].endswith("/ref_r2")
    # the gap torque: the reference against itself is exact, the others carry a noise
    assert table.loc["ref", "torque_gap_rel"] == 0
    assert (table.loc[["coarse", "soft", "bins3"], "torque_gap_rel_err"] > 0).all()
