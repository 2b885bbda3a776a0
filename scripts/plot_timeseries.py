"""Snakemake entry point: timeseries.csv -> time-development figure of one run."""

import json
from pathlib import Path

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_timeseries"):
    record = json.loads(Path(smk.input.scene).read_text())
    summary = json.loads(Path(smk.input.summary).read_text())
    ts = pd.read_csv(smk.input.timeseries)
    title = plots.title(f"{record['study']}/{record['name']}", "time development",
                        dict(smk.params.figures).get("timeseries"), smk.params.subtitle)
    plots.save(plots.time_development(ts, summary, title), smk.output[0])
