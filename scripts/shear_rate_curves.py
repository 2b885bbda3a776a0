"""Snakemake entry point: study summary -> shear-rate curve table and fits."""

import pandas as pd

from shearcell import atomic
from shearcell.study import curves
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "shear_rate_curves") as log:
    table = curves.curve_table(pd.read_csv(smk.input[0]), smk.params.diameter, smk.params.density,
                               smk.params.gravity)
    result = curves.fits(table)
    atomic.write_csv(smk.output.curves, table)
    atomic.write_json(smk.output.fits, result)
    log.info("%d runs; slopes %s", len(table), [(f["solid_fraction"], f["shear_rate"], round(f["n"], 3))
                                                for f in result["slopes"]])
