"""Snakemake entry point: the study's bins.csv -> rheology.csv (every bin, flowing flag) and rheology.json (fits)."""

import pandas as pd

from shearcell import atomic
from shearcell.smk import logged
from shearcell.study import rheology

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "rheology_table") as log:
    table = rheology.rheology_table(pd.read_csv(smk.input[0]))
    fits = rheology.rheology_fits(table, smk.params.diameter)
    table = rheology.with_predictions(table, fits)
    atomic.write_csv(smk.output.table, table)
    atomic.write_json(smk.output.fits, fits)
    log.info("%d bins, %d flowing; mu(I) %s; Phi(I) %s; nonlocal A %s", len(table), fits["flowing_bins"],
             *("fitted" if fits[k] else "not fitted" for k in ("mu_of_I", "phi_of_I", "nonlocal")))
