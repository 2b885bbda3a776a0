"""Where every run of a study stands (``status.csv``), readable even when some runs failed."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .. import layout
from ..runs import simulation_path


def run_status(run_dirs: list[str]) -> pd.DataFrame:
    """Where every run of a study stands, readable even when some runs failed.

    Columns: ``run``, ``status`` (``ok`` or ``unstable`` once analysed,
    ``simulated`` before the analysis, ``failed`` when the engine stopped with
    an error, ``pending`` when not run yet) and ``reason`` (the engine's error
    line, or the instability). A run that shares another's simulation
    (shared.json) reports that simulation's engine state until it is analysed.
    """
    rows = []
    for run_dir in map(Path, run_dirs):
        status, reason = "pending", None
        d = simulation_path(run_dir)
        if (run_dir / layout.SUMMARY).exists():
            summary = json.loads((run_dir / layout.SUMMARY).read_text())
            status, reason = summary["status"], summary["reason"]
        elif (d / layout.META).exists():
            status = "simulated"
        elif layout.log_file(d, "simulate").exists():
            # the engine's own ERROR lines, or the runner's EngineError (which quotes them)
            errors = [line.split("EngineError: ", 1)[-1].strip()
                      for line in layout.log_file(d, "simulate").read_text().splitlines()
                      if line.startswith("ERROR") or "EngineError: " in line]
            if errors:
                status, reason = "failed", errors[-1]
        rows.append({"run": run_dir.name, "status": status, "reason": reason})
    return pd.DataFrame(rows, columns=["run", "status", "reason"])
