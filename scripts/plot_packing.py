"""Snakemake entry point: first and last snapshot of a run -> packing.png coloured by particle stress,
with the run's verdict in the title where it is not converged."""

from pathlib import Path

from shearcell import plots, rundir
from shearcell.runs import Run
from shearcell.smk import logged
from shearcell.verdict import judge

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_packing"):
    run = Run(Path(smk.input.scene).parent, analysis=dict(smk.params.analysis))
    first = last = None
    for snap in run.snapshots():
        first = first or snap
        last = snap
    s = run.scene
    title = plots.title(f"{s.study}/{s.name}", "initial and final packing",
                        dict(smk.params.figures).get("packing"), smk.params.subtitle)
    # judged by the rule that writes summary.json's verdict (also one written before it)
    verdict = judge(rundir.read_json(Path(smk.input.summary))).verdict
    plots.save(plots.packing(first, last, s.inner_radius, s.outer_radius, s.cell_thickness, title, verdict=verdict),
               smk.output[0])
