"""One owner at a time: a run re-rendered by another invocation between this one's render and its
simulation is refused before the engine starts, never simulated with the other config's parameters."""

from __future__ import annotations

import json

import pytest

from shearcell import engines, layout
from shearcell.decks import write_run_inputs
from shearcell.engines.runner import recorded_inputs

from conftest import TINY, make_scene


def test_a_scene_of_another_invocation_is_refused_before_the_engine_starts(tmp_path):
    ours, theirs = make_scene(**TINY), make_scene(**{**TINY, "friction": 0.3})
    assert ours.hash != theirs.hash
    # the other invocation rendered last: the folder holds its deck and scene.json
    write_run_inputs(theirs, tmp_path / layout.DECK, tmp_path / layout.DATA, tmp_path / layout.SCENE,
                     resume_path=tmp_path / layout.RESUME_DECK)
    with pytest.raises(engines.EngineError) as info:
        engines.run("lammps", tmp_path, layout.DECK, tmp_path / "simulate.log", n_steps=ours.n_steps, n_atoms=1,
                    rendered=recorded_inputs(tmp_path / layout.SCENE), scene_hash=ours.hash)
    message = str(info.value)
    assert f"records simulation {theirs.hash!r}, this invocation asked for {ours.hash!r}" in message
    assert "\n" not in message
    assert not (tmp_path / layout.ENGINE_LOGS["lammps"]).exists() and not (tmp_path / layout.META).exists()
    assert json.loads((tmp_path / layout.SCENE).read_text())["hash"] == theirs.hash  # nothing touched
