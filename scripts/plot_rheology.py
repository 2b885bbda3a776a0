"""Snakemake entry point: rheology.csv and rheology.json -> rheology.png (mu(I) and Phi(I))."""

import json
from pathlib import Path

import pandas as pd

from shearcell import plots, rundir
from shearcell.smk import logged
from shearcell.verdict import judge

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_rheology"):
    table = pd.read_csv(smk.input.table)
    fits = json.loads(Path(smk.input.fits).read_text(encoding="utf-8"))
    title = plots.title(smk.wildcards.study, "local rheology", None, smk.params.subtitle)
    # each run judged by the rule that writes summary.json's verdict (also one written before it)
    converged = {Path(p).parent.name: judge(rundir.read_json(Path(p))).converged
                 for p in smk.input.summaries}
    plots.save(plots.rheology(table, fits, title, labels=dict(smk.params.labels), converged=converged),
               smk.output[0])
