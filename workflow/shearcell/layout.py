"""The file names of a results folder, defined once.

The workflow rules, the engine runner, the resume logic and :func:`shearcell.load_run`
all name files through these constants::

    <results>/<study>/            STUDY_FILES (bins.csv, summary.csv, status.csv, figures)
    <results>/<study>/<run>/      RUN_FILES (scene.json, deck.lmp, ..., summary.json)
    <results>/<study>/<run>/logs/<rule>.log
"""

from __future__ import annotations

from pathlib import Path

# ---- a run directory ---------------------------------------------------------
#: Simulation parameters, derived values, parameter hash and achieved packing.
SCENE = "scene.json"
#: The rendered deck and the deck that resumes it from a restart file.
DECK = "deck.lmp"
RESUME_DECK = "resume.lmp"
#: The initial packing (engine data file).
DATA = "atoms.data"
#: Per-atom snapshots and pair contacts per snapshot.
ATOMS_DUMP = "atoms.dump"
CONTACTS_DUMP = "contacts.dump"
#: The engine's log, named for the engine that wrote it (an adapter's ``log_name``). Not a
#: declared output of the simulate rule: a rule's outputs cannot depend on the run's engine.
ENGINE_LOGS = {"lammps": "log.lammps", "liggghts": "log.liggghts"}
#: Engine version, command, wall time, atom-steps/s, git commit.
META = "run.json"
#: Ring torques, one row per snapshot interval (fix ave/time).
TORQUE = "ring_torque.dat"
#: Contact torque moments in fine radial chunks, one block per snapshot interval (fix ave/chunk),
#: sampled on the same steps as TORQUE; the circle torque's contact part (analysis.circle).
CIRCLE = "circle_torque.dat"
#: Time-averaged radial profiles in the same chunks, one block per snapshot interval (fix ave/chunk),
#: sampled on the same steps as TORQUE: polar force moments, areas, velocity moments (analysis.profiles).
PROFILES = "profiles.dat"
#: The same profiles per particle, where the engine has no chunks (LIGGGHTS 3.8.0): one dump frame
#: per snapshot interval of each particle's means over its samples (fix ave/atom), and its mean
#: distance from the axis, by which shearcell puts it into PROFILES's chunks as it reads the run.
#: Not a declared output of the simulate rule (only one engine's deck writes it); copied with a run.
PROFILE_ATOMS = "profile_atoms.dump"
#: The bin table from the snapshots alone, beside bins.csv (which takes PROFILES where the run has them).
BINS_SNAPSHOTS = "bins_snapshots.csv"
#: The analysis outputs of a run.
BINS = "bins.csv"
#: The kernel coarse-graining's table beside bins.csv (analysis.cg).
BINS_CG = "bins_cg.csv"
TIMESERIES = "timeseries.csv"
SUMMARY = "summary.json"
#: Only in a run that reuses an identical run's simulation: ``{"source": "<study>/<run>"}``.
SHARED = "shared.json"
#: One log per rule, ``logs/<rule>.log``.
LOGS = "logs"
#: Per-run figures.
TIMESERIES_PNG = "timeseries.png"
PACKING_PNG = "packing.png"

#: Every file name a run directory can hold (besides ``logs/`` and the resume parts).
RUN_FILES = (SCENE, DECK, RESUME_DECK, DATA, ATOMS_DUMP, CONTACTS_DUMP, *ENGINE_LOGS.values(), META, TORQUE,
             CIRCLE, PROFILES, PROFILE_ATOMS, BINS, BINS_SNAPSHOTS, BINS_CG, TIMESERIES, SUMMARY, SHARED,
             TIMESERIES_PNG, PACKING_PNG)
#: The engine's outputs: what an unstable run leaves as empty placeholders.
DUMPS = (ATOMS_DUMP, CONTACTS_DUMP)
#: What an engine run writes into its run directory, by the simulate rule's output names
#: (and its log, one of ENGINE_LOGS).
ENGINE_OUTPUTS = {"atoms": ATOMS_DUMP, "contacts": CONTACTS_DUMP, "meta": META,
                  "torques": TORQUE, "circle": CIRCLE, "profiles": PROFILES}

# ---- a study folder ------------------------------------------------------------
STUDY_BINS = "bins.csv"
STUDY_SUMMARY = "summary.csv"
STATUS = "status.csv"
#: Every run's verdict and headline numbers (shearcell.study.verdicts), and the same as a page.
VERDICTS_CSV = "verdicts.csv"
VERDICTS_HTML = "verdicts.html"
#: With ``shear_rate_curve``: stress against shear rate, and the fits.
CURVES = "curves.csv"
FITS = "fits.json"
#: With ``rheology``: every bin's local rheology, the local laws fitted, their figure.
RHEOLOGY_CSV = "rheology.csv"
RHEOLOGY_JSON = "rheology.json"
RHEOLOGY_PNG = "rheology.png"
#: With ``tradeoff_reference``: cost and errors against the reference, and the profiles.
TRADEOFF = "tradeoff.csv"
TRADEOFF_PROFILES = "tradeoff_profiles.csv"
#: The study's figures.
DEVIATORIC_PNG = "deviatoric_fraction.png"
SIGMA_T_PNG = "sigma_T.png"
VELOCITY_PNG = "velocity.png"
TORQUE_PNG = "torque.png"
SHEAR_RATE_PNG = "shear_rate.png"
MU_I_PNG = "mu_I.png"
PARETO_PNG = "pareto.png"
TRADEOFF_PROFILES_PNG = "tradeoff_profiles.png"
STABILITY_PNG = "stability.png"
#: The Lätzel, kernel-CG and circle torque profiles with the ring torques, one panel per run.
TORQUE_CG_PNG = "torque_cg.png"
#: Names a run may not take: they would collide with the study's own files and folders.
STUDY_FILES = (STUDY_BINS, STUDY_SUMMARY, STATUS, VERDICTS_CSV, VERDICTS_HTML, LOGS, CURVES, FITS, TRADEOFF,
               TRADEOFF_PROFILES, DEVIATORIC_PNG, SIGMA_T_PNG, VELOCITY_PNG, TORQUE_PNG, SHEAR_RATE_PNG, MU_I_PNG, PARETO_PNG,
               TRADEOFF_PROFILES_PNG, STABILITY_PNG, TORQUE_CG_PNG, RHEOLOGY_CSV, RHEOLOGY_JSON, RHEOLOGY_PNG)


def log_file(run_dir: str | Path, rule: str) -> Path:
    """The log of one rule in a run or study folder."""
    return Path(run_dir) / LOGS / f"{rule}.log"
