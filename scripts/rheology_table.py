"""Snakemake entry point: the study's bins.csv -> rheology.csv (every bin, flowing flag) and rheology.json (fits
over the converged runs' bins, judged from each run's summary.json)."""

from pathlib import Path

import pandas as pd

from shearcell import atomic, rundir
from shearcell.smk import logged
from shearcell.study import rheology
from shearcell.verdict import judge

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "rheology_table") as log:
    table = rheology.rheology_table(pd.read_csv(smk.input.bins))
    # each run judged by the rule that writes summary.json's verdict (also one written before it)
    converged = {Path(p).parent.name: judge(rundir.read_json(Path(p))).converged
                 for p in smk.input.summaries}
    fits = rheology.rheology_fits(table, smk.params.diameter, converged)
    table = rheology.with_predictions(table, fits)
    atomic.write_csv(smk.output.table, table)
    atomic.write_json(smk.output.fits, fits)
    log.info("%d bins, %d flowing fitted; mu(I) %s; Phi(I) %s; nonlocal A %s", len(table), fits["flowing_bins"],
             *("fitted" if fits[k] else "not fitted" for k in ("mu_of_I", "phi_of_I", "nonlocal")))
    if fits["unconverged"]:
        log.info("not converged: %s (%s)", ", ".join(fits["unconverged"]),
                 "fitted all the same: no converged run flows" if fits["includes_unconverged"] else "left out")
