"""Snakemake entry point: every run's tables -> the study's long bin table and run summary."""

from shearcell.smk import logged
from shearcell.tables import study_summary, study_table, write_csv_atomic

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "study_table") as log:
    run_dirs = list(smk.params.run_dirs)
    table = study_table(run_dirs)
    write_csv_atomic(study_summary(run_dirs), smk.output.summary)
    write_csv_atomic(table, smk.output.bins)
    log.info("%d rows from %d runs", len(table), len(run_dirs))
