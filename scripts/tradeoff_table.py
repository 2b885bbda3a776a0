"""Snakemake entry point: a trade-off study's runs -> tradeoff.csv (cost and errors against the reference)
and tradeoff_profiles.csv (each setting's profiles and their differences from the reference's)."""

from shearcell.smk import logged
from shearcell.tables import write_csv_atomic
from shearcell.tradeoff import tradeoff_profiles, tradeoff_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "tradeoff_table") as log:
    run_dirs, groups = list(smk.params.run_dirs), dict(smk.params.groups)
    table = tradeoff_table(run_dirs, smk.params.reference, dict(smk.params.overrides), groups)
    write_csv_atomic(table, smk.output.table)
    write_csv_atomic(tradeoff_profiles(run_dirs, smk.params.reference, groups), smk.output.profiles)
    log.info("%d settings (%d runs) against %s", len(table), len(smk.params.run_dirs), smk.params.reference)
