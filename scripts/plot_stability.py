"""Snakemake entry point: study summary -> stability map."""

import pandas as pd

from shearcell import config, plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_stability"):
    # summary.csv's verdict column: each run judged as study_table read its summary.json
    axes = plots.stability_map(pd.read_csv(smk.input[0]), dict(smk.params.overrides), dict(smk.params.run_parameters),
                               f"{smk.wildcards.study}: stability map",
                               units=plots.units_from_schema(config.load_schema()))
    plots.save(axes, smk.output[0])
