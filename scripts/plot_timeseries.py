"""Snakemake entry point: timeseries.csv -> time-development figure of one run."""

from pathlib import Path

from shearcell import plots, rundir
from shearcell.runs import Run
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_timeseries"):
    record = rundir.read_scene(Path(smk.input.scene))
    # the run's own tables, checked as read (shearcell.rundir), the summary judged
    run = Run(Path(smk.input.timeseries).parent)
    summary, ts = run.summary, run.timeseries
    title = plots.title(f"{record['study']}/{record['name']}", "time development",
                        dict(smk.params.figures).get("timeseries"), smk.params.subtitle)
    plots.save(plots.time_development(ts, summary, title), smk.output[0])
