"""Snakemake entry point: timeseries.csv -> time-development figure of one run."""

from pathlib import Path

import pandas as pd

from shearcell import plots, rundir
from shearcell.runs import Run
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_timeseries"):
    record = rundir.read_scene(Path(smk.input.scene))
    # the summary checked and judged as read (shearcell.rundir); the time series as it is, since an
    # unstable run's is a header without rows, which the strict reader refuses
    summary = Run(Path(smk.input.timeseries).parent).summary
    ts = pd.read_csv(smk.input.timeseries)
    title = plots.title(f"{record['study']}/{record['name']}", "time development",
                        dict(smk.params.figures).get("timeseries"), smk.params.subtitle)
    plots.save(plots.time_development(ts, summary, title), smk.output[0])
