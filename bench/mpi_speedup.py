"""Speed-up of LAMMPS and LIGGGHTS on 2 MPI ranks, for the standard cell and a 4x larger one.

Usage::

    python bench/mpi_speedup.py [--time 0.2] [--repeats 2] [--engines lammps liggghts]

The larger cell doubles the inner radius and the gap (four times the area and
the particles). Each engine runs its benchmark inertia (the first of
``planar_inertias``: sphere on LAMMPS, disc on LIGGGHTS). Serial and 2-rank
runs are interleaved; prints the median wall time on 1 and 2 ranks and their
ratio, and the machine's load average before and after (2-rank runs suffer
most from other processes on the cores). ``mpi=mpiexec`` goes through the engine's adapter, as in the workflow:
the MPICH ``mpiexec`` that ``lammps[mpi]`` brings for LAMMPS, Debian's
``mpirun.openmpi`` for LIGGGHTS; the runner checks that each 2-rank run's log
says ``on 2 procs``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from shearcell import config as sc_config
from shearcell import engines
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine

CELLS = {"standard": {}, "4x area": {"inner_radius": 0.2, "gap": 0.3}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=0.2, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--engines", nargs="+", default=list(engines.ENGINES), choices=list(engines.ENGINES))
    args = ap.parse_args(argv)
    print(f"load average (1, 5, 15 min) before: {' '.join(f'{x:.1f}' for x in os.getloadavg())} "
          f"on {os.cpu_count()} CPUs", flush=True)
    print(f"{'engine':<9} {'cell':<9} {'particles':>9} {'1 rank [s]':>11} {'2 ranks [s]':>12} {'speed-up':>9}",
          flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for label, over in CELLS.items():
            for engine in args.engines:
                inertia = engines.get(engine).planar_inertias[0]
                scene = sc_config.scene_from("bench", "mpi", {**over, "engine": engine, "inertia": inertia,
                                                               "time": args.time, "transient": 0.0,
                                                               "transient_method": "fixed"})
                walls: dict[int, list[float]] = {1: [], 2: []}
                for rep in range(args.repeats):
                    for tasks in (1, 2):
                        work = Path(tmp) / f"{engine}{label.replace(' ', '')}{tasks}{rep}"
                        work.mkdir()
                        packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data",
                                                   work / "scene.json")
                        meta = run_engine(engine, work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps,
                                          n_atoms=packing.n, mpi="mpiexec", tasks=tasks)
                        walls[tasks].append(meta["wall_time_s"])
                one, two = statistics.median(walls[1]), statistics.median(walls[2])
                print(f"{engine:<9} {label:<9} {packing.n:>9} {one:>11.1f} {two:>12.1f} {one / two:>9.2f}",
                      flush=True)
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
