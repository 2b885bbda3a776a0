"""Snakemake entry point: study bin table -> profile figures."""

from pathlib import Path

import pandas as pd

from shearcell import plots, rundir
from shearcell.study.ensemble import ensemble_bins
from shearcell.smk import logged
from shearcell.verdict import judge

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "plot_study"):
    table = pd.read_csv(smk.input.bins)
    summaries = {Path(p).parent.name: rundir.read_json(Path(p)) for p in smk.input.summaries}
    # each run judged by the rule that writes summary.json's verdict (also one written before it), and the
    # parameter values for the legends
    verdicts = {run: judge(s).verdict for run, s in summaries.items()}
    converged = {run: v == "converged" for run, v in verdicts.items()}
    labels = run_labels = dict(smk.params.labels)
    study, sub, fig = smk.wildcards.study, smk.params.subtitle, dict(smk.params.figures)
    groups = dict(smk.params.groups)
    n = max(len(v) for v in groups.values())
    # torque.png: each run's own balance (with replicas, each setting's first seed)
    own = table[table["run"].isin(list(groups))]
    if n > 1:  # one line per setting: its replicas' mean, the seed scatter as the error bars
        unstable = [run for run, v in verdicts.items() if v == "unstable"]
        table = ensemble_bins(table, groups, skip=unstable)
        # a setting is converged when every replica is
        converged = {setting: all(converged.get(r, False) for r in runs) for setting, runs in groups.items()}
        # the seeds each mean is over (an unstable replica is left out of it)
        used = table.groupby("run")["n_replicas"].max().to_dict()
        labels = {setting: f"{labels.get(setting, setting)} ({used.get(setting, 0)} seeds)" for setting in groups}
        sub = f"{sub}; profiles: mean of {n} seeds, error bars their scatter s/√{n}; torque: first seed"

    def title(what, kind):
        return plots.title(study, what, fig.get(kind), sub)

    style = {"labels": labels, "converged": converged}
    plots.save(plots.profile(table, "deviatoric_fraction", r"deviatoric fraction $\sigma_D/\sigma_T$ [-]",
                             title("deviatoric fraction", "deviatoric_fraction"), **style), smk.output.deviatoric)
    plots.save(plots.profile(table, "sigma_T", r"trace $\sigma_T$ [Pa]", title("trace of the stress", "sigma_T"),
                             log=True, **style), smk.output.trace)
    plots.save(plots.velocity(table, title("velocity profile", "velocity"), **style), smk.output.velocity)
    plots.save(plots.torque(own, {run: s["torque_balance"] for run, s in summaries.items()},
                            title("torque balance", "torque"), labels=run_labels, verdicts=verdicts), smk.output.torque)
