"""Snakemake entry point: snapshots -> bins.csv and timeseries.csv of one run."""

from pathlib import Path

from shearcell.runs import Run
from shearcell.smk import logged
from shearcell.tables import analyse, write_csv_atomic

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "bin_run") as log:
    run = Run(Path(smk.input.scene).parent)
    bins, ts = analyse(run)
    write_csv_atomic(ts, smk.output.timeseries)
    write_csv_atomic(bins, smk.output.bins)
    log.info("%d snapshots, %d after the transient, %d bins", len(ts), bins["n_snapshots"].iloc[0], len(bins))
