# Snapshots -> radial bins and time series per run; one long table per study.


rule bin_run:
    input:
        # dumps from the run's own simulation, or from the run it shares
        unpack(simulation_files),
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
    output:
        bins=f"{RESULTS}/{{study}}/{{run}}/bins.csv",
        timeseries=f"{RESULTS}/{{study}}/{{run}}/timeseries.csv",
        summary=f"{RESULTS}/{{study}}/{{run}}/summary.json",
    params:
        analysis=analysis_params,
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/bin_run.log",
    script:
        "../../scripts/bin_run.py"


rule study_table:
    input:
        study_bins,
    output:
        bins=f"{RESULTS}/{{study}}/bins.csv",
        summary=f"{RESULTS}/{{study}}/summary.csv",
    params:
        run_dirs=run_dirs,
    log:
        f"{RESULTS}/{{study}}/logs/study_table.log",
    script:
        "../../scripts/study_table.py"


rule shear_rate_curves:
    input:
        f"{RESULTS}/{{study}}/summary.csv",
    output:
        curves=f"{RESULTS}/{{study}}/curves.csv",
        fits=f"{RESULTS}/{{study}}/fits.json",
    params:
        diameter=lambda wildcards: STUDIES[wildcards.study][0].diameter,
        density=lambda wildcards: STUDIES[wildcards.study][0].density,
        gravity=lambda wildcards: STUDIES[wildcards.study][0].gravity,
    log:
        f"{RESULTS}/{{study}}/logs/shear_rate_curves.log",
    script:
        "../../scripts/shear_rate_curves.py"


rule tradeoff_table:
    input:
        study_bins,
        summary=f"{RESULTS}/{{study}}/summary.csv",
    output:
        table=f"{RESULTS}/{{study}}/tradeoff.csv",
        profiles=f"{RESULTS}/{{study}}/tradeoff_profiles.csv",
    params:
        run_dirs=run_dirs,
        reference=tradeoff_reference,
        overrides=lambda wildcards: sc_config.overrides(config, wildcards.study),
        groups=lambda wildcards: sc_config.replica_groups(config, wildcards.study),
    log:
        f"{RESULTS}/{{study}}/logs/tradeoff_table.log",
    script:
        "../../scripts/tradeoff_table.py"
