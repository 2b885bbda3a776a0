"""Do a run's error bars hold across seeds? k seeds of one scene, their scatter against the errors they report.

Usage::

    python bench/replica_coverage.py --alphas 0.77 0.81 --seeds 6 [--time 40] [--fixed]
                                     [--engine lammps] [--work DIR] [--json out.json]
    python bench/replica_coverage.py --analyse bench_replicas/results/cov_a0p77 [...] [--replay 60]

The first form writes a config with one study per solid fraction, each the
default study's standard case with ``replicas: k`` (seeds 1..k), accuracy on
demand to the default targets with ``--time`` as the budget (or a fixed
``--time`` with ``--fixed``), and runs it as a user would
(``snakemake --cores 2``); the second only reads studies already run. For each
study it prints:

* per reported scalar (area-mean σ_T, the ring torques, the balance's gap
  torques, u_θ in the ring's bin) the ratio R = s / rms(reported errors), s the
  seeds' standard deviation; with honest errors R ≈ 1, and the 95 % range an
  honest R falls in for k seeds (√(χ²_{k−1}/(k−1)) quantiles) beside it;
* per bins.csv field with an error, the rms over bins and seeds of
  z = (x − x̄) / err · √(k/(k−1)), x̄ the seeds' mean in that bin (1 when honest;
  the bins of one run correlate, so its own spread is wider than the scalars');
* each seed's window in two halves (:func:`halves`): whether a seed's offset
  persists from one half to the next (a state of its own) and whether the
  halves drift (a residual transient);
* the routes' paired z of each run (summary.json ``routes``);
* with ``--replay W``: accuracy on demand with a warm-up of W seconds replayed
  on each fixed-time run's snapshots (:func:`replay`), and R of what it would report.

Simulations are long (the standard case at α = 0.77 to the default targets:
8–21 s simulated each, about 20 s of wall time per simulated second on the
2-core machine); ``--analyse`` re-reads them.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "workflow"))

from shearcell import load_run, stats, steady, stopping  # noqa: E402
from shearcell.study.ensemble import scatter, scatter_limit  # noqa: E402

#: Reported scalars: name -> how to read (value, error) from a run.
SCALARS = {
    "sigma_T_mean": lambda run: (run.summary["sigma_T_mean"], run.summary.get("sigma_T_mean_err")),
    "torque_inner": lambda run: _balance(run, "torque_inner"),
    "torque_outer": lambda run: _balance(run, "torque_outer"),
    "profile_mean": lambda run: _balance(run, "profile_mean"),
    "sampled_mean": lambda run: _balance(run, "sampled_mean"),
    "u_theta_ring": lambda run: (run.bins["u_theta"].iloc[0], run.bins["u_theta_err"].iloc[0]),
}


def _balance(run: Any, key: str) -> tuple[float | None, float | None]:
    tb = run.summary["torque_balance"]
    return tb.get(key), tb.get(f"{key}_err")


def honest_range(k: int, level: float = 0.95) -> tuple[float, float]:
    """The central ``level`` range of R = s / σ for k draws of a normal with the reported σ
    (both ends from :func:`shearcell.study.ensemble.scatter_limit`, the bound the study's ``seeds_agree`` uses)."""
    return scatter_limit(k, (1 - level) / 2), scatter_limit(k, (1 + level) / 2)


def rms_bin_z(values: np.ndarray, errors: np.ndarray) -> float:
    """rms over bins and seeds of (x − x̄_bin) / err · √(k/(k−1)); ``values``, ``errors`` of shape (k, n_bins).

    Bins without an error (NaN or 0) are left out; 1 when every error is the
    seed scatter's standard deviation.
    """
    x, e = np.asarray(values, float), np.asarray(errors, float)
    k = x.shape[0]
    z = (x - x.mean(axis=0)) / e * np.sqrt(k / (k - 1))
    z = z[np.isfinite(z) & (e > 0)]
    return float(np.sqrt(np.mean(z**2))) if z.size else float("nan")


#: timeseries.csv columns whose halves are compared (the stopping rule's two observables).
SERIES = ("sigma_T", "torque_inner")


def halves(runs: list[Any]) -> dict[str, dict[str, float]]:
    """Where the seed scatter comes from: each seed's averaging window cut in two halves.

    Per series: ``persistence``, the correlation across seeds of the first
    half's mean with the second's (near 1: each seed sits in a state of its own
    that outlasts its run, which no error bar from its own series can see;
    near 0: the seed offsets are noise the run's own error should cover);
    ``drift``, the mean over seeds of second − first half with its error
    (a residual transient the averaging window still holds), in units of the
    series. ``split_ratio`` = sd(first + second) / sd(second − first) over
    seeds: about 1 where the halves are independent draws, and then it equals
    the scatter ratio R the seeds' means would show if the runs' errors were
    honest; a split ratio as large as R says the excess scatter is seed
    offsets that persist. ``within_R`` = (sd(second − first) / 2) / rms(each
    run's own block error of the series' mean): about 1 where the block errors
    describe the noise within a run.
    """
    out = {}
    for col in SERIES:
        first, second, errs = [], [], []
        for r in runs:
            ts = r.timeseries
            x = ts.loc[ts["steady"] == 1, col].dropna().to_numpy()
            h = x.size // 2
            first.append(x[:h].mean())
            second.append(x[h:].mean())
            errs.append(float(stats.block_mean(x).error))
        a, b = np.array(first), np.array(second)
        d = b - a
        out[col] = {"persistence": float(np.corrcoef(a, b)[0, 1]), "drift": float(d.mean()),
                    "drift_err": float(d.std(ddof=1) / np.sqrt(d.size)),
                    "split_ratio": float((a + b).std(ddof=1) / d.std(ddof=1)),
                    "within_R": float(d.std(ddof=1) / 2 / np.sqrt(np.mean(np.square(errs)))),
                    "R_series": float(((a + b) / 2).std(ddof=1) / np.sqrt(np.mean(np.square(errs)))),
                    "first": a.tolist(), "second": b.tolist()}
    return out


def coverage(run_dirs: list[Path]) -> dict[str, Any]:
    """R per scalar, rms bin z per bins.csv field and the routes' z of one setting's seeds."""
    runs = [load_run(d) for d in run_dirs]
    runs = [r for r in runs if r.summary["status"] == "ok"]
    k = len(runs)
    out: dict[str, Any] = {"k": k, "runs": [r.path.name for r in runs], "honest_R_95": honest_range(k),
                           "verdicts": [r.summary["verdict"] for r in runs],
                           "simulated_time": [(r.summary["accuracy"] or {}).get("simulated_time") for r in runs]}
    scalars = {}
    for name, read in SCALARS.items():
        pairs = np.array([[np.nan if v is None else v for v in read(r)] for r in runs], float)
        got = scatter(pairs[:, 0], pairs[:, 1])
        scalars[name] = {"values": pairs[:, 0].tolist(), "errors": pairs[:, 1].tolist(), "mean": got["mean"],
                         "seed_err": got["err"], "R": got["ratio"]}
    out["scalars"] = scalars
    fields = [c for c in runs[0].bins.columns if f"{c}_err" in runs[0].bins.columns]
    out["bin_z"] = {f: rms_bin_z(np.stack([r.bins[f].to_numpy() for r in runs]),
                                 np.stack([r.bins[f"{f}_err"].to_numpy() for r in runs])) for f in fields}
    out["halves"] = halves(runs)
    out["routes_z"] = {r.path.name: {q: ((r.summary.get("routes") or {}).get(q) or {}).get("z")
                                     for q in ("sigma_T", "torque_profile")} for r in runs}
    return out


#: The default study's accuracy keys, which :func:`replay` decides with.
REPLAY_TARGETS = {"sigma_T": 0.10, "torque_inner": 0.05}
REPLAY_SEGMENT, REPLAY_MIN_TIME = 1.0, 4.0


def replay(run: Any, warmup: float, targets: dict[str, float] = REPLAY_TARGETS,
           segment: float = REPLAY_SEGMENT, min_time: float = REPLAY_MIN_TIME) -> dict[str, Any]:
    """Accuracy on demand with a warm-up, replayed on a fixed-time run's snapshots.

    At every ``segment`` the stopping decision (:func:`shearcell.stopping.evaluate`
    and :func:`~shearcell.stopping.decide`, ``warmup`` as the scene key) sees the
    snapshots before it, as a segment controller would; the run "stops" at the
    first segment end it says so (or at the end of the record, ``max_time``).
    Two approximations, both of which an adaptive run does otherwise: σ_T's
    target judges the snapshots' σ_T (an adaptive LAMMPS run judges the
    profiles'), and the snapshot at a segment end is not left out.

    Returns
    -------
    dict
        ``stopped`` (time [s]), ``because``, ``start`` (the window's [s]) and,
        for ``sigma_T`` and ``torque_inner``, the window's mean and block error
        (:func:`shearcell.stats.block_mean`, as the tables report them).
    """
    ts = run.timeseries
    t = ts["time"].to_numpy()
    series = {k: ts[k].to_numpy() for k in steady.OBSERVABLES}
    ends_all = np.arange(segment, t[-1] + 1e-9, segment)
    ev, n, end = None, t.size, float(t[-1])
    for end in ends_all:
        n = int(np.searchsorted(t, end - 1e-9))
        ends = np.searchsorted(t, ends_all[ends_all < end] - 1e-9)
        ev = (stopping.too_few(t[:n], warmup) if n < 2 * steady.MSER_BATCH
              else stopping.evaluate(t[:n], {k: v[:n] for k, v in series.items()}, ends, targets, warmup=warmup))
        d = stopping.decide(0, float(end), ev, min_reached=end >= min_time, budget_reached=end >= ends_all[-1])
        if d.stop:
            break
    i0 = int(np.searchsorted(t, ev["start"] - 1e-9))
    out: dict[str, Any] = {"stopped": float(end), "because": d.because, "start": float(ev["start"])}
    for col in ("sigma_T", "torque_inner"):
        x = series[col][i0:n]
        got = stats.block_mean(x[np.isfinite(x)])
        out[col] = (float(got.mean), float(got.error))
    return out


def replay_coverage(run_dirs: list[Path], warmup: float) -> dict[str, Any]:
    """R of σ_T and the inner-ring torque over seeds whose runs :func:`replay` stops."""
    runs = [r for r in (load_run(d) for d in run_dirs) if r.summary["status"] == "ok"]
    got = [replay(r, warmup) for r in runs]
    out: dict[str, Any] = {"warmup": warmup, "k": len(got), "runs": [r.path.name for r in runs],
                           "stopped": [g["stopped"] for g in got], "because": [g["because"] for g in got],
                           "start": [g["start"] for g in got]}
    for col in ("sigma_T", "torque_inner"):
        pairs = np.array([g[col] for g in got], float)
        sc = scatter(pairs[:, 0], pairs[:, 1])
        out[col] = {"values": pairs[:, 0].tolist(), "errors": pairs[:, 1].tolist(), "mean": sc["mean"],
                    "seed_err": sc["err"], "R": sc["ratio"]}
    return out


def _config(alphas: list[float], seeds: int, time: float, fixed: bool, engine: str, results: Path) -> dict:
    base = yaml.safe_load((ROOT / "config.yaml").read_text(encoding="utf-8"))
    base["engine"], base["results"] = engine, str(results)
    if engine == "liggghts":
        base["scene"]["inertia"] = "disc"
    base["scene"]["time"] = time
    if fixed:
        for key in ("target_sigma_T", "target_torque", "min_time", "segment_time"):
            base["scene"].pop(key, None)
    base["studies"] = {f"cov_a{a:g}".replace(".", "p"): {"description": f"replica coverage at alpha {a:g}", "replicas": seeds,
                                         "vary": {"solid_fraction": [a]}} for a in alphas}
    return base


def _print(study: str, c: dict[str, Any]) -> None:
    lo, hi = c["honest_R_95"]
    print(f"\n{study}: {c['k']} seeds, simulated {c['simulated_time']} s, verdicts {c['verdicts']}")
    print(f"  R = seed sd / rms(reported error); honest 95 % range for k = {c['k']}: {lo:.2f}-{hi:.2f}")
    for name, s in c["scalars"].items():
        flag = "" if not np.isfinite(s["R"]) or lo <= s["R"] <= hi else "  <- outside"
        print(f"  {name:<14} mean {s['mean']:.4g} seed err {s['seed_err']:.2g}  R {s['R']:.2f}{flag}")
    print("  rms bin z: " + ", ".join(f"{f} {z:.2f}" for f, z in c["bin_z"].items() if np.isfinite(z)))
    for col, h in c["halves"].items():
        print(f"  {col} (timeseries) halves: persistence across seeds {h['persistence']:+.2f}, split ratio "
              f"{h['split_ratio']:.2f}, R of the series' means {h['R_series']:.2f}, within a run R "
              f"{h['within_R']:.2f}; second - first {h['drift']:+.3g} +- {h['drift_err']:.2g}")
    print("  routes z (sigma_T, torque): " + "; ".join(
        f"{run} {v['sigma_T'] if v['sigma_T'] is None else round(v['sigma_T'], 2)}, "
        f"{v['torque_profile'] if v['torque_profile'] is None else round(v['torque_profile'], 2)}"
        for run, v in c["routes_z"].items()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--alphas", type=float, nargs="+", default=[0.77, 0.81])
    p.add_argument("--seeds", type=int, default=6)
    p.add_argument("--time", type=float, default=40.0, help="the budget (or, with --fixed, the time) [s]")
    p.add_argument("--fixed", action="store_true", help="a fixed time instead of the default targets")
    p.add_argument("--engine", default="lammps", choices=["lammps", "liggghts"])
    p.add_argument("--work", type=Path, default=Path("bench_replicas"), help="folder of the config and results")
    p.add_argument("--analyse", type=Path, nargs="+", help="only read these study folders")
    p.add_argument("--json", type=Path, help="also write the numbers to this file")
    p.add_argument("--replay", type=float, metavar="WARMUP",
                   help="also replay accuracy on demand (the default targets) with this warm-up [s] on the "
                        "runs' snapshots: where each would stop, and R of what it would report")
    args = p.parse_args(argv)
    if args.analyse:
        studies = {d.name: d for d in args.analyse}
    else:
        args.work.mkdir(parents=True, exist_ok=True)
        results = args.work.resolve() / "results"
        cfg = _config(args.alphas, args.seeds, args.time, args.fixed, args.engine, results)
        (args.work / "coverage.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
        subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(ROOT),
                        "--configfile", str(args.work / "coverage.yaml"), "--cores", "2"], check=True)
        studies = {s: results / s for s in cfg["studies"]}
    found = {}
    for study, folder in studies.items():
        run_dirs = sorted(d for d in folder.iterdir() if (d / "summary.json").exists())
        found[study] = coverage(run_dirs)
        _print(study, found[study])
        if args.replay is not None:
            r = found[study]["replay"] = replay_coverage(run_dirs, args.replay)
            lo, hi = honest_range(r["k"])
            print(f"  replayed with warmup {r['warmup']:g} s: stopped at {r['stopped']} s ({set(r['because'])}), "
                  f"windows from {[round(x, 1) for x in r['start']]} s")
            for col in ("sigma_T", "torque_inner"):
                q = r[col]
                print(f"    {col:<13} mean {q['mean']:.4g} seed err {q['seed_err']:.2g}  R {q['R']:.2f} "
                      f"(honest {lo:.2f}-{hi:.2f}); values {[round(v, 4) for v in q['values']]}")
    if args.json:
        args.json.write_text(json.dumps(found, indent=1, default=float), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
