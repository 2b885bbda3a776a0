"""What a rule's script costs before it does anything: every rule starts a Python process, and the Snakefile
and every script import ``shearcell.config``, so what that import path pulls in is paid 15 times by the smoke
study alone (docs/benchmarks.md "Tests and CI"). scipy.stats and scipy.signal took 0.8 s of its 1.3 s; they
are imported where they are used (``shearcell.stats``)."""

from __future__ import annotations

import json
import subprocess
import sys

#: The modules that rendering, simulating and tabulating import: none of them may import scipy when imported.
START_UP = ("shearcell.config", "shearcell.decks", "shearcell.accuracy", "shearcell.engines",
            "shearcell.engines.runner", "shearcell.engines.cores", "shearcell.rundir", "shearcell.runs",
            "shearcell.smk", "shearcell.verdict", "shearcell.study.status", "shearcell.study.tables",
            "shearcell.analysis", "shearcell.plots")

PROBE = """
import importlib, json, sys
out = {}
for name in sys.argv[1:]:
    before = set(sys.modules)
    importlib.import_module(name)
    out[name] = sorted(m for m in set(sys.modules) - before if m == "scipy" or m.startswith("scipy."))[:3]
print(json.dumps(out))
"""


def _scipy_imported_by(*names: str) -> dict[str, list[str]]:
    """For each module, in a fresh interpreter and in this order, the scipy modules its import added."""
    out = subprocess.run([sys.executable, "-c", PROBE, *names], capture_output=True, text=True, encoding="utf-8",
                         timeout=120, check=True)
    return json.loads(out.stdout)


def test_the_start_up_path_imports_no_scipy():
    assert _scipy_imported_by(*START_UP) == {name: [] for name in START_UP}


def test_the_probe_sees_a_module_that_imports_scipy():
    # the rheology fits need scipy.optimize at import: the probe must see it (and so the test above can fail)
    found = _scipy_imported_by("shearcell.config", "shearcell.study.rheology")
    assert found["shearcell.config"] == [] and found["shearcell.study.rheology"], found
