"""Snakemake entry point: each run's Lätzel, kernel-CG and circle torque profiles with the ring torques."""

import math
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from shearcell import plots, rundir
from shearcell.runs import Run
from shearcell.smk import logged
from shearcell.verdict import judge

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_torque_cg"):
    runs = list(smk.params.runs)
    n_cols = min(3, len(runs))
    n_rows = math.ceil(len(runs) / n_cols)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(5 * n_cols, 3.8 * n_rows), squeeze=False,
                             layout="constrained")
    # what every panel shares goes above them once; each panel names its run
    fig.suptitle(plots.title(smk.wildcards.study, "torque through each radius", None, smk.params.subtitle),
                 fontsize=9)
    for ax, run, bins, cg, summary in zip(axes.ravel(), runs, smk.input.bins, smk.input.bins_cg, smk.input.summaries):
        record = rundir.read_json(Path(summary))
        # bins.csv checked as read; bins_cg.csv as it is, since one written before the engine's samples
        # lacks their columns and is drawn without them
        plots.torque_cg(Run(Path(bins).parent).bins, pd.read_csv(cg), record["torque_balance"],
                        f"{smk.params.labels.get(run, run)}: {judge(record).verdict}", ax=ax)
    for ax in axes.ravel()[len(runs):]:
        ax.set_visible(False)
    plots.save(axes, smk.output[0])
