"""The trade-off table of docs/tradeoff.md, from a finished trade-off study.

Usage::

    python bench/tradeoff_table.py [results/tradeoff/tradeoff.csv]

Prints one markdown row per setting: the speed-up in atom-steps and each
error against the reference in percent, with its noise in brackets; bold
where the difference is resolved (``resolved_*``: permutation test p < 0.05,
or without enough seeds for one more than twice its noise); † where it holds
among all the table's tests (``q_*``, Benjamini-Hochberg q < 0.05).
"""

from __future__ import annotations

import sys

import pandas as pd

from shearcell.tradeoff import SIGNIFICANCE

#: (error column, noise column, resolved column, header, signed, decimals)
COLUMNS = (("l2_profile", "l2_profile_noise", "resolved_profile", "L2 of σ_D/σ_T profile", False, 0),
           ("l2_velocity", "l2_velocity_noise", "resolved_velocity", "L2 of u_θ/ΩR", False, 1),
           ("sigma_T_rel", "sigma_T_rel_err", "resolved_sigma_T", "σ_T", True, 0),
           ("torque_rel", "torque_rel_err", "resolved_torque", "inner-ring torque", True, 0),
           ("torque_gap_rel", "torque_gap_rel_err", "resolved_torque_gap", "torque across the gap", True, 0))


def cell(row: pd.Series, col: str, noise: str, resolved: str, signed: bool, decimals: int) -> str:
    """One table cell: ``error % (noise)``, bold when resolved, † when it holds as one of the table's tests (q < 0.05)."""
    text = f"{100 * row[col]:{'+' if signed else ''}.{decimals}f} % ({100 * row[noise]:.{decimals}f})"
    text = f"**{text}**" if bool(row[resolved]) else text
    q = row.get(resolved.replace("resolved_", "q_"), float("nan"))
    return text + " †" if q < SIGNIFICANCE else text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    table = pd.read_csv(argv[0] if argv else "results/tradeoff/tradeoff.csv")
    print("| setting | changed | speed-up | " + " | ".join(c[3] for c in COLUMNS) + " |")
    print("| --- " * (3 + len(COLUMNS)) + "|")
    for _, row in table.iterrows():
        if row["status"] != "ok":
            print(f"| {row['run']} | {row['changed']} | {row['status']} |" + " |" * len(COLUMNS))
            continue
        cells = [cell(row, *c[:3], c[4], c[5]) for c in COLUMNS]
        print(f"| {row['run']} | {row['changed']} | {row['speedup_steps']:.1f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
