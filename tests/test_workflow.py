"""The smoke study end to end through Snakemake, and what the workflow promises around it."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from shearcell import binning, load_run
from shearcell.study.status import run_status

from conftest import ROOT, record_edits

SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def _smk(workdir, configfile, *args):
    return subprocess.run(SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "-d", str(workdir),
                                       "--configfile", str(configfile), "--cores", "2", *args],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    work = tmp_path_factory.mktemp("smoke")
    cfg = work / "smoke.yaml"
    shutil.copy(ROOT / "studies" / "smoke.yaml", cfg)
    out = _smk(work, cfg)
    assert out.returncode == 0, out.stderr[-3000:]
    (work / "terminal.log").write_text(out.stderr)
    return work, cfg


def test_a_too_short_run_reads_too_short_everywhere(smoke):
    """The smoke runs (0.04 s) cannot be tested for drift: status.csv, summary.csv, summary.json and the
    terminal's last screen all say so, while the process status stays ok."""
    work, _ = smoke
    study = work / "results" / "smoke"
    status = pd.read_csv(study / "status.csv")
    assert list(status["status"]) == ["ok", "ok"] and list(status["verdict"]) == ["too short"] * 2
    assert status["verdict_reason"].str.contains("too short for a drift test").all()
    summary = pd.read_csv(study / "summary.csv")
    assert list(summary["verdict"]) == ["too short"] * 2
    assert load_run(study / "alpha0.7").summary["verdict"] == "too short"
    screen = (work / "terminal.log").read_text().rstrip().splitlines()
    at = max(i for i, line in enumerate(screen) if line.startswith("shearcell: what the runs' own checks say"))
    rows = [line.split() for line in screen[at:] if line.startswith("  alpha")]
    assert [r[:3] for r in rows[:2]] == [["alpha0.7", "too", "short"], ["alpha0.75", "too", "short"]]
    verdicts = pd.read_csv(study / "verdicts.csv")
    assert list(verdicts["verdict"]) == ["too short"] * 2 and verdicts["torque_inner"].str.contains(r"\+-").all()
    assert "too short" in (study / "verdicts.html").read_text()
    assert "2 too short" in screen[at:]
    # after the screen only Snakemake's own two closing lines
    assert len(screen) - screen.index("2 too short") <= 4, screen[-6:]


def test_smoke_outputs(smoke):
    work, cfg = smoke
    study = work / "results" / "smoke"
    spec = yaml.safe_load(cfg.read_text())
    runs = [f"alpha{v:g}" for v in spec["studies"]["smoke"]["vary"]["solid_fraction"]]
    for name in ("bins.csv", "summary.csv", "deviatoric_fraction.png", "sigma_T.png", "velocity.png", "torque.png"):
        assert (study / name).stat().st_size > 0
    for run in runs:
        for name in ("deck.lmp", "atoms.data", "scene.json", "run.json", "log.lammps", "bins.csv", "summary.json",
                     "timeseries.csv", "timeseries.png", "logs/simulate.log"):
            assert (study / run / name).exists(), name
    table = pd.read_csv(study / "bins.csv")
    assert set(table["run"]) == set(runs)
    status = pd.read_csv(study / "status.csv")
    assert list(status["status"]) == ["ok"] * len(runs)
    for col in ("r_lo", "r_hi", "x_over_d", "solid_fraction", "sigma_rr", "sigma_tt", "sigma_rt", "sigma_T",
                "sigma_D", "deviatoric_fraction", "u_theta", "n_snapshots"):
        assert col in table.columns, col
    assert (study / runs[0] / "logs" / "simulate.log").read_text().count("LAMMPS (") == 1


def test_report_opens_on_the_verdict_table(smoke):
    """snakemake --report: the landing page (workflow/report/workflow.rst) embeds each study's verdicts.csv,
    and verdicts.html is a result of its own. (The page seen in a browser: docs/development.md.)"""
    work, cfg = smoke
    out = _smk(work, cfg, "--report", "report.html")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "ERROR/" not in out.stderr, out.stderr[-2000:]  # docutils errors in a caption
    page = (work / "report.html").read_text()
    start = page.index("workflow_desc")
    desc = page[start:start + 20000]
    assert "Study" in desc and "smoke" in desc and "too short" in desc and "alpha0.75" in desc
    assert "verdicts.html" in page


def test_bins_recomputed_independently_from_snapshots(smoke):
    """Loop over particles with plain numpy: polar rotation, weights, bin sums, time mean."""
    work, _ = smoke
    for run_dir in sorted((work / "results" / "smoke").glob("alpha*")):
        run = load_run(run_dir)
        sc = run.scene
        edges = np.linspace(sc.inner_radius, sc.outer_radius, sc.n_bins + 1)
        area = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
        acc, n = np.zeros((sc.n_bins, 3)), 0
        for t, df in run.snapshots():
            if t < run.summary["cut"] - 1e-12:
                continue
            n += 1
            for row in df.itertuples():
                r = np.hypot(row.x, row.y)
                c, s = row.x / r, row.y / r
                m = np.array([[row.mxx, row.mxy], [row.myx, row.myy]])
                er, et = np.array([c, s]), np.array([-s, c])
                w = binning.weights(np.array([r]), np.array([row.radius]), edges)[0]
                acc[:, 0] += w * (er @ m @ er)
                acc[:, 1] += w * (et @ m @ et)
                acc[:, 2] += w * 0.5 * (er @ m @ et + et @ m @ er)
        sigma = -acc / n / (area * sc.cell_thickness)[:, None]
        bins = run.bins_snapshots  # bins.csv comes from the engine's profiles (tests/test_profiles.py)
        assert (bins["n_snapshots"] == n).all()
        for k, col in enumerate(("sigma_rr", "sigma_tt", "sigma_rt")):
            np.testing.assert_allclose(bins[col], sigma[:, k], rtol=1e-6, atol=1e-9 * np.abs(sigma).max())


def _nothing_to_do(out) -> bool:
    """A dry run that plans only the status job of every invocation (rule invocation) and the target."""
    jobs = {line.split()[1].rstrip(":") for line in (out.stdout + out.stderr).splitlines()
            if line.startswith(("rule ", "localrule "))}
    return out.returncode == 0 and jobs == {"invocation", "all"}


def test_rerun_does_nothing_and_a_change_reruns_only_its_runs(smoke):
    work, cfg = smoke
    out = _smk(work, cfg, "-n")
    assert _nothing_to_do(out), out.stdout[-2000:]
    spec = yaml.safe_load(cfg.read_text())
    spec["studies"]["smoke"]["runs"] = [{"name": "slow", "omega": 5}]
    changed = work / "changed.yaml"
    changed.write_text(yaml.safe_dump(spec))
    out = _smk(work, changed, "-n", "--quiet", "rules")
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "simulate" in text and "render_deck" in text
    dry = _smk(work, changed, "-n")
    log = dry.stdout + dry.stderr
    assert "smoke/slow/deck.lmp" in log
    assert "alpha0.7/deck.lmp" not in log


def _planned(work, cfg_path):
    """(rule, run directory) pairs a dry run would execute."""
    out = _smk(work, cfg_path, "-n")
    assert out.returncode == 0, out.stderr[-2000:]
    jobs, rule = set(), None
    for line in (out.stdout + out.stderr).splitlines():
        if line.startswith(("rule ", "localrule ")):
            rule = line.split()[1].rstrip(":")
        elif line.strip().startswith("output:") and rule:
            jobs.add((rule, line.split("output:")[1].split(",")[0].strip().rsplit("/", 1)[0]))
    return jobs


def test_changing_one_run_reruns_only_that_run(smoke):
    work, cfg = smoke
    spec = yaml.safe_load(cfg.read_text())
    spec["studies"]["smoke"]["vary"]["solid_fraction"] = [0.70, 0.74]  # alpha0.75 -> alpha0.74
    one = work / "one.yaml"
    one.write_text(yaml.safe_dump(spec))
    jobs = _planned(work, one)
    assert ("simulate", "results/smoke/alpha0.74") in jobs
    assert not any(d == "results/smoke/alpha0.7" for _, d in jobs)
    # an analysis-only key re-bins every run but reruns no engine
    spec = yaml.safe_load(cfg.read_text())
    spec["scene"]["n_bins"] = 4
    bins = work / "bins.yaml"
    bins.write_text(yaml.safe_dump(spec))
    jobs = _planned(work, bins)
    assert ("bin_run", "results/smoke/alpha0.7") in jobs
    assert not any(rule in ("simulate", "render_deck") for rule, _ in jobs)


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


@pytest.mark.skipif(shutil.which("liggghts") is None and not os.environ.get("CI"),
                    reason="LIGGGHTS not installed (apt-get install liggghts); CI installs it")
def test_smoke_study_on_liggghts_gives_the_same_files(smoke, tmp_path):
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["engine"] = "liggghts"
    cfg["scene"]["inertia"] = "disc"
    path = tmp_path / "smoke_liggghts.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = _smk(tmp_path, path)
    assert out.returncode == 0, out.stderr[-3000:]
    work, _ = smoke
    ref = sorted(p.relative_to(work / "results").as_posix() for p in (work / "results").rglob("*")
                 if p.is_file() and "logs" not in p.parts)
    got = sorted(p.relative_to(tmp_path / "results").as_posix() for p in (tmp_path / "results").rglob("*")
                 if p.is_file() and "logs" not in p.parts)
    assert got == ref
    a = pd.read_csv(work / "results" / "smoke" / "bins.csv")
    b = pd.read_csv(tmp_path / "results" / "smoke" / "bins.csv")
    assert list(a.columns) == list(b.columns)
    assert b["sigma_T"].notna().all()
    assert load_run(tmp_path / "results" / "smoke" / "alpha0.7").meta["engine_version"].startswith("LIGGGHTS")


@pytest.mark.engine
def test_missing_engine_fails_at_start_with_the_install_command(tmp_path):
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    cfg["engine"] = "liggghts"
    cfg["scene"]["inertia"] = "disc"
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PATH": str(Path(sys.executable).parent)}  # the venv only: no /usr/bin/liggghts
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


def _jobs(out) -> list[str]:
    """The rules of the jobs an invocation ran (or a dry run planned)."""
    return [line.split()[1].rstrip(":") for line in (out.stdout + out.stderr).splitlines()
            if line.startswith(("rule ", "localrule "))]


def test_a_results_folder_is_checked_against_its_config(smoke, tmp_path):
    """Whatever Snakemake's metadata says: a deleted intermediate is rebuilt, status.csv is rewritten on an
    invocation with nothing else to do, and with .snakemake/ gone a changed analysis key re-bins and a
    changed simulation parameter re-simulates (shearcell.study.reconcile)."""
    work, cfg = smoke
    shutil.copytree(work, tmp_path / "w", symlinks=True)
    work = tmp_path / "w"
    study = work / "results" / "smoke"
    (study / "alpha0.7" / "summary.json").unlink()
    (study / "status.csv").unlink()
    out = _smk(work, cfg)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "bin_run" in _jobs(out) and "simulate" not in _jobs(out)
    assert load_run(study / "alpha0.7").summary["verdict"] == "too short"
    assert (study / "status.csv").exists()
    (study / "status.csv").unlink()
    out = _smk(work, cfg)
    assert set(_jobs(out)) == {"invocation", "all"} and (study / "status.csv").exists()
    # another analysis key, no metadata: the runs are re-binned, not re-simulated
    shutil.rmtree(work / ".snakemake")
    spec = yaml.safe_load(cfg.read_text())
    spec["scene"]["n_bins"] = 4
    other = work / "four_bins.yaml"
    other.write_text(yaml.safe_dump(spec))
    out = _smk(work, other)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "was analysed with other analysis keys" in out.stderr
    assert _jobs(out).count("bin_run") == 2 and "simulate" not in _jobs(out)
    assert len(pd.read_csv(study / "alpha0.7" / "bins.csv")) == 4
    # another simulation parameter, no metadata: the runs are simulated again
    shutil.rmtree(work / ".snakemake")
    spec["scene"]["omega"] = 5
    other.write_text(yaml.safe_dump(spec))
    dry = _smk(work, other, "-n")
    assert "would be redone (a dry run changes nothing)" in dry.stderr
    out = _smk(work, other)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "holds simulation" in out.stderr and _jobs(out).count("simulate") == 2
    summary = pd.read_csv(study / "summary.csv")
    assert list(summary["omega"]) == [5, 5]
    assert list(summary["hash"]) == [load_run(study / r).scene.hash for r in ("alpha0.7", "alpha0.75")]
