"""Snakemake entry point: a run identical to one of an earlier study copies that run's simulation files."""

from pathlib import Path

from shearcell.rundir import copy_simulation
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "copy_run") as log:
    names = [name for name in smk.output.keys() if name != "meta"]
    files = {Path(smk.input[name]): Path(smk.output[name]) for name in names}
    copy_simulation(Path(smk.input.source_scene).parent, Path(smk.input.scene).parent, files, smk.params.source)
    log.info("copied the simulation of %s (%d files, and run.json)", smk.params.source, len(files))
