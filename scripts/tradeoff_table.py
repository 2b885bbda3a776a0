"""Snakemake entry point: a trade-off study's runs -> tradeoff.csv (cost and errors against the reference)."""

from shearcell.smk import logged
from shearcell.tables import write_csv_atomic
from shearcell.tradeoff import tradeoff_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "tradeoff_table") as log:
    table = tradeoff_table(list(smk.params.run_dirs), smk.params.reference, dict(smk.params.overrides),
                           dict(smk.params.groups))
    write_csv_atomic(table, smk.output[0])
    log.info("%d settings (%d runs) against %s", len(table), len(smk.params.run_dirs), smk.params.reference)
