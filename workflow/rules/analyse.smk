# Snapshots -> radial bins and time series per run; one long table per study.


rule bin_run:
    input:
        # dumps from the run's own simulation, or from the run it shares
        unpack(simulation_files),
        scene=run_file(layout.SCENE),
    output:
        bins=run_file(layout.BINS),
        # the kernel coarse-graining beside the Lätzel bins (shearcell.analysis.cg)
        bins_cg=run_file(layout.BINS_CG),
        # the bins from the snapshots alone, the cross-check of bins.csv where the engine
        # averages profiles (shearcell.analysis.profiles)
        bins_snapshots=run_file(layout.BINS_SNAPSHOTS),
        timeseries=run_file(layout.TIMESERIES),
        summary=run_file(layout.SUMMARY),
    params:
        analysis=analysis_params,
    log:
        run_log("bin_run"),
    script:
        "../../scripts/bin_run.py"


rule study_table:
    input:
        # every run's bins.csv, summary.json, scene.json, and run.json where it was simulated
        unpack(study_table_inputs),
    output:
        bins=study_file(layout.STUDY_BINS),
        summary=study_file(layout.STUDY_SUMMARY),
    params:
        run_dirs=run_dirs,
        # setting -> its replicas: summary.csv's ensemble columns
        groups=replica_groups,
        # run -> the scene hash the config asks for: no table of another invocation's runs
        hashes=study_hashes,
    log:
        study_log("study_table"),
    script:
        "../../scripts/study_table.py"


rule verdict_table:
    input:
        # the study table's inputs are what the verdicts read: each run's summary.json and records
        unpack(study_table_inputs),
        summary=rules.study_table.output.summary,
    output:
        table=study_file(layout.VERDICTS_CSV),
        page=report(
            study_file(layout.VERDICTS_HTML),
            caption="../report/verdicts.rst",
            category="{study}",
            subcategory="0 verdicts",
        ),
    params:
        run_dirs=run_dirs,
    log:
        study_log("verdict_table"),
    script:
        "../../scripts/verdict_table.py"


rule shear_rate_curves:
    input:
        rules.study_table.output.summary,
    output:
        curves=study_file(layout.CURVES),
        fits=study_file(layout.FITS),
    params:
        diameter=study_diameter,
        density=study_density,
        gravity=study_gravity,
    log:
        study_log("shear_rate_curves"),
    script:
        "../../scripts/shear_rate_curves.py"


rule rheology_table:
    input:
        bins=rules.study_table.output.bins,
        # each run's summary.json, for its verdict: the fits leave unconverged runs out
        summaries=lambda wc: study_run_files(wc, layout.SUMMARY),
    output:
        table=study_file(layout.RHEOLOGY_CSV),
        fits=study_file(layout.RHEOLOGY_JSON),
    params:
        diameter=study_mean_diameter,
    log:
        study_log("rheology_table"),
    script:
        "../../scripts/rheology_table.py"


rule tradeoff_table:
    input:
        # what study_table reads, plus every run's timeseries.csv
        unpack(tradeoff_inputs),
        summary=rules.study_table.output.summary,
    output:
        table=study_file(layout.TRADEOFF),
        profiles=study_file(layout.TRADEOFF_PROFILES),
    params:
        run_dirs=run_dirs,
        reference=tradeoff_reference,
        overrides=study_overrides,
        groups=replica_groups,
    log:
        study_log("tradeoff_table"),
    script:
        "../../scripts/tradeoff_table.py"
