"""The smoke study through the Slurm profile, on a real (single-node) Slurm cluster.

.ci/run installs Debian's slurm-wlm and munge, starts the cluster with
.ci/slurm-up and sets SHEARCELL_SLURM=1; elsewhere the test is skipped unless
a cluster answers sinfo.
"""

import os
import shutil
import subprocess
import sys
from collections import Counter

import pandas as pd
import pytest

from conftest import ROOT


def _cluster_up() -> bool:
    if shutil.which("sinfo") is None:
        return False
    out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=30)
    return out.returncode == 0 and any(s in out.stdout for s in ("idle", "mix", "alloc"))


pytestmark = [pytest.mark.skipif(not os.environ.get("SHEARCELL_SLURM") and not _cluster_up(),
                                 reason="no Slurm cluster (CI starts one with .ci/slurm-up)"),
              pytest.mark.engine]


def test_smoke_study_through_slurm(tmp_path):
    shutil.copy(ROOT / "studies" / "smoke.yaml", tmp_path / "smoke.yaml")
    out = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path),
                          "--configfile", str(tmp_path / "smoke.yaml"), "--profile", str(ROOT / "profiles" / "slurm")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    status = pd.read_csv(tmp_path / "results" / "smoke" / "status.csv")
    assert list(status["status"]) == ["ok", "ok"]
    # render, simulate and bin of each run ran as Slurm jobs, one sbatch log each (slurm-<rule>-<jobid>.log);
    # the cheap rules (study table, figures) are localrules and were not submitted
    slurm_logs = list((tmp_path / ".snakemake").glob("slurm-*.log"))
    assert Counter(p.name.split("-")[1] for p in slurm_logs) == {"render_deck": 2, "simulate": 2, "bin_run": 2}
    assert "Submitted job" in out.stdout + out.stderr or "external jobid" in out.stdout + out.stderr
