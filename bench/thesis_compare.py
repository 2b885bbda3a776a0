"""The numbers docs/thesis.md sets beside the thesis's stated trends, from a finished thesis study.

Usage::

    python bench/thesis_compare.py [results]          # after studies/thesis.yaml
    python bench/thesis_compare.py results/quick      # after studies/thesis_quick.yaml

Reads each study's ``bins.csv``, ``summary.csv`` (and ``fits.json`` of the
shear-rate study) and prints, per study, the quantities each thesis trend is
about: area means over the gap, means over the inner (x < 3 d), middle
(3 d <= x < 9 d) and outer (x >= 9 d) bins, with standard errors where the
tables have them; the slope fits; the spikes per run; and the cost (engine
wall time per study, shared runs counted once).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from shearcell.plots import lifted
from shearcell.runs import Run

ZONES = {"inner": (0.0, 3.0), "middle": (3.0, 9.0), "outer": (9.0, 1e9)}


def zone_means(part: pd.DataFrame, column: str) -> dict[str, str]:
    """Area-weighted mean of a bin column per zone, with the error of independent bins."""
    out = {}
    for zone, (lo, hi) in ZONES.items():
        z = part[(part["x_over_d"] >= lo) & (part["x_over_d"] < hi)]
        w = z["area"].to_numpy() / z["area"].sum()
        mean = float(w @ z[column].to_numpy())
        err_col = f"{column}_err"
        err = float(np.sqrt(np.nansum((w * z[err_col].to_numpy()) ** 2))) if err_col in z else float("nan")
        out[zone] = f"{mean:.3g} ± {err:.2g}"
    return out


def climbers(run_dir: Path) -> str:
    """Particles off the floor (:func:`shearcell.plots.lifted`) in the last snapshot (monolayer runs)."""
    last = None
    for frame in Run(run_dir).frames():
        last = frame
    at = last.atoms
    if "z" not in at:
        return "-"
    return str(int(lifted(at).sum()))


def main(argv: list[str]) -> int:
    root = Path(argv[0] if argv else "results")
    total = 0.0
    for study in ("initial_packing", "solid_fraction", "friction", "size_distribution", "quasi_2d", "shear_rate"):
        folder = root / study
        if not (folder / "summary.csv").exists():
            print(f"## {study}: not run")
            continue
        summary = pd.read_csv(folder / "summary.csv")
        bins = pd.read_csv(folder / "bins.csv")
        own = summary[summary["shared_with"].isna()]
        cost = float(own["wall_time_s"].sum())
        total += cost
        print(f"## {study}: {len(summary)} runs, {len(own)} simulated, engine wall time {cost:.0f} s "
              f"(longest {own['wall_time_s'].max():.0f} s)")
        for _, s in summary.iterrows():
            part = bins[bins["run"] == s["run"]]
            line = (f"  {s['run']:<22} sigma_T {s['sigma_T_mean']:.3g} Pa, steady from "
                    f"{s['steady_state_start']:.2g} s, spikes {s['n_spikes']}, balance {s['torque_balance']}")
            print(line)
            print(f"      sigma_D/sigma_T {zone_means(part, 'deviatoric_fraction')}")
            print(f"      sigma_T [Pa]    {zone_means(part, 'sigma_T')}")
            if s.get("mode") == "monolayer" or study == "quasi_2d":
                print(f"      off the floor at the end: {climbers(folder / s['run'])}")
        if study == "shear_rate" and (folder / "fits.json").exists():
            fits = json.loads((folder / "fits.json").read_text(encoding="utf-8"))
            for f in fits["slopes"]:
                if f["shear_rate"] == "tardos":
                    print(f"  slope alpha={f['solid_fraction']:g} {f['range']:<4} Omega {f['omega_min']:g}-"
                          f"{f['omega_max']:g}: n = {f['n']:.2f} [{f['n_lo']:.2f}, {f['n_hi']:.2f}]")
            print(f"  mu(I) fit: {fits['mu_of_I']}")
    print(f"engine wall time, all studies: {total:.0f} s (serial sum; --cores 2 runs two at a time)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
