# Deck -> engine run: dumps, engine log and run metadata. A killed run resumes
# from its latest restart file when the rule runs again (shearcell.resume).
# MPI: --set-resources simulate:mpi=mpiexec simulate:tasks=2


rule simulate:
    input:
        deck=f"{RESULTS}/{{study}}/{{run}}/deck.lmp",
        resume=f"{RESULTS}/{{study}}/{{run}}/resume.lmp",
        data=f"{RESULTS}/{{study}}/{{run}}/atoms.data",
        scene=f"{RESULTS}/{{study}}/{{run}}/scene.json",
    output:
        atoms=f"{RESULTS}/{{study}}/{{run}}/atoms.dump",
        contacts=f"{RESULTS}/{{study}}/{{run}}/contacts.dump",
        engine_log=f"{RESULTS}/{{study}}/{{run}}/log.lammps",
        meta=f"{RESULTS}/{{study}}/{{run}}/run.json",
    params:
        engine=lambda wildcards: scene_of(wildcards).engine,
    resources:
        mpi="",
        tasks=1,
        # minutes: the run's atom-steps at a pessimistic 1e6 atom-steps/s, twice, + 5
        runtime=lambda wildcards: estimated_minutes(scene_of(wildcards)),
        mem_mb=lambda wildcards: 500 + scene_of(wildcards).n_steps // 10**6,
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/simulate.log",
    script:
        "../../scripts/simulate.py"


# A run identical to an earlier one in another study reuses that run's
# simulation: shared.json names it, and the analysis reads its dumps.
rule share_run:
    input:
        meta=lambda wildcards: f"{simulation_dir(wildcards)}/run.json",
        scene=lambda wildcards: f"{simulation_dir(wildcards)}/scene.json",
    output:
        f"{RESULTS}/{{study}}/{{run}}/shared.json",
    params:
        hash=lambda wildcards: scene_of(wildcards).hash,
        source=lambda wildcards: "/".join(CANONICAL[(wildcards.study, wildcards.run)]),
    log:
        f"{RESULTS}/{{study}}/{{run}}/logs/share_run.log",
    script:
        "../../scripts/share_run.py"
