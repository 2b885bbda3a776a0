"""Snakemake entry point: reuse another run's simulation (shared.json names it)."""

import json
from pathlib import Path

from shearcell import atomic
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "share_run") as log:
    theirs = json.loads(Path(smk.input.scene).read_text())
    if theirs["hash"] != smk.params.hash:
        raise ValueError(f"{smk.params.source} has scene hash {theirs['hash']}, this run needs {smk.params.hash}")
    atomic.write_json(smk.output[0], {"source": smk.params.source, "hash": smk.params.hash})
    log.info("reuses the simulation of %s (scene hash %s)", smk.params.source, smk.params.hash)
