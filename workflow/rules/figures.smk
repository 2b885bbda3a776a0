# Tables -> figures.


rule plot_study:
    input:
        bins=rules.study_table.output.bins,
        # each run's verdict and ring torques
        summaries=lambda wc: study_run_files(wc, layout.SUMMARY),
    output:
        deviatoric=report(
            study_file(layout.DEVIATORIC_PNG),
            caption="../report/deviatoric_fraction.rst",
            category="{study}",
        ),
        trace=report(
            study_file(layout.SIGMA_T_PNG),
            caption="../report/sigma_T.rst",
            category="{study}",
        ),
        velocity=report(
            study_file(layout.VELOCITY_PNG),
            caption="../report/velocity.rst",
            category="{study}",
        ),
        torque=report(
            study_file(layout.TORQUE_PNG),
            caption="../report/torque.rst",
            category="{study}",
        ),
    params:
        subtitle=study_subtitle,
        figures=thesis_figures,
        groups=replica_groups,
        labels=study_labels,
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
            study_file(layout.STABILITY_PNG),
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
            study_file(layout.SHEAR_RATE_PNG),
            caption="../report/shear_rate.rst",
            category="{study}",
        ),
        mu=report(
            study_file(layout.MU_I_PNG),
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


rule plot_rheology:
    input:
        table=rules.rheology_table.output.table,
        fits=rules.rheology_table.output.fits,
        # each run's summary.json, for its verdict
        summaries=lambda wc: study_run_files(wc, layout.SUMMARY),
    output:
        report(
            study_file(layout.RHEOLOGY_PNG),
            caption="../report/rheology.rst",
            category="{study}",
        ),
    params:
        subtitle=study_subtitle,
        labels=study_labels,
    log:
        study_log("plot_rheology"),
    script:
        "../../scripts/plot_rheology.py"


rule plot_packing:
    input:
        # dumps from the run's own simulation, or from the run it shares
        unpack(simulation_files),
        scene=rules.render_deck.output.scene,
        # the run's verdict for the title: waits for the binning, which reruns when the dumps or the
        # analysis change, as this figure does already (no cycle: the binning reads no figure)
        summary=rules.bin_run.output.summary,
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
            study_file(layout.PARETO_PNG),
            caption="../report/pareto.rst",
            category="{study}",
        ),
        profiles=report(
            study_file(layout.TRADEOFF_PROFILES_PNG),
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


rule plot_torque_cg:
    input:
        # every run's Lätzel and kernel-CG tables and its ring torques
        bins=study_bins,
        bins_cg=lambda wc: study_run_files(wc, layout.BINS_CG),
        summaries=lambda wc: study_run_files(wc, layout.SUMMARY),
    output:
        report(
            study_file(layout.TORQUE_CG_PNG),
            caption="../report/torque_cg.rst",
            category="{study}",
        ),
    params:
        runs=lambda wc: [s.name for s in study_scenes(wc)],
        subtitle=study_subtitle,
        labels=study_labels,
    log:
        study_log("plot_torque_cg"),
    # cheap: runs in the main Snakemake process, also with a cluster profile
    localrule: True
    script:
        "../../scripts/plot_torque_cg.py"
