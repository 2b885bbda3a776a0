"""The last screen of an invocation: every run's verdict and headline numbers, then the counts.

Printed by the Snakefile's ``onsuccess`` and ``onerror`` handlers after the
status tables are written, so that what a user reads last is whether the
numbers can be quoted, not Snakemake's "100% done".
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from .. import layout
from ..errors import ShearcellError
from ..runs import Run, simulation_path
from ..verdict import CONVERGED

#: The table's columns: header and width.
_HEAD = (("run", 14), ("status", 9), ("verdict", 15), ("sigma_T [Pa]", 19), ("inner torque [mN m]", 21),
         ("time [s]", 9), ("stopped", 12))


def _pm(mean: Any, err: Any, scale: float = 1.0) -> str:
    """``mean ± err`` with the error's precision (two significant digits), ``-`` where there is no mean."""
    if not _finite(mean):
        return "-"
    if not _finite(err) or err <= 0:
        return f"{scale * mean:.4g}"
    digits = max(0, 1 - math.floor(math.log10(abs(scale * err))))
    return f"{scale * mean:.{digits}f} +- {scale * err:.{digits}f}"


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(run_dir: Path) -> dict[str, str]:
    """σ_T, the inner-ring torque, simulated time and stop reason of an analysed run, as table cells."""
    s = Run(run_dir).summary
    acc, tb = s.get("accuracy") or {}, s["torque_balance"]
    rel = (acc.get("achieved") or {}).get("sigma_T")
    sigma_err = rel * abs(s["sigma_T_mean"]) if _finite(rel) and _finite(s["sigma_T_mean"]) else None
    t = acc.get("simulated_time")
    return {"sigma_T [Pa]": _pm(s["sigma_T_mean"], sigma_err),
            "inner torque [mN m]": _pm(tb.get("torque_inner"), tb.get("torque_inner_err"), 1e3),
            "time [s]": f"{t:.3g}" if _finite(t) else "-", "stopped": acc.get("stopped_because") or "-"}


def study_screen(study: str, folder: str | Path, status: pd.DataFrame) -> tuple[list[str], Counter]:
    """The lines of one study: a row per run, then each unconverged or failed run's reason.

    Parameters
    ----------
    study : str
        The study's name.
    folder : str or Path
        Its results folder (``<results>/<study>``).
    status : DataFrame
        Its status.csv as :func:`shearcell.study.status.run_status` returned it.

    Returns
    -------
    lines : list of str
        The study's block of the screen.
    counts : Counter
        Runs by verdict (by status where a run has no verdict: failed, pending, ...).
    """
    folder = Path(folder)
    lines = [f"{study}  ({folder})", ("  " + " ".join(f"{h:<{w}}" for h, w in _HEAD)).rstrip()]
    notes, counts = [], Counter()
    for row in status.to_dict("records"):
        run_dir, verdict = folder / row["run"], row.get("verdict")
        cells = {"run": row["run"], "status": row["status"], "verdict": verdict or "-"}
        if isinstance(verdict, str):
            try:
                cells.update(_numbers(run_dir))
            except ShearcellError:
                pass  # changed since the status was read: the numbers stay blank
            counts[verdict] += 1
            if verdict != CONVERGED:
                notes.append(f"  {row['run']}: {verdict}: {row['verdict_reason']}")
        else:
            counts[row["status"]] += 1
            if isinstance(row.get("reason"), str) and row["reason"]:
                notes.append(f"  {row['run']}: {row['status']}: {row['reason']}{_log_hint(run_dir, row['status'])}")
        lines.append("  " + " ".join(f"{str(cells.get(h, '')):<{w}}" for h, w in _HEAD).rstrip())
    return lines + notes, counts


def _log_hint(run_dir: Path, status: str) -> str:
    """`` (log: ...)`` naming the simulate log of a failed run."""
    if status != "failed":
        return ""
    try:
        d = simulation_path(run_dir)
    except ShearcellError:
        d = run_dir
    return f" (log: {layout.log_file(d, 'simulate')})"


def screen(studies: Mapping[str, tuple[str | Path, pd.DataFrame]]) -> str:
    """The whole last screen: each study's block, the counts and where the tables are.

    Parameters
    ----------
    studies : mapping
        Study name -> (its results folder, its status table).

    Returns
    -------
    str
        Lines to print, ending with e.g. ``3 converged, 1 drifting``.
    """
    out, total = ["", "shearcell: what the runs' own checks say (docs/statistics.md#the-verdict)"], Counter()
    for study, (folder, status) in studies.items():
        lines, counts = study_screen(study, folder, status)
        out += lines + [f"  tables: {Path(folder) / layout.STUDY_SUMMARY}, {Path(folder) / layout.STATUS}", ""]
        total += counts
    order = sorted(total, key=lambda k: (k != CONVERGED, k))
    out.append(", ".join(f"{total[k]} {k}" for k in order) or "no runs")
    out.append("figures and verdicts in one page: snakemake --report report.html (with the same --configfile)")
    return "\n".join(out)
