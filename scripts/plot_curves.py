"""Snakemake entry point: curve table and fits -> shear-rate and mu(I) figures."""

import json
from pathlib import Path

import pandas as pd

from shearcell import plots
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_curves"):
    table = pd.read_csv(smk.input.curves)
    fits = json.loads(Path(smk.input.fits).read_text(encoding="utf-8"))
    study, sub, fig = smk.wildcards.study, smk.params.subtitle, dict(smk.params.figures)
    plots.save(plots.shear_rate(table, fits, plots.title(study, "shear stress vs shear rate", fig.get("shear_rate"),
                                                         sub)), smk.output.shear_rate)
    plots.save(plots.mu_of_i(table, fits, plots.title(study, "effective friction", fig.get("mu_I"), sub)),
               smk.output.mu)
