"""The package installed the normal way (a wheel, not editable) opens runs, validates configs and renders decks."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import textwrap
import venv
from pathlib import Path

import pytest

from conftest import TINY_ANALYSIS
from shearcell import load_run

ROOT = Path(__file__).resolve().parents[1]

CHECK = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    import yaml
    import shearcell
    from shearcell import config, decks, load_run
    from shearcell.analysis import RunAnalysis

    run = load_run(sys.argv[1], json.loads(sys.argv[3]))
    analysis = RunAnalysis(run).run()
    config.check(yaml.safe_load(Path(sys.argv[2]).read_text()))
    scenes = config.expand(yaml.safe_load(Path(sys.argv[2]).read_text()))
    scene = next(iter(scenes.values()))[0]
    lammps = decks.render_deck(scene)
    liggghts = decks.render_deck(config.scene_from("s", "r", {"engine": "liggghts", "inertia": "disc"}))
    print(json.dumps({"file": shearcell.__file__, "n_bins": len(analysis.bins),
                      "n_snapshots": analysis.summary.n_snapshots,
                      "lammps": "fix" in lammps and "wall/gran" in lammps,
                      "liggghts": "wall/gran" in liggghts and "property/global" in liggghts}))
""")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel of this checkout, built the way pip builds one."""
    out = tmp_path_factory.mktemp("wheel")
    # from a copy of what the wheel is made of: setuptools leaves build/ in the source tree,
    # and a stale build/lib (a module since removed) would end up in later wheels
    src = tmp_path_factory.mktemp("source")
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("pyproject.toml", "README.md", "decks", "workflow"):
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy2
        copy(ROOT / name, src / name, **({"ignore": skip} if (ROOT / name).is_dir() else {}))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(src)],
                   check=True, capture_output=True, text=True)
    (found,) = out.glob("shearcell-*.whl")
    return found


def test_wheel_ships_templates_and_schema(wheel):
    import zipfile

    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"shearcell/templates/lammps.in.j2", "shearcell/templates/liggghts.in.j2",
            "shearcell/schemas/config.schema.yaml"} <= names


def test_non_editable_install_opens_a_run_and_renders_decks(wheel, tiny_run, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                   check=True, capture_output=True, text=True)
    # the dependencies (numpy, pandas, lammps, ...) from this interpreter's site-packages, read
    # after the fresh venv's own: shearcell itself can only come from the wheel
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    Path(purelib, "shearcell_test_deps.pth").write_text("\n".join(deps) + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([str(py), "-I", "-c", CHECK, str(tiny_run), str(ROOT / "studies" / "smoke.yaml"),
                          json.dumps(TINY_ANALYSIS)],
                         cwd=tmp_path, capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(result["file"]).is_relative_to(env_dir), result["file"]
    # the same run read by this checkout's package
    expected = len(list(load_run(tiny_run, TINY_ANALYSIS).frames()))
    assert result["n_bins"] == TINY_ANALYSIS["n_bins"] and result["n_snapshots"] == expected
    assert result["lammps"] and result["liggghts"]
