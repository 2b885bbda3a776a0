"""Snakemake entry point: tradeoff.csv -> Pareto plot of error against speed-up."""

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_tradeoff"):
    table = pd.read_csv(smk.input[0])
    plots.tradeoff(table, plots.title(smk.wildcards.study, "speed against accuracy", None, smk.params.subtitle),
                   smk.output[0])
