"""Snakemake entry point: reuse another run's simulation (shared.json names it)."""

from pathlib import Path

from shearcell import rundir
from shearcell.errors import RunDirError
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "share_run") as log:
    scene_path = Path(smk.input.scene)
    theirs = rundir.read_scene(scene_path)
    if theirs["hash"] != smk.params.hash:
        raise RunDirError(f"{scene_path}: scene hash {theirs['hash']}, this run needs {smk.params.hash}; "
                          f"{smk.params.source} is not an identical run")
    rundir.write_shared(smk.output[0], smk.params.source, smk.params.hash)
    log.info("reuses the simulation of %s (scene hash %s)", smk.params.source, smk.params.hash)
