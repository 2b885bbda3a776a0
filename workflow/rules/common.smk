# Config loading, validation and study expansion; helpers shared by the rules.

import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

# the package lives in workflow/; importable even without `pip install -e .`
sys.path.insert(0, str(Path(workflow.basedir) / "workflow"))

from shearcell import config as sc_config  # noqa: E402

from shearcell import engines  # noqa: E402

try:
    # one line naming the key and the allowed values, before anything runs
    sc_config.check(config)
    validate(config, "../schemas/config.schema.yaml", set_default=True)
    STUDIES = sc_config.expand(config)
except sc_config.ConfigError as err:
    raise WorkflowError(f"invalid config: {err}") from None
try:
    # a missing engine is a start-up error with the install command, not a failed job
    for engine in sorted({s.engine for scenes in STUDIES.values() for s in scenes}):
        engines.executable(engine)
except engines.EngineError as err:
    raise WorkflowError(str(err)) from None

RESULTS = config["results"]
SCENES = {(s.study, s.name): s for scenes in STUDIES.values() for s in scenes}
# A run whose engine and simulation parameters equal an earlier run's (the
# thesis standard case appears in several studies) is simulated once: the
# later one names the first in its shared.json (rule share_run), is binned from
# that run's dumps with its own analysis parameters, and keeps its own deck.
CANONICAL = sc_config.canonical_runs(STUDIES)
SHARED = {k: v for k, v in CANONICAL.items() if k != v}

wildcard_constraints:
    study=r"[A-Za-z][A-Za-z0-9_-]*",
    run=r"[A-Za-z0-9][A-Za-z0-9._-]*",


def scene_of(wildcards):
    """The Scene of a (study, run) pair."""
    return SCENES[(wildcards.study, wildcards.run)]


def estimated_minutes(scene):
    """Wall-time request of a run [min]: its atom-steps at 1e6 atom-steps/s, doubled, plus 5."""
    atom_steps = scene.expected_particles * scene.n_steps
    return int(2 * atom_steps / 1e6 / 60) + 5


def simulation_dir(wildcards):
    """The run directory that holds a run's simulation: its own, or the one it shares."""
    study, run = CANONICAL[(wildcards.study, wildcards.run)]
    return f"{RESULTS}/{study}/{run}"


def simulation_files(wildcards):
    """The dumps and metadata a run is binned from (plus shared.json for a shared run)."""
    d = simulation_dir(wildcards)
    files = {"atoms": f"{d}/atoms.dump", "contacts": f"{d}/contacts.dump", "meta": f"{d}/run.json"}
    if (wildcards.study, wildcards.run) in SHARED:
        files["shared"] = f"{RESULTS}/{wildcards.study}/{wildcards.run}/shared.json"
    return files


def simulation_params(wildcards):
    """The parameters of the engine run: a change reruns the run and everything after it."""
    return scene_of(wildcards).simulation_parameters()


def analysis_params(wildcards):
    """The parameters of the analysis (bins, weights, cut): a change only re-bins."""
    return scene_of(wildcards).analysis_parameters()


def thesis_figures(wildcards):
    """Thesis figure numbers of a study's figures, by kind (labels for the titles)."""
    return config["studies"][wildcards.study].get("thesis_figures", {})


def tradeoff_reference(wildcards):
    """The reference setting of a trade-off study (key ``tradeoff_reference``)."""
    return config["studies"][wildcards.study]["tradeoff_reference"]


def run_dirs(wildcards):
    """Run directories of a study, in config order."""
    return [f"{RESULTS}/{wildcards.study}/{s.name}" for s in STUDIES[wildcards.study]]


def study_bins(wildcards):
    """Bin tables of every run of a study."""
    return [f"{d}/bins.csv" for d in run_dirs(wildcards)]


def all_targets():
    """Every study's figures and tables, and every run's time-development plot."""
    out = []
    for study, scenes in STUDIES.items():
        out += [f"{RESULTS}/{study}/{name}" for name in
                ("bins.csv", "summary.csv", "deviatoric_fraction.png", "sigma_T.png",
                 "velocity.png", "torque.png")]
        out += [f"{RESULTS}/{study}/{s.name}/timeseries.png" for s in scenes]
        if config["studies"][study].get("snapshots"):
            out += [f"{RESULTS}/{study}/{s.name}/packing.png" for s in scenes]
        if config["studies"][study].get("tradeoff_reference"):
            out += [f"{RESULTS}/{study}/{name}" for name in
                    ("tradeoff.csv", "tradeoff_profiles.csv", "pareto.png", "tradeoff_profiles.png")]
        if config["studies"][study].get("stability_map"):
            out.append(f"{RESULTS}/{study}/stability.png")
        if config["studies"][study].get("shear_rate_curve"):
            out += [f"{RESULTS}/{study}/{name}" for name in
                    ("curves.csv", "fits.json", "shear_rate.png", "mu_I.png")]
    return out


def write_status():
    """Write results/<study>/status.csv for every study (see shearcell.tables.run_status)."""
    from shearcell.tables import run_status, write_csv_atomic

    for study, scenes in STUDIES.items():
        folder = Path(RESULTS) / study
        if folder.exists():
            dirs = [str(folder / s.name) for s in scenes]
            write_csv_atomic(run_status(dirs), folder / "status.csv")
