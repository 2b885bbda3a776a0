# Deck -> engine run: dumps, engine log and run metadata. A killed run resumes
# from its latest restart file when the rule runs again (shearcell.resume).
# MPI: --set-resources simulate:mpi=mpiexec simulate:tasks=2


rule simulate:
    input:
        deck=rules.render_deck.output.deck,
        resume=rules.render_deck.output.resume,
        data=rules.render_deck.output.data,
        scene=rules.render_deck.output.scene,
    output:
        atoms=run_file(layout.ATOMS_DUMP),
        contacts=run_file(layout.CONTACTS_DUMP),
        engine_log=run_file(layout.ENGINE_LOG),
        meta=run_file(layout.META),
        torques=run_file(layout.TORQUE),
        circle=run_file(layout.CIRCLE),
        profiles=run_file(layout.PROFILES),
    params:
        engine=scene_engine,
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


# A run identical to an earlier one in another study reuses that run's
# simulation: shared.json names it, and the analysis reads its dumps.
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
