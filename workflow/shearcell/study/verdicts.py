"""Every run's verdict and headline numbers: the invocation's last screen, verdicts.csv and the report's table.

:func:`verdict_table` builds one row per run from the study's status table
(:func:`shearcell.study.status.run_status`) and each analysed run's
summary.json; :func:`screen` prints it after every invocation (the
Snakefile's ``onsuccess`` and ``onerror``), so that what a user reads last is
whether the numbers can be quoted, not Snakemake's "100% done"; the rule
``verdict_table`` writes it as ``verdicts.csv`` and ``verdicts.html``, the HTML
report's first page.
"""

from __future__ import annotations

import html
import math
from collections import Counter
from pathlib import Path
from typing import Any, Mapping

import pandas as pd

from .. import columns, layout
from ..errors import ShearcellError
from ..rundir import simulation_path
from ..runs import Run
from ..verdict import CONVERGED, NOTE, finite_number

#: The screen's columns: table column -> (header, width).
_SCREEN = {"run": ("run", 14), "verdict": ("verdict", 15), "sigma_T": ("sigma_T [Pa]", 19),
           "torque_inner": ("inner torque [mN m]", 21), "time": ("time [s]", 9)}


def plus_minus(mean: Any, err: Any, scale: float = 1.0) -> str:
    """``mean +- err`` rounded to the error's second significant digit; ``-`` where there is no mean.

    Examples
    --------
    >>> plus_minus(1.2743e-3, 3.81e-5, 1e3)
    '1.274 +- 0.038'
    """
    if not finite_number(mean):
        return "-"
    if not finite_number(err) or err <= 0:
        return f"{scale * mean:.4g}"
    digits = max(0, 1 - math.floor(math.log10(abs(scale * err))))
    return f"{scale * mean:.{digits}f} +- {scale * err:.{digits}f}"


def _numbers(run_dir: Path) -> dict[str, str]:
    """σ_T, the inner-ring torque, simulated time and stop reason of an analysed run, as table cells."""
    s = Run(run_dir).summary
    acc, tb = s.get("accuracy") or {}, s["torque_balance"]
    # the reported mean's own error; a summary.json from before it has only the stopping rule's relative one
    sigma_err = s.get("sigma_T_mean_err")
    rel = (acc.get("achieved") or {}).get("sigma_T")
    if not finite_number(sigma_err) and finite_number(rel) and finite_number(s["sigma_T_mean"]):
        sigma_err = rel * abs(s["sigma_T_mean"])
    t = acc.get("simulated_time")
    return {"sigma_T": plus_minus(s["sigma_T_mean"], sigma_err),
            "torque_inner": plus_minus(tb.get("torque_inner"), tb.get("torque_inner_err"), 1e3),
            "time": f"{t:.3g}" if finite_number(t) else "-"}


def _log_hint(run_dir: Path) -> str:
    """`` (log: ...)`` naming the newest log of a failed run: its render_deck log, or its simulation's
    simulate or copy_run log."""
    try:
        d = simulation_path(run_dir)
    except ShearcellError:
        d = run_dir
    logs = [p for p in (layout.log_file(run_dir, "render_deck"), layout.log_file(d, "simulate"),
                        layout.log_file(d, "copy_run")) if p.exists()]
    newest = max(logs, key=lambda p: p.stat().st_mtime) if logs else layout.log_file(d, "simulate")
    return f" (log: {newest})"


def verdict_table(folder: str | Path, status: pd.DataFrame) -> pd.DataFrame:
    """One row per run: its verdict, σ_T and the inner-ring torque with errors, the simulated time, why.

    Parameters
    ----------
    folder : str or Path
        The study's results folder (``<results>/<study>``).
    status : DataFrame
        Its status table as :func:`shearcell.study.status.run_status` returns it.

    Returns
    -------
    DataFrame
        The columns of :data:`shearcell.columns.VERDICT_TABLE`, as text. A run
        without a verdict (failed, pending, ...) has its status there and its
        status's reason, with its log for a failed run.
    """
    rows = []
    for row in status.to_dict("records"):
        run_dir, verdict = Path(folder) / row["run"], row.get("verdict")
        cells = {"run": row["run"], "verdict": row["status"], "sigma_T": "-", "torque_inner": "-", "time": "-",
                 "reason": ""}
        if isinstance(verdict, str):
            cells.update(verdict=verdict, reason=row.get("verdict_reason") or "")
            try:
                cells.update(_numbers(run_dir))
            except ShearcellError:
                pass  # changed since the status was read: the numbers stay blank
        elif isinstance(row.get("reason"), str) and row["reason"]:
            cells["reason"] = row["reason"] + (_log_hint(run_dir) if row["status"] == "failed" else "")
        rows.append(cells)
    return pd.DataFrame(rows, columns=list(columns.names(columns.VERDICT_TABLE)))


def counts(table: pd.DataFrame) -> Counter:
    """Runs by verdict (by status where a run has none: failed, pending, ...)."""
    return Counter(table["verdict"])


def count_line(counted: Counter) -> str:
    """``3 converged, 1 drifting``: converged first, then the others by name."""
    order = sorted(counted, key=lambda k: (k != CONVERGED, k))
    return ", ".join(f"{counted[k]} {k}" for k in order) or "no runs"


def study_screen(study: str, folder: str | Path, table: pd.DataFrame) -> list[str]:
    """The lines of one study: a row per run, then each unconverged or failed run's reason."""
    def line(cells: Mapping[str, Any]) -> str:
        return ("  " + " ".join(f"{str(cells[k]):<{w}}" for k, (_, w) in _SCREEN.items())).rstrip()

    lines = [f"{study}  ({folder})", line({k: h for k, (h, _) in _SCREEN.items()})]
    lines += [line(row) for row in table.to_dict("records")]
    lines += [f"  {row['run']}: {row['verdict']}: {row['reason']}"
              for row in table.to_dict("records") if row["verdict"] != CONVERGED and row["reason"]]
    # a converged run's note (its two routes disagree) is shown too
    lines += [f"  {row['run']}: note: {row['reason'].split(NOTE, 1)[1]}"
              for row in table.to_dict("records") if row["verdict"] == CONVERGED and NOTE in str(row["reason"])]
    return lines


def _replica_counts(folder: str | Path) -> pd.DataFrame | None:
    """The study's summary.csv where it has the ``n_replicas`` column; None where it is missing or unreadable."""
    try:
        table = pd.read_csv(Path(folder) / layout.STUDY_SUMMARY)
    except (OSError, ValueError):
        return None
    return table if "n_replicas" in table else None


def ensemble_lines(folder: str | Path) -> list[str]:
    """Per setting with replicas: the ensemble mean of σ_T and of the inner-ring torque with the seed scatter as
    the error, and the scatter ratios (summary.csv's ensemble columns); none without replicas or summary.csv."""
    table = _replica_counts(folder)
    if table is None or not (table["n_replicas"] > 1).any():
        return []
    lines = ["  ensemble of each setting's seeds (error: their scatter s/sqrt(k); R = s / a run's own error):"]
    for _, row in table[table["n_replicas"] > 1].drop_duplicates("setting").iterrows():
        ratios = ", ".join(f"R {name} {row[col]:.2g}" for name, col in (("sigma_T", "sigma_T_mean_scatter_ratio"),
                                                                           ("torque", "torque_inner_scatter_ratio"))
                           if finite_number(row[col]))
        lines.append(f"  {row['setting']:<14} {int(row['n_replicas'])} seeds  sigma_T "
                     f"{plus_minus(row['sigma_T_mean_ensemble'], row['sigma_T_mean_ensemble_err'])} Pa  torque "
                     f"{plus_minus(row['torque_inner_ensemble'], row['torque_inner_ensemble_err'], 1e3)} mN m"
                     + (f"  ({ratios})" if ratios else ""))
        lines += [f"  {'':<14} {text}" for text in _ensemble_notes(row)]
    return lines


#: The last screen's line under a study that runs each setting once.
ONE_SEED = ("  one seed per setting: each error bar is its own run's, and a dense flow's states can outlast a "
            "run (seeds scattered 1.9-5 times their errors at alpha 0.77-0.81, also past a 60 s warm-up); "
            "`replicas: k` in the study measures it (docs/statistics.md#error-bars-across-seeds-replicas)")


def seed_lines(folder: str | Path) -> list[str]:
    """:data:`ONE_SEED` under a study whose summary.csv has runs and no setting with replicas; else none."""
    table = _replica_counts(folder)
    if table is None or table.empty or (table["n_replicas"] > 1).any():
        return []
    return [ONE_SEED]


def _ensemble_notes(row: Mapping[str, Any]) -> list[str]:
    """What a setting's seeds say beyond their mean: that they disagree, and the seeds a target needs."""
    notes = []
    if str(row.get("seeds_agree")).lower() == "false":
        notes.append("seeds disagree beyond their own errors (an R above the bound honest errors keep in 97.5 % "
                     "of ensembles): the runs sit in states that outlast a run; quote the ensemble")
    need = {name: row.get(f"{q}_seeds_needed") for name, q in (("sigma_T", "sigma_T_mean"),
                                                               ("torque", "torque_inner"))}
    need = {name: int(v) for name, v in need.items() if finite_number(v) and int(v) > int(row["n_replicas"])}
    if need:
        notes.append("for the targets: about " + ", ".join(f"{v} seeds ({name})" for name, v in need.items())
                     + " at the same run length")
    return notes


def screen(studies: Mapping[str, tuple[str | Path, pd.DataFrame]]) -> str:
    """The whole last screen: each study's block, the counts and where the tables and the report are.

    Parameters
    ----------
    studies : mapping
        Study name -> (its results folder, its status table).

    Returns
    -------
    str
        Lines to print, the counts (``3 converged, 1 drifting``) second to last.
    """
    out, total = ["", "shearcell: what the runs' own checks say (docs/statistics.md#the-verdict)"], Counter()
    for study, (folder, status) in studies.items():
        table = verdict_table(folder, status)
        out += study_screen(study, folder, table)
        out += ensemble_lines(folder) or seed_lines(folder)
        out += [f"  tables: {Path(folder) / layout.STUDY_SUMMARY}, {Path(folder) / layout.STATUS}", ""]
        total += counts(table)
    out.append(count_line(total))
    out.append("figures and verdicts on one page: snakemake --report report.html (with the same --configfile)")
    return "\n".join(out)


#: Background colours of the verdict cells in verdicts.html.
_COLOURS = {CONVERGED: "#d9f2d9"}


def to_html(study: str, table: pd.DataFrame) -> str:
    """verdicts.html: the study's verdict table as a page of its own, converged runs green, the others amber."""
    head = "".join(f"<th>{html.escape(c.name + (f' [{c.unit}]' if c.unit != '-' else ''))}</th>"
                   for c in columns.VERDICT_TABLE)
    body = []
    for row in table.to_dict("records"):
        colour = _COLOURS.get(row["verdict"], "#ffe0b3")
        cells = "".join(f"<td style='background:{colour}'>{html.escape(str(row[k]))}</td>" if k == "verdict"
                        else f"<td>{html.escape(str(row[k]))}</td>" for k in row)
        body.append(f"<tr>{cells}</tr>")
    return ("<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>"
            f"{html.escape(study)}: verdicts</title><style>body{{font-family:sans-serif}}"
            "table{border-collapse:collapse}td,th{border:1px solid #999;padding:3px 6px;text-align:left;"
            "font-size:13px}</style></head><body>"
            f"<h2>{html.escape(study)}: can the numbers be quoted?</h2>"
            f"<p>{html.escape(count_line(counts(table)))}. The rule: docs/statistics.md, the verdict.</p>"
            f"<table><tr>{head}</tr>{''.join(body)}</table></body></html>\n")
