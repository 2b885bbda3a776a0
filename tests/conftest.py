"""Shared fixtures: tiny scenes and real LAMMPS runs."""

from __future__ import annotations

import json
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
