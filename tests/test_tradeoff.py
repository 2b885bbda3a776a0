"""The trade-off table: error measures on constructed profiles, and a tiny study end to end."""

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml
from numpy.testing import assert_allclose

from shearcell.study.tradeoff import (MEASURES, Setting, StudyRuns, _changed, difference_pvalues, paired_difference,
                                paired_l2, paired_ratio, pareto_front, profile_l2, ratio_error, tradeoff_table)

from conftest import ROOT
from shearcell.columns import names
from shearcell.study.tradeoff import table_columns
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


# ---- a constructed study (no engine): runs with just the attributes a Setting reads --------------------


def _fake_run(rng, name, path, n_bins=13, amp=1.0, trace=1e4, e=6e8, data_path=None, until=None,
             status="ok", wall=100.0, steps=1e5, n_steady=40, source="ring_torque.dat", verdict="converged"):
    x = np.linspace(0.5, 14.5, n_bins)
    noise = lambda s: 1 + s * rng.normal(size=n_bins)  # noqa: E731
    bins = pd.DataFrame({"x_over_d": x,
                         "deviatoric_fraction": amp * (0.1 + 0.3 * np.exp(-x / 2)) * noise(0.02),
                         "deviatoric_fraction_err": np.full(n_bins, 0.004),
                         "u_theta_norm": amp * np.exp(-x / 3) * noise(0.03),
                         "u_theta_norm_err": np.full(n_bins, 0.002)})
    ts = pd.DataFrame({"steady": np.r_[np.zeros(10), np.ones(n_steady)],
                       "sigma_T": trace * amp * (1 + 0.05 * rng.normal(size=10 + n_steady))})
    tq = amp * (1 + 0.05 * rng.normal())
    summary = {"status": status, "n_steady": n_steady, "verdict": "unstable" if status == "unstable" else verdict,
               "torque_balance": {"torque_inner": tq, "torque_inner_err": 0.03, "profile_mean": tq * 1.01,
                                  "profile_mean_err": 0.02, "ring_torques_from": source}}
    scene = SimpleNamespace(youngs_modulus=e, average_until=until, time=0.3)
    return SimpleNamespace(name=name, path=path, data_path=data_path or path, bins=bins, timeseries=ts,
                           summary=summary, scene=scene,
                           record={"packing": {"n_particles": 500}, "derived": {"n_steps": steps}},
                           meta={"wall_time_s": wall, "atom_steps_per_s": 500 * steps / wall})


def _fake_study(seed=1):
    """ref (4 seeds), coarse (4, 7 bins), soft (4, E/100), every2 and half (paired re-analyses),
    bins3 (paired, 3 bins), few (2 seeds: mixed; one drifting), broken (one replica unstable), big (2 seeds,
    scaled)."""
    rng = np.random.default_rng(seed)
    runs, groups = {}, {}

    def add(setting, n, **kw):
        names = [setting] + [f"{setting}_r{k + 1}" for k in range(1, n)]
        groups[setting] = names
        for k, name in enumerate(names):
            amp = 1 + 0.08 * rng.normal()
            over = dict(kw)
            if over.pop("shared", False):
                over["data_path"] = f"/fake/ref{'' if k == 0 else f'_r{k + 1}'}"
                amp = runs[groups["ref"][k]].amp
            status = over.pop("statuses", ["ok"] * n)[k]
            verdict = over.pop("verdicts", ["converged"] * n)[k]
            run = _fake_run(rng, name, f"/fake/{name}", amp=amp * over.pop("scale", 1.0), status=status,
                            verdict=verdict, **over)
            run.amp = amp
            runs[name] = run

    add("ref", 4, wall=400.0, steps=4e5)
    add("coarse", 4, n_bins=7, wall=200.0, steps=2e5)
    add("soft", 4, e=6e6, trace=2e3, wall=60.0, steps=6e4)
    add("every2", 4, shared=True, wall=400.0, steps=4e5, n_steady=20)
    add("half", 4, shared=True, until=0.15, wall=400.0, steps=4e5)
    add("bins3", 4, shared=True, n_bins=3, wall=400.0, steps=4e5)
    add("few", 2, wall=150.0, steps=1.5e5, source="snapshots", verdicts=["converged", "drifting"])
    add("broken", 3, statuses=["ok", "unstable", "ok"])
    add("big", 3, scale=1.3, wall=100.0, steps=1e5)
    study = object.__new__(StudyRuns)
    study.runs, study.groups = runs, groups
    study.settings = {name: Setting([runs[m] for m in members]) for name, members in groups.items()
                      if all(runs[m].summary["status"] == "ok" for m in members)}
    overrides = {"coarse": {"n_res": 12}, "soft": {"youngs_modulus": 6e6}, "every2": {"snapshot_stride": 2},
                 "half": {"average_until": 0.15}, "bins3": {"n_bins": 3}, "few": {"n_res": 16},
                 "broken": {"time_step": 1e-4}, "big": {"omega": 2.0}}
    return study, overrides


#: tradeoff.csv's columns, in order: the layout docs and users read (the registry must reproduce it).
TABLE_COLUMNS = [
    "run", "changed", "n_replicas", "status", "verdict", "noise_basis", "cost_s", "cost_basis", "speedup", "atom_steps",
    "speedup_steps", "atom_steps_per_s", "n_particles", "n_steady", "l2_profile", "l2_profile_noise",
    "l2_velocity", "l2_velocity_noise", "sigma_T_rel", "sigma_T_rel_err", "sigma_T_err_block",
    "sigma_T_err_scatter", "sigma_T_scaled_rel", "sigma_T_scaled_rel_err", "torque_rel", "torque_rel_err",
    "torque_from", "torque_gap_rel", "torque_gap_rel_err"] + [
    f"{kind}_{key}" for kind in ("p", "resolved", "q")
    for key in ("profile", "velocity", "sigma_T", "sigma_T_scaled", "torque", "torque_gap")]


def test_constructed_study_table_columns_and_tests():
    study, overrides = _fake_study()
    table = tradeoff_table(study, "ref", overrides).set_index("run", drop=False)
    assert list(table.columns) == TABLE_COLUMNS
    assert list(names(table_columns())) == TABLE_COLUMNS  # the specification docs/outputs.md is made from
    assert [m.key for m in MEASURES] == ["profile", "velocity", "sigma_T", "sigma_T_scaled", "torque", "torque_gap"]
    assert table.loc["every2", "noise_basis"] == "paired (4 seeds)" and table.loc["few", "noise_basis"] == "mixed"
    assert table.loc["broken", "status"] == "unstable (1 of 3)" and np.isnan(table.loc["broken", "p_profile"])
    # a setting is converged only when every replica is; else the first other verdict, counted
    assert table.loc["few", "verdict"] == "drifting (1 of 2)" and table.loc["broken", "verdict"] == "unstable (1 of 3)"
    assert (table.loc[["ref", "coarse", "soft", "big"], "verdict"] == "converged").all()
    # exact permutation tests: 4 seeds against 4 in comb(8, 4) = 70 labellings, 4 pairs in 2^4 = 16
    for run, n in (("coarse", 70), ("soft", 70), ("every2", 16), ("half", 16), ("bins3", 16), ("big", 35)):
        p = table.loc[run, [m.p for m in MEASURES]].to_numpy(float)
        assert_allclose(p * n, np.round(p * n), atol=1e-9, err_msg=run)
    assert (table.loc["ref", [m.resolved for m in MEASURES]] == False).all()  # noqa: E712
    tested = table.loc[["coarse", "soft", "every2", "half", "bins3", "big"], [m.q for m in MEASURES]]
    assert tested.notna().all().all() and table.loc[["ref", "few"], [m.q for m in MEASURES]].isna().all().all()
