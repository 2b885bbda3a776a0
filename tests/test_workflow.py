"""The smoke study end to end through Snakemake, and what the workflow promises around it."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from shearcell import binning, layout, load_run

from conftest import ROOT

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
    """A dry run that plans nothing but the status job of every invocation (rule invocation) and the target."""
    jobs = {line.split()[1].rstrip(":") for line in (out.stdout + out.stderr).splitlines()
            if line.startswith(("rule ", "localrule "))}
    return out.returncode == 0 and jobs <= {"invocation", "all"}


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
    # (the target rule lists every run's files as its inputs: only the jobs planned count)
    assert not any(d.endswith("/alpha0.7") and r in ("render_deck", "simulate") for r, d in _planned(work, changed))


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
    # (the invocation flag, a hidden file, comes and goes with each invocation)
    ref = sorted(p.relative_to(work / "results").as_posix() for p in (work / "results").rglob("*")
                 if p.is_file() and "logs" not in p.parts and not p.name.startswith("."))
    got = sorted(p.relative_to(tmp_path / "results").as_posix() for p in (tmp_path / "results").rglob("*")
                 if p.is_file() and "logs" not in p.parts and not p.name.startswith("."))
    # the same files, the engine log named for its engine, and beside profiles.dat (one comment line
    # naming it) LIGGGHTS's profiles per particle
    per_particle = [name.replace("log.lammps", layout.PROFILE_ATOMS) for name in ref if name.endswith("/log.lammps")]
    assert got == sorted([name.replace("log.lammps", "log.liggghts") for name in ref] + per_particle)
    assert load_run(tmp_path / "results" / "smoke" / "alpha0.7").summary["profiles_from"] == layout.PROFILE_ATOMS
    a = pd.read_csv(work / "results" / "smoke" / "bins.csv")
    b = pd.read_csv(tmp_path / "results" / "smoke" / "bins.csv")
    assert list(a.columns) == list(b.columns)
    assert b["sigma_T"].notna().all()
    assert load_run(tmp_path / "results" / "smoke" / "alpha0.7").meta["engine_version"].startswith("LIGGGHTS")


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
    assert "a run would redo it (this invocation changes nothing)" in dry.stderr
    out = _smk(work, other)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "holds simulation" in out.stderr and _jobs(out).count("simulate") == 2
    summary = pd.read_csv(study / "summary.csv")
    assert list(summary["omega"]) == [5, 5]
    assert list(summary["hash"]) == [load_run(study / r).scene.hash for r in ("alpha0.7", "alpha0.75")]


@pytest.mark.engine
def test_a_study_with_replicas_reports_each_settings_ensemble(tmp_path):
    """replicas: 3 -> summary.csv holds each replica's setting and the ensemble mean with the seed scatter as
    its error, equal to what the three rows give; the profile figure draws one line per setting; the last
    screen prints the ensemble."""
    spec = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text())
    spec["studies"] = {"rep": {"replicas": 3, "vary": {"solid_fraction": [0.7]}}}
    cfg = tmp_path / "rep.yaml"
    cfg.write_text(yaml.safe_dump(spec))
    out = _smk(tmp_path, cfg)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = pd.read_csv(tmp_path / "results" / "rep" / "summary.csv")
    assert summary["run"].tolist() == ["alpha0.7", "alpha0.7_r2", "alpha0.7_r3"]
    assert (summary["setting"] == "alpha0.7").all() and (summary["n_replicas"] == 3).all()
    values = summary["sigma_T_mean"].to_numpy()
    assert len(set(values)) == 3  # three seeds, three trajectories
    assert summary["sigma_T_mean_ensemble"].iloc[0] == pytest.approx(values.mean(), rel=1e-9)
    assert summary["sigma_T_mean_ensemble_err"].iloc[0] == pytest.approx(values.std(ddof=1) / np.sqrt(3), rel=1e-9)
    torque = summary["torque_inner"].to_numpy()
    assert summary["torque_inner_ensemble_err"].iloc[0] == pytest.approx(torque.std(ddof=1) / np.sqrt(3), rel=1e-9)
    assert np.isfinite(summary["sigma_T_mean_err"]).all() and np.isfinite(summary["torque_inner_err"]).all()
    ensemble = [line for line in out.stderr.splitlines() if line.startswith("  alpha0.7 ") and "seeds" in line]
    assert len(ensemble) == 1 and "3 seeds" in ensemble[0], out.stderr[-2000:]
