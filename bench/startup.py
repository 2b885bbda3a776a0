"""What starting Python costs the pipeline: the import time of the modules every rule's script reads, and the
CPU time of each process of the smoke study.

Usage::

    python bench/startup.py [--repeats 5] [--no-study]

Every rule's script is a Python process of its own, and the Snakefile and every script import
``shearcell.config``: what that import path pulls in is paid once per job (the smoke study starts 15 such
processes, 14 scripts and Snakemake itself). The first table is each module's import time in a fresh
interpreter (``python -X importtime``'s cumulative time of the module, median of ``--repeats``). The second
runs ``studies/smoke.yaml`` through ``snakemake --cores 2`` in a temporary folder, with a ``sitecustomize``
on ``PYTHONPATH`` that writes each Python process's CPU time when it ends, and prints them by script
(Snakemake's own process is the row ``snakemake``; ``lmp`` is PyPI LAMMPS's Python launcher, the engine it
starts is not Python and is counted only in the last line, the CPU of everything Snakemake started).
Measurements of 25 December 2026: docs/benchmarks.md "Tests and CI".
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODULES = ("shearcell.config", "shearcell.accuracy", "shearcell.runs", "shearcell.analysis", "shearcell.plots",
           "shearcell.study.tables", "shearcell.study.rheology", "scipy.stats", "scipy.signal", "pandas",
           "matplotlib.pyplot")
#: Written into the probe folder: each Python process appends one JSON line when it ends.
PROBE = """\
import atexit, json, os, resource, sys
def _report():
    use = resource.getrusage(resource.RUSAGE_SELF)
    with open(os.environ["SHEARCELL_STARTUP_LOG"], "a", encoding="utf-8") as f:
        f.write(json.dumps({"argv": sys.argv[:1], "cpu": use.ru_utime + use.ru_stime}) + "\\n")
atexit.register(_report)
"""


def import_time(module: str) -> float:
    """Seconds a fresh interpreter takes to import ``module`` and what it imports (``-X importtime``)."""
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"], capture_output=True,
                         text=True, encoding="utf-8", check=True, timeout=120)
    # the module's own line is the last one naming it: "import time: self | cumulative | name" in microseconds
    rows = [line.split("|") for line in out.stderr.splitlines() if line.startswith("import time:")]
    mine = [int(r[1]) for r in rows if len(r) == 3 and r[2].strip() == module]
    return mine[-1] / 1e6


def script_name(argv0: str) -> str:
    """``.snakemake/scripts/tmpXXXX.bin_run.py`` -> ``bin_run``; Snakemake's own process -> ``snakemake``."""
    found = re.search(r"tmp[^.]+\.(\w+)\.py$", argv0)
    return found.group(1) if found else ("snakemake" if "snakemake" in argv0 else Path(argv0).name)


def smoke_study(work: Path) -> tuple[float, dict[str, list[dict]]]:
    """Run the smoke study in ``work`` with the probe; Snakemake's children's CPU and each process's record."""
    probe = work / "probe"
    probe.mkdir()
    (probe / "sitecustomize.py").write_text(PROBE, encoding="utf-8")
    log = work / "startup.jsonl"
    shutil.copy(ROOT / "studies" / "smoke.yaml", work / "smoke.yaml")
    path = os.pathsep.join(filter(None, (str(probe), os.environ.get("PYTHONPATH"))))
    env = {**os.environ, "PYTHONPATH": path, "SHEARCELL_STARTUP_LOG": str(log)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(work),
                    "--configfile", str(work / "smoke.yaml"), "--cores", "2", "--quiet"],
                   check=True, env=env, capture_output=True, timeout=900)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    by = defaultdict(list)
    for line in log.read_text(encoding="utf-8").splitlines():
        rec = json.loads(line)
        by[script_name(rec["argv"][0] if rec["argv"] else "")].append(rec)
    children = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return children, by


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="imports timed per module (median)")
    parser.add_argument("--no-study", action="store_true", help="only the import times")
    args = parser.parse_args(argv)

    print("| module | import [s] (median) |\n| --- | --- |")
    for module in MODULES:
        times = [import_time(module) for _ in range(args.repeats)]
        print(f"| {module} | {statistics.median(times):.2f} |")
    if args.no_study:
        return
    with tempfile.TemporaryDirectory(prefix="shearcell-startup-") as tmp:
        children, by = smoke_study(Path(tmp))
    print("\n| process | count | CPU [s] each (median) | CPU [s] in all |\n| --- | --- | --- | --- |")
    for name, recs in sorted(by.items(), key=lambda kv: -sum(r["cpu"] for r in kv[1])):
        cpu = [r["cpu"] for r in recs]
        print(f"| {name} | {len(recs)} | {statistics.median(cpu):.2f} | {sum(cpu):.1f} |")
    python = sum(r["cpu"] for recs in by.values() for r in recs)
    print(f"\nPython processes: {python:.1f} s of CPU; everything Snakemake started, engines included: "
          f"{children:.1f} s")


if __name__ == "__main__":
    main()
