"""Ring torque sampled at the snapshots against the same torque averaged over every step.

Usage::

    python bench/ring_torque.py [--n-res 50 12] [--time 6] [--cut 2] [--seed 1]

The pipeline reads the ring torques from the wall contacts of each snapshot.
Next to a dilute layer at the inner ring few snapshots catch a contact at all,
and those few carry impulses 100x the mean: a rare-event estimate. This
benchmark renders the trade-off study's cell (alpha = 0.77, LAMMPS) for each
n_res, adds to the deck a fix ave/time that sums the same per-atom wall
forces into the z torque of each ring at every step and averages them between
snapshots, runs it, and prints after ``--cut`` seconds the mean torque of each
ring from every step and from the snapshots alone, with standard errors of the
mean over the snapshot intervals, and the share of snapshots that see any
inner-ring torque. Diagnostic only: the pipeline deck is not changed.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from shearcell import config as sc_config
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine

#: Added before the deck's progress output: z torque of each ring on the
#: particles, summed over the contacts flagged by the wall fixes, averaged over
#: every step between snapshots (ringavg.dat) and taken at the snapshots (ringinst.dat).
DIAGNOSTIC = """
# ---- diagnostic (bench/ring_torque.py): ring torques at every step
variable        tzin atom f_wall_in[1]*(f_wall_in[5]*f_wall_in[3]-f_wall_in[6]*f_wall_in[2])
variable        tzout atom f_wall_out[1]*(f_wall_out[5]*f_wall_out[3]-f_wall_out[6]*f_wall_out[2])
compute         tin all reduce sum v_tzin
compute         tout all reduce sum v_tzout
fix             ringavg all ave/time 1 ${n_sample} ${n_sample} c_tin c_tout file ringavg.dat
fix             ringinst all ave/time ${n_sample} 1 ${n_sample} c_tin c_tout file ringinst.dat
"""
ANCHOR = "# progress: simulated time"


def measure(n_res: float, time_s: float, cut: float, seed: int, work: Path) -> dict[str, float]:
    """Run one diagnostic deck and return the ring torques from every step and from the snapshots."""
    scene = sc_config.scene_from("bench", f"nres{n_res:g}", {
        "solid_fraction": 0.77, "time": time_s, "n_res": n_res, "seed": seed,
        "transient": 0.0, "transient_method": "fixed"})
    work.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json", "stress")
    deck = (work / "deck.lmp").read_text()
    if ANCHOR not in deck:
        raise RuntimeError("the deck has no progress section to put the diagnostic before")
    (work / "deck.lmp").write_text(deck.replace(ANCHOR, DIAGNOSTIC + "\n" + ANCHOR))
    meta = run_engine(scene.engine, work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps, n_atoms=packing.n)
    every, inst = np.loadtxt(work / "ringavg.dat"), np.loadtxt(work / "ringinst.dat")
    n = min(len(every), len(inst))
    keep = np.arange(1, n + 1) * scene.sample_interval > cut
    every, inst = every[:n][keep], inst[:n][keep]

    def mean_sem(x: np.ndarray) -> tuple[float, float]:
        return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))

    out = {"n_res": n_res, "snapshots": int(keep.sum()), "wall_s": meta["wall_time_s"],
           "seen": float(np.mean(inst[:, 1] != 0))}
    for key, col in (("in", 1), ("out", 2)):
        out[f"every_{key}"], out[f"every_{key}_sem"] = mean_sem(every[:, col])
        out[f"snap_{key}"], out[f"snap_{key}_sem"] = mean_sem(inst[:, col])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-res", type=float, nargs="+", default=[50, 12])
    ap.add_argument("--time", type=float, default=6.0, help="simulated time per run [s]")
    ap.add_argument("--cut", type=float, default=2.0, help="average after this time [s]")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print(f"{'n_res':>5} {'snaps':>5} {'T_in every step':>22} {'T_in at snapshots':>22} "
          f"{'T_out every step':>22} {'T_out at snapshots':>22} {'seen':>5}  [N m, (sem)]")
    with tempfile.TemporaryDirectory() as tmp:
        for n_res in args.n_res:
            r = measure(n_res, args.time, args.cut, args.seed, Path(tmp) / f"nres{n_res:g}")
            cells = [f"{r[k]:.3e} ({r[k + '_sem']:.1e})" for k in ("every_in", "snap_in", "every_out", "snap_out")]
            print(f"{n_res:5g} {r['snapshots']:5d} " + " ".join(f"{c:>22}" for c in cells) + f" {r['seen']:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
