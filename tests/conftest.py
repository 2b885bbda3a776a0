"""Shared fixtures: tiny scenes and real LAMMPS runs; the `engine` tier.

Every test that starts a real engine, Snakemake or an install is marked
``engine``, so that ``pytest -m "not engine"`` is the inner loop (under a
minute) and plain ``pytest`` runs everything. A test is marked when it uses a
fixture of :data:`ENGINE_FIXTURES` (directly or through another fixture) or
carries ``@pytest.mark.engine`` itself; a guard fails any other test that
starts one of :data:`ENGINE_PROGRAMS`, so the tier cannot silently go slow.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from shearcell import atomic
from shearcell import config as sc_config
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine
from shearcell.scene import Scene  # noqa: F401 (re-exported for tests)

ROOT = Path(__file__).resolve().parents[1]


def make_scene(**over) -> Scene:
    """A scene from the schema defaults plus overrides (study 'test', run 'r')."""
    return sc_config.scene_from("test", "r", over)


TINY = dict(inner_radius=0.05, gap=0.06, solid_fraction=0.75, time=0.01, transient=0.004,
            transient_method="fixed", sample_interval=0.002, n_bins=6)


def analysis_of(scene: Scene) -> dict:
    """The analysis parameters of a scene, to pass to load_run for runs made by run_scene."""
    return scene.analysis_parameters()


TINY_ANALYSIS = analysis_of(make_scene(**TINY))


def run_scene(scene: Scene, run_dir: Path) -> Path:
    """Render and run a scene with its real engine in run_dir."""
    run_dir.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    run_engine(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
               n_atoms=packing.n, meta_path=run_dir / "run.json")
    return run_dir


def record_edits(run_dir: Path) -> None:
    """Record the current deck and data file in scene.json, as if rendered so (tests that edit inputs on purpose).

    Without it the run's analysis refuses the run: run.json then records other
    inputs than scene.json (a run re-rendered after its simulation).
    """
    record = json.loads((run_dir / "scene.json").read_text())
    for name in record.get("rendered", {}):
        record["rendered"][name] = atomic.sha256(run_dir / name)
    (run_dir / "scene.json").write_text(json.dumps(record))


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """A real ~300-particle LAMMPS run of 0.01 s."""
    return run_scene(make_scene(**TINY), tmp_path_factory.mktemp("tiny") / "run")


# ---- the engine tier -------------------------------------------------------------------
#: Fixtures that run a real engine or Snakemake (or build and install the wheel).
ENGINE_FIXTURES = frozenset({
    "tiny_run", "adaptive_runs", "whole", "killed", "undamped_run", "wheel", "mono_runs", "standard_run",
    "standard_runs",
    "every_step_run", "sheared_run", "killed_and_resumed", "tiny_tradeoff", "smoke",
})
#: Programs a test outside the engine tier may not start (``python -m snakemake`` / ``-m pip`` too).
ENGINE_PROGRAMS = frozenset({"lmp", "liggghts", "mpirun", "mpiexec", "mpirun.openmpi", "srun", "sbatch",
                             "snakemake", "pip"})


#: Files that take longest (``pytest --durations=0`` summed per file, 24 Dec 2026), started first so
#: that their waits overlap the rest: the Slurm file mostly waits on the scheduler (2 of its 6 minutes are
#: a job's 1-minute time limit and the plugin's status polling), the others run Snakemake studies.
#: pytest-xdist hands whole files to workers in this order (``--no-loadscope-reorder`` in pyproject.toml).
FIRST = ("test_slurm.py", "test_workflow.py", "test_pressure.py", "test_workflow_failures.py",
         "test_accuracy.py", "test_tradeoff.py", "test_environment.py", "test_crashes.py")


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker per core, and one more where the Slurm tests run (CI sets SHEARCELL_SLURM).
    That file mostly waits on the scheduler (a job's 1-minute time limit, the plugin's status polling) and
    holds its worker for 6 to 7 minutes; the extra worker keeps both cores busy meanwhile."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS") or not os.environ.get("SHEARCELL_SLURM"):
        return None  # pytest-xdist's own count
    return len(os.sched_getaffinity(0)) + 1


def pytest_collection_modifyitems(config, items):
    for item in items:
        if ENGINE_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.engine)
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))  # stable: the rest keep their order


def _program(args) -> str | None:
    """The engine program a Popen call starts, or None."""
    argv = [str(a) for a in ([args] if isinstance(args, (str, Path)) else list(args))]
    if not argv:
        return None
    argv = argv[0].split() + argv[1:] if len(argv) == 1 else argv
    name = Path(argv[0]).name
    if name in ENGINE_PROGRAMS:
        return name
    if name.startswith("python") and "-m" in argv[1:-1]:
        module = argv[argv.index("-m", 1) + 1]
        return module if module in ENGINE_PROGRAMS else None
    return None


_RUNNING: dict[str, pytest.Item | None] = {"item": None}
_POPEN_INIT = subprocess.Popen.__init__


def _guarded_popen_init(self, args, *more, **kw):
    item = _RUNNING["item"]
    program = _program(args)
    if item is not None and program and item.get_closest_marker("engine") is None:
        pytest.fail(f"{item.nodeid} starts {program} but is not in the engine tier: use an engine fixture "
                    "(tests/conftest.py ENGINE_FIXTURES) or mark it @pytest.mark.engine", pytrace=False)
    _POPEN_INIT(self, args, *more, **kw)


subprocess.Popen.__init__ = _guarded_popen_init


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _RUNNING["item"] = item
    try:
        yield
    finally:
        _RUNNING["item"] = None
