"""Snakemake entry point: every run's bins.csv -> the study's long bin table."""

from shearcell.smk import logged
from shearcell.tables import study_table, write_csv_atomic

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "study_table") as log:
    table = study_table(list(smk.params.run_dirs))
    write_csv_atomic(table, smk.output[0])
    log.info("%d rows from %d runs", len(table), len(smk.params.run_dirs))
