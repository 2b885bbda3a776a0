# Tables -> figures.


rule plot_study:
    input:
        rules.study_table.output.bins,
    output:
        deviatoric=report(
            study_file("deviatoric_fraction.png"),
            caption="../report/deviatoric_fraction.rst",
            category="{study}",
        ),
        trace=report(
            study_file("sigma_T.png"),
            caption="../report/sigma_T.rst",
            category="{study}",
        ),
        velocity=report(
            study_file("velocity.png"),
            caption="../report/velocity.rst",
            category="{study}",
        ),
        torque=report(
            study_file("torque.png"),
            caption="../report/torque.rst",
            category="{study}",
        ),
    params:
        subtitle=study_subtitle,
        figures=thesis_figures,
        groups=replica_groups,
    log:
        study_log("plot_study"),
    script:
        "../../scripts/plot_study.py"


rule plot_timeseries:
    input:
        timeseries=rules.bin_run.output.timeseries,
        scene=rules.render_deck.output.scene,
        summary=rules.bin_run.output.summary,
    output:
        report(
            run_file(layout.TIMESERIES_PNG),
            caption="../report/timeseries.rst",
            category="{study}",
        ),
    params:
        figures=thesis_figures,
        subtitle=run_subtitle,
    log:
        run_log("plot_timeseries"),
    script:
        "../../scripts/plot_timeseries.py"


rule plot_stability:
    input:
        rules.study_table.output.summary,
    output:
        report(
            study_file("stability.png"),
            caption="../report/stability.rst",
            category="{study}",
        ),
    params:
        overrides=study_overrides,
        run_parameters=run_parameters,
    log:
        study_log("plot_stability"),
    script:
        "../../scripts/plot_stability.py"


rule plot_curves:
    input:
        curves=rules.shear_rate_curves.output.curves,
        fits=rules.shear_rate_curves.output.fits,
    output:
        shear_rate=report(
            study_file("shear_rate.png"),
            caption="../report/shear_rate.rst",
            category="{study}",
        ),
        mu=report(
            study_file("mu_I.png"),
            caption="../report/mu_I.rst",
            category="{study}",
        ),
    params:
        subtitle=study_subtitle,
        figures=thesis_figures,
    log:
        study_log("plot_curves"),
    script:
        "../../scripts/plot_curves.py"


rule plot_packing:
    input:
        # dumps from the run's own simulation, or from the run it shares
        unpack(simulation_files),
        scene=rules.render_deck.output.scene,
    output:
        report(
            run_file(layout.PACKING_PNG),
            caption="../report/packing.rst",
            category="{study}",
        ),
    params:
        analysis=analysis_params,
        figures=thesis_figures,
        subtitle=run_subtitle,
    log:
        run_log("plot_packing"),
    script:
        "../../scripts/plot_packing.py"


rule plot_tradeoff:
    input:
        table=rules.tradeoff_table.output.table,
        profiles=rules.tradeoff_table.output.profiles,
    output:
        pareto=report(
            study_file("pareto.png"),
            caption="../report/pareto.rst",
            category="{study}",
        ),
        profiles=report(
            study_file("tradeoff_profiles.png"),
            caption="../report/tradeoff_profiles.rst",
            category="{study}",
        ),
    params:
        subtitle=study_subtitle,
        reference=tradeoff_reference,
    log:
        study_log("plot_tradeoff"),
    script:
        "../../scripts/plot_tradeoff.py"
