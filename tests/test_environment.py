"""The machine's faults are one line: an ASCII locale, a full disk (issue 31, item 6).

Every text file shearcell reads or writes is UTF-8 whatever the locale
(``LC_ALL=C PYTHONUTF8=0`` makes Python's default ASCII); a full disk
(ENOSPC) in any rule is one line on stderr and in status.csv, leaves no
temporary file and no truncated file that a rerun trusts, and a rerun after
space is freed completes.
"""

from __future__ import annotations

import ast
import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest
import yaml

from shearcell import smk

from conftest import ROOT

SNAKEMAKE = [sys.executable, "-m", "snakemake"]
#: Python's default text encoding is ASCII here (no UTF-8 mode, no locale coercion: LC_ALL is set).
ASCII_LOCALE = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
#: A config description and values that are not ASCII.
NON_ASCII = "σ_T ± its error at α = 0.75 — Lätzel's bins"


# ---- explicit UTF-8 ----------------------------------------------------------------------------
def _unnamed_encodings(path: Path) -> list[str]:
    """Text reads and writes in ``path`` that leave the encoding to the locale (``file:line: call``).

    ``Path.read_text``/``write_text``, ``open`` in text mode, ``logging.FileHandler`` and
    ``subprocess`` text pipes (``text=True``) must name ``encoding``. shearcell's own helpers
    (``atomic.write_text``, ``resources.read_text``, called by bare name or through their module)
    are UTF-8 inside; pandas reads and writes CSV as UTF-8 whatever the locale.
    """
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.Call):
            continue
        kw = {k.arg: k.value for k in node.keywords}
        f = node.func
        if isinstance(f, ast.Attribute) and f.attr in ("read_text", "write_text"):
            bad = not (isinstance(f.value, ast.Name) and f.value.id in ("atomic", "resources")) \
                and "encoding" not in kw
        elif (isinstance(f, ast.Name) and f.id == "open") or \
                (isinstance(f, ast.Attribute) and f.attr == "open" and not
                 (isinstance(f.value, ast.Name) and f.value.id == "os")):
            mode = node.args[1] if len(node.args) > 1 and isinstance(f, ast.Name) else \
                node.args[0] if node.args and isinstance(f, ast.Attribute) else kw.get("mode")
            binary = isinstance(mode, ast.Constant) and "b" in str(mode.value)
            bad = not binary and "encoding" not in kw
        elif (isinstance(f, ast.Attribute) and f.attr == "FileHandler") or (isinstance(f, ast.Name)
                                                                            and f.id == "FileHandler"):
            bad = "encoding" not in kw
        elif any(isinstance(kw.get(k), ast.Constant) and kw[k].value is True for k in ("text", "universal_newlines")):
            bad = "encoding" not in kw
        else:
            continue
        if bad:
            where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
            found.append(f"{where}:{node.lineno}: {ast.unparse(node)[:80]}")
    return found


def test_every_text_read_and_write_names_its_encoding():
    """Under LC_ALL=C Python's default is ASCII: a σ in a config, a log or an engine's output would not pass."""
    found = [line for folder in ("workflow", "scripts", "bench") for path in sorted((ROOT / folder).rglob("*.py"))
             for line in _unnamed_encodings(path)]
    assert found == []


def test_the_encoding_check_finds_what_it_is_for(tmp_path):
    """The check above is not vacuous: each kind of call it is for is caught, the UTF-8 helpers pass."""
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent("""
        p.read_text()
        p.write_text(s)
        open(p, "a")
        p.open()
        logging.FileHandler(p)
        subprocess.run(cmd, text=True)
        p.read_text(encoding="utf-8"); open(p, "rb"); p.open("rb"); os.open(p, 0)
        atomic.write_text(p, s); read_text("templates", "x")
        subprocess.run(cmd, text=True, encoding="utf-8", errors="replace")
    """), encoding="utf-8")
    assert [line.split(": ", 1)[0].rsplit(":", 1)[1] for line in _unnamed_encodings(probe)] == \
        ["2", "3", "4", "5", "6", "7"]


_ASCII_PROBE = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from shearcell import atomic, config, rundir, smk
    from shearcell.study.status import last_failure
    d = Path(sys.argv[1])
    assert sys.getfilesystemencoding() and __import__("locale").getpreferredencoding(False).lower() in (
        "ansi_x3.4-1968", "ascii", "us-ascii"), __import__("locale").getpreferredencoding(False)
    studies = config.load(d / "c.yaml")                      # a config with a non-ASCII description
    atomic.write_json(d / "summary.json", {"σ_T": "± 1"})    # a record holding σ_T
    assert rundir.read_json(d / "summary.json") == {"σ_T": "± 1"}
    try:
        with smk.logged(d / "logs" / "simulate.log", "simulate"):
            raise ValueError("σ_T ± 1 is not a number")
    except ValueError:
        pass
    print(last_failure(d / "logs" / "simulate.log"), file=sys.stderr)
""")


def test_start_up_files_records_and_logs_under_an_ascii_locale(tmp_path):
    """The config, a summary.json holding σ_T, a rule's log and status.csv's reason under LC_ALL=C, PYTHONUTF8=0."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text(encoding="utf-8"))
    cfg["studies"]["smoke"]["description"] = NON_ASCII
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg, allow_unicode=True), encoding="utf-8")
    assert "σ" in (tmp_path / "c.yaml").read_text(encoding="utf-8")
    # a file, not -c: a command line is decoded by the locale too (Python source files are UTF-8)
    (tmp_path / "probe.py").write_text(_ASCII_PROBE, encoding="utf-8")
    out = subprocess.run([sys.executable, str(tmp_path / "probe.py"), str(tmp_path)], env=ASCII_LOCALE,
                         capture_output=True, timeout=120)
    err = out.stderr.decode("utf-8", errors="replace")
    assert out.returncode == 0, err
    assert "Unicode" not in err
    # the reason is read back from the UTF-8 log; stderr is ASCII here, so σ arrives escaped
    assert err.strip().splitlines()[-1] in ("\\u03c3_T \\xb1 1 is not a number", "σ_T ± 1 is not a number")
    assert "σ_T ± 1 is not a number" in (tmp_path / "logs" / "simulate.log").read_text(encoding="utf-8")


@pytest.mark.engine
def test_the_smoke_study_runs_under_an_ascii_locale(tmp_path):
    """End to end under LC_ALL=C PYTHONUTF8=0, with a non-ASCII study description: rc 0, no Unicode error
    anywhere, and the run reads back (load_run) in the same locale."""
    cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text(encoding="utf-8"))
    cfg["studies"]["smoke"]["description"] = NON_ASCII
    cfg["studies"]["smoke"]["vary"]["solid_fraction"] = [0.75]
    cfg["studies"]["smoke"]["rheology"] = False
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg, allow_unicode=True), encoding="utf-8")
    out = subprocess.run(SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "--configfile",
                                      str(tmp_path / "c.yaml"), "--cores", "1"], env=ASCII_LOCALE,
                         capture_output=True, timeout=600)
    err = out.stderr.decode("utf-8", errors="replace")
    assert out.returncode == 0, err[-3000:]
    logs = "".join(p.read_text(encoding="utf-8", errors="replace") for p in (tmp_path / "results").rglob("*.log"))
    assert "UnicodeDecodeError" not in err + logs and "UnicodeEncodeError" not in err + logs
    run = tmp_path / "results" / "smoke" / "alpha0.75"
    assert pd.read_csv(tmp_path / "results" / "smoke" / "status.csv")["status"].tolist() == ["ok"]
    read = subprocess.run([sys.executable, "-c", "import sys; from shearcell import load_run; "
                           "print(load_run(sys.argv[1]).summary['sigma_T_mean'])", str(run)],
                          env=ASCII_LOCALE, capture_output=True, timeout=120)
    assert read.returncode == 0, read.stderr.decode("utf-8", errors="replace")
    assert float(read.stdout) > 0


# ---- a full disk -------------------------------------------------------------------------------
def test_a_failure_line_names_what_failed_and_where():
    assert smk.failure_line(OSError(errno.ENOSPC, "No space left on device", "/r/s/a/bins.csv")) == \
        "No space left on device (ENOSPC, /r/s/a/bins.csv)"
    assert smk.failure_line(OSError(errno.ENOSPC, "No space left on device"), "/r/s/a/logs/bin_run.log") == \
        "No space left on device (ENOSPC, writing in /r/s/a)"
    assert smk.failure_line(ValueError("bins.csv: a lost row\n  more")) == "bins.csv: a lost row more"


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (every write: ENOSPC)")
def test_a_rule_whose_log_cannot_be_written_still_ends_in_one_line(capsys):
    """A full disk fails the rule's own log too: logging's "--- Logging error ---" traceback stays off stderr."""
    with pytest.raises(SystemExit) as info:
        with smk.logged("/dev/full", "bin_run") as log:
            log.info("a record the disk cannot take")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert info.value.code == 1
    assert capsys.readouterr().err == "shearcell bin_run: No space left on device (ENOSPC, writing in /)\n"


def _mount(disk: Path, size: str) -> None:
    disk.mkdir()
    try:
        out = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(disk)],
                             capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"cannot mount a tmpfs here ({exc})")
    if out.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({out.stderr.strip()})")


def _leftovers(results: Path) -> list[str]:
    """Temporary files of atomic writes (``.<name>.<random>.tmp``) or the old fixed ``<name>.tmp``."""
    return sorted(str(p) for p in results.rglob("*.tmp"))


@pytest.mark.engine
def test_a_full_disk_is_one_line_and_a_rerun_completes_once_there_is_room(tmp_path):
    """A tmpfs as the results folder, too small for the simulation and then too full for the analysis:
    every failure is one line on stderr and a `failed` run in status.csv with its reason, nothing
    temporary is left, and once there is room the same command completes from the partial files
    (resumed where they are whole: none is trusted beyond that)."""
    disk = tmp_path / "disk"
    _mount(disk, "300k")
    try:
        results = disk / "results"
        cfg = yaml.safe_load((ROOT / "studies" / "smoke.yaml").read_text(encoding="utf-8"))
        cfg["results"] = str(results)
        cfg["studies"]["smoke"]["vary"]["solid_fraction"] = [0.75]
        cfg["studies"]["smoke"]["rheology"] = False
        (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
        run, status = results / "smoke" / "alpha0.75", results / "smoke" / "status.csv"

        def snakemake(*targets: str) -> subprocess.CompletedProcess:
            return subprocess.run(SNAKEMAKE + ["-s", str(ROOT / "Snakefile"), "-d", str(tmp_path / "work"),
                                               "--configfile", str(tmp_path / "c.yaml"), "--cores", "1", *targets],
                                  capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=600)

        def one_line_failure(out: subprocess.CompletedProcess, rule: str) -> str:
            assert out.returncode == 1, out.stderr[-3000:]
            lines = [line for line in out.stderr.splitlines() if line.startswith(f"shearcell {rule}: ")]
            assert len(lines) == 1, out.stderr[-3000:]
            assert "Traceback" not in out.stderr and "Logging error" not in out.stderr
            assert _leftovers(results) == []
            return lines[0]

        # 1. too small for the simulation: the engine's or shearcell's own write fails
        (tmp_path / "work").mkdir()
        line = one_line_failure(snakemake(), "simulate")
        assert "No space left on device" in line or "I/O error" in line, line
        if status.exists():  # on a full disk status.csv itself may not fit: then no older one is left either
            row = pd.read_csv(status).iloc[0]
            assert row["status"] == "failed" and row["reason"] in line, row
        assert not (run / "run.json").exists()

        # 2. room for the simulation, then a disk too full for the analysis
        subprocess.run(["mount", "-o", "remount,size=8m", str(disk)], check=True, timeout=30)
        out = snakemake(str(run / "run.json"))
        assert out.returncode == 0, out.stderr[-3000:]
        free = os.statvfs(disk)
        with open(disk / "filler", "wb") as f:
            f.write(b"\0" * (free.f_bavail * free.f_frsize - 8192))
        line = one_line_failure(snakemake(), "bin_run")
        assert line.startswith("shearcell bin_run: No space left on device (ENOSPC"), line
        assert not (run / "summary.json").exists() and not (run / "bins.csv").exists()
        if status.exists():
            row = pd.read_csv(status).iloc[0]
            assert row["status"] == "failed" and "No space left on device" in row["reason"], row

        # 3. space freed: before anything reruns, the status read from the folder says what happened
        (disk / "filler").unlink()
        from shearcell.study.status import run_status
        row = run_status([str(run)]).iloc[0]
        assert row["status"] == "failed" and "No space left on device" in row["reason"], row
        out = snakemake()
        assert out.returncode == 0, out.stderr[-3000:]
        assert _leftovers(results) == []
        assert pd.read_csv(status)["status"].tolist() == ["ok"]
        from shearcell import load_run
        done = load_run(run)
        # every planned snapshot is there, whatever the failed attempts left behind
        assert len(list(done.frames())) == done.scene.n_steps // done.scene.sample_every + 1
        assert done.summary["status"] == "ok"
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=30)
        shutil.rmtree(disk, ignore_errors=True)
