"""Snakemake entry point: tradeoff.csv -> Pareto plot of error against speed-up;
tradeoff_profiles.csv -> each setting's profiles against the reference's."""

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_tradeoff"):
    study, subtitle = smk.wildcards.study, smk.params.subtitle
    table = pd.read_csv(smk.input.table)
    # tradeoff.csv's verdict per setting (its replicas judged as the table read their summary.json); a table
    # from before the column: every setting drawn as converged
    converged = (dict(zip(table["run"], table["verdict"].fillna("converged") == "converged"))
                 if "verdict" in table else None)
    plots.save(plots.tradeoff(table, plots.title(study, "speed against accuracy", None, subtitle)),
               smk.output.pareto)
    plots.save(plots.tradeoff_profiles(pd.read_csv(smk.input.profiles), smk.params.reference,
                                       plots.title(study, "profiles against the reference", None, subtitle),
                                       converged=converged),
               smk.output.profiles)
