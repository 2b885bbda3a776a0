# Tables -> figures.


rule plot_study:
    input:
        f"{RESULTS}/{{study}}/bins.csv",
    output:
        deviatoric=report(
            f"{RESULTS}/{{study}}/deviatoric_fraction.png",
            caption="../report/deviatoric_fraction.rst",
            category="{study}",
        ),
        trace=report(
            f"{RESULTS}/{{study}}/sigma_T.png",
            caption="../report/sigma_T.rst",
            category="{study}",
        ),
        velocity=report(
            f"{RESULTS}/{{study}}/velocity.png",
            caption="../report/velocity.rst",
            category="{study}",
        ),
        torque=report(
            f"{RESULTS}/{{study}}/torque.png",
            caption="../report/torque.rst",
            category="{study}",
        ),
    params:
        subtitle=lambda wildcards: sc_config.describe(STUDIES[wildcards.study]),
        figures=thesis_figures,
        groups=lambda wildcards: sc_config.replica_groups(config, wildcards.study),
    log:
        f"{RESULTS}/{{study}}/logs/plot_study.log",
    script:
        "../../scripts/plot_study.py"


rule plot_timeseries:
    input:
        timeseries=f"{RESULTS}/{{study}}/{{run}}/timeseries.csv",
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
        summary=f"{RESULTS}/{{study}}/{{run}}/summary.json",
    output:
        report(
            f"{RESULTS}/{{study}}/{{run}}/timeseries.png",
            caption="../report/timeseries.rst",
            category="{study}",
        ),
    params:
        figures=thesis_figures,
        subtitle=lambda wildcards: sc_config.describe([scene_of(wildcards)]),
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/plot_timeseries.log",
    script:
        "../../scripts/plot_timeseries.py"


rule plot_stability:
    input:
        f"{RESULTS}/{{study}}/summary.csv",
    output:
        report(
            f"{RESULTS}/{{study}}/stability.png",
            caption="../report/stability.rst",
            category="{study}",
        ),
    params:
        overrides=lambda wildcards: sc_config.overrides(config, wildcards.study),
        run_parameters=lambda wildcards: {s.name: s.parameters() for s in STUDIES[wildcards.study]},
    log:
        f"{RESULTS}/{{study}}/logs/plot_stability.log",
    script:
        "../../scripts/plot_stability.py"


rule plot_curves:
    input:
        curves=f"{RESULTS}/{{study}}/curves.csv",
        fits=f"{RESULTS}/{{study}}/fits.json",
    output:
        shear_rate=report(
            f"{RESULTS}/{{study}}/shear_rate.png",
            caption="../report/shear_rate.rst",
            category="{study}",
        ),
        mu=report(
            f"{RESULTS}/{{study}}/mu_I.png",
            caption="../report/mu_I.rst",
            category="{study}",
        ),
    params:
        subtitle=lambda wildcards: sc_config.describe(STUDIES[wildcards.study]),
        figures=thesis_figures,
    log:
        f"{RESULTS}/{{study}}/logs/plot_curves.log",
    script:
        "../../scripts/plot_curves.py"


rule plot_packing:
    input:
        unpack(simulation_files),
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
    output:
        report(
            f"{RESULTS}/{{study}}/{{run}}/packing.png",
            caption="../report/packing.rst",
            category="{study}",
        ),
    params:
        analysis=analysis_params,
        figures=thesis_figures,
        subtitle=lambda wildcards: sc_config.describe([scene_of(wildcards)]),
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/plot_packing.log",
    script:
        "../../scripts/plot_packing.py"


rule plot_tradeoff:
    input:
        table=f"{RESULTS}/{{study}}/tradeoff.csv",
        profiles=f"{RESULTS}/{{study}}/tradeoff_profiles.csv",
    output:
        pareto=report(
            f"{RESULTS}/{{study}}/pareto.png",
            caption="../report/pareto.rst",
            category="{study}",
        ),
        profiles=report(
            f"{RESULTS}/{{study}}/tradeoff_profiles.png",
            caption="../report/tradeoff_profiles.rst",
            category="{study}",
        ),
    params:
        subtitle=lambda wildcards: sc_config.describe(STUDIES[wildcards.study]),
        reference=tradeoff_reference,
    log:
        f"{RESULTS}/{{study}}/logs/plot_tradeoff.log",
    script:
        "../../scripts/plot_tradeoff.py"
