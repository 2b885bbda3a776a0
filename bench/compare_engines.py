"""Compare two studies bin by bin (e.g. the same scene on LAMMPS and LIGGGHTS).

Usage::

    python bench/compare_engines.py results/engines_lammps results/engines_liggghts

Prints a markdown table of sigma_T, deviatoric fraction and u_theta/(Omega R)
per bin with standard errors, the difference in units of the combined error,
and the runs' headline numbers (verdict, torque profile, ring torques, under
pressure control the wall's pressure and radius, wall time, atom-steps/s).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__)
        return 2
    a_dir, b_dir = (Path(p) for p in argv)
    a, b = (pd.read_csv(d / "bins.csv") for d in (a_dir, b_dir))
    sa, sb = (pd.read_csv(d / "summary.csv").iloc[0] for d in (a_dir, b_dir))
    print(f"| x/d | {a_dir.name} sigma_T [Pa] | {b_dir.name} sigma_T [Pa] | z | "
          f"{a_dir.name} sigma_D/sigma_T | {b_dir.name} sigma_D/sigma_T | z | u/(Omega R) a | u/(Omega R) b |")
    print("| --- " * 9 + "|")
    for (_, ra), (_, rb) in zip(a.iterrows(), b.iterrows()):
        z_t = (ra.sigma_T - rb.sigma_T) / np.hypot(ra.sigma_T_err, rb.sigma_T_err)
        z_f = (ra.deviatoric_fraction - rb.deviatoric_fraction) / np.hypot(
            ra.deviatoric_fraction_err, rb.deviatoric_fraction_err)
        print(f"| {ra.x_over_d:.2f} | {ra.sigma_T:.4g} ± {ra.sigma_T_err:.2g} | {rb.sigma_T:.4g} ± {rb.sigma_T_err:.2g}"
              f" | {z_t:+.1f} | {ra.deviatoric_fraction:.3f} ± {ra.deviatoric_fraction_err:.3f} | "
              f"{rb.deviatoric_fraction:.3f} ± {rb.deviatoric_fraction_err:.3f} | {z_f:+.1f} | "
              f"{ra.u_theta_norm:.3f} | {rb.u_theta_norm:.3f} |")
    print()
    print("| | " + a_dir.name + " | " + b_dir.name + " |")
    print("| --- | --- | --- |")
    servo = [k for k in ("wall_pressure_mean", "outer_radius_mean", "pressure_held") if pd.notna(sa.get(k))]
    for key in ("status", "verdict", "steady_state_start", "sigma_T_mean", "sigma_T_mean_err", "sigma_D_mean",
                "torque_profile", "torque_inner", "torque_inner_err", "torque_outer", "torque_balance",
                "shear_band_width_d", "n_spikes", *servo, "wall_time_s", "atom_steps_per_s"):
        va, vb = sa[key], sb[key]
        fmt = (lambda v: f"{v:.4g}") if isinstance(va, (float, np.floating)) else str
        print(f"| {key} | {fmt(va)} | {fmt(vb)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
