"""Local rheology per bin (issue 21, item 3): pressure, full shear rate, inertial number, stress ratio."""

import numpy as np
import pandas as pd
import pytest

from shearcell import columns

from shearcell.analysis.fields import local_rheology, local_shear_rate, wall_bins

from conftest import make_scene


def _couette(n_snap=400, seed=0, noise=0.0):
    """A Couette flow u = A r + B / r (rate -2B/r^2) under constant stresses, with optional white noise."""
    rng = np.random.default_rng(seed)
    r = np.linspace(0.105, 0.245, 13)
    a, b = 0.5, -2.0e-3
    u = np.broadcast_to(a * r + b / r, (n_snap, r.size)) * (1 + noise * rng.standard_normal((n_snap, r.size)))
    ones = np.ones((n_snap, r.size))
    contact = {"sigma_rr": 300.0 * ones, "sigma_tt": 100.0 * ones, "sigma_rt": -40.0 / r**2 * 1e-2 * ones}
    kinetic = {"rr": 10.0 * ones, "tt": 30.0 * ones, "rt": 2.0 * ones}
    return r, u, contact, kinetic, (a, b)


def test_an_exact_couette_flow_gives_the_rate_pressure_inertial_number_and_mu_it_was_built_with():
    r, u, contact, kinetic, (a, b) = _couette()
    d, rho2, h = 0.01, 2.0 / 3.0 * 964 * 0.01, 0.01
    got = local_rheology(r, u, contact, kinetic, d, rho2, h)
    rate = 2 * abs(b) / r**2  # |du/dr - u/r| = |-2B/r^2|; the rigid part A r has none
    # np.gradient is second order inside and first order at the ends: exact inside for this u only up to O(dr^2)
    np.testing.assert_allclose(got["shear_rate"].mean[1:-1], rate[1:-1], rtol=2e-2)
    p = 0.5 * (300 + 100 + 10 + 30)
    np.testing.assert_allclose(got["pressure"].mean, p)
    tau = np.abs(-40.0 / r**2 * 1e-2 + 2.0)
    np.testing.assert_allclose(got["mu_local"].mean, tau / p)
    np.testing.assert_allclose(got["inertial_number"].mean, got["shear_rate"].mean * d * np.sqrt(rho2 / (p * h)))
    # twice the thesis's eq 2.15 rate
    np.testing.assert_allclose(got["shear_rate"].mean, 2 * local_shear_rate(r, u.mean(axis=0)))
    # noise-free: no scatter
    assert np.nanmax(got["pressure"].error) < 1e-9 and np.nanmax(got["mu_local"].error) < 1e-9


def test_the_errors_of_the_inertial_number_and_mu_follow_the_scatter_of_the_snapshots():
    # replicate the noisy flow; the reported errors should match the spread of the replicas' means
    means, errors = [], []
    for seed in range(60):
        r, u, contact, kinetic, _ = _couette(n_snap=200, seed=seed, noise=0.3)
        rng = np.random.default_rng(1000 + seed)
        contact = {k: v * (1 + 0.2 * rng.standard_normal(v.shape)) for k, v in contact.items()}
        got = local_rheology(r, u, contact, kinetic, 0.01, 6.4, 0.01)
        means.append(got["inertial_number"].mean[6])
        errors.append(got["inertial_number"].error[6])
    spread, typical = np.std(means, ddof=1), np.median(errors)
    assert typical == pytest.approx(spread, rel=0.3)


def test_the_bins_next_to_the_rings_are_flagged():
    s = make_scene()  # the standard cell: H = 15 d in 13 bins of 1.15 d
    edges = np.linspace(s.inner_radius, s.outer_radius, 14)
    flags = wall_bins(edges[:-1], edges[1:], s.inner_radius, s.outer_radius, s.mean_diameter)
    assert flags.tolist() == [1, 1] + [0] * 9 + [1, 1]


def test_the_mean_diameter_and_areal_density_of_a_bimodal_mix():
    s = make_scene(size_distribution="bimodal", size_ratio=0.8, small_fraction=0.5, packing="random")
    assert s.mean_diameter == pytest.approx(0.9 * s.diameter)
    d3, d2 = 0.5 * (0.8**3 + 1), 0.5 * (0.8**2 + 1)
    assert s.grain_areal_density == pytest.approx(2 / 3 * s.density * s.diameter * d3 / d2)
    mono = make_scene()
    assert mono.grain_areal_density == pytest.approx(2 / 3 * mono.density * mono.diameter)


def test_a_real_run_reports_the_local_rheology(tiny_run):
    from shearcell import load_run
    from shearcell.analysis import analyse
    from conftest import TINY_ANALYSIS

    bins, _, _ = analyse(load_run(tiny_run, TINY_ANALYSIS))
    for col in ("pressure", "shear_rate", "inertial_number", "mu_local", "wall_bin"):
        assert col in bins.columns
    ok = bins["shear_rate"].notna()
    np.testing.assert_allclose(bins.loc[ok, "shear_rate"], 2 * bins.loc[ok, "shear_rate_local"], rtol=1e-9)
    np.testing.assert_allclose(bins["pressure"], 0.5 * (bins["sigma_T"] + bins["sigma_k_T"]), rtol=1e-9)
    assert bins["wall_bin"].iloc[0] == 1 and bins["wall_bin"].iloc[-1] == 1


# ---------------------------------------------------------------- the study's fits
from shearcell.study import rheology as rheo  # noqa: E402


def _law_bins(seed, mu_s=0.25, mu_2=0.65, i_0=0.3, phi_max=0.82, a=0.35, n=40, rel=0.03):
    """Bins on the laws with relative noise of known size, I over three decades."""
    rng = np.random.default_rng(seed)
    i_num = np.logspace(-3, 0, n)
    mu = rheo.jop(i_num, mu_s, mu_2, i_0)
    phi = rheo.dilatancy(i_num, phi_max, a)
    mu_err, phi_err = rel * mu, 0.005 * np.ones(n)
    return i_num, mu + mu_err * rng.standard_normal(n), mu_err, phi + phi_err * rng.standard_normal(n), phi_err


def test_the_local_laws_are_recovered_within_their_intervals_at_the_nominal_rate():
    hits = {"mu_s": 0, "mu_2": 0, "I_0": 0, "phi_max": 0, "a": 0}
    truth = {"mu_s": 0.25, "mu_2": 0.65, "I_0": 0.3, "phi_max": 0.82, "a": 0.35}
    n_rep = 200
    for seed in range(n_rep):
        i_num, mu, mu_err, phi, phi_err = _law_bins(seed)
        fits = {**rheo.fit_mu_of_i(i_num, mu, mu_err), **rheo.fit_phi_of_i(i_num, phi, phi_err)}
        for k, v in truth.items():
            hits[k] += fits[f"{k}_lo"] <= v <= fits[f"{k}_hi"]
    # 95 % intervals: 190 of 200 expected, one binomial sd about 3
    for k, h in hits.items():
        assert 180 <= h <= 200, (k, h)


def test_too_few_bins_or_too_narrow_a_range_give_no_fit():
    i_num, mu, mu_err, phi, phi_err = _law_bins(0)
    assert rheo.fit_mu_of_i(i_num[:4], mu[:4], mu_err[:4]) is None
    narrow = (i_num > 0.1) & (i_num < 0.5)
    assert rheo.fit_mu_of_i(i_num[narrow], mu[narrow], mu_err[narrow]) is None
    assert rheo.fit_phi_of_i(i_num[narrow], phi[narrow], phi_err[narrow]) is None


def test_the_table_flags_the_flowing_bins():
    bins = pd.DataFrame({"study": "s", "run": ["a"] * 4, "bin": range(4), "r_mid": 0.1, "x_over_d": [0.5, 1.5, 2.5, 3.5],
                         "inertial_number": [0.5, 0.1, 1e-4, np.nan], "mu_local": 0.4, "solid_fraction": 0.8,
                         "wall_bin": [1, 0, 0, 0], "extra": 1.0})
    for c in ("inertial_number_err", "mu_local_err", "solid_fraction_err", "pressure", "pressure_err",
              "shear_rate", "shear_rate_err"):
        bins[c] = 0.01
    table = rheo.rheology_table(bins)
    assert list(table.columns) == [c.name for c in columns.RHEOLOGY]
    assert table["flowing"].tolist() == [0, 1, 0, 0]  # a wall bin, flowing, creeping, undefined


def test_the_rheology_figure_draws_bins_fits_and_bands(tmp_path):
    from shearcell import plots

    i_num, mu, mu_err, phi, phi_err = _law_bins(1)
    table = pd.DataFrame({"study": "s", "run": np.repeat(["a", "b"], 20), "bin": np.tile(range(20), 2),
                          "x_over_d": 1.0, "inertial_number": i_num, "inertial_number_err": 0.0,
                          "mu_local": mu, "mu_local_err": mu_err, "solid_fraction": phi,
                          "solid_fraction_err": phi_err, "pressure": 1.0, "pressure_err": 0.0, "shear_rate": 1.0,
                          "shear_rate_err": 0.0, "wall_bin": 0, "flowing": (i_num >= rheo.I_MIN).astype(int)})
    table["r_mid"] = 0.1 + 0.01 * table["bin"]
    table["shear_rate_local_law"] = table["shear_rate_nonlocal"] = np.nan
    fits = rheo.rheology_fits(table, 0.01)
    table = rheo.with_predictions(table, fits)
    assert fits["mu_of_I"] and fits["phi_of_I"] and fits["flowing_bins"] == 40 and fits["runs"] == ["a", "b"]
    axes = plots.rheology(table, fits, "s: local rheology")
    assert "inertial number" in axes[0].get_xlabel() and axes[0].get_xscale() == "log"
    # every panel labelled, with units
    for ax, y in zip(axes, ("mu", "Phi", "shear rate")):
        assert ax.get_xlabel().endswith("]") and ax.get_ylabel().endswith("]") and y in ax.get_ylabel()
    assert "x / d" in axes[2].get_xlabel() and axes[2].get_yscale() == "log"
    assert len(axes[0].collections) >= 1  # the band
    labels = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert "a" in labels and "b" in labels and any("μ_s" in t for t in labels)
    plots.save(axes, tmp_path / "rheology.png")
    assert (tmp_path / "rheology.png").stat().st_size > 10_000
    # legends by parameter value; an unconverged run in crosses and named so
    axes = plots.rheology(table, fits, "s", labels={"a": "α = 0.77", "b": "α = 0.81"},
                          converged={"a": True, "b": False})
    for ax in axes[[0, 2]]:
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "α = 0.77" in labels and "α = 0.81 (not converged)" in labels
    markers = {c.get_label(): c.lines[0].get_marker() for c in axes[2].containers}
    assert markers == {"α = 0.77": "o", "α = 0.81 (not converged)": "x"}


def _two_law_table():
    """Run a on the laws with μ_s = 0.25, run b on a stiffer law (μ_s = 0.6): 40 flowing bins each."""
    parts = []
    for run, seed, mu_s, mu_2 in (("a", 2, 0.25, 0.65), ("b", 3, 0.6, 1.0)):
        i_num, mu, mu_err, phi, phi_err = _law_bins(seed, mu_s=mu_s, mu_2=mu_2)
        parts.append(pd.DataFrame({"study": "s", "run": run, "bin": range(i_num.size), "x_over_d": 1.0,
                                   "r_mid": 0.1 + 0.001 * np.arange(i_num.size), "inertial_number": i_num,
                                   "inertial_number_err": 0.0, "mu_local": mu, "mu_local_err": mu_err,
                                   "solid_fraction": phi, "solid_fraction_err": phi_err, "pressure": 1.0,
                                   "pressure_err": 0.0, "shear_rate": 1.0, "shear_rate_err": 0.0, "wall_bin": 0,
                                   "flowing": (i_num >= rheo.I_MIN).astype(int)}))
    table = pd.concat(parts, ignore_index=True)
    table["shear_rate_local_law"] = table["shear_rate_nonlocal"] = np.nan
    return table


def test_the_fits_leave_the_bins_of_unconverged_runs_out():
    table = _two_law_table()
    both = rheo.rheology_fits(table, 0.01)  # no verdicts: every run counts as converged
    assert both["runs"] == ["a", "b"] and both["unconverged"] == [] and both["includes_unconverged"] is False
    # the two laws together pull μ_s well away from run a's 0.25: leaving b out must show
    assert not both["mu_of_I"]["mu_s_lo"] <= 0.25 <= both["mu_of_I"]["mu_s_hi"]
    fits = rheo.rheology_fits(table, 0.01, {"a": True, "b": False})
    assert fits["runs"] == ["a"] and fits["unconverged"] == ["b"] and fits["includes_unconverged"] is False
    assert fits["flowing_bins"] == int(table.loc[table["run"] == "a", "flowing"].sum())
    mu = fits["mu_of_I"]
    assert mu["mu_s_lo"] <= 0.25 <= mu["mu_s_hi"] and abs(mu["mu_s"] - both["mu_of_I"]["mu_s"]) > 0.05
    assert fits["phi_of_I"]["points"] == fits["flowing_bins"]
    # no converged run: every run fitted, and rheology.json says so
    none = rheo.rheology_fits(table, 0.01, {"a": False, "b": False})
    assert none["runs"] == ["a", "b"] and none["unconverged"] == ["a", "b"] and none["includes_unconverged"] is True
    assert none["mu_of_I"]["mu_s"] == pytest.approx(both["mu_of_I"]["mu_s"])
    # a converged run without flowing bins fits nothing: every run fitted then, flagged
    creeping = table.assign(flowing=np.where(table["run"] == "a", 0, table["flowing"]))
    flagged = rheo.rheology_fits(creeping, 0.01, {"a": True, "b": False})
    assert flagged["runs"] == ["b"] and flagged["includes_unconverged"] is True and flagged["mu_of_I"]


def test_the_rheology_figure_says_when_the_fits_include_unconverged_runs():
    from shearcell import plots

    table = _two_law_table()
    for verdicts, caveat in (({"a": True, "b": False}, False), ({"a": False, "b": False}, True)):
        fits = rheo.rheology_fits(table, 0.01, verdicts)
        axes = plots.rheology(rheo.with_predictions(table, fits), fits, "s", converged=verdicts)
        for ax in axes[:2]:
            fitted = [t.get_text() for t in ax.get_legend().get_texts() if t.get_text().startswith(("μ_s", "Φ_max"))]
            assert len(fitted) == 1 and fitted[0].endswith("(fit includes unconverged runs)") == caveat


# ---------------------------------------------------------------- the nonlocal fluidity model
from shearcell.study import fluidity  # noqa: E402

R_IN, GAP, D = 0.1, 0.15, 0.01
R_BINS = R_IN + (np.arange(13) + 0.5) * GAP / 13


LAW = {"mu_s": 0.25, "mu_2": 0.65, "I_0": 0.3, "I_cap": 1.0}


def _annulus(amplitude, mu_wall=0.45, scale=50.0):
    """A steady annulus at constant pressure: μ = μ_w (R/r)² from the torque balance."""
    mu = mu_wall * (R_IN / R_BINS) ** 2
    rate_scale = np.full(R_BINS.size, scale)
    return mu, rate_scale, fluidity.predict(R_BINS, mu, rate_scale, LAW, amplitude, D, (R_IN, R_IN + GAP))


def test_a_vanishing_amplitude_is_the_local_law_and_a_larger_one_spreads_the_flow():
    mu, scale, rate = _annulus(1e-3)
    local = fluidity.local_rate(mu, scale, LAW)
    # the local law inverted: mu = jop(I_loc)
    np.testing.assert_allclose(rheo.jop(local[mu > 0.26] / scale[mu > 0.26], 0.25, 0.65, 0.3), mu[mu > 0.26])
    flowing = mu > 0.26
    np.testing.assert_allclose(rate[flowing], local[flowing], rtol=0.02)
    assert np.all(rate[mu < 0.24] < 1e-3 * rate[0])
    _, _, wide = _annulus(1.0)
    assert np.all(wide[~flowing] > 0) and wide[-1] > 1e-3 * wide[0]  # flow where the local law has none


def test_the_solver_keeps_the_fluidity_of_a_uniform_local_fluidity():
    # g_loc constant, any xi: g = g_loc solves the ODE with zero flux exactly
    r = np.linspace(R_IN, R_IN + GAP, fluidity.GRID)
    mu = np.full(r.size, 0.4)
    g = fluidity.solve(r, mu, np.full(r.size, 3.0), 0.7, D, 0.25)
    np.testing.assert_allclose(g, 3.0, rtol=1e-9)


def test_the_amplitude_is_recovered_within_its_interval():
    rng = np.random.default_rng(7)
    runs = []
    for mu_wall in (0.35, 0.45, 0.6):
        mu, scale, rate = _annulus(0.6, mu_wall=mu_wall)
        noisy = rate * np.exp(0.05 * rng.standard_normal(rate.size))
        runs.append({"r": R_BINS, "mu": mu, "rate_scale": scale, "shear_rate": noisy,
                     "use": np.ones(R_BINS.size, bool), "walls": (R_IN, R_IN + GAP)})
    got = fluidity.fit_amplitude(runs, LAW, D)
    assert got["A_lo"] <= 0.6 <= got["A_hi"] and got["A_hi"] / got["A_lo"] < 1.5
    assert got["A"] == pytest.approx(0.6, rel=0.1)
    assert got["rms_log"] == pytest.approx(0.05, rel=0.4)
    assert got["rms_log_local"] > 3 * got["rms_log"]  # the local law misses the creeping tail
