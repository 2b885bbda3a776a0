# Deck -> engine run: dumps, sampled tables and run metadata, and the engine log
# (log.lammps or log.liggghts: not a declared output, as its name is the engine's). A killed run resumes
# from its latest restart file when the rule runs again (shearcell.engines.resume).
# MPI: --set-resources simulate:mpi=mpiexec simulate:tasks=2


rule simulate:
    input:
        deck=rules.render_deck.output.deck,
        resume=rules.render_deck.output.resume,
        data=rules.render_deck.output.data,
        scene=rules.render_deck.output.scene,
    output:
        **{name: run_file(file) for name, file in layout.ENGINE_OUTPUTS.items()},
    params:
        engine=scene_engine,
    # the longest first (run_priority)
    priority: run_priority
    resources:
        mpi="",
        tasks=1,
        # minutes: the run's atom-steps at a pessimistic 1e6 atom-steps/s, twice, + 5
        runtime=runtime_minutes,
        mem_mb=memory_mb,
    log:
        run_log("simulate"),
    script:
        "../../scripts/simulate.py"


# A run identical to an earlier run of its study reuses that run's simulation:
# shared.json names it, and the analysis reads its dumps.
rule share_run:
    input:
        # meta, scene: run.json and scene.json of the run it shares
        unpack(source_files),
    output:
        run_file(layout.SHARED),
    params:
        hash=scene_hash,
        source=shared_source,
    log:
        run_log("share_run"),
    script:
        "../../scripts/share_run.py"


# The first run of a study identical to a run of an earlier study copies that
# run's simulation files into its own folder instead of simulating: the study
# folder then holds its own data. (Copies, not hard links: Snakemake resets
# the modification times of a job's outputs, which through a link would make
# the source and every other copy look newer than their analysis.) Its
# run.json says where the simulation ran.
ruleorder: copy_run > simulate


rule copy_run:
    input:
        unpack(copied_inputs),
    output:
        **{name: f"{RESULTS}/{{copied}}/{file}" for name, file in layout.ENGINE_OUTPUTS.items()},
    wildcard_constraints:
        copied=copied_pattern(),
    params:
        source=copied_source,
    log:
        f"{RESULTS}/{{copied}}/{layout.LOGS}/copy_run.log",
    script:
        "../../scripts/copy_run.py"
