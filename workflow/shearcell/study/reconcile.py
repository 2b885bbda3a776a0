"""A results folder checked against the config that asks for it, whatever Snakemake's metadata says.

Snakemake reruns a job whose parameters changed only while ``.snakemake/``
holds the record of its last run, and only for the checkout that ran it: a run
folder made by another config or checkout, or one whose metadata was removed
(the usual cure for a stale lock), is taken as up to date. So at start-up each
run folder's records are compared with the config (:func:`out_of_date`):
scene.json's simulation hash, and summary.json's analysis keys. A record that
differs, or cannot be read, is removed (:func:`send_back`): its rule's output is
missing, so that Snakemake redoes the run from that step (rendering and all
after it, or the analysis). It described another config's run, which the next
step would overwrite anyway.

Two invocations of different configs on one results folder at the same time:
each run's steps check its scene hash (the simulate and analysis steps), the
study tables check every run's (:func:`check_owned`), and an invocation ends
with exit status 1 where another config's records appeared in its study
folders while it ran (:func:`changed_by_another`), so that none ends 0 with
another config's runs in its tables or figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from .. import layout
from ..errors import RunDirError, ShearcellError, one_line
from ..rundir import as_recorded, read_json
from ..scene import Scene


def out_of_date(scene: Scene, run_dir: str | Path) -> list[tuple[Path, str]]:
    """The records of a run folder that do not describe what ``scene`` asks for, each with why.

    Parameters
    ----------
    scene : Scene
        The run as the config asks for it.
    run_dir : str or Path
        Its folder.

    Returns
    -------
    list of (Path, str)
        scene.json where its hash differs from ``scene.hash`` (or it cannot be
        read), else summary.json where its analysis keys differ from the
        scene's (or it cannot be read); empty where the folder agrees or holds
        nothing yet.
    """
    run_dir = Path(run_dir)
    record = run_dir / layout.SCENE
    if record.exists():
        try:
            got = read_json(record).get("hash")
        except ShearcellError as exc:
            return [(record, str(exc))]
        if got != scene.hash:
            return [(record, f"holds simulation {got!r}; the config asks for {scene.hash!r}")]
    summary = run_dir / layout.SUMMARY
    if summary.exists():
        try:
            got = read_json(summary).get("analysis")
        except ShearcellError as exc:
            return [(summary, str(exc))]
        if got != as_recorded(scene.analysis_parameters()):
            return [(summary, "was analysed with other analysis keys than the config's")]
    return []


def send_back(record: Path) -> None:
    """Remove ``record``, so that the rule that writes it runs again (a missing output always reruns; an
    older date would not where Snakemake's metadata vouches for the inputs' checksums)."""
    record.unlink()


#: What a record of another invocation's config says (one line, the wording of the simulate step's own check).
_OTHER = "another invocation of another config re-did the run while this one ran; run snakemake again"


def check_owned(runs: list[Any], hashes: dict[str, str]) -> None:
    """Refuse to make a study's tables from runs that are not all this config's.

    The study rules run after the runs' own steps, each of which checks its
    run's scene hash; another invocation of another config on the same results
    folder may still have re-done a run in between. Each run's scene.json and
    summary.json must record the simulation this invocation asks for.

    Parameters
    ----------
    runs : list of shearcell.runs.Run
        The study's runs, opened.
    hashes : dict
        Run name -> the scene hash the config asks for.

    Raises
    ------
    RunDirError
        One line naming the record, both hashes and what to do.
    """
    for run in runs:
        asked = hashes[run.path.name]
        for name, got in ((layout.SCENE, run.scene.hash), (layout.SUMMARY, run.summary.get("hash"))):
            if got != asked:
                raise RunDirError(f"{run.path / name}: records simulation {got!r}, this invocation asked for "
                                  f"{asked!r}: {_OTHER}")


def changed_by_another(scenes: list[Scene], study_dir: str | Path, since: float) -> list[str]:
    """Records of a study folder that another config's invocation wrote since ``since``, one line each.

    Run at the end of an invocation: a run's scene.json or summary.json, or the
    study's summary.csv row of a run, that records another simulation than the
    config's and was written after this invocation started, came from another
    invocation on the same results folder; this one's tables and figures may
    then hold its runs. A record written before (a run this invocation did
    not target) is not counted.

    Parameters
    ----------
    scenes : list of Scene
        The study's runs as the config asks for them.
    study_dir : str or Path
        The study folder.
    since : float
        When this invocation started (seconds since the epoch, as file modification times).

    Returns
    -------
    list of str
        ``<record>: records simulation 'x', this invocation asked for 'y'`` per such record.
    """
    study_dir, found = Path(study_dir), []
    asked = {s.name: s.hash for s in scenes}
    for s in scenes:
        for record in (study_dir / s.name / layout.SCENE, study_dir / s.name / layout.SUMMARY):
            got = _recorded_hash(record, since)
            if got is not None and got != s.hash:
                found.append(f"{record}: records simulation {got!r}, this invocation asked for {s.hash!r}")
    table = study_dir / layout.STUDY_SUMMARY
    if _written_since(table, since):
        try:
            rows = pd.read_csv(table, usecols=["run", "hash"], dtype=str, encoding="utf-8")
        except (OSError, ValueError) as exc:
            return [*found, f"{table}: cannot be read ({one_line(exc)})"]
        found += [f"{table}: run {r.run} records simulation {r.hash!r}, this invocation asked for "
                  f"{asked[r.run]!r}" for r in rows.itertuples() if r.run in asked and r.hash != asked[r.run]]
    return found


def _written_since(path: Path, since: float) -> bool:
    try:
        return path.stat().st_mtime >= since
    except OSError:
        return False


def _recorded_hash(record: Path, since: float) -> str | None:
    """The hash a record written since ``since`` holds ('?' where it cannot be read); None if older or absent."""
    if not _written_since(record, since):
        return None
    try:
        return str(read_json(record).get("hash"))
    except ShearcellError:
        return "?"
