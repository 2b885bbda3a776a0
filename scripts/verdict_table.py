"""Snakemake entry point: every run's verdict -> verdicts.csv and verdicts.html (the report's first page)."""

from shearcell import atomic
from shearcell.smk import logged
from shearcell.study.status import run_status
from shearcell.study.verdicts import to_html, verdict_table

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "verdict_table"):
    folder = smk.output.table.rsplit("/", 1)[0]
    table = verdict_table(folder, run_status(list(smk.params.run_dirs)))
    atomic.write_csv(smk.output.table, table)
    atomic.write_text(smk.output.page, to_html(smk.wildcards.study, table))
