"""Time to answer: wall time until a run is steady and its targets are met, against the bare engine.

Usage::

    python bench/time_to_target.py [--engine lammps] [--alphas 0.73 0.77 0.81]
                                   [--target-sigma-T 0.05] [--target-torque 0.05]
                                   [--budget 60] [--segment 1] [--no-bare]

For each solid fraction it renders the standard-case cell (thesis table 4.1)
with the accuracy targets, runs it as the pipeline does (segments, a decision
after each: ``shearcell.accuracy``), and prints the simulated time and wall
time it took, why it stopped and the errors achieved; then the bare deck
(``outputs none``: the physics without any output) for the same simulated
time, and the ratio. Runs go one after the other (the machine is shared: quote
the ratio, and rerun both in one invocation when comparing).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from shearcell import accuracy, engines
from shearcell import config as sc_config
from shearcell.decks import write_run_inputs
from shearcell.rundir import read_scene


def _scene(alpha: float, engine: str, over: dict):
    return sc_config.scene_from("bench", f"alpha{alpha:g}", {
        "solid_fraction": alpha, "engine": engine, "inertia": engines.get(engine).planar_inertias[0], **over})


def adaptive(alpha: float, args, work: Path) -> dict:
    """One adaptive pipeline run: simulated time, wall time, why it stopped, achieved errors."""
    scene = _scene(alpha, args.engine, {"time": args.budget, "target_sigma_T": args.target_sigma_T,
                                        "target_torque": args.target_torque, "segment_time": args.segment,
                                        "min_time": args.min_time})
    work.mkdir(parents=True)
    write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json",
                     resume_path=work / "resume.lmp")
    record = read_scene(work / "scene.json")
    control = accuracy.Controller.for_run(record, work, f"{args.engine} alpha {alpha:g}")
    t0 = time.perf_counter()
    meta = engines.run(args.engine, work, "deck.lmp", work / "simulate.log", n_steps=scene.n_steps,
                       n_atoms=record["packing"]["n_particles"], meta_path=work / "run.json",
                       resume_deck="resume.lmp", control=control, label=f"{args.engine} alpha {alpha:g}")
    wall = time.perf_counter() - t0
    last = meta["accuracy"]["segments"][-1]
    return {"alpha": alpha, "n_atoms": record["packing"]["n_particles"],
            "simulated_s": meta["n_steps"] * scene.timestep, "wall_s": wall,
            "stopped_because": meta["accuracy"]["stopped_because"], "segments": len(meta["accuracy"]["segments"]),
            "achieved": {k: v["rel_error"] for k, v in last["targets"].items()}}


def bare(alpha: float, simulated: float, args, work: Path) -> float:
    """Wall time of the bare deck (no output) for ``simulated`` seconds."""
    scene = _scene(alpha, args.engine, {"time": simulated, "transient": 0.0, "transient_method": "fixed"})
    work.mkdir(parents=True)
    packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json", outputs="none")
    t0 = time.perf_counter()
    engines.run(args.engine, work, "deck.lmp", work / "simulate.log", n_steps=scene.n_steps, n_atoms=packing.n,
                label=f"{args.engine} alpha {alpha:g} bare")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--engine", default="lammps", choices=sorted(engines.ENGINES))
    p.add_argument("--alphas", type=float, nargs="+", default=[0.73, 0.77, 0.81])
    p.add_argument("--target-sigma-T", type=float, default=0.05)
    p.add_argument("--target-torque", type=float, default=0.05)
    p.add_argument("--budget", type=float, default=60.0, help="most simulated time per run [s]")
    p.add_argument("--segment", type=float, default=1.0, help="simulated time between decisions [s]")
    p.add_argument("--min-time", type=float, default=2.0)
    p.add_argument("--no-bare", action="store_true", help="skip the bare-engine runs")
    p.add_argument("--json", type=Path, help="also write the rows to this file")
    args = p.parse_args(argv)
    rows = []
    print(f"{'alpha':>5} {'atoms':>5} {'simulated s':>11} {'wall s':>7} {'bare s':>7} {'ratio':>5} "
          f"{'segments':>8}  stopped because; achieved")
    with tempfile.TemporaryDirectory(prefix="time_to_target-") as tmp:
        for alpha in args.alphas:
            row = adaptive(alpha, args, Path(tmp) / f"a{alpha:g}")
            row["bare_s"] = None if args.no_bare else bare(alpha, row["simulated_s"], args, Path(tmp) / f"b{alpha:g}")
            rows.append(row)
            ratio = f"{row['wall_s'] / row['bare_s']:5.2f}" if row["bare_s"] else "    -"
            bare_s = f"{row['bare_s']:7.1f}" if row["bare_s"] else "      -"
            got = ", ".join(f"{k} {100 * v:.2f} %" if v is not None else f"{k} n/a"
                            for k, v in row["achieved"].items())
            print(f"{alpha:5.2f} {row['n_atoms']:5d} {row['simulated_s']:11.2f} {row['wall_s']:7.1f} {bare_s} "
                  f"{ratio} {row['segments']:8d}  {row['stopped_because']}; {got}", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"engine": args.engine, "rows": rows}, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
