"""Snakemake entry point: study bin table -> profile figures."""

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_study"):
    table = pd.read_csv(smk.input[0])
    study = smk.wildcards.study
    plots.profile(table, "deviatoric_fraction", r"deviatoric fraction $\sigma_D/\sigma_T$ [-]",
                  f"{study}: deviatoric fraction", smk.output.deviatoric)
    plots.profile(table, "sigma_T", r"trace $\sigma_T$ [Pa]", f"{study}: trace of the stress",
                  smk.output.trace, log=True)
    plots.velocity(table, f"{study}: velocity profile", smk.output.velocity)
    plots.torque(table, f"{study}: torque balance", smk.output.torque)
