"""Snakemake entry point: scene -> packing, deck, data file and scene.json."""

from shearcell.config import scene_from
from shearcell.decks import write_run_inputs
from shearcell.smk import logged

smk = snakemake  # noqa: F821 (provided by Snakemake)
with logged(smk.log[0], "render_deck") as log:
    scene = scene_from(smk.wildcards.study, smk.wildcards.run, dict(smk.params.scene))
    packing = write_run_inputs(scene, smk.output.deck, smk.output.data, smk.output.scene,
                               resume_path=smk.output.resume)
    log.info("%s/%s: %d particles, %s spacing %.4g m, solid fraction %.4f (target %.4f)",
             scene.study, scene.name, packing.n, scene.packing, packing.spacing,
             packing.solid_fraction, scene.solid_fraction)
    log.info("time step %.4g s = Hertz collision time %.4g s / n_res %g; %d steps",
             scene.timestep, scene.collision_time, scene.n_res, scene.n_steps)
