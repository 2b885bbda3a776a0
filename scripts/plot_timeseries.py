"""Snakemake entry point: timeseries.csv -> time-development figure of one run."""

from pathlib import Path

import pandas as pd

from shearcell import plots, rundir
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_timeseries"):
    record = rundir.read_scene(Path(smk.input.scene))
    summary = rundir.read_json(Path(smk.input.summary))
    ts = pd.read_csv(smk.input.timeseries)
    title = plots.title(f"{record['study']}/{record['name']}", "time development",
                        dict(smk.params.figures).get("timeseries"), smk.params.subtitle)
    plots.save(plots.time_development(ts, summary, title), smk.output[0])
