"""Snakemake entry point: one run -> bins.csv, bins_snapshots.csv, bins_cg.csv, timeseries.csv, summary.json."""

from pathlib import Path

from shearcell import atomic, layout, rundir
from shearcell.config import asked_scene
from shearcell.engines.runner import check_scene_hash
from shearcell.runs import Run
from shearcell.smk import logged
from shearcell.analysis import RunAnalysis

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "bin_run") as log:
    run_dir = Path(smk.input.scene).parent
    # left from a config that shared this run
    if not hasattr(smk.input, "shared") and rundir.remove_stale_shared(run_dir):
        log.info("removed a stale %s: the run has its own simulation now", layout.SHARED)
    run = Run(run_dir, analysis=dict(smk.params.analysis))
    # re-rendered by another invocation since this one simulated it: the simulate step's own check
    check_scene_hash(run_dir / layout.SCENE, asked_scene(smk.config, smk.wildcards.study, smk.wildcards.run).hash)
    analysis = RunAnalysis(run).run()
    summary = analysis.summary.to_json()
    atomic.write_csv(smk.output.timeseries, analysis.timeseries)
    atomic.write_csv(smk.output.bins_cg, analysis.bins_cg)
    atomic.write_csv(smk.output.bins_snapshots, analysis.bins_snapshots)
    atomic.write_csv(smk.output.bins, analysis.bins)
    rundir.write_summary(smk.output.summary, summary)
    tb = summary["torque_balance"]
    # None where nothing was averaged (an unstable run)
    cut, start = (("-" if summary[k] is None else f"{summary[k]:.3g} s") for k in ("cut", "steady_state_start"))
    log.info("%s: %d snapshots, averaged from %s (%s; MSER-5 steady from %s), %d averaged, %d spikes; "
             "torque balance %s %s", summary["status"], summary["n_snapshots"], cut, summary["cut_method"], start,
             summary["n_steady"], len(summary["spikes"]), tb["balance"], "; ".join(tb["reasons"]))
