"""What LIGGGHTS's servo does to the outer ring: the ring made again every K steps, at a radius that does not move.

Usage::

    python bench/servo_history.py [--time 4] [--transient 1] [--solid-fraction 0.81] [--every K] [--pressure P]

LIGGGHTS 3.8.0's ring is a primitive cylinder of fixed radius, so under
``control: pressure`` its deck makes the outer cylinder again at the servo
wall's radius every ``n_servo`` steps (``Liggghts.servo_every``), and each
time the tangential history of the cylinder's contacts starts over. This
bench separates that from the wall's motion. It renders the standard case
(thesis table 4.1, as ``bench/throughput.py``) on LIGGGHTS at fixed volume
and runs, from the same packing:

1. ``fixed``     the pipeline deck (the ring keeps its contacts' history);
2. ``remade``    the same deck whose run makes the fixed ring again at its own
                 radius every K steps, with ``enforce2d`` after it, as the
                 servo deck does (K: ``--every``, by default what the servo
                 takes on this cell at ``--reference-pressure``);
3. ``servo``     with ``--pressure P``: the pipeline deck under pressure
                 control at P (its packing moves, so only its cost compares;
                 ``--no-remade`` leaves deck 2 out).

Printed per deck: the wall time of the engine, and the inner and outer ring
torques (``ring_torque.dat``, mean and block error over the samples after
``--transient``). The two fixed-ring runs part after a few thousand steps (a
chaotic flow), so their torques compare as two seeds would, and the seed
scatter of a dense flow exceeds the runs' own error bars (issue 32): the
difference over the combined error is printed, but it cannot separate the
reset from the scatter.

``--phases`` measures the reset within one trajectory instead: the remade
deck also writes both ring torques at every step, and the mean outer torque
is printed against the steps since the ring was last made again (its
contacts' history age). Without an effect of the history every phase has the
same mean; the chunk's mean against its last quarter's is the reset's
cost, and the early phases show how fast the history builds up again.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from throughput import scene_for

from shearcell import config as sc_config
from shearcell import engines, stats
from shearcell.decks import write_run_inputs
from shearcell.engines import command


def remade_every(deck: str, every: int) -> str:
    """The volume deck whose run makes the outer ring again every ``every`` steps at its radius."""
    wall = re.search(r"(?m)^fix +wall_out .*$", deck)
    run = re.search(r"(?m)^run +\$\{n_steps\}$", deck)
    if wall is None or run is None:
        raise SystemExit("bench: the deck has no 'fix wall_out' line or no plain 'run ${n_steps}' line")
    line = (f'run             ${{n_steps}} post no every {every} "echo none" "unfix wall_out" "{wall.group(0)}" '
            '"unfix plane" "fix plane all enforce2d"')
    return deck[:run.start()] + line + deck[run.end():]


def with_every_step_torques(deck: str) -> str:
    """The deck that also writes both ring torques at every step (``torque_steps.dat``), before its run."""
    run = re.search(r"(?m)^run +\$\{n_steps\} post no every", deck)
    if run is None or "compute         ring_torque all reduce sum v_tz_wall_in v_tz_wall_out" not in deck:
        raise SystemExit("bench: the remade deck has no ring-torque compute or no 'run ... every' line")
    line = "fix             every_step all ave/time 1 1 1 c_ring_torque[1] c_ring_torque[2] file torque_steps.dat\n"
    return deck[:run.start()] + line + deck[run.start():]


def phases(folder: Path, timestep: float, transient: float, every: int) -> np.ndarray:
    """Mean inner and outer torque [N m] per step since the ring was made again (rows: 1 .. every)."""
    steps = np.loadtxt(folder / "torque_steps.dat", ndmin=2)
    steps = steps[steps[:, 0] * timestep > transient]
    # a move happens after each multiple of ``every``: the step there still had the old ring (age every)
    age = (steps[:, 0].astype(np.int64) - 1) % every
    count = np.bincount(age, minlength=every)
    return np.stack([np.bincount(age, steps[:, k], minlength=every) / count for k in (1, 2)], axis=1)


def print_phases(by_age: np.ndarray) -> None:
    """The torques per step since the move, in groups of steps, over their means in the interval's last quarter."""
    every = len(by_age)
    late = by_age[3 * every // 4:].mean(axis=0)
    print(f"{'steps since the move':>22} {'inner / late':>13} {'outer / late':>13}")
    edges = sorted({1, 2, 3, 5, 10, 20, every // 4, every // 2, 3 * every // 4, every + 1})
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = by_age[lo - 1:hi - 1].mean(axis=0) / late
        print(f"{f'{lo}-{hi - 1}':>22} {m[0]:13.4f} {m[1]:13.4f}")
    whole = by_age.mean(axis=0) / late
    print(f"{'all (the chunk mean)':>22} {whole[0]:13.4f} {whole[1]:13.4f}")


def one(scene, folder: Path, edit: Callable[[str], str] | None = None) -> tuple[float, np.ndarray]:
    """Run the scene's deck in ``folder`` (``edit``: changed so first): engine wall time [s] and the torque table."""
    folder.mkdir(parents=True)
    write_run_inputs(scene, folder / "deck.lmp", folder / "atoms.data", folder / "scene.json")
    if edit is not None:
        deck = folder / "deck.lmp"
        deck.write_text(edit(deck.read_text(encoding="utf-8")), encoding="utf-8")
    t0 = time.perf_counter()
    out = subprocess.run(command(scene.engine, "deck.lmp", log="log.bench") + ["-screen", "none"], cwd=folder,
                         capture_output=True, text=True, encoding="utf-8", errors="replace")
    wall = time.perf_counter() - t0
    table = folder / "ring_torque.dat.part"
    if not table.exists():
        raise SystemExit(f"bench: {folder} wrote no ring_torque.dat.part (exit {out.returncode}; see log.bench)")
    return wall, np.loadtxt(table, ndmin=2)


def torques(table: np.ndarray, timestep: float, transient: float) -> list[stats.MeanError]:
    """Inner and outer ring torque [N m]: mean and block error over the rows after ``transient``."""
    kept = table[table[:, 0] * timestep > transient]
    return [stats.block_mean(kept[:, k]) for k in (1, 2)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=4.0, help="simulated time per run [s]")
    ap.add_argument("--transient", type=float, default=1.0, help="simulated time left out of the means [s]")
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    ap.add_argument("--every", type=int, default=None, help="steps between the ring's re-creations")
    ap.add_argument("--reference-pressure", type=float, default=10.0,
                    help="the pressure [Pa] whose servo interval is the default --every")
    ap.add_argument("--pressure", type=float, default=None, help="also run the servo deck at this pressure [Pa]")
    ap.add_argument("--no-remade", action="store_true", help="leave out the remade deck (the servo's cost only)")
    ap.add_argument("--phases", action="store_true",
                    help="only the remade deck, with the outer torque against the steps since each move")
    args = ap.parse_args(argv)
    scene = scene_for(args.time, args.solid_fraction, "liggghts")
    liggghts = engines.get("liggghts")

    def under_pressure(p: float):
        return sc_config.scene_from("bench", "servo", {**scene.parameters(), "control": "pressure", "pressure": p})

    every = args.every or liggghts.servo_every(under_pressure(args.reference_pressure))
    if every is None:
        raise SystemExit(f"bench: the servo has no interval at {args.reference_pressure:g} Pa on this cell "
                         "(Liggghts.servo_every); give --every")
    print(f"standard cell, LIGGGHTS, alpha {args.solid_fraction:g}, {args.time:g} s, means after "
          f"{args.transient:g} s; the ring made again every {every} steps ({every * scene.timestep * 1e3:.3g} ms)")
    print(f"{'deck':>8} {'wall s':>8} {'inner mN m':>18} {'outer mN m':>18}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        def remade(deck: str) -> str:
            deck = remade_every(deck, every)
            return with_every_step_torques(deck) if args.phases else deck

        runs = [("fixed", scene, None)] + ([] if args.no_remade else [("remade", scene, remade)])
        if args.phases:
            runs = [("remade", scene, remade)]
        if args.pressure is not None:
            runs.append(("servo", under_pressure(args.pressure), None))
        for name, sc, edit in runs:
            wall, table = one(sc, base / name, edit)
            if args.phases:
                print_phases(phases(base / name, sc.timestep, args.transient, every))
            inner, outer = torques(table, sc.timestep, args.transient)
            results[name] = (inner, outer)
            print(f"{name:>8} {wall:8.1f} {1e3 * inner.mean:9.3f} ± {1e3 * inner.error:6.3f} "
                  f"{1e3 * outer.mean:9.3f} ± {1e3 * outer.error:6.3f}", flush=True)
    for k, label in ((0, "inner"), (1, "outer")) if {"fixed", "remade"} <= set(results) else ():
        a, b = results["fixed"][k], results["remade"][k]
        z = (b.mean - a.mean) / float(np.hypot(a.error, b.error))
        print(f"remade - fixed, {label} torque: {1e3 * (b.mean - a.mean):+.3f} mN m "
              f"({100 * (b.mean - a.mean) / abs(a.mean):+.1f} %, z = {z:+.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
