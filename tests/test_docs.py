"""The docs stay true: generated pages fresh, columns as written, links alive, CI's README command."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import shearcell
from shearcell import columns, docgen
from shearcell.config import load_schema

from conftest import TINY_ANALYSIS

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md"))


def _ci_module(name: str):
    """Import a helper script of .ci/ (not a package) by its path."""
    spec = importlib.util.spec_from_file_location(name, ROOT / ".ci" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---- the column specification against what the analysis writes -------------------
def _analyse(run_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """bins, time series and summary of a run, by the package's analysis entry point.

    The analysis is being moved from ``tables`` into ``analysis``; whichever
    exists is used, so this test checks the written columns either way.
    """
    run = shearcell.load_run(run_dir, TINY_ANALYSIS)
    for module, name in (("shearcell.analysis", "analyse"), ("shearcell.tables", "analyse")):
        try:
            fn = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            continue
        result = fn(run)
        if isinstance(result, tuple):
            bins, ts, summary = result
        else:  # a results object
            bins, ts, summary = result.bins, result.timeseries, result.summary
        if dataclasses.is_dataclass(summary):
            summary = dataclasses.asdict(summary)
        elif not isinstance(summary, dict):
            summary = summary.to_dict()
        return bins, ts, summary
    raise AssertionError("no analysis entry point found (shearcell.analysis.analyse or shearcell.tables.analyse)")


@pytest.fixture(scope="module")
def analysed(tiny_run):
    return _analyse(tiny_run)


def test_columns_are_those_the_analysis_writes(analysed):
    bins, ts, summary = analysed
    assert tuple(bins.columns) == columns.names(columns.BINS)
    assert tuple(ts.columns) == columns.names(columns.TIMESERIES)
    # summary.json: every top-level key documented, in the order written
    assert tuple(summary) == columns.summary_names(False)
    assert set(summary["torque_balance"]) <= set(columns.names(columns.TORQUE_BALANCE))
    for spike in summary["spikes"]:
        assert tuple(spike) == columns.names(columns.SPIKE)
    # JSON as written to disk keeps that order
    assert tuple(json.loads(json.dumps(summary))) == columns.summary_names(False)


def test_columns_match_the_analysis_constants():
    """Where the analysis keeps its own column-order constants they must be these."""
    checked = 0
    for module in ("shearcell.analysis", "shearcell.tables"):
        try:
            mod = importlib.import_module(module)
        except ImportError:  # moved or removed by the restructuring
            continue
        if hasattr(mod, "BIN_COLUMNS"):
            assert tuple(mod.BIN_COLUMNS) == columns.names(columns.BINS), module
            checked += 1
        if hasattr(mod, "TIMESERIES_COLUMNS"):
            assert tuple(mod.TIMESERIES_COLUMNS) == columns.names(columns.TIMESERIES), module
            checked += 1
    if not checked:
        pytest.skip("no column constants left in the analysis (the tiny_run test covers the written order)")


def test_column_names_are_unique_and_described():
    for spec in (columns.BINS, columns.TIMESERIES, columns.STUDY_BINS, columns.STUDY_SUMMARY, columns.STATUS,
                 columns.SUMMARY_JSON, columns.TORQUE_BALANCE, columns.SPIKE):
        names = columns.names(spec)
        assert len(set(names)) == len(names)
        for c in spec:
            assert c.unit and c.meaning, c.name
    assert columns.names(columns.STUDY_BINS_FRONT) == (
        "study", "run", "hash", "target_solid_fraction", "packing_solid_fraction", "omega", "friction", "packing")
    assert columns.names(columns.STATUS) == ("run", "status", "reason", "verdict", "verdict_reason")
    with pytest.raises(dataclasses.FrozenInstanceError):
        columns.BINS[0].name = "x"


# ---- generated reference pages -----------------------------------------------------
@pytest.mark.parametrize("rel", sorted(docgen.pages()), ids=str)
def test_generated_pages_are_fresh(rel):
    path = ROOT / rel
    assert path.exists(), f"{rel} is missing: run `python -m shearcell.docgen`"
    assert path.read_text(encoding="utf-8") == docgen.pages()[rel], \
        f"{rel} is stale: run `python -m shearcell.docgen`"


def test_every_schema_key_has_a_description():
    schema = load_schema()
    for group, props in docgen.schema_sections(schema).items():
        for key, sub in props.items():
            assert str(sub.get("description", "")).strip(), f"schema key {group}.{key} has no description"


def test_configuration_reference_lists_every_key():
    text = docgen.configuration_md()
    for group, props in docgen.schema_sections().items():
        assert props, group
        for key, sub in props.items():
            assert f"| `{key}` |" in text, f"docs/configuration.md does not document {group} key {key}"
            if "default" in sub:
                assert f"| {docgen._value(sub['default'])} |" in text.split(f"| `{key}` |", 1)[1].split("\n")[0]


def test_outputs_reference_lists_every_column():
    text = docgen.outputs_md()
    for spec in (columns.BINS, columns.TIMESERIES, columns.SUMMARY_JSON, columns.STUDY_SUMMARY, columns.STATUS):
        for c in spec:
            assert f"| `{c.name}` |" in text, c.name


def test_docgen_main_writes_both_pages(tmp_path):
    docgen.main(["--root", str(tmp_path)])
    for rel, text in docgen.pages().items():
        assert (tmp_path / rel).read_text(encoding="utf-8") == text


# ---- README, links, the late-start wording --------------------------------------------
def test_readme_is_short_and_its_first_block_has_the_two_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 150
    commands = _ci_module("readme_command").first_block_commands(readme)
    assert len(commands) == 2, commands
    assert commands[0].startswith("python3 -m venv .venv") and commands[0].endswith("snakemake --cores 2")
    assert commands[1].startswith("python3 -m venv .venv") and commands[1].endswith("pytest")


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "awk" not in ci
    assert "python3 .ci/readme_command.py 2" in ci and 'bash -euo pipefail -c "$cmd"' in ci
    out = subprocess.run([sys.executable, str(ROOT / ".ci" / "readme_command.py"), "2"],
                         capture_output=True, text=True, check=True).stdout.strip()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert out == _ci_module("readme_command").first_block_commands(readme)[1]
    missing = subprocess.run([sys.executable, str(ROOT / ".ci" / "readme_command.py"), "3"],
                             capture_output=True, text=True)
    assert missing.returncode == 1 and "2 command(s)" in missing.stderr
    assert ".ci/lint.py" in ci


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m) for m in re.findall(r"^#+ (.+)$", text, flags=re.M)}


@pytest.mark.parametrize("page", [ROOT / "README.md", ROOT / "CHANGELOG.md", *DOCS], ids=lambda p: p.name)
def test_links_between_pages_resolve(page):
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        assert dest.exists(), f"{page.name}: link to missing {target}"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{page.name}: no heading for #{anchor} in {dest.name}"


def test_docs_state_the_late_start_rule_as_coded():
    """The late-steady-start rule is ``i_steady >= 0.45 * n``: the docs say 45 %, not 'second half'."""
    for page in [ROOT / "README.md", *DOCS]:
        text = page.read_text(encoding="utf-8")
        assert "starts in the second half" not in text, page.name
    assert "after 45 % of the snapshots" in (ROOT / "docs" / "statistics.md").read_text(encoding="utf-8")


# ---- the lint filter of CI ---------------------------------------------------------------
def test_lint_filter_allows_only_the_conda_container_advice():
    lint = _ci_module("lint")
    advice = {"title": lint.ALLOWED[0], "body": "...", "links": []}
    other = {"title": "No log directive defined", "body": "...", "links": []}
    clean = {"snakefiles": [], "rules": [{"for": {"rule": "a"}, "lints": [advice]}]}
    assert lint.findings(json.dumps(clean)) == []
    dirty = {"snakefiles": [], "rules": [{"for": {"rule": "b"}, "lints": [advice, other]}]}
    assert lint.findings(json.dumps(dirty)) == ["rule b: No log directive defined"]
    text = ("Lints for rule a (line 4, x.smk):\n"
            f"    * {lint.ALLOWED[0]}:\n      This way, the used software ...\n\n")
    assert lint.findings(text) == []
    assert lint.findings(text + "Lints for rule b (line 9, x.smk):\n    * No log directive defined:\n"
                                "      Without a log ...\n") == ["rule b (line 9, x.smk): No log directive defined"]
    # output that is no lint report (a workflow that fails to parse) never passes
    assert lint.findings("AttributeError in file common.smk, line 27:\n")


def _architecture_rows() -> dict[str, str]:
    """docs/architecture.md's module table: first-column text -> the row."""
    rows = {}
    for line in (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8").splitlines():
        if line.startswith("| `"):
            first = line.split("|")[1]
            rows[first] = line
    return rows


def test_the_architecture_table_names_every_module_and_only_modules():
    """Every module of the package has its row (a subpackage's modules are named in its row), and every
    module the table names exists."""
    package = ROOT / "workflow" / "shearcell"
    rows = _architecture_rows()
    named = {name for first in rows for name in re.findall(r"`([\w/]+)`", first)}
    top = {p.stem for p in package.glob("*.py") if p.stem != "__init__"}
    subpackages = {p.name for p in package.iterdir() if (p / "__init__.py").exists()}
    assert top - named == set(), f"modules without a row in docs/architecture.md: {sorted(top - named)}"
    assert {f"{s}/" for s in subpackages} - named == set()
    assert named - top - {f"{s}/" for s in subpackages} == set(), "rows naming no module"
    for sub in subpackages:
        row = rows[f" `{sub}/` "]
        inside = {p.stem for p in (package / sub).glob("*.py") if p.stem != "__init__"}
        missing = {m for m in inside if f"`{m}`" not in row}
        assert not missing, f"{sub}/ modules missing from its row: {sorted(missing)}"
