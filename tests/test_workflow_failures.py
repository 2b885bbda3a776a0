"""The workflow when something goes wrong or runs are special: bad configs, unstable and failed runs, a
missing engine, shared and copied runs, the quasi-2D mode (a file of its own so that the test workers
share the workflow's tests evenly)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from shearcell.study.status import run_status

from conftest import ROOT, record_edits
from test_workflow import SNAKEMAKE, _nothing_to_do, _smk


@pytest.mark.engine
def test_bad_config_fails_at_start_with_one_line(tmp_path):
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["friction"] = -1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    out = _smk(tmp_path, bad, "-n")
    assert out.returncode != 0
    lines = [l for l in (out.stdout + out.stderr).splitlines() if "invalid config" in l]
    assert lines and "scene.friction" in lines[0] and "allowed" in lines[0]
    assert 'File "' not in out.stdout + out.stderr  # the line alone, no traceback line of common.smk
    assert not (tmp_path / "results").exists()


@pytest.mark.engine
def test_unstable_run_is_flagged_and_the_study_goes_on(tmp_path):
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["time"] = 0.02
    cfg["studies"] = {"mixed": {"stability_map": True, "shear_rate_curve": True,
                                "runs": [{"name": "sound"}, {"name": "blowup", "n_res": 0.3}]}}
    path = tmp_path / "mixed.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = _smk(tmp_path, path)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = pd.read_csv(tmp_path / "results" / "mixed" / "summary.csv").set_index("run")
    assert summary.loc["sound", "status"] == "ok"
    assert summary.loc["blowup", "status"] == "unstable"
    assert "Lost atoms" in summary.loc["blowup", "reason"]
    bins = pd.read_csv(tmp_path / "results" / "mixed" / "bins.csv")
    assert bins[bins["run"] == "blowup"]["sigma_T"].isna().all()
    assert bins[bins["run"] == "sound"]["sigma_T"].notna().all()
    assert (tmp_path / "results" / "mixed" / "blowup" / "timeseries.png").exists()
    assert (tmp_path / "results" / "mixed" / "stability.png").stat().st_size > 0
    curves = pd.read_csv(tmp_path / "results" / "mixed" / "curves.csv")
    assert list(curves["run"]) == ["sound"]  # the unstable run is left out of the curves
    assert (tmp_path / "results" / "mixed" / "shear_rate.png").stat().st_size > 0


@pytest.mark.engine
def test_missing_engine_fails_at_start_with_the_install_command(tmp_path):
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["engine"] = "liggghts"
    cfg["scene"]["inertia"] = "disc"
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    # the venv and the shell tools Snakemake itself looks up, but no /usr/bin/liggghts
    tools = tmp_path / "bin"
    tools.mkdir()
    for name in ("bash", "sh", "which"):
        if (found := shutil.which(name)):
            (tools / name).symlink_to(found)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{tools}"}
    out = subprocess.run(SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "--configfile",
                                      str(path), "--cores", "1", "-n"], capture_output=True, text=True, env=env)
    assert out.returncode != 0
    assert "apt-get install liggghts" in out.stdout + out.stderr


@pytest.mark.engine
def test_failed_runs_are_listed_in_status(tmp_path):
    """An engine that cannot start fails its runs; --keep-going ends, status.csv names them and why."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["time"] = 0.02
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = _smk(tmp_path, path, "--keep-going", "--set-resources", "simulate:mpi=false", "simulate:tasks=2")
    assert out.returncode != 0
    status = pd.read_csv(tmp_path / "results" / "smoke" / "status.csv")
    assert set(status["status"]) == {"failed"}
    assert status["reason"].str.contains("exit status 1").all()
    assert not (tmp_path / "results" / "smoke" / "bins.csv").exists()  # no partial table


@pytest.mark.engine
def test_engine_error_in_one_run_fails_only_that_run(tmp_path):
    """A corrupt data file in one run: LAMMPS stops with an ERROR there; the other run completes."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["time"] = 0.02
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert _smk(tmp_path, path, "--until", "render_deck").returncode == 0
    data = tmp_path / "results" / "smoke" / "alpha0.75" / "atoms.data"
    data.write_text(data.read_text()[:600])  # cut inside the Atoms section
    record_edits(data.parent)  # as if rendered so: the engine, not the hash check, is what fails
    out = _smk(tmp_path, path, "--keep-going")
    assert out.returncode != 0
    status = pd.read_csv(tmp_path / "results" / "smoke" / "status.csv").set_index("run")
    assert status.loc["alpha0.7", "status"] == "ok"
    assert status.loc["alpha0.75", "status"] == "failed"
    assert "ERROR" in status.loc["alpha0.75", "reason"]
    assert (tmp_path / "results" / "smoke" / "alpha0.7" / "bins.csv").exists()
    assert not (tmp_path / "results" / "smoke" / "alpha0.75" / "atoms.dump").exists()
    assert not (tmp_path / "results" / "smoke" / "bins.csv").exists()  # no study table missing a run


@pytest.mark.engine
def test_shared_runs_monolayer_and_packing_figures(tmp_path):
    """An identical run is simulated once: shared within its study, copied into later studies (whose
    folders then need no other); the quasi-2D mode and the packing figures go through the same rules;
    a finished workflow reruns nothing, whatever the file sizes."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"]["time"] = 0.02
    cfg["studies"] = {
        "first": {"runs": [{"name": "base"}, {"name": "twin", "n_bins": 4}]},
        "modes": {"snapshots": True,
                  "thesis_figures": {"deviatoric_fraction": "4.12", "packing": "4.11"},
                  "runs": [{"name": "same"},
                           {"name": "free", "mode": "monolayer", "size_distribution": "bimodal",
                            "packing": "random"},
                           {"name": "confined", "mode": "monolayer", "size_distribution": "bimodal",
                            "packing": "random", "confine": True}]},
        "more": {"runs": [{"name": "again"}]},
    }
    path = tmp_path / "modes.yaml"
    path.write_text(yaml.safe_dump(cfg))
    # a shared.json left from an older config, in a run that is simulated now: it goes
    stale = tmp_path / "results" / "modes" / "free" / "shared.json"
    stale.parent.mkdir(parents=True)
    stale.write_text('{"source": "modes/same"}')
    out = _smk(tmp_path, path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert not stale.exists()
    res = tmp_path / "results"
    # one simulation for the four identical runs
    assert (res / "first" / "base" / "log.lammps").exists()
    for run in ("first/twin", "modes/same", "more/again"):
        assert not (res / run / "logs" / "simulate.log").exists(), run
    # within the study: shared.json; in other studies: copies of the files themselves
    assert yaml.safe_load((res / "first" / "twin" / "shared.json").read_text())["source"] == "first/base"
    for run in ("modes/same", "more/again"):
        assert not (res / run / "shared.json").exists()
        for name in ("atoms.dump", "contacts.dump", "log.lammps", "ring_torque.dat", "profiles.dat"):
            assert (res / run / name).read_bytes() == (res / "first" / "base" / name).read_bytes(), (run, name)
            assert not (res / run / name).samefile(res / "first" / "base" / name), (run, name)
        assert yaml.safe_load((res / run / "run.json").read_text())["simulated_in"] == "first/base"
    # identical scenes render identical decks, whatever the study and run
    assert (res / "modes" / "same" / "deck.lmp").read_bytes() == (res / "first" / "base" / "deck.lmp").read_bytes()
    a = pd.read_csv(res / "first" / "base" / "bins.csv")
    b = pd.read_csv(res / "modes" / "same" / "bins.csv")
    pd.testing.assert_frame_equal(a, b)
    assert len(pd.read_csv(res / "first" / "twin" / "bins.csv")) == 4
    assert pd.read_csv(res / "first" / "summary.csv").set_index("run").loc["twin", "shared_with"] == "first/base"
    summary = pd.read_csv(res / "modes" / "summary.csv").set_index("run")
    assert summary.loc["same", "shared_with"] == "first/base"
    assert summary.loc["free", "mode"] == "monolayer" and bool(summary.loc["confined", "confine"])
    assert list(pd.read_csv(res / "modes" / "status.csv")["status"]) == ["ok"] * 3
    for run in ("same", "free", "confined"):
        assert (res / "modes" / run / "packing.png").stat().st_size > 0
    assert "fix             gravity" in (res / "modes" / "free" / "deck.lmp").read_text()
    assert "gravity" not in (res / "modes" / "same" / "deck.lmp").read_text()
    # by modification times alone (no checksums, as for dumps over 1 MB): still nothing to do
    again = _smk(tmp_path, path, "-n", "--max-checksum-file-size", "0")
    assert _nothing_to_do(again), again.stdout[-2000:]
    for study, runs in (("first", ["base", "twin"]), ("modes", ["same", "free", "confined"]), ("more", ["again"])):
        assert list(run_status([res / study / r for r in runs])["status"]) == ["ok"] * len(runs), study
    # the second study's folder holds all its data: the first's removal harms no run of it
    shutil.rmtree(res / "first")
    assert list(run_status([res / "modes" / r for r in ("same", "free", "confined")])["status"]) == ["ok"] * 3


@pytest.mark.engine
def test_a_placement_that_cannot_be_made_is_a_failed_run_with_its_reason(tmp_path):
    """Bimodal discs at alpha 0.78 in a 3 d gap pass the start-up limits (0.789 there, what monodisperse discs
    reach) but cannot be placed (bimodal ones reached 0.75): the render fails in one line, status.csv says
    failed with the reason, the last screen names the render log."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["scene"].update(gap=0.03, n_bins=3, size_distribution="bimodal", packing="random", solid_fraction=0.78)
    cfg["studies"] = {"pk": {"vary": {"seed": [1]}}}
    path = tmp_path / "pk.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = _smk(tmp_path, path)
    assert out.returncode != 0
    assert "shearcell render_deck: scene.solid_fraction = 0.78: the random placement kept overlaps" in out.stderr
    assert "Traceback" not in out.stderr
    status = pd.read_csv(tmp_path / "results" / "pk" / "status.csv")
    assert list(status["status"]) == ["failed"] and "kept overlaps" in status.loc[0, "reason"]
    assert "logs/render_deck.log)" in out.stderr.split("shearcell: what the runs' own checks say")[-1]


def test_a_size_distribution_wider_than_the_gap_is_refused_at_start_up():
    from shearcell import config as sc_config

    cfg = {"scene": {"gap": 0.03, "size_distribution": "lognormal", "size_spread": 0.6, "packing": "random",
                     "solid_fraction": 0.7}, "studies": {"s": {"vary": {"seed": [1]}}}}
    with pytest.raises(sc_config.ConfigError, match=r"holds 0.9 of the largest grains \(lognormal, 0.0332 m\); "
                                                    r"allowed: gap >= 3 x the largest diameter"):
        sc_config.expand(sc_config.with_defaults(cfg))
