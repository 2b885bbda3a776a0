#!/usr/bin/env python3
"""``snakemake --lint``, failing on every lint item but the conda/container advice.

We install from PyPI and Debian, so Snakemake's advice to give each rule a
conda environment or a container is expected and allowed; anything else it
reports (a missing ``log:``, a long ``run:`` block, a path built by hand, ...)
fails CI, and so does output this script cannot read (a workflow that does not
even parse). Run in the repository root with the project's environment active.

Snakemake 9 accepts ``--lint json`` but prints the plain-text report anyway
(its command line does not pass the format on), so both forms are read: the
JSON report where it comes, else the text report line by line.

Usage: ``python .ci/lint.py`` (runs ``snakemake --lint json``), or
``python .ci/lint.py FILE`` to check a report an earlier run wrote.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

#: Titles of the allowed lint items: the conda/container advice (and its
#: variant for rules that name environment modules).
ALLOWED = ("Specify a conda environment or container for each rule.",
           "Additionally specify a conda environment or container for each rule, "
           "environment modules are not enough")

_HEADER = re.compile(r"^Lints for (?P<what>.+):$")
_ITEM = re.compile(r"^ {4}\* (?P<title>.+):$")
_CLEAN = "Congratulations, your workflow is in a good condition!"


def findings_json(report: dict[str, Any]) -> list[str]:
    """The not-allowed items of a ``snakemake --lint json`` report, one line each.

    Parameters
    ----------
    report : dict
        ``{"snakefiles": [...], "rules": [...]}``, each entry
        ``{"for": {...}, "lints": [{"title": ..., "body": ..., "links": [...]}]}``.

    Returns
    -------
    list of str
        ``<where>: <title>`` for every item outside :data:`ALLOWED`.
    """
    out = []
    for kind in ("snakefiles", "rules"):
        for entry in report.get(kind) or []:
            where = entry.get("for", {})
            name = where.get("rule") or where.get("snakefile") or kind
            for lint in entry.get("lints", []):
                title = str(lint.get("title", "")).strip()
                if title not in ALLOWED:
                    out.append(f"{kind[:-1]} {name}: {title}")
    return out


def findings_text(text: str) -> list[str]:
    """The not-allowed items of the plain-text lint report, one line each.

    Every line must be a report header (``Lints for ...:``), an item
    (``    * <title>:``), an indented body line, blank, or the all-clear; any other
    line (a traceback, a workflow error) is itself a finding, so an unreadable
    report never passes.

    Parameters
    ----------
    text : str
        What ``snakemake --lint`` printed (stdout and stderr).

    Returns
    -------
    list of str
        ``<where>: <title>`` for every item outside :data:`ALLOWED`, and
        ``unexpected output: <line>`` for lines of no known form.
    """
    out, where = [], "?"
    for line in text.splitlines():
        if m := _HEADER.match(line):
            where = m["what"]
        elif m := _ITEM.match(line):
            if m["title"].strip() not in ALLOWED:
                out.append(f"{where}: {m['title'].strip()}")
        elif not line.strip() or line.startswith("      ") or line.strip() == _CLEAN:
            continue
        else:
            out.append(f"unexpected output: {line.strip()}")
    return out


def findings(text: str) -> list[str]:
    """The not-allowed items of a lint report in either form (JSON or text)."""
    try:
        report = json.loads(text)
    except json.JSONDecodeError:
        return findings_text(text)
    return findings_json(report) if isinstance(report, dict) else [f"unexpected output: {text[:200]}"]


def main(argv: list[str]) -> int:
    if argv:
        text = Path(argv[0]).read_text()
    else:
        # snakemake exits 1 whenever it prints any lint, so its status says
        # nothing; what counts is the report. JSON, if any, comes on stdout.
        proc = subprocess.run([sys.executable, "-m", "snakemake", "--lint", "json"],
                              capture_output=True, text=True)
        text = proc.stdout if proc.stdout.strip().startswith("{") else proc.stdout + proc.stderr
        if not text.strip():
            print(f"snakemake --lint printed nothing (exit status {proc.returncode})", file=sys.stderr)
            return 1
    bad = findings(text)
    for line in bad:
        print(line)
    print(f"snakemake --lint: {len(bad)} finding(s) other than the conda/container advice")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
