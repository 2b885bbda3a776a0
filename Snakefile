# shearcell: stresses in a granular Couette shear cell with real DEM engines.
#
#   snakemake --cores 2                                  # the studies in config.yaml
#   snakemake --cores 2 --configfile studies/smoke.yaml  # another study file, used instead
#
# Data path: config -> scene -> deck -> engine run -> snapshots -> bins -> figures.

from snakemake.utils import min_version

min_version("8.0")

# A study file given with --configfile replaces config.yaml instead of being
# merged into it, so that its studies are the only ones run.
if not workflow.overwrite_configfiles:

    configfile: "config.yaml"


# The HTML report (snakemake --report report.html) opens on every study's verdict table.
report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/decks.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/figures.smk"


# Cheap rules run in the main Snakemake process, also with a cluster profile:
# a queue slot for each would cost more than the work. Rendering, the engine
# runs, the binning and the packing figure (it reads every snapshot, like the
# binning) stay cluster jobs.
localrules:
    invocation,
    share_run,
    copy_run,
    study_table,
    verdict_table,
    shear_rate_curves,
    rheology_table,
    tradeoff_table,
    plot_study,
    plot_timeseries,
    plot_stability,
    plot_curves,
    plot_rheology,
    plot_tradeoff,


rule all:
    input:
        all_targets(),
        INVOCATION_FLAG,
    default_target: True


# Runs on every invocation (common.smk removes its flag at start-up): so that even one with nothing
# else to do rewrites status.csv from the folder as it is and ends with the verdict table.
rule invocation:
    output:
        INVOCATION_FLAG,
    log:
        f"{RESULTS}/.shearcell-invocation.log",
    shell:
        "touch {output} 2> {log}"


# After every invocation, also a failed one (--keep-going), each study gets a
# status.csv saying which runs are ok, unstable, failed (with the engine's
# error line) or not run yet. A successful one then ends with exit status 1
# where another config's invocation wrote into its study folders meanwhile.
onsuccess:
    write_status()
    check_ownership()


onerror:
    write_status()
