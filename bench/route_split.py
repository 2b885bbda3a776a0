"""Where the two routes of one trajectory part: the chunk-to-bin mapping, or the moments themselves.

Usage::

    python bench/route_split.py [--from SECONDS] RUN_DIR [RUN_DIR ...]

For a LAMMPS run with ``profiles.dat``, over the averaged snapshots that have
an interval, the paired difference (block mean, error, z) of the whole gap's
force-moment trace sum_bins tr M by three routes: the snapshots' Lätzel sums,
the engine's interval profiles mapped onto the bins, and the profiles' chunks
before the mapping. A mapping that loses or moves moment shows as a nonzero
"mapped − chunks"; a difference of the instants themselves (a snapshot step
that is not a random step of its interval) as "snapshots − chunks". Then the
same per bin. summary.json ``routes`` compares σ_T, the same sums divided by
area and thickness. With ``--from`` the intervals are those ending after that
time instead of the run's steady window (which the analysis chooses on the
snapshots' own series).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow"))

from shearcell import load_run, stats  # noqa: E402
from shearcell.analysis.profiles import SampledBins  # noqa: E402
from shearcell.analysis.run import RunAnalysis  # noqa: E402


def _trace(m: np.ndarray) -> np.ndarray:
    return m[..., 0, 0] + m[..., 1, 1]


def split(run_dir: Path, t_from: float | None = None) -> None:
    """Print the three paired differences of one run and the per-bin ones (from t_from on, else the steady window)."""
    run = load_run(run_dir)
    a = RunAnalysis(run).run()
    t = a.timeseries["time"].to_numpy()
    if t_from is None:
        idx = np.flatnonzero(a.timeseries["steady"].to_numpy() == 1)
    else:
        idx = np.flatnonzero(t > t_from)
    got = run.profiles(t)
    if got is None:
        print(f"{run_dir}: no time-averaged profiles (profiles.dat or profile_atoms.dump)")
        return
    table, means = got
    sb = SampledBins(table, means, a.edges, a.scene.weights, 0.5 * a.scene.mean_diameter)
    rows = idx[np.isin(idx, sb.valid)]
    snap_bins = _trace(a.latzel.stack("m")[rows])
    prof_bins = _trace(sb.stack("m", rows))
    totals = {"snapshots": snap_bins.sum(axis=1), "mapped": prof_bins.sum(axis=1),
              "chunks": (means["mrr"] + means["mtt"])[rows].sum(axis=1)}
    window = "steady window" if t_from is None else f"ending after {t_from:g} s"
    print(f"{run_dir} ({rows.size} intervals, {window})")
    for x, y in (("snapshots", "mapped"), ("mapped", "chunks"), ("snapshots", "chunks")):
        d = stats.block_mean(totals[x] - totals[y])
        rel = float(d.mean) / float(np.mean(totals[y]))
        print(f"  {x} - {y:<9} {float(d.mean):+.3e} ± {float(d.error):.2e} N m  z {float(d.mean / d.error):+.2f}"
              f"  ({100 * rel:+.2f} % of the trace)")
    per_bin = stats.block_mean(snap_bins - prof_bins)
    print("  per bin, snapshots - mapped, z: " + " ".join(f"{z:+.1f}" for z in per_bin.mean / per_bin.error))


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--from", dest="t_from", type=float, default=None,
                   help="use the intervals ending after this time [s] instead of the steady window")
    args = p.parse_args()
    for run_dir in args.runs:
        split(run_dir, args.t_from)
