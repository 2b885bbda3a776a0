"""The trade-off table of docs/tradeoff-results.md, from a finished trade-off study.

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

from shearcell.study.tradeoff import MEASURE_BY_KEY, SIGNIFICANCE, Measure

#: (measure, header, signed, decimals): the measures docs/tradeoff-results.md shows (its columns from the registry)
COLUMNS = ((MEASURE_BY_KEY["profile"], "L2 of σ_D/σ_T profile", False, 0),
           (MEASURE_BY_KEY["velocity"], "L2 of u_θ/ΩR", False, 1),
           (MEASURE_BY_KEY["sigma_T"], "σ_T", True, 0),
           (MEASURE_BY_KEY["torque"], "inner-ring torque", True, 0),
           (MEASURE_BY_KEY["torque_gap"], "torque across the gap", True, 0))


def cell(row: pd.Series, measure: Measure, signed: bool, decimals: int) -> str:
    """One table cell: ``error % (noise)``, bold when resolved, † when it holds as one of the table's tests (q < 0.05)."""
    text = f"{100 * row[measure.value]:{'+' if signed else ''}.{decimals}f} % ({100 * row[measure.noise]:.{decimals}f})"
    text = f"**{text}**" if bool(row[measure.resolved]) else text
    return text + " †" if row.get(measure.q, float("nan")) < SIGNIFICANCE else text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    table = pd.read_csv(argv[0] if argv else "results/tradeoff/tradeoff.csv")
    print("| setting | changed | speed-up | " + " | ".join(c[1] for c in COLUMNS) + " |")
    print("| --- " * (3 + len(COLUMNS)) + "|")
    for _, row in table.iterrows():
        if row["status"] != "ok":
            print(f"| {row['run']} | {row['changed']} | {row['status']} |" + " |" * len(COLUMNS))
            continue
        cells = [cell(row, measure, signed, decimals) for measure, _, signed, decimals in COLUMNS]
        print(f"| {row['run']} | {row['changed']} | {row['speedup_steps']:.1f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
