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
"""

from __future__ import annotations

from pathlib import Path

from .. import layout
from ..errors import ShearcellError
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
