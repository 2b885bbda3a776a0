"""Snakemake entry point: run the engine on a rendered deck.

The runner holds the run directory's lock for the whole run (a second
invocation on the same folder stops with one line naming the first), refuses a
deck, resume deck or data file that differs from the SHA-256 recorded in
scene.json at render time or a scene.json of another simulation than the
config asks for (another invocation re-rendered the run), and resumes only from
a restart its partial outputs reach.
"""

from pathlib import Path

from shearcell import accuracy, engines, layout, rundir
from shearcell.config import asked_scene
from shearcell.engines.cores import Share
from shearcell.engines.runner import recorded_inputs
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "simulate") as log:
    record = rundir.read_scene(Path(smk.input.scene))
    run_dir = Path(smk.input.deck).parent
    label = f"{record['study']}/{record['name']}"
    if rundir.remove_stale_shared(run_dir):  # left from a config that shared another run's simulation
        log.info("removed a stale %s: the run has its own simulation now", layout.SHARED)
    # with an accuracy target the run goes in segments, each ended by a decision (shearcell.accuracy)
    control = accuracy.Controller.for_run(record, run_dir, label, smk.log[0])
    mpi, tasks, n_atoms = smk.resources.get("mpi", ""), int(smk.resources.get("tasks", 1)), \
        record["packing"]["n_particles"]
    # with idle_cores: true, the cores other runs leave idle as MPI ranks (shearcell.engines.cores)
    share = Share.for_job(run_dir, n_atoms, enabled=smk.config.get("idle_cores", False), mpi=mpi, tasks=tasks)
    meta = engines.run(
        smk.params.engine, run_dir, Path(smk.input.deck).name, smk.log[0],
        n_steps=record["derived"]["n_steps"], n_atoms=n_atoms,
        label=label, mpi=mpi, tasks=tasks, share=share, meta_path=smk.output.meta,
        resume_deck=Path(smk.input.resume).name, sample_every=record["derived"]["sample_every"],
        rendered=recorded_inputs(smk.input.scene), control=control,
        # checked under the run's lock: another invocation may have re-rendered the run meanwhile
        scene_hash=asked_scene(smk.config, smk.wildcards.study, smk.wildcards.run).hash)
    log.info("%s %s: %.1f s wall, %.3g atom-steps/s", meta["engine"], meta["engine_version"],
             meta["wall_time_s"], meta["atom_steps_per_s"])
    if share is not None:
        log.info("ranks by segment (first step, ranks): %s", meta["ranks_by_segment"])
    if control is not None:
        log.info("stopped after %d segments (%.4g s): %s", len(control.decisions),
                 meta["n_steps"] * record["derived"]["timestep"], meta["accuracy"]["stopped_because"])
