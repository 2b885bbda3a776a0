"""Snakemake entry point: a trade-off study's runs -> tradeoff.csv (cost and errors against the reference)
and tradeoff_profiles.csv (each setting's profiles and their differences from the reference's)."""

from shearcell import atomic
from shearcell.smk import logged
from shearcell.study.tradeoff import StudyRuns, tradeoff_profiles, tradeoff_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "tradeoff_table") as log:
    study = StudyRuns(list(smk.params.run_dirs), dict(smk.params.groups))  # read once for both tables
    table = tradeoff_table(study, smk.params.reference, dict(smk.params.overrides))
    atomic.write_csv(smk.output.table, table)
    atomic.write_csv(smk.output.profiles, tradeoff_profiles(study, smk.params.reference))
    log.info("%d settings (%d runs) against %s", len(table), len(smk.params.run_dirs), smk.params.reference)
