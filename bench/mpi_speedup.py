"""Speed-up of LAMMPS on 2 MPI ranks, for the standard cell and a 4x larger one.

Usage::

    python bench/mpi_speedup.py [--time 0.2] [--repeats 2]

The larger cell doubles the inner radius and the gap (four times the area and
the particles). Prints the median wall time on 1 and 2 ranks and their ratio.
Uses the MPICH ``mpiexec`` that ``lammps[mpi]`` brings.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from shearcell import config as sc_config
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=0.2, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    cells = {"standard": {}, "4x area": {"inner_radius": 0.2, "gap": 0.3}}
    print(f"{'cell':<10} {'particles':>9} {'1 rank [s]':>11} {'2 ranks [s]':>12} {'speed-up':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, over in cells.items():
            scene = sc_config.scene_from("bench", "mpi", {**over, "time": args.time, "transient": 0.0,
                                                           "transient_method": "fixed"})
            walls: dict[int, list[float]] = {1: [], 2: []}
            for rep in range(args.repeats):
                for tasks in (1, 2):
                    work = Path(tmp) / f"{label.replace(' ', '')}{tasks}{rep}"
                    work.mkdir()
                    packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json")
                    meta = run_engine("lammps", work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps,
                                      n_atoms=packing.n, mpi="mpiexec", tasks=tasks)
                    walls[tasks].append(meta["wall_time_s"])
            one, two = statistics.median(walls[1]), statistics.median(walls[2])
            print(f"{label:<10} {packing.n:>9} {one:>11.1f} {two:>12.1f} {one / two:>9.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
