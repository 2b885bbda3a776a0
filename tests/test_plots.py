"""Figures read back: every panel's axis labels (with units), titles and the number of series drawn."""

import re

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.container import ErrorbarContainer

from shearcell import plots
from shearcell.study.tradeoff import MEASURES

UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _labelled(ax, x_unit=True, y_unit=True):
    """Both axis labels present, each with a unit in brackets where the quantity has one."""
    for label, unit in ((ax.get_xlabel(), x_unit), (ax.get_ylabel(), y_unit)):
        assert label.strip(), "empty axis label"
        assert not unit or UNIT.search(label), f"no unit in {label!r}"


def _errorbars(ax):
    return [c for c in ax.containers if isinstance(c, ErrorbarContainer)]


def _bins(runs=("a", "b", "c"), n=5):
    x = np.linspace(0.5, 9.5, n)
    return pd.concat([pd.DataFrame({"run": r, "x_over_d": x, "deviatoric_fraction": 0.2 + 0.01 * k + 0 * x,
                                    "deviatoric_fraction_err": 0.01, "u_theta_norm": np.exp(-x / (k + 2)),
                                    "u_theta_norm_err": 0.001, "torque_profile": 1.0 + 0 * x})
                      for k, r in enumerate(runs)], ignore_index=True)


def test_profile_velocity_and_torque_one_series_per_run(tmp_path):
    table = _bins()
    ax = plots.profile(table, "deviatoric_fraction", r"$\sigma_D/\sigma_T$ [-]", "study: deviatoric fraction")
    _labelled(ax)
    assert ax.get_title() == "study: deviatoric fraction"
    assert len(_errorbars(ax)) == 3 and [t.get_text() for t in ax.get_legend().get_texts()] == ["a", "b", "c"]
    ax = plots.velocity(table, "t")
    _labelled(ax)
    assert ax.get_yscale() == "log" and len(_errorbars(ax)) == 3
    # drawn into a given Axes, saved separately
    fig, given = plt.subplots()
    assert plots.profile(table, "deviatoric_fraction", "f [-]", "t", ax=given) is given
    plots.save(given, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0 and not plt.fignum_exists(fig.number)


def _timeseries():
    t = np.linspace(0, 1, 50)
    ts = pd.DataFrame({"time": t, "sigma_D": 10 + np.sin(9 * t), "sigma_D_ma": 10.0, "spike": 0})
    ts.loc[20, "spike"] = 1
    return ts


def test_profile_legend_names_values_and_marks_unconverged_runs():
    table = _bins()
    labels = {"a": "α = 0.73", "b": "α = 0.77", "c": "α = 0.81"}
    ax = plots.profile(table, "deviatoric_fraction", "f [-]", "t", labels=labels,
                       converged={"a": True, "b": False, "c": True})
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["α = 0.73", "α = 0.77 (not converged)",
                                                                   "α = 0.81"]
    lines = [c.lines[0] for c in _errorbars(ax)]
    assert [ln.get_linestyle() for ln in lines] == ["-", "--", "-"]
    assert lines[1].get_markerfacecolor() == "none" and lines[0].get_markerfacecolor() != "none"


def _balances():
    return {"a": {"torque_inner": 1e-3, "torque_inner_err": 5e-5, "torque_outer": -0.9e-3,
                  "torque_outer_err": 4e-5, "measure": "torque_sampled"},
            "b": {"torque_inner": 2e-3, "torque_inner_err": 1e-4, "torque_outer": -2e-3,
                  "torque_outer_err": 1e-4, "measure": "torque_profile"}}


def test_torque_balance_panel_per_run_linear_with_ring_bands_and_verdicts():
    table = _bins(runs=("a", "b"))
    table["torque_profile_err"] = 0.05
    table["torque_sampled"], table["torque_sampled_err"] = 2.0e-3, 1e-4
    axes = plots.torque(table, _balances(), "study: torque balance", labels={"a": "μ = 0.2", "b": "μ = 0.8"},
                        verdicts={"a": "converged", "b": "drifting"})
    assert len(axes) == 2
    for ax in axes:
        _labelled(ax)
        assert ax.get_yscale() == "linear" and len(_errorbars(ax)) == 1
        assert len(ax.patches) == 2  # the inner and outer ring bands
    assert axes[0].get_title() == "μ = 0.2: converged" and axes[1].get_title() == "μ = 0.8: drifting"
    # each run's own measure, in mN m: a's sampled circles (2e-3 N m), b's torque profile (1 N m)
    np.testing.assert_allclose(np.asarray(_errorbars(axes[0])[0].lines[0].get_ydata(), float), 2.0)
    np.testing.assert_allclose(np.asarray(_errorbars(axes[1])[0].lines[0].get_ydata(), float), 1e3)
    # the outer band is minus the outer torque, ± its error
    outer = axes[0].patches[1]
    np.testing.assert_allclose([outer.get_y(), outer.get_y() + outer.get_height()], [0.86, 0.94])
    legend = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert sorted(legend) == ["inner ring 1 ± 0.05 mN m", "outer ring, sign flipped 0.9 ± 0.04 mN m",
                              "through circles, sampled every few steps in the engine"], legend
    assert _errorbars(axes[1])[0].lines[0].get_linestyle() == "--"  # not converged


def test_time_development_lines_cut_and_spikes():
    steady = {"verdict": "steady"}
    ax = plots.time_development(_timeseries(), {"status": "ok", "steady_state_start": 0.2, "cut": 0.3,
                                                "steady": steady, "verdict": "converged"}, "run: t")
    _labelled(ax)
    assert ax.get_title() == "verdict: converged\nrun: t"
    assert len(ax.lines) == 5  # snapshots, moving average, steady start, cut, spikes


def test_time_development_claims_no_steady_start_for_an_unsteady_window():
    for window in ("too short", "drifting"):
        ax = plots.time_development(_timeseries(), {"status": "ok", "steady_state_start": 0.2, "cut": 0.3,
                                                    "steady": {"verdict": window}, "verdict": window}, "run: t")
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert not any("steady from" in t for t in legend), legend
        assert f"averages from 0.3 s (window {window})" in legend
        assert len(ax.lines) == 4  # no steady-start line
        assert ax.get_title().startswith(f"verdict: {window}")


def test_time_development_wraps_a_long_subtitle():
    sub = "alpha = 0.7, mu = 0.8, Omega = 10 rad/s, triangular, monodisperse, planar, 0.04 s, lammps, more, more"
    ax = plots.time_development(_timeseries(), {"status": "ok", "steady_state_start": 0.2, "cut": 0.3}, sub)
    assert max(len(line) for line in ax.get_title().splitlines()) <= 80
    unstable = plots.time_development(_timeseries(), {"status": "unstable", "reason": "lost atoms"}, "run: t")
    assert len(unstable.lines) == 3 and "lost atoms" in unstable.texts[0].get_text()


def test_stability_map_panel_per_parameter_with_units():
    summary = pd.DataFrame({"run": ["ref", "soft", "stiff", "fast"], "status": ["ok", "ok", "unstable", "ok"]})
    overrides = {"ref": {}, "soft": {"youngs_modulus": 6e6}, "stiff": {"youngs_modulus": 6e10},
                 "fast": {"omega": 20.0}}
    values = {"ref": {"youngs_modulus": 6e8, "omega": 5.0}}
    units = plots.units_from_schema({"properties": {"scene": {"properties": {
        "youngs_modulus": {"type": "number", "description": "Young's modulus E [Pa]."},
        "omega": {"type": "number", "description": "Angular velocity Omega [rad/s]."},
        "n_res": {"type": "number", "description": "steps per collision"},
        "packing": {"type": "string", "description": "lattice or random"}}}}})
    assert units == {"youngs_modulus": "Pa", "omega": "rad/s", "n_res": "-"}
    axes = plots.stability_map(summary, overrides, values, "stability", units=units)
    assert axes.shape == (2, 1)
    omega, modulus = axes[:, 0]
    assert omega.get_xlabel() == "omega [rad/s]" and modulus.get_xlabel() == "youngs_modulus [Pa]"
    for ax in axes[:, 0]:
        _labelled(ax, y_unit=False)  # the y axis is the outcome: ok or unstable
    assert len(modulus.lines) == 3 and len(omega.lines) == 2  # the reference run appears on every panel
    assert [p.get_ydata()[0] for p in modulus.lines] == [1, 0, 1]  # soft ok, stiff unstable, ref ok
    assert modulus.get_xscale() == "log"
    assert axes[0, 0].figure.get_suptitle().startswith("stability")
    assert all(ax.get_legend() is None for ax in axes[:, 0])  # no verdicts: nothing to key


def test_stability_map_draws_ok_runs_that_are_not_converged_hollow_with_a_key():
    summary = pd.DataFrame({"run": ["ref", "soft", "stiff", "fast"], "status": ["ok", "ok", "unstable", "ok"],
                            "verdict": ["converged", "drifting", "unstable", "too short"]})
    overrides = {"ref": {}, "soft": {"youngs_modulus": 6e6}, "stiff": {"youngs_modulus": 6e10},
                 "fast": {"omega": 20.0}}
    values = {"ref": {"youngs_modulus": 6e8, "omega": 5.0}}
    omega, modulus = plots.stability_map(summary, overrides, values, "stability")[:, 0]
    # one point per run still: soft hollow, stiff its own unstable cross, ref filled
    faces = {(ln.get_xdata()[0], ln.get_marker()): ln.get_markerfacecolor() for ln in modulus.lines}
    assert faces[(6e6, "o")] == "white" and faces[(6e10, "X")] != "white" and faces[(6e8, "o")] != "white"
    assert [ln.get_markerfacecolor() == "white" for ln in omega.lines] == [True, False]  # fast, ref
    key = [t.get_text() for t in omega.get_legend().get_texts()]
    assert key == ["ok", "ok (not converged)", "unstable"]
    assert "hollow" in omega.figure.get_suptitle()


def _snapshot(n, seed):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.01, 0.03, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    return pd.DataFrame({"x": 0.1 * np.cos(ang) * r * 10, "y": 0.1 * np.sin(ang) * r * 10, "radius": 0.002,
                         "mxx": -rng.uniform(0, 1e-3, n), "myy": -rng.uniform(0, 1e-3, n)})


def test_packing_two_panels_of_particles_in_metres():
    axes = plots.packing((0.0, _snapshot(30, 1)), (1.0, _snapshot(30, 2)), 0.05, 0.11, 0.004, "run: packing")
    assert axes.shape == (2,)
    for ax, t in zip(axes, ("t = 0 s", "t = 1 s")):
        _labelled(ax)
        assert ax.get_xlabel() == "x [m]" and ax.get_title().startswith(t)
        assert len(ax.collections) == 2 and len(ax.patches) == 2  # grey and coloured particles; the two rings
    colourbar = axes[0].figure.axes[-1]
    assert "[Pa]" in colourbar.get_ylabel()


def test_packing_title_names_the_verdict_of_a_run_that_is_not_converged():
    frames = (0.0, _snapshot(30, 1)), (1.0, _snapshot(30, 2))
    head = "s/run: initial and final packing"
    axes = plots.packing(*frames, 0.05, 0.11, 0.004, head + "\nα = 0.8", verdict="too short")
    assert axes[0].figure.get_suptitle() == head + " — not converged: too short\nα = 0.8"
    for verdict in ("converged", None):  # converged, or not analysed: the title as given
        axes = plots.packing(*frames, 0.05, 0.11, 0.004, head, verdict=verdict)
        assert axes[0].figure.get_suptitle() == head


def _curves():
    omega = np.array([1.0, 3.0, 10.0, 30.0])
    rows = [pd.DataFrame({"solid_fraction": alpha, "omega": omega, "shear_rate_tardos": omega * 0.7,
                          "shear_rate_local": omega * 0.5, "tau": 10 * alpha * omega**1.5,
                          "inertial_number_tardos": 1e-3 * omega * alpha, "mu_eff": 0.3 + 0.01 * omega})
            for alpha in (0.78, 0.82)]
    return pd.concat(rows, ignore_index=True)


def test_shear_rate_and_mu_of_i():
    from shearcell.study import curves

    table = _curves()
    fits = curves.fits(table)
    axes = plots.shear_rate(table, fits, "study: shear")
    assert axes.shape == (2,)
    for ax in axes:
        _labelled(ax)
        # per solid fraction: the points and the fitted line; then three regime guides
        assert len(ax.lines) == 2 * 2 + 3
        assert len(ax.get_legend().get_texts()) == 2
    ax = plots.mu_of_i(table, fits, "study: mu(I)")
    _labelled(ax)
    assert ax.get_title() == "study: mu(I)"
    assert len(ax.lines) == 2 + (fits["mu_of_I"] is not None)


def test_shear_rate_and_mu_of_i_draw_unconverged_runs_hollow():
    from shearcell.study import curves

    table = _curves()
    table["verdict"] = "converged"
    table.loc[[1, 6], "verdict"] = ["drifting", "too short"]
    fits = curves.fits(table)
    for ax in (*plots.shear_rate(table, fits, "s"), plots.mu_of_i(table, fits, "s")):
        hollow = [ln for ln in ax.lines if ln.get_markerfacecolor() == "white" and len(ln.get_xdata())]
        assert sum(len(ln.get_xdata()) for ln in hollow) == 2
        assert "hollow: run not converged" in [t.get_text() for t in ax.get_legend().get_texts()]


def _tradeoff_table():
    """Five ok settings (three cost bases) and one unstable one, each measure's columns filled."""
    rng = np.random.default_rng(3)
    runs = ["ref", "coarse", "soft", "every2", "half", "bad"]
    table = pd.DataFrame({"run": runs, "changed": ["(study scene)", "n_res=12", "youngs_modulus=6e+06",
                                                   "snapshot_stride=2", "average_until=0.1", "time_step=1"],
                          "n_replicas": 3, "status": ["ok"] * 5 + ["unstable"],
                          "cost_basis": ["measured", "measured", "measured", "shared", "until", np.nan],
                          "speedup_steps": [1.0, 2.0, 6.3, 1.0, 2.0, np.nan], "torque_from": "ring_torque.dat"})
    for m in MEASURES:
        table[m.value] = np.r_[0.0, rng.uniform(0.01, 0.2, 4), np.nan]
        table[m.noise] = 0.02
        table[m.resolved] = [False, True, True, False, False, False]
    table.loc[2, "torque_gap_rel"] = 3.0  # far above the capped axis: noted, not plotted at its value
    return table


def test_pareto_plot_labels_every_panel_and_numbers_the_settings():
    axes = plots.tradeoff(_tradeoff_table(), "study: speed against accuracy")
    assert axes.shape == (2, 3)
    for ax, m in zip(axes.flat, MEASURES):
        _labelled(ax)
        assert ax.get_ylabel() == m.label and "error" in ax.get_ylabel()  # not the legend's label
        assert ax.get_title() == m.title.format(torque_from="ring_torque.dat")
        # measured: resolved (coarse, soft) and not (ref); shared and until: one series each
        assert len(_errorbars(ax)) == 4
        numbers = {n for t in ax.texts for n in t.get_text().split(",") if n.isdigit()}
        capped = m.key == "torque_gap"
        assert numbers == ({"1", "2", "4", "5"} if capped else {"1", "2", "3", "4", "5"})
    assert "3: 3" in axes.flat[5].texts[-1].get_text()  # the capped one, numbered and valued
    key = [t.get_text() for t in axes.flat[0].figure.legends[0].get_texts()]
    assert key == ["1  ref: (study scene)", "2  coarse: n_res=12", "3  soft: youngs_modulus=6e+06",
                   "4  every2: snapshot_stride=2", "5  half: average_until=0.1"]


def _crosses(ax):
    return [ln for ln in ax.lines if ln.get_marker() == "x"]


def test_pareto_plot_crosses_out_the_settings_that_are_not_converged():
    axes = plots.tradeoff(_tradeoff_table(), "t")
    assert not any(_crosses(ax) for ax in axes.flat)  # no verdict column: none marked
    plt.close("all")
    table = _tradeoff_table().assign(verdict="converged")
    table.loc[1, "verdict"] = "drifting (1 of 3)"  # coarse
    axes = plots.tradeoff(table, "t")
    for ax, m in zip(axes.flat, MEASURES):
        (cross,) = _crosses(ax)  # one series, over coarse's point only
        assert cross.get_xdata().tolist() == [2.0] and cross.get_ydata()[0] == pytest.approx(abs(table.loc[1, m.value]))
    assert "×: not converged" in [t.get_text() for t in axes.flat[0].get_legend().get_texts()]
    key = [t.get_text() for t in axes.flat[0].figure.legends[0].get_texts()]
    assert key[1] == "2  coarse: n_res=12 (not converged)" and not any("not converged" in k for k in key[:1] + key[2:])


def test_pareto_numbers_of_coincident_points_share_one_label():
    table = _tradeoff_table()
    table.loc[[3, 4], "speedup_steps"] = 1.0
    for m in MEASURES:
        table.loc[[0, 3, 4], m.value] = 0.0  # three settings on one spot: one label "1,4,5", not three on top
    ax = plots.tradeoff(table, "t")[0, 0]
    labels = [t.get_text() for t in ax.texts]
    assert sorted(labels) == sorted(["1,4,5", "2", "3"])


def _tradeoff_profiles():
    x = np.linspace(0.5, 9.5, 5)
    frames = [pd.DataFrame({"setting": s, "bin": range(5), "x_over_d": x, "deviatoric_fraction": 0.2 + k * 0.01,
                            "deviatoric_fraction_err": 0.01, "d_deviatoric_fraction": k * 0.01,
                            "d_deviatoric_fraction_err": 0.01, "u_theta_norm": np.exp(-x) * (1 + k / 10),
                            "u_theta_norm_err": 1e-3, "d_u_theta_norm": k * 1e-3, "d_u_theta_norm_err": 1e-3})
              for k, s in enumerate(("ref", "coarse", "soft"))]
    return pd.concat(frames, ignore_index=True)


def test_tradeoff_profiles_means_and_differences():
    axes = plots.tradeoff_profiles(_tradeoff_profiles(), "ref", "study: profiles")
    assert axes.shape == (2, 2)
    for ax in axes.flat:
        _labelled(ax)
    assert all(len(_errorbars(ax)) == 3 for ax in axes[0])  # every setting's mean, the reference's included
    assert all(len(_errorbars(ax)) == 2 and len(ax.collections) >= 1 for ax in axes[1])  # differences, band
    assert "reference" in axes[1, 0].get_ylabel() and axes[0, 1].get_yscale() == "log"
    assert axes[0, 0].figure.get_suptitle().startswith("study: profiles")
    assert [t.get_text() for t in axes[0, 0].get_legend().get_texts()] == ["ref (reference)", "coarse", "soft"]


def test_tradeoff_profiles_draw_settings_that_are_not_converged_dashed_and_hollow():
    axes = plots.tradeoff_profiles(_tradeoff_profiles(), "ref", "t", converged={"ref": False, "coarse": True,
                                                                                 "soft": False})
    assert [t.get_text() for t in axes[0, 0].get_legend().get_texts()] == [
        "ref (reference) (not converged)", "coarse", "soft (not converged)"]
    hollow = {"ref": True, "coarse": False, "soft": True}
    for row, shown in ((0, ["ref", "coarse", "soft"]), (1, ["coarse", "soft"])):  # no difference for the reference
        for ax in axes[row]:
            lines = [c.lines[0] for c in _errorbars(ax)]
            assert [ln.get_linestyle() == "--" for ln in lines] == [hollow[s] for s in shown]
            assert [ln.get_markerfacecolor() == "none" for ln in lines] == [hollow[s] for s in shown]


def test_torque_cg_five_profiles_and_the_ring_torques():
    x = np.linspace(0.5, 9.5, 6)
    bins = pd.DataFrame({"x_over_d": x, "torque_profile": 1e-3, "torque_profile_err": 1e-4,
                         "torque_circle": 0.9e-3, "torque_circle_err": 2e-4,
                         "torque_sampled": 1.0e-3, "torque_sampled_err": 5e-5})
    cg = pd.DataFrame({"x_over_d": x, "torque_profile": 1.1e-3, "torque_profile_err": 1e-4,
                       "torque_sampled": 1.02e-3, "torque_sampled_err": 5e-5})
    balance = {"torque_inner": 1.0e-3, "torque_inner_err": 5e-5, "torque_outer": -1.05e-3}
    fig, given = plt.subplots()
    ax = plots.torque_cg(bins, cg, balance, "study: alpha0.77", ax=given)
    assert ax is given
    _labelled(ax)
    assert "mN m" in ax.get_ylabel() and ax.get_title() == "study: alpha0.77"
    assert len(_errorbars(ax)) == 5  # Lätzel; kernel CG and circle from the snapshots and from the samples
    lines = [ln for ln in ax.lines if ln.get_label().startswith(("inner", "outer"))]
    assert len(lines) == 2 and len(ax.patches) == 1  # inner and outer ring; the inner ring's error band
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"stress in radial bins (Lätzel), snapshots", "smoothed stress (kernel CG), snapshots",
            "smoothed stress (kernel CG), engine samples", "force across circles, snapshots",
            "force across circles, engine samples"} <= set(labels)
    assert len(labels) == 7
    assert any(t.startswith("inner ring 1 mN m") for t in labels)
    # an unstable run: no ring torques, the profiles (NaN) still drawn
    bare = plots.torque_cg(bins * np.nan, cg * np.nan, {"balance": "not computed"}, "t")
    assert len(_errorbars(bare)) == 3 and not bare.patches  # no sampled profiles to draw
    # a run without engine samples (LIGGGHTS): three series
    no_samples = ["torque_sampled", "torque_sampled_err"]
    assert len(_errorbars(plots.torque_cg(bins.drop(columns=no_samples), cg.assign(torque_sampled=np.nan),
                                          balance, "t"))) == 3
    # null errors in summary.json (too few blocks): the ring lines without the band
    nulls = plots.torque_cg(bins, cg, {**balance, "torque_inner_err": None, "torque_outer": None}, "t")
    assert len([ln for ln in nulls.lines if ln.get_label().startswith("inner")]) == 1 and not nulls.patches
