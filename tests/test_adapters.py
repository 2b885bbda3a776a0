"""The engine adapters: one per engine the schema allows, each complete."""

from __future__ import annotations

import pytest

from shearcell import config as sc_config
from shearcell import engines, resources


def test_every_engine_the_schema_allows_has_an_adapter():
    schema = sc_config.load_schema()
    top = schema["properties"]["engine"]["enum"]
    study = schema["properties"]["studies"]["additionalProperties"]["properties"]["engine"]["enum"]
    assert sorted(top) == sorted(study) == sorted(engines.ENGINES)


@pytest.mark.parametrize("name", sorted(engines.ENGINES))
def test_adapter_is_complete(name):
    adapter = engines.get(name)
    assert adapter.name == name
    assert resources.read_text("templates", adapter.template).strip()
    assert adapter.planar_inertias and set(adapter.planar_inertias) <= {"sphere", "disc"}
    scene = sc_config.scene_from("t", "r", {"engine": name, "inertia": adapter.planar_inertias[0]})
    assert adapter.refuse(scene) is None
    assert 0 < adapter.restitution(scene.damping) < 1
    assert scene.n_steps % adapter.run_segment(scene) == 0
    assert adapter.version_line.match(f"{name.upper()} (22 Jul 2025)").group(1) == "22 Jul 2025"


def test_unknown_engine_is_one_line():
    with pytest.raises(ValueError, match="allowed: lammps, liggghts"):
        engines.get("gromacs")


def test_liggghts_refuses_sphere_inertia_in_2d():
    scene = sc_config.scene_from("t", "r", {"engine": "liggghts", "inertia": "sphere"})
    assert "inertia" in engines.get("liggghts").refuse(scene)
