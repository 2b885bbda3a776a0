"""Snakemake entry point: study bin table -> profile figures."""

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_study"):
    table = pd.read_csv(smk.input[0])
    study, sub, fig = smk.wildcards.study, smk.params.subtitle, dict(smk.params.figures)
    groups = dict(smk.params.groups)
    n = max(len(v) for v in groups.values())
    if n > 1:  # one line per setting: its first seed (the trade-off table averages them)
        table = table[table["run"].isin(list(groups))]
        sub = f"{sub}; first of {n} seeds shown"

    def title(what, kind):
        return plots.title(study, what, fig.get(kind), sub)

    plots.save(plots.profile(table, "deviatoric_fraction", r"deviatoric fraction $\sigma_D/\sigma_T$ [-]",
                             title("deviatoric fraction", "deviatoric_fraction")), smk.output.deviatoric)
    plots.save(plots.profile(table, "sigma_T", r"trace $\sigma_T$ [Pa]", title("trace of the stress", "sigma_T"),
                             log=True), smk.output.trace)
    plots.save(plots.velocity(table, title("velocity profile", "velocity")), smk.output.velocity)
    plots.save(plots.torque(table, title("torque balance", "torque")), smk.output.torque)
