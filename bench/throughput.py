"""Throughput of the pipeline deck against leaner decks, and the analysis cost.

Usage::

    python bench/throughput.py [--time 0.3] [--repeats 3] [--solid-fraction 0.81] [--engine lammps]
    python bench/throughput.py --scales 0.5 1 2 [--time 0.2] [--repeats 2]

Renders the standard-case scene (thesis table 4.1) for a short simulated time
with each output level of ``shearcell.decks.OUTPUTS`` — ``stress`` (what the
pipeline runs), ``motion`` (atom positions only) and ``none`` (bare physics) —
runs each ``--repeats`` times serially with ``--engine``, and prints the median
atom-steps/s with its range, its ratio to the bare deck (of the medians, and
the median and range of each repeat's ratio to the bare run beside it), and
the analysis time per snapshot next to the simulation time per snapshot. The
machine is shared: medians and ratios are what to quote (``bench/deck_pieces.py``
takes the pipeline deck apart piece by piece).

With ``--scales`` it instead runs the pipeline deck on cells whose inner radius
and gap are scaled by each factor (particle count ~ factor^2) and prints, per
cell, the simulation and analysis time per snapshot: how both grow with the
particle count.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from shearcell import config as sc_config
from shearcell import engines
from shearcell.decks import OUTPUTS, write_run_inputs
from shearcell.engines import run as run_engine
from shearcell.runs import Run
from shearcell.scene import Scene
from shearcell.analysis import analyse


def scene_for(time_s: float, alpha: float, engine: str, scale: float = 1.0) -> Scene:
    base = sc_config.scene_defaults()
    return sc_config.scene_from("bench", "standard", {
        "time": time_s, "transient": 0.0, "transient_method": "fixed", "solid_fraction": alpha,
        "engine": engine, "inertia": engines.get(engine).planar_inertias[0],
        "inner_radius": scale * base["inner_radius"], "gap": scale * base["gap"]})


def scaling(args) -> int:
    """Simulation and analysis time per snapshot against the particle count."""
    print(f"{'scale':>5} {'particles':>9} {'sim/snapshot ms':>16} {'analysis/snapshot ms':>21} {'ratio %':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for scale in args.scales:
            scene = scene_for(args.time, args.solid_fraction, args.engine, scale)
            sims, anas = [], []
            for rep in range(args.repeats):
                work = Path(tmp) / f"s{scale}_{rep}"
                wall, n_atoms, _ = one_run(scene, "stress", work)
                t0 = time.perf_counter()
                _, ts, _ = analyse(Run(work))
                anas.append((time.perf_counter() - t0) / len(ts))
                sims.append(wall / len(ts))
            sim, ana = statistics.median(sims), statistics.median(anas)
            print(f"{scale:5g} {n_atoms:9d} {sim * 1e3:16.1f} {ana * 1e3:21.1f} {100 * ana / sim:8.1f}")
    return 0


def one_run(scene: Scene, outputs: str, work: Path) -> tuple[float, int, int]:
    work.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json", outputs)
    meta = run_engine(scene.engine, work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps,
                      n_atoms=packing.n)
    return meta["wall_time_s"], packing.n, scene.n_steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=0.3, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    ap.add_argument("--engine", choices=("lammps", "liggghts"), default="lammps")
    ap.add_argument("--scales", type=float, nargs="+", help="cell scale factors (particle-count scaling)")
    args = ap.parse_args(argv)
    if args.scales:
        return scaling(args)
    scene = scene_for(args.time, args.solid_fraction, args.engine)
    results: dict[str, list[float]] = {k: [] for k in OUTPUTS}
    analysis: list[float] = []
    n_snap = 0
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):
            for outputs in OUTPUTS:  # interleaved, so drifts in machine load hit all alike
                work = Path(tmp) / f"{outputs}{rep}"
                wall, n_atoms, n_steps = one_run(scene, outputs, work)
                results[outputs].append(n_atoms * n_steps / wall)
                if outputs == "stress":
                    t0 = time.perf_counter()
                    bins, ts, _ = analyse(Run(work))
                    analysis.append(time.perf_counter() - t0)
                    n_snap = len(ts)
    bare = statistics.median(results["none"])
    print(f"{scene.engine}: {n_atoms} particles, {n_steps} steps of {scene.timestep:.4g} s, "
          f"{n_snap} snapshots, {args.repeats} repeats (median)")
    print(f"{'outputs':<8} {'atom-steps/s':>14} {'min':>10} {'max':>10} {'vs bare':>8} {'paired':>7} {'range':>13}")
    for outputs in OUTPUTS:
        med = statistics.median(results[outputs])
        # the ratio of each repeat's run to the bare run next to it: a drift in
        # the machine's load between repeats cancels in it
        paired = [a / b for a, b in zip(results[outputs], results["none"])]
        print(f"{outputs:<8} {med:14.4g} {min(results[outputs]):10.4g} {max(results[outputs]):10.4g} "
              f"{med / bare:8.3f} {statistics.median(paired):7.3f} {min(paired):6.3f}-{max(paired):<6.3f}")
    sim_per_snap = n_atoms * n_steps / statistics.median(results["stress"]) / max(n_snap, 1)
    ana_per_snap = statistics.median(analysis) / max(n_snap, 1)
    print(f"simulation per snapshot {sim_per_snap * 1e3:.1f} ms, analysis per snapshot "
          f"{ana_per_snap * 1e3:.1f} ms ({100 * ana_per_snap / sim_per_snap:.1f} % of simulation)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
