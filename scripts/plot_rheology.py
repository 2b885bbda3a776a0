"""Snakemake entry point: rheology.csv and rheology.json -> rheology.png (mu(I) and Phi(I))."""

import json
from pathlib import Path

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_rheology"):
    table = pd.read_csv(smk.input.table)
    fits = json.loads(Path(smk.input.fits).read_text())
    title = plots.title(smk.wildcards.study, "local rheology", None, smk.params.subtitle)
    verdicts = pd.read_csv(smk.input.summary).set_index("run")["verdict"]
    plots.save(plots.rheology(table, fits, title, labels=dict(smk.params.labels),
                              converged={run: v == "converged" for run, v in verdicts.items()}), smk.output[0])
