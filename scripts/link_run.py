"""Snakemake entry point: a run identical to one of an earlier study links that run's simulation files."""

from pathlib import Path

from shearcell.runs import link_simulation
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "link_run") as log:
    names = [name for name in smk.output.keys() if name != "meta"]
    files = {Path(smk.input[name]): Path(smk.output[name]) for name in names}
    link_simulation(Path(smk.input.source_scene).parent, Path(smk.input.scene).parent, files, smk.params.source)
    log.info("links the simulation of %s (%d files and run.json)", smk.params.source, len(files))
