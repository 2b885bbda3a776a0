"""Snakemake entry point: a trade-off study's runs -> tradeoff.csv (cost and errors against the reference)
and tradeoff_profiles.csv (each setting's profiles and their differences from the reference's)."""

from shearcell.smk import logged
from shearcell.tables import write_csv_atomic
from shearcell.tradeoff import StudyRuns, tradeoff_profiles, tradeoff_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "tradeoff_table") as log:
    study = StudyRuns(list(smk.params.run_dirs), dict(smk.params.groups))  # read once for both tables
    table = tradeoff_table(study, smk.params.reference, dict(smk.params.overrides))
    write_csv_atomic(table, smk.output.table)
    write_csv_atomic(tradeoff_profiles(study, smk.params.reference), smk.output.profiles)
    log.info("%d settings (%d runs) against %s", len(table), len(smk.params.run_dirs), smk.params.reference)
