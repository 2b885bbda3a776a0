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


@pytest.mark.parametrize("root", [True, False])
def test_liggghts_launches_debians_openmpi(monkeypatch, root):
    """A plain mpiexec/mpirun becomes mpirun.openmpi (not the venv's MPICH), --allow-run-as-root for root only."""
    import shutil
    import sys
    from pathlib import Path

    from shearcell.engines import liggghts

    venv_bin = str(Path(sys.executable).parent)
    found = {"mpirun.openmpi": "/usr/bin/mpirun.openmpi", "mpiexec": f"{venv_bin}/mpiexec", "srun": "/usr/bin/srun"}
    monkeypatch.setattr(shutil, "which", lambda name, path=None: found.get(name) if path is None else None)
    monkeypatch.setattr(liggghts.os, "geteuid", lambda: 0 if root else 1000)
    flag = ["--allow-run-as-root"] if root else []
    adapter = engines.get("liggghts")
    assert adapter.launcher("mpiexec") == ["/usr/bin/mpirun.openmpi"] + flag
    assert adapter.launcher("mpirun --oversubscribe") == ["/usr/bin/mpirun.openmpi"] + flag + ["--oversubscribe"]
    assert adapter.launcher("mpirun.openmpi --allow-run-as-root") == ["/usr/bin/mpirun.openmpi",
                                                                       "--allow-run-as-root"]
    assert adapter.launcher("srun --mpi=pmi2") == ["/usr/bin/srun", "--mpi=pmi2"]  # srun stays srun
    assert adapter.launcher(f"{venv_bin}/mpiexec") == [f"{venv_bin}/mpiexec"]  # a path is taken as given
    assert engines.get("lammps").launcher("mpiexec") == [f"{venv_bin}/mpiexec"]  # LAMMPS: the venv's MPICH
    # no mpirun.openmpi: the first mpiexec on PATH outside the venv
    found.pop("mpirun.openmpi")
    monkeypatch.setenv("PATH", f"{venv_bin}:/opt/ompi/bin")
    monkeypatch.setattr(shutil, "which", lambda name, path=None: (
        "/opt/ompi/bin/mpiexec" if path == "/opt/ompi/bin" and name == "mpiexec" else found.get(name)))
    assert adapter.launcher("mpiexec")[0] == "/opt/ompi/bin/mpiexec"


def _segment(loops, rc=0, errors=()):
    from shearcell.engines.runner import _Segment

    return _Segment(rc, list(errors), "3.8.0", True,
                    [(n, f"Loop time of 0.0{k} on {n} procs") for k, n in enumerate(loops)])


def test_the_ranks_in_the_log_are_checked(tmp_path):
    """A run asked for N ranks whose loops ran on fewer (or as serial copies) fails in one line."""
    from shearcell.engines.base import EngineError
    from shearcell.engines.runner import _check_ranks

    cmd = ["/usr/bin/mpirun.openmpi", "--allow-run-as-root", "-n", "2", "liggghts", "-in", "deck.lmp"]
    _check_ranks("liggghts", tmp_path, _segment([2, 2]), cmd, 2, 0)
    _check_ranks("liggghts", tmp_path, _segment([1]), cmd[4:], 1, 0)
    _check_ranks("liggghts", tmp_path, _segment([]), cmd[4:], 1, 0)  # serial: no loop line needed
    _check_ranks("liggghts", tmp_path, _segment([], rc=1), cmd, 2, 0)  # failed anyway: its own message
    for step in (100, 200, 300):
        (tmp_path / f"restart.{step}.bin").write_text("")
    (tmp_path / "restart.400.bin.part").write_text("")
    with pytest.raises(EngineError) as caught:
        _check_ranks("liggghts", tmp_path, _segment([1, 1]), cmd, 2, 100)
    assert str(caught.value) == (
        f"liggghts run in {tmp_path} asked for 2 MPI ranks, but its log says 'Loop time of 0.00 on 1 procs' 2 "
        "times (serial copies of the engine: a launcher of another MPI than the engine's); launcher: "
        "/usr/bin/mpirun.openmpi --allow-run-as-root (docs/running.md#mpi)")
    # the copies' restart files are gone, the one the run resumed from stays
    assert sorted(p.name for p in tmp_path.glob("restart.*")) == ["restart.100.bin"]
    with pytest.raises(EngineError, match=r"asked for 4 MPI ranks, but its log says 'Loop time of 0.00 on 2 "
                                          r"procs'; launcher"):
        _check_ranks("lammps", tmp_path, _segment([2]), cmd[:3] + ["4"] + cmd[4:], 4, 0)
    with pytest.raises(EngineError, match="no 'Loop time of ... on N procs' line"):
        _check_ranks("lammps", tmp_path, _segment([]), cmd, 2, 0)



def test_progress_tells_the_simulated_time_from_the_step(tmp_path, capsys):
    """A LIGGGHTS deck's guard run (run 0) prints a thermo line in the default style (step, atoms, ke, cpu):
    the progress line's time is step x dt from the run's scene.json, not that line's atom count."""
    import sys

    from shearcell.decks import write_run_inputs
    from shearcell.engines import runner

    from conftest import TINY, make_scene

    scene = make_scene(**TINY, engine="liggghts", inertia="disc")
    write_run_inputs(scene, tmp_path / "deck.lmp", tmp_path / "atoms.data", tmp_path / "scene.json")
    lines = ["       0     1705   0.0085595349              0 ", f"{scene.n_steps // 2} 0.5 0.0079 0"]
    cmd = [sys.executable, "-c", f"print({chr(10).join(lines)!r})"]
    runner._stream(cmd, tmp_path, tmp_path / "simulate.log", scene.n_steps, "s/r", engines.get("liggghts"))
    shown = capsys.readouterr().err.splitlines()
    assert shown[0].startswith("[s/r]   0%  t = 0 s"), shown
    assert shown[1].startswith(f"[s/r]  50%  t = {scene.n_steps // 2 * scene.timestep:.4g} s"), shown
