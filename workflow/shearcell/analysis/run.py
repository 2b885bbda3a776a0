"""The analysis of one run: snapshots -> bin table, time series and summary.

:class:`RunAnalysis` reads every selected snapshot through its reducers
(:mod:`.reducers`), then concludes in steps: the per-snapshot stresses and the
time series, the steady-state window, the spikes, the time means with their
errors, the kinetic stress, the torque profile and balance, and the tables.
The bin table is built twice by the same code: from the snapshots'
Lätzel sums (bins_snapshots.csv), and from the engine's time-averaged
profiles (:mod:`.profiles`) where the run has them, which then make
bins.csv and the summary's profile figures. Each output column is defined in
:mod:`shearcell.columns`.

A run marked unstable by the engine runner, or whose snapshots show numerical
trouble (:class:`shearcell.stability.Monitor`), is not averaged: its tables
hold NaN and its summary ``status: unstable`` with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .. import binning, columns, layout, stats, steady, stopping
from ..errors import DumpError
from .base import Progress, SnapshotAnalysis
from .cg import KernelCG
from .circle import CircleTorque, circle_radii, sampled_contact
from .fields import (bin_stress, domain_stresses, kinetic_stress, linearised_errors, local_rheology,
                     local_shear_rate, moving_average, shear_band_width, wall_bins)
from . import routes
from .profiles import KINETIC, SampledBins
from .order import HexaticOrder, order_trend, trend_limit
from .reducers import DomainSeries, LatzelBins, StabilityWatch
from .snapshot import Snapshot
from .summary import RunSummary
from .torque import gap_torque, profile_weights, torque_balance

if TYPE_CHECKING:
    from ..runs import Run

#: Window of the moving average in the time-development plot (thesis fig 4.1) [s].
MOVING_AVERAGE_WINDOW = 0.4
#: MSER batch size (MSER-5).
MSER_BATCH = 5
#: Sign that makes the torque profile positive when it carries the inner ring's drive.
TORQUE_SIGN = 1.0
#: The servo holds its pressure when the time mean is within this fraction of the target (issue 21) ...
PRESSURE_TOLERANCE = 0.02
#: ... or within this many of its standard errors: a deviation the run cannot resolve is not one.
PRESSURE_SIGMAS = 2.0
#: summary.json's torque_balance keys of the circle torque, from the profile keys of the same rule.
CIRCLE_BALANCE_KEYS = {"mean": "profile_mean", "mean_err": "profile_mean_err", "chi2_dof": "chi2_dof"}
#: The torque profiles whose contact part is the inner ring's torque less the engine's chunk sums: every
#: bin carries the ring's noise, so their flatness is judged on each bin's deviation (torque_balance samples).
SHARED_NOISE = ("sampled", "cg_sampled")
#: The profile the torque-balance verdict is taken from: the circle torque with its contact part
#: sampled in the engine where the run has it (``circle_torque.dat``), else the Lätzel profile.
SAMPLED_MEASURE, PROFILE_MEASURE = "torque_sampled", "torque_profile"
#: summary.json ``profiles_from`` of a run whose bins.csv comes from its snapshots.
SNAPSHOTS = "snapshots"
#: Where the bin sums of a bin table come from: the snapshots, or the engine's interval profiles.
BinSums = LatzelBins | SampledBins
#: The circle-torque columns, the same in bins.csv and bins_snapshots.csv (they take no bin sums).
CIRCLE_COLUMNS = ("r_circle", "torque_circle", "torque_circle_err", "torque_sampled", "torque_sampled_err")
#: Columns of bins.csv and timeseries.csv, in order.
BIN_COLUMNS = columns.names(columns.BINS)
BIN_VALUE_COLUMNS = columns.names(columns.BIN_VALUES)
TIMESERIES_COLUMNS = columns.names(columns.TIMESERIES)


@dataclass(frozen=True)
class Window:
    """The steady-state window: which snapshots are averaged, and how it was found.

    Attributes
    ----------
    idx : numpy.ndarray
        Indices of the averaged snapshots.
    i_steady, i_steady_ke : int
        MSER-5 start on sigma_D and on the kinetic energy (after the first snapshot).
    t_steady, t_cut : float
        Time of the MSER start, and of the cut used (MSER's, or the fixed transient) [s].
    """

    idx: np.ndarray
    i_steady: int
    i_steady_ke: int
    t_steady: float
    t_cut: float


class RunAnalysis(SnapshotAnalysis):
    """Bin table, time series and summary of a run.

    Examples
    --------
    >>> a = RunAnalysis(load_run("results/smoke/alpha0.8")).run()   # doctest: +SKIP
    >>> a.bins[["x_over_d", "sigma_T"]], a.summary.torque_balance     # doctest: +SKIP
    """

    def __init__(self, run: "Run"):
        super().__init__(run)
        s = self.scene
        self.edges = binning.bin_edges(s.inner_radius, s.outer_radius, s.n_bins)
        self.areas = binning.bin_areas(self.edges)
        self.r_mid = 0.5 * (self.edges[:-1] + self.edges[1:])
        self.h = s.cell_thickness
        self.watch = StabilityWatch(s)
        self.latzel = LatzelBins(s, self.edges)
        self.series = DomainSeries(s)
        self.circle = CircleTorque(s, *circle_radii(s, self.r_mid))
        self.cg = KernelCG(s, self.r_mid)
        self.order = HexaticOrder(s)
        #: The reducers every snapshot passes through, in order.
        self.reducers = [self.watch, self.latzel, self.series, self.circle, self.cg, self.order]
        self._bins: pd.DataFrame | None = None
        self._bins_cg: pd.DataFrame | None = None
        self._bins_snapshots: pd.DataFrame | None = None
        self._timeseries: pd.DataFrame | None = None
        self._summary: RunSummary | None = None
        #: The torque profiles besides the Lätzel one, per steady snapshot (or interval) with their means,
        #: by the summary's prefix (circle, sampled, cg, cg_sampled; None where the run has none); empty
        #: until computed and in an unstable run.
        self.torque_profiles: dict[str, tuple[np.ndarray, stats.MeanError] | None] = {}

    # ---- results -----------------------------------------------------------------
    @property
    def bins(self) -> pd.DataFrame:
        """The radial bin table (bins.csv): from the engine's profiles where the run has them, else the snapshots."""
        self._require("bins")
        return self._bins

    @property
    def bins_cg(self) -> pd.DataFrame:
        """The kernel coarse-graining at the bins' middle radii (bins_cg.csv), over the same steady window."""
        self._require("bins_cg")
        return self._bins_cg

    @property
    def bins_snapshots(self) -> pd.DataFrame:
        """The same bin table from the snapshots alone (bins_snapshots.csv): bins.csv's cross-check."""
        self._require("bins_snapshots")
        return self._bins_snapshots

    @property
    def timeseries(self) -> pd.DataFrame:
        """Domain averages per snapshot (timeseries.csv)."""
        self._require("timeseries")
        return self._timeseries

    @property
    def summary(self) -> RunSummary:
        """The run summary (summary.json)."""
        self._require("summary")
        return self._summary

    # ---- the loop ------------------------------------------------------------------
    def run(self, progress: Progress | None = None) -> "RunAnalysis":
        """Analyse the run; one the engine runner marked unstable is not read."""
        meta = self._meta()
        if meta.get("status") == "unstable":
            self._set_unstable(meta.get("reason") or "marked unstable by the engine run")
            self._done = True
            return self
        super().run(progress)
        return self

    def _single_snapshot(self, snapshot: Snapshot) -> None:
        for reducer in self.reducers:
            reducer.accumulate(snapshot)

    def _conclude(self) -> None:
        if self.watch.reasons():
            self._set_unstable("; ".join(self.watch.reasons()))
            return
        n = len(self.series.rows)
        if n < 2:
            raise DumpError(f"{self.run_dir.data_path / layout.ATOMS_DUMP}: {n} snapshot(s) to analyse; "
                            "at least 2 are needed (a longer run, or a later average_until)")
        m_all = self.latzel.stack("m")
        snap = bin_stress(m_all, self.areas, self.h)
        ts, rings_sampled = self._series(snap)
        window = self._window(ts)
        spike_list = self._spikes(ts, window, snap)
        bins, profile = self._bin_table(self.latzel, m_all, snap, ts, window.idx)
        circle = self._circle_torque(window.idx)
        bins["r_circle"] = self.circle.radii
        bins["torque_circle"], bins["torque_circle_err"] = circle[1].mean, circle[1].error
        # the engine's chunk tables, each interval's means at the snapshots (None where the run has none)
        t = ts["time"].to_numpy()
        chunk_sums, chunk_profiles = self.run_dir.circle_sums(t), self.run_dir.profiles(t)
        sampled = self._sampled_circle(ts, window.idx, chunk_sums)
        bins["torque_sampled"], bins["torque_sampled_err"] = ((sampled[1].mean, sampled[1].error) if sampled
                                                              else (np.nan, np.nan))
        self._timeseries = ts[list(columns.timeseries_names(self.scene.pressure_controlled))]
        self._bins_snapshots = bins[list(BIN_COLUMNS)]
        self._bins_cg = self.cg.table(window.idx, float(ts["time"].iloc[window.idx[0]]))
        cg = self.cg.torque(window.idx)[0]  # per snapshot (the table holds only its mean)
        cg = cg, stats.block_mean(cg)
        cg_sampled = self._sampled_cg(ts, window.idx, chunk_sums, chunk_profiles)
        if cg_sampled is not None:
            self._bins_cg["torque_sampled"] = cg_sampled[1].mean
            self._bins_cg["torque_sampled_err"] = cg_sampled[1].error
        # the engine's time-averaged profiles are the primary route where the run has them
        from_profiles = self._sampled_table(ts, window.idx, bins, chunk_profiles)
        compared = None
        # the reported area-mean sigma_T per snapshot (or interval) of the route bins.csv takes
        reported, used = snap["sigma_T"], window.idx
        if from_profiles is not None:
            table, sampled_profile, rows, sampled_sigma_t = from_profiles
            at = np.searchsorted(window.idx, rows)  # the compared intervals among the snapshots' window
            # the gap torques with the fixed weights the balance gives bins.csv's profile (gap_torque)
            good, wt = profile_weights(sampled_profile[1])
            weights = np.zeros(good.size)
            weights[good] = wt
            compared = routes.compare((snap["sigma_T"][rows], sampled_sigma_t[rows]),
                                      (profile[0][at], sampled_profile[0]), self.areas, weights)
            bins, profile, reported, used = table, sampled_profile, sampled_sigma_t, rows
        self._bins = bins[list(BIN_COLUMNS)]
        self.torque_profiles = {"circle": circle, "sampled": sampled, "cg": cg, "cg_sampled": cg_sampled}
        # the stopping rule's σ_T target judges the reported σ_T: the profiles' where bins.csv takes them
        judged = {"sigma_T": routes.area_mean(reported, self.areas)} if from_profiles is not None else None
        self._summary = self._summarise(bins, ts, window, spike_list, rings_sampled, profile, self.torque_profiles,
                                        judged)
        self._summary.profiles_from = self.run_dir.profiles_source if from_profiles is not None else SNAPSHOTS
        reported_mean = stats.block_mean(routes.area_mean(reported[used], self.areas))
        self._summary.sigma_T_mean_err = _finite_or_none(reported_mean.error)
        self._summary.slow_modes = (["sigma_T_mean"] if bool(reported_mean.slow) else []) + self._summary.slow_modes
        self._summary.routes = compared

    # ---- the steps of the conclusion ---------------------------------------------------
    def _series(self, snap: dict[str, np.ndarray]) -> tuple[pd.DataFrame, bool]:
        """The time series, with the sampled ring torques where the run wrote them; and whether it did."""
        ts = pd.DataFrame(self.series.rows)
        t = ts["time"].to_numpy()
        # the ring torques sampled once per collision time (ring_torque.dat) where
        # the deck wrote them: the snapshots' own are a rare-event sample next to a dilute layer
        sampled = self.run_dir.ring_torques(t)
        if sampled is not None:
            ts[list(sampled.columns)] = sampled.to_numpy()
        sigma_d, sigma_t = domain_stresses(self.latzel.stack("m"), self.areas, self.h)
        ts.insert(1, "sigma_D", sigma_d)
        ts.insert(2, "sigma_T", sigma_t)
        with np.errstate(divide="ignore", invalid="ignore"):
            ts.insert(3, "deviatoric_fraction", ts["sigma_D"] / ts["sigma_T"])
        ts.insert(4, "sigma_D_ma", moving_average(t, ts["sigma_D"].to_numpy(), MOVING_AVERAGE_WINDOW))
        ts.insert(5, "sigma_T_ma", moving_average(t, ts["sigma_T"].to_numpy(), MOVING_AVERAGE_WINDOW))
        return ts, sampled is not None

    def _window(self, ts: pd.DataFrame) -> Window:
        """The averaged snapshots, after MSER's start or the fixed transient; marks ``ts.steady``.

        MSER-5 on sigma_D after the first snapshot (the contact-free packing, never
        part of a steady state); the same rule on the kinetic energy is reported beside it.
        An adaptive run's ``warmup`` is never averaged: the starts are sought after it.
        """
        s, t = self.scene, ts["time"].to_numpy()
        skip = steady.warmup_skip(t, s.warmup)
        i_steady = skip + stats.mser_start(ts["sigma_D"].to_numpy()[skip:], batch=MSER_BATCH)
        if s.adaptive:
            # the window the segment controller judged (shearcell.stopping): the latest start of the five observables
            i_steady = steady.steady_start({k: ts[k].to_numpy() for k in steady.OBSERVABLES}, skip=skip).index
        i_steady_ke = skip + stats.mser_start(ts["kinetic_energy"].to_numpy()[skip:], batch=MSER_BATCH)
        t_steady = float(t[i_steady])
        t_cut = t_steady if s.transient_method == "mser" else max(s.transient, s.warmup)
        use = t >= t_cut - 1e-9 * s.timestep
        if use.sum() < 2:
            raise DumpError(f"{self.run_dir.data_path / layout.ATOMS_DUMP}: fewer than 2 snapshots after the cut "
                            f"at {t_cut:g} s; expected a transient shorter than the run")
        ts["steady"] = use.astype(int)
        return Window(np.flatnonzero(use), i_steady, i_steady_ke, t_steady, float(t_cut))

    def _spikes(self, ts: pd.DataFrame, window: Window, snap: dict[str, np.ndarray]) -> list[dict[str, float]]:
        """Flag the spikes among the averaged snapshots (``ts.spike``) and describe each."""
        t, idx = ts["time"].to_numpy(), window.idx
        spike = np.zeros(t.size, dtype=bool)
        spike[idx] = stats.spikes(ts["sigma_D"].to_numpy()[idx])
        ts["spike"] = spike.astype(int)
        sd = ts["sigma_D"].to_numpy()[idx]
        med = float(np.median(sd))
        mad = stats.robust_sigma(sd)
        where = (self.r_mid - self.scene.inner_radius) / self.scene.diameter
        return [{"time": float(t[i]), "sigma_D": float(ts["sigma_D"].iloc[i]),
                 "robust_z": float((ts["sigma_D"].iloc[i] - med) / mad) if mad else float("inf"),
                 "x_over_d": float(where[np.nanargmax(snap["sigma_D"][i])])}
                for i in np.flatnonzero(spike)]

    def _stress_means(self, m_all: np.ndarray, snap: dict[str, np.ndarray], quiet: np.ndarray,
                      idx: np.ndarray) -> dict[str, Any]:
        """Time means of the stress tensor's components and invariants, their errors, and the spike-free ones."""
        inv = bin_stress(m_all[idx].mean(axis=0), self.areas, self.h)
        steady = {k: v[idx] for k, v in snap.items()}
        errors = {k: stats.block_mean(steady[k]).error for k in ("sigma_rr", "sigma_tt", "sigma_rt")}
        trace_stats = stats.block_mean(steady["sigma_T"])
        errors["sigma_T"] = trace_stats.error
        errors.update(linearised_errors(steady, inv))
        no_spike = bin_stress(m_all[quiet].mean(axis=0), self.areas, self.h) if quiet.size else inv
        return {"inv": inv, "steady": steady, "errors": errors, "trace": trace_stats, "no_spike": no_spike}

    def _torque_profile(self, sums: "BinSums", sigma_rt: np.ndarray, k_rt: np.ndarray, idx: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, stats.MeanError]:
        """The torque carried across each bin's middle radius, per steady snapshot, and its time mean.

        Angular momentum crosses a circle by contacts and by streaming particles,
        and the floor and lid take their share on the way out (monolayer mode).
        """
        base_b = sums.stack("base", idx)
        base_inside = -(np.cumsum(base_b, axis=1) - 0.5 * base_b)
        profile_snap = TORQUE_SIGN * 2 * np.pi * self.r_mid**2 * self.h * (sigma_rt + k_rt) + base_inside
        return base_inside, profile_snap, stats.block_mean(profile_snap)

    def _circle_torque(self, idx: np.ndarray) -> tuple[np.ndarray, stats.MeanError]:
        """The torque through each bin's middle circle (:mod:`.circle`), per steady snapshot, and its time mean."""
        circle_snap = self.circle.torque(idx)
        return circle_snap, stats.block_mean(circle_snap)

    def _sampled_circle(self, ts: pd.DataFrame, idx: np.ndarray, got: tuple[Any, np.ndarray] | None
                        ) -> tuple[np.ndarray, stats.MeanError] | None:
        """The circle torque with its contact part from the engine's samples, per steady snapshot, and its mean.

        The contact part (with the floor's, monolayer mode) is the inner ring's
        torque less the shell-weighted chunk sums of ``circle_torque.dat``, both
        averaged over the same samples of each interval (:func:`.circle.sampled_contact`);
        the kinetic part is the snapshots' (:class:`.circle.CircleTorque`). None
        where the run has no chunk sums (``got``: :meth:`shearcell.runs.Run.circle_sums`).
        """
        rows = self._sampled_rows(ts, idx, got)
        if rows is None:
            return None
        table, tz = got
        inside = sampled_contact(tz[rows], table.r_lo, table.r_hi, self.circle.radii, self.circle.delta)
        snap = TORQUE_SIGN * (ts["torque_inner"].to_numpy()[rows, None] - inside) + self.circle.parts(rows)["kinetic"]
        return snap, stats.block_mean(snap)

    def _sampled_cg(self, ts: pd.DataFrame, idx: np.ndarray, got: tuple[Any, np.ndarray] | None,
                    profiles: tuple[Any, dict[str, np.ndarray]] | None) -> tuple[np.ndarray, stats.MeanError] | None:
        """The kernel-CG torque profile from the engine's samples, per steady interval, and its mean.

        Contact part from the chunk sums (:meth:`.cg.KernelCG.sampled_torque`),
        kinetic part from the engine's velocity moments (``profiles``) where the
        run has them, else from the snapshots. None where the run has no chunk sums.
        """
        rows = self._sampled_rows(ts, idx, got)
        if rows is None:
            return None
        table, tz = got
        kin = None
        if profiles is not None:
            means = profiles[1]
            with_profiles = rows[np.isfinite(means["count"][rows]).all(axis=1)]
            if with_profiles.size >= 2:  # else the snapshots' kinetic part, as without profiles
                rows = with_profiles
                kin = np.stack([means[k][rows] for k in KINETIC], axis=-1)
        snap = self.cg.sampled_torque(ts["torque_inner"].to_numpy()[rows], tz[rows], table.r_lo, table.r_hi, kin, rows)
        return snap, stats.block_mean(snap)

    @staticmethod
    def _sampled_rows(ts: pd.DataFrame, idx: np.ndarray, got: tuple[Any, np.ndarray] | None) -> np.ndarray | None:
        """The steady snapshots whose interval has chunk sums and a ring torque (None: fewer than two)."""
        if got is None:
            return None
        tz, inner = got[1], ts["torque_inner"].to_numpy()
        rows = idx[np.isfinite(tz[idx]).all(axis=1) & np.isfinite(inner[idx])]
        return rows if rows.size >= 2 else None

    def _bin_table(self, sums: "BinSums", m_all: np.ndarray, snap: dict[str, np.ndarray], ts: pd.DataFrame,
                   idx: np.ndarray) -> tuple[pd.DataFrame, tuple[np.ndarray, stats.MeanError]]:
        """The bin table (columns in any order), and the torque profile per snapshot and its mean.

        ``sums`` gives the bin sums per snapshot (the Lätzel bins of the
        snapshots, or of the engine's interval profiles), ``idx`` the rows averaged.
        """
        s, areas = self.scene, self.areas
        quiet = np.setdiff1d(idx, np.flatnonzero(ts["spike"].to_numpy()))
        st = self._stress_means(m_all, snap, quiet, idx)
        inv = st["inv"]
        phi = stats.block_mean(sums.stack("area", idx) / areas)
        with np.errstate(divide="ignore", invalid="ignore"):
            u_snap = sums.stack("wu", idx) / sums.stack("w", idx)
        u = stats.block_mean(u_snap)
        kinetic = kinetic_stress(sums.stack("kin", idx), areas, self.h)
        k_rr, k_tt, k_rt = (kinetic[k].mean(axis=0) for k in ("rr", "tt", "rt"))
        base_inside, profile_snap, profile = self._torque_profile(sums, st["steady"]["sigma_rt"], kinetic["rt"],
                                                                  idx)
        gamma_local = local_shear_rate(self.r_mid, u.mean)
        rheo = local_rheology(self.r_mid, u_snap, st["steady"], kinetic, s.mean_diameter, s.grain_areal_density,
                              self.h)
        x_over_d = (self.r_mid - s.inner_radius) / s.diameter
        bins = pd.DataFrame({
            "bin": np.arange(s.n_bins), "r_lo": self.edges[:-1], "r_hi": self.edges[1:], "r_mid": self.r_mid,
            "x_over_d": x_over_d, "area": areas,
            "solid_fraction": phi.mean, "solid_fraction_err": phi.error,
            **{k: inv[k] for k in ("sigma_rr", "sigma_tt", "sigma_rt", "sigma_T", "sigma_D",
                                   "deviatoric_fraction", "sigma_D_3d", "deviatoric_fraction_3d")},
            **{f"{k}_err": v for k, v in st["errors"].items()},
            "u_theta": u.mean, "u_theta_err": u.error,
            "u_theta_norm": u.mean / s.ring_speed, "u_theta_norm_err": u.error / s.ring_speed,
            "n_eff": st["trace"].n_eff,
            "sigma_k_rr": k_rr, "sigma_k_tt": k_tt, "sigma_k_rt": k_rt, "sigma_k_T": k_rr + k_tt,
            "torque_base_inside": base_inside.mean(axis=0),
            "torque_profile": profile.mean, "torque_profile_err": profile.error,
            "shear_rate_local": gamma_local,
            **{k: m.mean for k, m in rheo.items()}, **{f"{k}_err": m.error for k, m in rheo.items()},
            "wall_bin": wall_bins(self.edges[:-1], self.edges[1:], s.inner_radius, s.outer_radius,
                                  s.mean_diameter),
            **{f"{k}_no_spikes": st["no_spike"][k] for k in ("sigma_T", "sigma_D", "deviatoric_fraction")},
            "n_snapshots": idx.size, "t_from": float(ts["time"].iloc[idx[0]]),
        })
        with np.errstate(divide="ignore", invalid="ignore"):
            bins["kinetic_fraction"] = bins["sigma_k_T"] / (bins["sigma_T"] + bins["sigma_k_T"])
        return bins, (profile_snap, profile)

    def _sampled_table(self, ts: pd.DataFrame, idx: np.ndarray, bins: pd.DataFrame,
                       got: tuple[Any, dict[str, np.ndarray]] | None
                       ) -> tuple[pd.DataFrame, tuple[np.ndarray, stats.MeanError], np.ndarray, np.ndarray] | None:
        """The bin table and torque profile from the engine's interval profiles, over the same window.

        Every interval that ends at an averaged snapshot is averaged; the
        circle-torque columns are the snapshot table's (``bins``). Also returns
        the averaged snapshots (``rows``, those with an interval) and every
        interval's per-bin σ_T (NaN where it has none), for the paired
        comparison with the snapshots (:mod:`.routes`). None where the run has
        no profiles (the monolayer mode, older decks) or fewer than
        two such intervals (``got``: :meth:`shearcell.runs.Run.profiles`).
        """
        if got is None:
            return None
        sb = SampledBins(*got, self.edges, self.scene.weights, 0.5 * self.scene.mean_diameter)
        rows = idx[np.isin(idx, sb.valid)]
        if rows.size < 2:
            return None
        m_all = sb.stack("m")
        with np.errstate(invalid="ignore"):  # the first snapshot has no interval: NaN
            snap = bin_stress(m_all, self.areas, self.h)
        table, profile = self._bin_table(sb, m_all, snap, ts, rows)
        for col in CIRCLE_COLUMNS:
            table[col] = bins[col].to_numpy()
        return table, profile, rows, snap["sigma_T"]

    def _nan_bins(self) -> pd.DataFrame:
        """The bin table's geometry with every average NaN and no snapshot."""
        s = self.scene
        bins = pd.DataFrame({"bin": np.arange(s.n_bins), "r_lo": self.edges[:-1], "r_hi": self.edges[1:],
                             "r_mid": self.r_mid, "x_over_d": (self.r_mid - s.inner_radius) / s.diameter,
                             "area": self.areas})
        for col in BIN_VALUE_COLUMNS + ("t_from",):
            bins[col] = np.nan
        bins["n_snapshots"] = 0
        return bins[list(BIN_COLUMNS)]

    def _summarise(self, bins: pd.DataFrame, ts: pd.DataFrame, window: Window,
                   spike_list: list[dict[str, float]], rings_sampled: bool,
                   profile: tuple[np.ndarray, stats.MeanError],
                   measured: dict[str, tuple[np.ndarray, stats.MeanError] | None],
                   judged: dict[str, np.ndarray] | None = None) -> RunSummary:
        """The run summary: steady state, balance, spikes, shear band, area means.

        ``measured``: the other torque profiles by their summary prefix (per
        snapshot or interval, and the mean): ``circle``, ``sampled``, ``cg``,
        ``cg_sampled``; None where the run has no such profile. ``judged``:
        the series a stopping target judges where not the snapshots'
        (:func:`shearcell.stopping.evaluate`).
        """
        s, idx, areas = self.scene, window.idx, self.areas
        t = ts["time"].to_numpy()
        profile_snap, profile_mean = profile
        rings = idx[np.isfinite(ts["torque_inner"].to_numpy()[idx])]  # the first snapshot has no interval mean
        inner, outer = (stats.block_mean(ts[c].to_numpy()[rings]) for c in ("torque_inner", "torque_outer"))
        base = stats.block_mean(ts["torque_base"].to_numpy()[rings]) if s.monolayer else None
        late = steady.late_start(window.i_steady, t, s.warmup)
        # from the snapshot that opens the first averaged ring-torque interval to the last
        ends = np.r_[rings[0] - 1, rings] if rings.size and rings[0] > 0 else rings
        spun = steady.trend(t[ends], ts["angular_momentum"].to_numpy()[ends])
        spin = spun.rate, spun.error
        out = RunSummary.start(s)
        out.slow_modes = [name for name, got in (("torque_inner", inner), ("torque_outer", outer))
                          if got.slow is not None and bool(got.slow)]
        out.hexatic_order = self._order_block(t, idx)
        out.n_snapshots, out.n_steady = int(t.size), int(idx.size)
        out.steady_state_start, out.steady_state_start_ke = window.t_steady, float(t[window.i_steady_ke])
        out.steady = steady.report(t, {k: ts[k].to_numpy() for k in steady.OBSERVABLES}, idx,
                                   skip=steady.warmup_skip(t, s.warmup))
        out.cut = window.t_cut
        out.n_eff_median = float(np.nanmedian(bins["n_eff"].to_numpy()))
        out.torque_balance = {**torque_balance(profile_mean, inner, outer, late, base,
                                                 gap_torque(profile_snap, profile_mean), spin=spin),
                              "ring_torques_from": layout.TORQUE if rings_sampled else "snapshots"}
        # the other torque profiles' means and flatness by the same rule as the profile's, where that
        # rule has them (two bins with an error bar); the verdict is the sampled circle torque's where
        # the run has it: it alone sees every contact next to a dilute layer
        for prefix, got in measured.items():
            if got is None:
                continue
            # the sampled profiles share the inner ring's noise: their flatness is judged on deviations
            by = torque_balance(got[1], inner, outer, late, base, gap_torque(*got), what=f"{prefix} torque",
                                samples=got[0] if prefix in SHARED_NOISE else None, spin=spin)
            out.torque_balance.update({f"{prefix}_{k}": by[key] for k, key in CIRCLE_BALANCE_KEYS.items()
                                       if key in by})
            if prefix == "sampled":
                out.torque_balance.update(balance=by["balance"], reasons=by["reasons"])
        out.torque_balance["measure"] = SAMPLED_MEASURE if measured["sampled"] is not None else PROFILE_MEASURE
        out.spikes = spike_list
        out.shear_band_width_d = shear_band_width(bins["x_over_d"].to_numpy(), bins["u_theta_norm"].to_numpy())
        gamma = bins["shear_rate_local"].to_numpy()
        out.shear_rate_local_mean = float(np.nansum(gamma * areas) / areas.sum())
        out.sigma_T_mean = float(np.sum(bins["sigma_T"].to_numpy() * areas) / areas.sum())
        out.sigma_D_mean = float(np.sum(bins["sigma_D"].to_numpy() * areas) / areas.sum())
        out.kinetic_fraction_max = float(np.nanmax(bins["kinetic_fraction"]))
        out.accuracy = stopping.summary_block(s, t, {k: ts[k].to_numpy() for k in steady.OBSERVABLES}, idx,
                                              self._meta(), np.rint(t / s.timestep).astype(int), judged)
        if s.pressure_controlled:
            out.pressure_control = self._pressure_block(ts, idx)
        return out

    def _order_block(self, time: np.ndarray, idx: np.ndarray) -> dict[str, Any]:
        """summary.json ``hexatic_order`` (columns.HEXATIC_ORDER): the packing's mean |ψ6| over the window,
        its error and its trend."""
        x = np.asarray(self.order.values, float)[idx]
        ok = np.isfinite(x)
        got = stats.block_mean(x[ok]) if ok.any() else None
        rate, _, z = order_trend(time[idx], x)
        return {"mean": _finite_or_none(got.mean) if got else None,
                "error": _finite_or_none(got.error) if got else None,
                "rate": _finite_or_none(rate), "drift_z": _finite_or_none(z),
                "ordering": bool(np.isfinite(z) and abs(float(z)) > trend_limit())}

    def _pressure_block(self, ts: pd.DataFrame, idx: np.ndarray) -> dict[str, Any]:
        """summary.json ``pressure_control``: the servo wall's pressure and radius (columns.PRESSURE_CONTROL)."""
        s = self.scene
        if "wall_pressure" not in ts:
            raise DumpError(f"{self.run_dir.data_path / layout.TORQUE}: no servo columns; a run under control "
                            "pressure writes the wall's radius and pressure there (step, inner, outer, radius, "
                            "pressure)")
        kept = idx[np.isfinite(ts["wall_pressure"].to_numpy()[idx])]  # the first snapshot has no interval mean
        if kept.size == 0:
            raise DumpError(f"{self.run_dir.data_path / layout.TORQUE}: no servo row in the averaging window; "
                            "expected the wall's radius and pressure for every snapshot interval")
        pressure = stats.block_mean(ts["wall_pressure"].to_numpy()[kept])
        radius = ts["outer_radius"].to_numpy()
        deviation = (pressure.mean - s.pressure) / s.pressure
        return {"target": s.pressure, "mean": float(pressure.mean), "mean_err": float(pressure.error),
                "deviation": float(deviation), "held": pressure_held(pressure.mean, pressure.error, s.pressure),
                "binned_radius": s.outer_radius, "radius_mean": float(np.mean(radius[kept])),
                "radius_std": float(np.std(radius[kept])), "radius_min": float(np.nanmin(radius)),
                "radius_max": float(np.nanmax(radius)), "wall_mass": s.wall_mass, "wall_drag": s.wall_drag}

    def _meta(self) -> dict[str, Any]:
        """run.json, or nothing (a run analysed before it has one: tests, ad-hoc decks)."""
        return self.run_dir.meta if (self.run_dir.data_path / layout.META).exists() else {}

    def _set_unstable(self, reason: str) -> None:
        """Tables of a run that went bad: geometry only, every average NaN, and the reason."""
        s = self.scene
        self._bins = self._nan_bins()
        self._bins_snapshots = self._nan_bins()
        self._bins_cg = self.cg.unstable_table()
        self._timeseries = pd.DataFrame({c: [] for c in columns.timeseries_names(s.pressure_controlled)})
        self._summary = RunSummary.unstable(s, reason)
        self._summary.accuracy = stopping.unstable_block(s, self._meta())


def pressure_held(mean: float, error: float, target: float) -> bool:
    """Whether the servo held its target: the time mean within 2 % of it, or within 2 standard errors.

    The second clause keeps a run whose pressure is consistent with its target
    from being called off: the servo's mean also carries the drag on the
    wall's net motion (drag x mean velocity over its circumference), which a
    packing that still compacts or dilates makes a few per cent.

    Parameters
    ----------
    mean, error : float
        Time mean of the wall's pressure and its standard error [Pa] (error NaN: no error bar).
    target : float
        The scene's ``pressure`` [Pa].
    """
    off = abs(mean - target)
    return bool(off <= PRESSURE_TOLERANCE * target or (math.isfinite(error) and off <= PRESSURE_SIGMAS * error))


def _finite_or_none(x: Any) -> float | None:
    return float(x) if np.isfinite(x) else None


def analyse(run: "Run", progress: Progress | None = None) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """Bin table, time series and summary record of a run (:class:`RunAnalysis`)."""
    a = RunAnalysis(run).run(progress)
    return a.bins, a.timeseries, a.summary.to_json()
