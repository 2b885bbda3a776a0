# Config loading, validation and study expansion; helpers shared by the rules.

import os
import re
import sys
import time
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

# the package lives in workflow/; importable even without `pip install -e .`
sys.path.insert(0, str(Path(workflow.basedir) / "workflow"))

from shearcell import config as sc_config  # noqa: E402

from shearcell import engines  # noqa: E402
from shearcell import layout  # noqa: E402
from shearcell import lock  # noqa: E402
from shearcell.engines import cores  # noqa: E402


def stop_at_start_up(message):
    """End the start-up with ``message`` as its one line on stderr, exit status 1.

    Not an exception: Snakemake prints any exception whose traceback passes a
    .smk file with its class, file and line, and one 'File ".../common.smk",
    line N, in <module>' line per frame, whatever its type; a SystemExit is
    no Exception, so it passes Snakemake's handlers and ends the process.
    """
    print(message, file=sys.stderr, flush=True)
    sys.exit(1)


try:
    # the files Snakemake read, read again strictly (its YAML loader keeps the last of a duplicated key
    # and expands aliases without limit): one line naming the file, key and lines
    for configfile in workflow.configfiles:
        sc_config.read(configfile)
    # one line naming the key and the allowed values, before anything runs
    sc_config.check(config)
    validate(config, "../schemas/config.schema.yaml", set_default=True)
    STUDIES = sc_config.expand(config)
    # results stay inside the working directory (or an explicit absolute folder), never in the project's own,
    # and so does every study and run folder under it
    results_path = sc_config.results_folder(config["results"], Path.cwd(), workflow.basedir)
    sc_config.confine_runs(results_path, STUDIES, workflow.basedir)
except sc_config.ConfigError as err:
    stop_at_start_up(f"invalid config: {err}")
try:
    # a missing engine is a start-up error with the install command, not a failed job
    for engine in sorted({s.engine for scenes in STUDIES.values() for s in scenes}):
        engines.executable(engine)
except engines.EngineError as err:
    stop_at_start_up(str(err))

RESULTS = config["results"]
SCENES = {(s.study, s.name): s for scenes in STUDIES.values() for s in scenes}


#: Whether this invocation builds nothing: a dry run (-n, also combined as -np or -nc1, or --dry-run
#: abbreviated), or a command that only reports (--lint, --report, --summary, --list, --dag, ...) or
#: touches. Snakemake chooses its executor after reading the workflow, so the command line says.
_REPORTING = ("--dry", "--lint", "--report", "--summary", "--detailed-summary", "--list", "--dag", "--rulegraph",
              "--filegraph", "--unlock", "--touch", "--cleanup-metadata", "--containerize", "--export",
              "--print-compilation", "--d3dag", "--archive", "--generate-unit-tests")
DRY_RUN = workflow.dryrun or any(a.startswith(_REPORTING) or re.fullmatch(r"-[a-zA-Z]*n[a-zA-Z0-9]*", a)
                                 or a in ("-t", "-S") for a in sys.argv[1:])


def send_back_out_of_date_runs():
    """Where a run folder holds another config's simulation or analysis, date that record to the epoch
    so that Snakemake redoes the run from there, whatever its metadata says (shearcell.study.reconcile);
    a dry run only says which."""
    from shearcell.study import reconcile

    for (study, run), scene in SCENES.items():
        for record, why in reconcile.out_of_date(scene, Path(RESULTS) / study / run):
            print(f"shearcell: {record} {why}: "
                  f"{'a run would redo it (this invocation changes nothing)' if DRY_RUN else 'removed, redone'}",
                  file=sys.stderr)
            if not DRY_RUN:
                reconcile.send_back(record)


#: When this invocation started: a record of another config written after it came from another invocation
#: on the same results folder (check_ownership).
INVOCATION_START = time.time()


# once, in the process that plans the jobs (not again in each job's own), and only where it builds
if workflow.is_main_process:
    try:
        if not DRY_RUN:
            # each run and study folder of this config is this invocation's until it ends, before anything is
            # read or removed: another invocation asking for one of them (a run, or a study's tables) stops here
            # (shearcell.lock.claim; in sorted order, so that two invocations never each hold a part)
            HELD = lock.claim(sorted({results_path / study for study, _ in SCENES}
                                     | {results_path / study / run for study, run in SCENES}))
        send_back_out_of_date_runs()
        if not DRY_RUN:
            # the folder says it holds results, so that no other config's study folder is it
            results_path.mkdir(parents=True, exist_ok=True)
            (results_path / sc_config.RESULTS_MARKER).touch()
    except lock.RunLocked as err:
        stop_at_start_up(f"shearcell: {err}")
    except OSError as err:  # a results folder without write permission: one line, not a traceback
        stop_at_start_up(f"results folder {results_path}: {err.strerror or err} ({getattr(err, 'filename', '')})")


# A run whose engine and simulation parameters equal an earlier run's (the
# thesis standard case appears in several studies) is simulated once. A later
# run of the same study names that run in its shared.json (rule share_run) and
# is binned from its dumps with its own analysis parameters; the first such run
# of a later study copies the simulation's files into its own folder (rule
# copy_run), so that each study folder holds its own data. Each keeps its deck.
SHARED, COPIED = sc_config.reused_simulations(STUDIES)

wildcard_constraints:
    study=r"[A-Za-z][A-Za-z0-9_-]*",
    run=r"[A-Za-z0-9][A-Za-z0-9._-]*",


# ---- paths: every file name comes from shearcell.layout -----------------------
#: A run directory and a study folder as wildcard patterns (rule outputs).
RUN_DIR = f"{RESULTS}/{{study}}/{{run}}"
STUDY_DIR = f"{RESULTS}/{{study}}"
#: Engine -> its deck template (named by the engine's adapter) in decks/.
DECK_TEMPLATES = {
    name: workflow.source_path(f"../../decks/{adapter.template}")
    for name, adapter in engines.ENGINES.items()
}



def run_file(name):
    """Pattern of a file in a run directory: ``results/{study}/{run}/<name>``."""
    return f"{RUN_DIR}/{name}"


def study_file(name):
    """Pattern of a file in a study folder: ``results/{study}/<name>``."""
    return f"{STUDY_DIR}/{name}"


def run_log(rule):
    """Pattern of a rule's log in a run directory: ``results/{study}/{run}/logs/<rule>.log``."""
    return run_file(f"{layout.LOGS}/{rule}.log")


def study_log(rule):
    """Pattern of a rule's log in a study folder: ``results/{study}/logs/<rule>.log``."""
    return study_file(f"{layout.LOGS}/{rule}.log")


def run_path(study, run, name):
    """A file of one run: ``results/<study>/<run>/<name>``."""
    return f"{RESULTS}/{study}/{run}/{name}"


# ---- a run's scene and simulation ------------------------------------------------
def scene_of(wildcards):
    """The Scene of a (study, run) pair."""
    return SCENES[(wildcards.study, wildcards.run)]


def scene_engine(wildcards):
    """The engine of a run (``lammps`` or ``liggghts``)."""
    return scene_of(wildcards).engine


def scene_hash(wildcards):
    """The hash of a run's simulation parameters (a shared run checks its source against it)."""
    return scene_of(wildcards).hash


def deck_template(wildcards):
    """The deck template of a run's engine: editing it re-renders that engine's runs only."""
    return DECK_TEMPLATES[scene_engine(wildcards)]


def estimated_minutes(scene):
    """Wall-time request of a run [min]: its atom-steps at 1e6 atom-steps/s, doubled, plus 5."""
    atom_steps = scene.expected_particles * scene.n_steps
    return int(2 * atom_steps / 1e6 / 60) + 5


def runtime_minutes(wildcards):
    """The ``runtime`` resource of a run's simulation [min] (:func:`estimated_minutes`)."""
    return estimated_minutes(scene_of(wildcards))


def run_priority(wildcards):
    """The scheduling priority of a run's render_deck and simulate jobs: its atom-steps budget in millions, so
    that the longest runs start first and the shorter ones fill the cores beside them (on the default study,
    alpha 0.81 started last ran alone for its last 5 of 13 minutes). Both rules: a rule's priority does not
    pass to the jobs it waits for, and a simulation waiting for its deck would lose its turn. Serial runs'
    trajectories do not depend on the order."""
    scene = scene_of(wildcards)
    return max(1, round(scene.expected_particles * scene.n_steps / 1e6))


def memory_mb(wildcards):
    """The ``mem_mb`` resource of a run's simulation: 500 MB plus 1 MB per million steps."""
    return 500 + scene_of(wildcards).n_steps // 10**6


def shared_source(wildcards):
    """``<study>/<run>`` of the sibling run whose simulation a shared run reads."""
    return "/".join(SHARED[(wildcards.study, wildcards.run)])


def simulation_dir(wildcards):
    """The run directory that holds a run's simulation: its own (also when copied), or the sibling it shares."""
    study, run = SHARED.get((wildcards.study, wildcards.run), (wildcards.study, wildcards.run))
    return f"{RESULTS}/{study}/{run}"


def source_files(wildcards):
    """The run.json and scene.json of the run whose simulation a shared run reuses."""
    d = simulation_dir(wildcards)
    return {"meta": f"{d}/{layout.META}", "scene": f"{d}/{layout.SCENE}"}


def copied_pattern():
    """The ``copied`` wildcard's pattern: exactly the ``<study>/<run>`` of the copied runs (none: matches nothing)."""
    return "|".join(re.escape(f"{study}/{run}") for study, run in COPIED) or "(?!)"


def copied_source(wildcards):
    """``<study>/<run>`` of the run of an earlier study whose simulation a copied run copies."""
    study, run = COPIED[tuple(wildcards.copied.split("/"))]
    return f"{study}/{run}"


def copied_inputs(wildcards):
    """The source run's simulation files and scene.json; the copied run's own rendered deck, data and scene.json."""
    d, mine = f"{RESULTS}/{copied_source(wildcards)}", f"{RESULTS}/{wildcards.copied}"
    return {**{name: f"{d}/{file}" for name, file in layout.ENGINE_OUTPUTS.items()},
            "source_scene": f"{d}/{layout.SCENE}", "scene": f"{mine}/{layout.SCENE}",
            "deck": f"{mine}/{layout.DECK}", "data": f"{mine}/{layout.DATA}"}


def simulation_files(wildcards):
    """The dumps, sampled torques and metadata a run is binned from (plus shared.json for a shared run)."""
    d = simulation_dir(wildcards)
    files = {name: f"{d}/{file}" for name, file in layout.ENGINE_OUTPUTS.items()}
    if (wildcards.study, wildcards.run) in SHARED:
        files["shared"] = run_path(wildcards.study, wildcards.run, layout.SHARED)
    return files


def simulation_params(wildcards):
    """The parameters of the engine run: a change reruns the run and everything after it."""
    return scene_of(wildcards).simulation_parameters()


def analysis_params(wildcards):
    """The parameters of the analysis (bins, weights, cut): a change only re-bins."""
    return scene_of(wildcards).analysis_parameters()


def run_subtitle(wildcards):
    """The parameters of one run, for the subtitle of a per-run figure."""
    return sc_config.describe([scene_of(wildcards)])


# ---- a study -----------------------------------------------------------------------
def study_scenes(wildcards):
    """The Scenes of a study, in config order."""
    return STUDIES[wildcards.study]


def study_subtitle(wildcards):
    """The parameters every run of a study shares, for figure subtitles."""
    return sc_config.describe(study_scenes(wildcards))


def study_labels(wildcards):
    """Run name -> the parameter values that set it apart, for figure legends (``α = 0.77``)."""
    return sc_config.legend_labels(study_scenes(wildcards), replica_groups(wildcards))


def study_diameter(wildcards):
    """Particle diameter of a study [m] (its first run's; the shear-rate curves scale by it)."""
    return study_scenes(wildcards)[0].diameter


def study_mean_diameter(wildcards):
    """Number-mean particle diameter of a study [m] (its first run's; the nonlocal length scales by it)."""
    return study_scenes(wildcards)[0].mean_diameter


def study_density(wildcards):
    """Particle density of a study [kg/m^3] (its first run's)."""
    return study_scenes(wildcards)[0].density


def study_gravity(wildcards):
    """Gravity of a study [m/s^2] (its first run's)."""
    return study_scenes(wildcards)[0].gravity


def study_overrides(wildcards):
    """Run name -> the parameters each run of a study sets on top of the study's scene."""
    return sc_config.overrides(config, wildcards.study)


def replica_groups(wildcards):
    """Setting name -> the run names of its replicas (seeds), for a study."""
    return sc_config.replica_groups(config, wildcards.study)


def run_parameters(wildcards):
    """Run name -> every parameter of that run, for a study."""
    return {s.name: s.parameters() for s in study_scenes(wildcards)}


def thesis_figures(wildcards):
    """Thesis figure numbers of a study's figures, by kind (labels for the titles)."""
    return config["studies"][wildcards.study].get("thesis_figures", {})


def tradeoff_reference(wildcards):
    """The reference setting of a trade-off study (key ``tradeoff_reference``)."""
    return config["studies"][wildcards.study]["tradeoff_reference"]


def study_hashes(wildcards):
    """Run name -> the scene hash the config asks for, for a study."""
    return {s.name: s.hash for s in study_scenes(wildcards)}


def run_dirs(wildcards):
    """Run directories of a study, in config order."""
    return [f"{RESULTS}/{wildcards.study}/{s.name}" for s in study_scenes(wildcards)]


def study_run_files(wildcards, *names):
    """Files ``names`` of every run of a study, in config order."""
    return [f"{d}/{name}" for d in run_dirs(wildcards) for name in names]


def study_bins(wildcards):
    """Bin tables of every run of a study."""
    return study_run_files(wildcards, layout.BINS)


def study_simulation_files(wildcards):
    """What shearcell.runs.Run reads of a study's simulations besides a run's own folder:
    each run's run.json in its simulation directory, and shared.json of a shared run."""
    files = []
    for s in study_scenes(wildcards):
        key = (wildcards.study, s.name)
        study, run = SHARED.get(key, key)
        files.append(run_path(study, run, layout.META))
        if key in SHARED:
            files.append(run_path(wildcards.study, s.name, layout.SHARED))
    return files


def study_table_inputs(wildcards):
    """Every file the study tables read through shearcell.runs.Run: each run's
    bins.csv, summary.json and scene.json, and its run.json (and shared.json)."""
    return {"bins": study_bins(wildcards),
            "runs": study_run_files(wildcards, layout.SUMMARY, layout.SCENE),
            "simulations": study_simulation_files(wildcards)}


def tradeoff_inputs(wildcards):
    """The study table inputs plus each run's timeseries.csv (the trade-off's mean trace)."""
    return {**study_table_inputs(wildcards), "timeseries": study_run_files(wildcards, layout.TIMESERIES)}


def all_targets():
    """Every study's figures and tables, and every run's time-development plot
    (the outputs of the rules that make them, so that each file is named once)."""
    out = []
    for study, scenes in STUDIES.items():
        spec, runs = config["studies"][study], [s.name for s in scenes]
        per_study = [rules.study_table, rules.verdict_table, rules.plot_study, rules.plot_torque_cg]
        # each run's rendered inputs and own tables are targets too: a deleted one (or one that
        # shearcell.study.reconcile removed) is rebuilt even where every figure made from it is still there
        per_run = [rules.plot_timeseries, rules.render_deck, rules.bin_run]
        if spec.get("snapshots"):
            per_run.append(rules.plot_packing)
        if spec.get("tradeoff_reference"):
            per_study += [rules.tradeoff_table, rules.plot_tradeoff]
        if spec.get("stability_map"):
            per_study.append(rules.plot_stability)
        if spec.get("shear_rate_curve"):
            per_study += [rules.shear_rate_curves, rules.plot_curves]
        if spec.get("rheology"):
            per_study += [rules.rheology_table, rules.plot_rheology]
        out += [str(f) for r in per_study for f in expand(list(r.output), study=study)]
        out += [str(f) for r in per_run for f in expand(list(r.output), study=study, run=runs)]
        # and the simulation's files, in each run that holds its own (not in one sharing a sibling's)
        own = [s.name for s in scenes if (study, s.name) not in SHARED]
        out += [run_path(study, run, f) for run in own for f in layout.ENGINE_OUTPUTS.values()]
    return out


#: A flag removed at every start-up and made again by the `invocation` job, which makes every invocation,
#: one with nothing else to do included, end in the onsuccess/onerror handlers, which rewrite
#: status.csv and print the verdicts.
INVOCATION_FLAG = f"{RESULTS}/.shearcell-invocation"
if workflow.is_main_process and not DRY_RUN:
    try:
        Path(INVOCATION_FLAG).unlink(missing_ok=True)
    except OSError as err:
        stop_at_start_up(f"results folder {RESULTS}: {err.strerror or err} ({INVOCATION_FLAG})")
    # the jobs (subprocesses of this one) learn the invocation's cores, to take those other runs leave idle
    # as MPI ranks (shearcell.engines.cores); not where Snakemake was given no --cores (a cluster executor)
    try:
        os.environ[cores.ENV] = str(int(workflow.cores))
        os.environ[cores.ENV_JOB] = os.environ.get("SLURM_JOB_ID", "")
    except (WorkflowError, TypeError, ValueError):
        pass


def write_status():
    """Write results/<study>/status.csv for every study (see shearcell.study.status.run_status),
    then print every run's verdict as the invocation's last screen (shearcell.study.verdicts)."""
    from shearcell import atomic
    from shearcell.study.status import run_status
    from shearcell.study.verdicts import screen

    written = {}
    for study, scenes in STUDIES.items():
        folder = Path(RESULTS) / study
        if folder.exists():
            status, path = run_status([str(folder / s.name) for s in scenes]), folder / layout.STATUS
            try:
                atomic.write_csv(path, status)
            except OSError:
                # a full disk: the older status.csv would tell of the runs before this invocation, so it goes
                # (which frees its space for one more try); the screen below still says where each run stands
                try:
                    path.unlink(missing_ok=True)
                    atomic.write_csv(path, status)
                except OSError as err:
                    print(f"shearcell: {path} not written ({err.strerror or err}); no older one is left",
                          file=sys.stderr)
            written[study] = (folder, status)
    text = screen(written) + "\n"
    # a terminal that cannot show σ or ± gets a replacement character, not a traceback
    sys.stderr.buffer.write(text.encode(sys.stderr.encoding or "utf-8", errors="replace"))
    sys.stderr.flush()


def check_ownership():
    """End an otherwise successful invocation with exit status 1 where another config's invocation wrote
    records into its study folders while it ran (shearcell.study.reconcile.changed_by_another): its tables
    and figures may hold that config's runs, so it must not end 0."""
    from shearcell.study.reconcile import changed_by_another

    found = [line for study, scenes in STUDIES.items()
             for line in changed_by_another(scenes, Path(RESULTS) / study, INVOCATION_START)]
    if found:
        for line in found[:5]:
            print(f"shearcell: {line}", file=sys.stderr)
        # the last line, and exit status 1 (a SystemExit passes Snakemake's handlers, as at start-up)
        print(f"shearcell: another invocation of another config wrote {len(found)} record(s) into this one's "
              "study folders while it ran (one results folder for both); its tables and figures may hold the "
              "other config's runs: run snakemake again once the other has ended", file=sys.stderr, flush=True)
        sys.exit(1)
