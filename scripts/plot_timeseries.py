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
    p = record["parameters"]
    title = (f"{record['study']}/{record['name']}: alpha={p['solid_fraction']:g}, "
             f"mu={p['friction']:g}, Omega={p['omega']:g} rad/s")
    plots.time_development(ts, summary, title, smk.output[0])
