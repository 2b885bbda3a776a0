"""What the engine's time-averaged profiles buy: error bars and time to 5 %, against the snapshots.

Usage::

    python bench/profile_gain.py [--alphas 0.73 0.77 0.81] [--time 10] [--work DIR]

For each solid fraction it runs the default study's cell (the ``scene`` block
of ``config.yaml``, without its accuracy targets) for a fixed ``--time`` with
the MSER window, one run after the other, and analyses it once: ``bins.csv``
(from ``profiles.dat``) and ``bins_snapshots.csv`` over the same averaged
snapshots. Printed as markdown:

1. per column, the ratio of the snapshots' standard error to the profiles'
   (median over the bins, with the range), and the largest difference between
   the routes in combined errors;
2. per route, the median relative error per bin of σ_T and σ_rθ and that of
   the area-mean σ_T, each with the simulated time to 5 % estimated as
   window × (error / 5 %)² (the 1/√T law, not a run).

These are the tables of docs/physics.md ("Time-averaged profiles in the
engine") and docs/statistics.md ("Time to 5 %"). The cost of the profiles is
``bench/instructions.py`` and ``bench/deck_pieces.py``'s ``-profiles`` step.
With ``--work DIR`` the runs are kept (and reused if already there).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from shearcell import config as sc_config
from shearcell import engines, load_run, stats
from shearcell.analysis import RunAnalysis
from shearcell.analysis.fields import bin_stress
from shearcell.analysis.profiles import SampledBins
from shearcell.decks import write_run_inputs

ROOT = Path(__file__).resolve().parents[1]
#: The columns whose error bars are compared.
COLUMNS = ("sigma_rt", "sigma_T", "sigma_D", "deviatoric_fraction", "u_theta", "solid_fraction", "torque_profile")
#: The relative error the time-to-target estimate aims at.
TARGET = 0.05


def run(alpha: float, seconds: float, run_dir: Path) -> Path:
    """Simulate the default cell at ``alpha`` for ``seconds`` in ``run_dir`` (kept if it has run.json)."""
    if (run_dir / "run.json").exists():
        return run_dir
    scene_over = dict(yaml.safe_load((ROOT / "config.yaml").read_text(encoding="utf-8"))["scene"])
    for key in ("target_sigma_T", "target_torque", "min_time", "segment_time"):
        scene_over.pop(key, None)
    scene = sc_config.scene_from("bench", f"alpha{alpha:g}", {
        **scene_over, "solid_fraction": alpha, "time": seconds, "transient_method": "mser"})
    run_dir.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    engines.run(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                n_atoms=packing.n, meta_path=run_dir / "run.json")
    return run_dir


def area_mean_error(analysis: RunAnalysis, m: np.ndarray, rows: np.ndarray) -> float:
    """Relative standard error of the area-mean σ_T over ``rows`` of the moment sums ``m``."""
    sigma_t = bin_stress(m[rows], analysis.areas, analysis.h)["sigma_T"] @ analysis.areas / analysis.areas.sum()
    got = stats.block_mean(sigma_t)
    return float(got.error / got.mean)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alphas", type=float, nargs="+", default=[0.73, 0.77, 0.81])
    ap.add_argument("--time", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--work", type=Path, default=None, help="keep the runs here (reused when present)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        ratios, times = [], []
        for alpha in args.alphas:
            print(f"  alpha {alpha:g}: {args.time:g} s", file=sys.stderr)
            loaded = load_run(run(alpha, args.time, work / f"alpha{alpha:g}"))
            a = RunAnalysis(loaded).run()
            if a.summary.profiles_from == "snapshots":
                raise SystemExit(f"profile_gain: alpha {alpha:g} has no profiles ({a.summary.profiles_from})")
            snap, prof = a.bins_snapshots, a.bins
            for col in COLUMNS:
                r = (snap[f"{col}_err"] / prof[f"{col}_err"]).to_numpy()
                z = np.abs(snap[col] - prof[col]) / np.hypot(snap[f"{col}_err"], prof[f"{col}_err"])
                ratios.append(f"| {alpha:g} | `{col}` | {np.nanmedian(r):.2f} ({np.nanmin(r):.2f}–{np.nanmax(r):.2f}) "
                              f"| {np.nanmax(z.to_numpy()):.2f} |")
            ts = a.timeseries
            idx = np.flatnonzero(ts["steady"].to_numpy())
            t = ts["time"].to_numpy()
            window = float(t[idx[-1]] - t[idx[0]] + loaded.scene.sample_interval)
            sampled = SampledBins(*loaded.profiles(t), a.edges, loaded.scene.weights,
                                  0.5 * loaded.scene.mean_diameter)
            rows = idx[np.isin(idx, sampled.valid)]
            for route, table, m, kept in (("snapshots", snap, a.latzel.stack("m"), idx),
                                          ("profiles", prof, sampled.stack("m"), rows)):
                rel = [float(np.nanmedian(table[f"{c}_err"] / table[c].abs())) for c in ("sigma_T", "sigma_rt")]
                rel.append(area_mean_error(a, m, kept))
                cells = " | ".join(f"{100 * e:.1f} % | {window * (e / TARGET) ** 2:.0f} s" for e in rel)
                times.append(f"| {alpha:g} | {window:.1f} s | {route} | {cells} |")
    print("| α | column | error ratio snapshots / profiles: median (range over the bins) | largest difference "
          "[combined errors] |")
    print("| --- | --- | --- | --- |")
    print("\n".join(ratios))
    print()
    print("| α | window | route | σ_T per bin: median rel. error | time to 5 % | σ_rθ per bin: median rel. error "
          "| time to 5 % | area-mean σ_T rel. error | time to 5 % |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(times))
    return 0


if __name__ == "__main__":
    sys.exit(main())
