"""Snakemake entry point: every run's tables -> the study's long bin table and run summary."""

from shearcell import atomic
from shearcell.runs import Run
from shearcell.smk import logged
from shearcell.study.reconcile import check_owned
from shearcell.study.tables import study_summary, study_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "study_table") as log:
    runs = [Run(d) for d in smk.params.run_dirs]  # each opened (and checked) once for both tables
    # another config's invocation on the same results folder may have re-done a run since its analysis
    check_owned(runs, dict(smk.params.hashes))
    table = study_table(runs)
    atomic.write_csv(smk.output.summary, study_summary(runs, dict(smk.params.groups)))
    atomic.write_csv(smk.output.bins, table)
    log.info("%d rows from %d runs", len(table), len(runs))
