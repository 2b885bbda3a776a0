"""Ring torque from every step, from the pipeline's samples and from the snapshots alone.

Usage::

    python bench/ring_torque.py [--n-res 50 12] [--time 6] [--cut 2] [--seed 1]

Next to a dilute layer at the inner ring few snapshots catch a ring contact
at all, and those few carry impulses 100x the mean: read at the snapshots, the
ring torque is a rare-event estimate. Since shearcell 0.3.0 the pipeline deck
samples it once per collision time (``Scene.torque_every`` steps) and writes
the interval means to ``ring_torque.dat``. This benchmark renders the
trade-off study's cell (alpha = 0.77, LAMMPS) for each n_res, adds to the
deck a fix ave/time over every step and one at the snapshots only, runs it,
and prints after ``--cut`` seconds the mean torque of each ring from every
step, from the pipeline's samples and from the snapshots, with standard errors
of the mean over the snapshot intervals, and the share of snapshots that see
any inner-ring torque.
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

#: Added before the deck's progress output: the deck's own ring torques
#: (compute ring_torque) averaged over every step between snapshots
#: (ringavg.dat) and taken at the snapshots only (ringinst.dat).
DIAGNOSTIC = """
# ---- diagnostic (bench/ring_torque.py): ring torques at every step and at the snapshots
fix             ringavg all ave/time 1 ${n_sample} ${n_sample} c_ring_torque[1] c_ring_torque[2] file ringavg.dat
fix             ringinst all ave/time ${n_sample} 1 ${n_sample} c_ring_torque[1] c_ring_torque[2] file ringinst.dat
"""
ANCHOR = "# progress: simulated time"


def measure(n_res: float, time_s: float, cut: float, seed: int, work: Path) -> dict[str, float]:
    """Run one diagnostic deck and return the ring torques from every step and from the snapshots."""
    scene = sc_config.scene_from("bench", f"nres{n_res:g}", {
        "solid_fraction": 0.77, "time": time_s, "n_res": n_res, "seed": seed,
        "transient": 0.0, "transient_method": "fixed"})
    work.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json", "stress")
    deck = (work / "deck.lmp").read_text(encoding="utf-8")
    if ANCHOR not in deck:
        raise RuntimeError("the deck has no progress section to put the diagnostic before")
    (work / "deck.lmp").write_text(deck.replace(ANCHOR, DIAGNOSTIC + "\n" + ANCHOR), encoding="utf-8")
    meta = run_engine(scene.engine, work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps, n_atoms=packing.n)
    every, inst = np.loadtxt(work / "ringavg.dat"), np.loadtxt(work / "ringinst.dat")
    piped = np.loadtxt(work / "ring_torque.dat")
    n = min(len(every), len(inst), len(piped))
    keep = every[:n, 0] * scene.timestep > cut
    every, inst, piped = every[:n][keep], inst[:n][keep], piped[:n][keep]

    def mean_sem(x: np.ndarray) -> tuple[float, float]:
        return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))

    out = {"n_res": n_res, "snapshots": int(keep.sum()), "wall_s": meta["wall_time_s"],
           "seen": float(np.mean(inst[:, 1] != 0)), "stride": scene.torque_every}
    for key, col in (("in", 1), ("out", 2)):
        out[f"every_{key}"], out[f"every_{key}_sem"] = mean_sem(every[:, col])
        out[f"pipe_{key}"], out[f"pipe_{key}_sem"] = mean_sem(piped[:, col])
        out[f"snap_{key}"], out[f"snap_{key}_sem"] = mean_sem(inst[:, col])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-res", type=float, nargs="+", default=[50, 12])
    ap.add_argument("--time", type=float, default=6.0, help="simulated time per run [s]")
    ap.add_argument("--cut", type=float, default=2.0, help="average after this time [s]")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print(f"{'n_res':>5} {'snaps':>5} {'stride':>6} {'T_in every step':>22} {'T_in pipeline':>22} "
          f"{'T_in at snapshots':>22} {'T_out every step':>22} {'T_out pipeline':>22} {'seen':>5}  [N m, (sem)]")
    with tempfile.TemporaryDirectory() as tmp:
        for n_res in args.n_res:
            r = measure(n_res, args.time, args.cut, args.seed, Path(tmp) / f"nres{n_res:g}")
            cells = [f"{r[k]:.3e} ({r[k + '_sem']:.1e})" for k in ("every_in", "pipe_in", "snap_in", "every_out",
                                                                    "pipe_out")]
            print(f"{n_res:5g} {r['snapshots']:5d} {r['stride']:6d} " + " ".join(f"{c:>22}" for c in cells)
                  + f" {r['seen']:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
