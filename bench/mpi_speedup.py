"""Speed-up of LAMMPS and LIGGGHTS on 2 MPI ranks, and of LAMMPS on 2 OpenMP threads, for the smoke cell,
the standard cell and a 4x larger one.

Usage::

    python bench/mpi_speedup.py [--time 0.2] [--repeats 2] [--engines lammps liggghts] [--cells standard ...]

The larger cell doubles the inner radius and the gap (four times the area and
the particles); the smoke cell is the tests' (studies/smoke.yaml, at solid fraction 0.75). Each engine
runs its benchmark inertia (the first of ``planar_inertias``: sphere on LAMMPS,
disc on LIGGGHTS). The variants are interleaved; prints the median wall time of
each and its speed-up over serial, and the machine's load average before and
after (2-rank runs suffer most from other processes on the cores). Threads are
LAMMPS's OPENMP package (``package omp 2`` and ``suffix omp`` put at the top of
the bench's copy of the deck, ``OMP_NUM_THREADS=2``). ``mpi=mpiexec`` goes through the engine's adapter, as in the workflow:
the MPICH ``mpiexec`` that ``lammps[mpi]`` brings for LAMMPS, Debian's
``mpirun.openmpi`` for LIGGGHTS; the runner checks that each 2-rank run's log
says ``on 2 procs``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from shearcell import config as sc_config
from shearcell import engines
from shearcell.decks import write_run_inputs
from shearcell.engines import run as run_engine

CELLS = {"smoke": {"inner_radius": 0.05, "gap": 0.06, "solid_fraction": 0.75}, "standard": {}, "4x area": {"inner_radius": 0.2, "gap": 0.3}}
#: How each variant runs: (label, MPI ranks, OpenMP threads). LIGGGHTS 3.8 has no OPENMP package.
MODES = {"lammps": [("serial", 1, 1), ("2 threads", 1, 2), ("2 ranks", 2, 1)],
         "liggghts": [("serial", 1, 1), ("2 ranks", 2, 1)]}
#: The OPENMP package on: its styles (gran/hertz/history/omp, ...) where it has them, threads from the deck.
OMP_LINES = "package omp {threads} neigh yes\nsuffix omp\n"


def _threaded(deck: Path, threads: int) -> None:
    """Put the OPENMP package on at the top of ``deck`` (a bench copy; the pipeline's decks stay serial)."""
    text = deck.read_text(encoding="utf-8")
    deck.write_text(OMP_LINES.format(threads=threads) + text, encoding="utf-8")


def _run_threaded(engine: str, work: Path, threads: int) -> float:
    """Wall time of the deck in ``work`` on ``threads`` OpenMP threads of one rank.

    Run outside the runner: LAMMPS's ``Loop time of ... on N procs`` counts
    ranks times threads, which the runner's rank check would refuse.
    """
    _threaded(work / "deck.lmp", threads)
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    t0 = time.perf_counter()
    out = subprocess.run(engines.command(engine, "deck.lmp"), cwd=work, env=env, capture_output=True,
                         text=True, encoding="utf-8", errors="replace", check=False)
    wall = time.perf_counter() - t0
    said = f"1 MPI tasks x {threads} OpenMP threads"
    if out.returncode != 0 or said not in out.stdout:
        raise RuntimeError(f"{engine} on {threads} threads in {work}: exit {out.returncode}, no '{said}':\n"
                           + (out.stdout + out.stderr)[-2000:])
    return wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=0.2, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--engines", nargs="+", default=list(engines.ENGINES), choices=list(engines.ENGINES))
    ap.add_argument("--cells", nargs="+", default=list(CELLS), choices=list(CELLS))
    args = ap.parse_args(argv)
    print(f"load average (1, 5, 15 min) before: {' '.join(f'{x:.1f}' for x in os.getloadavg())} "
          f"on {os.cpu_count()} CPUs", flush=True)
    print(f"{'engine':<9} {'cell':<9} {'particles':>9} {'variant':<10} {'wall [s]':>9} {'speed-up':>9}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for label in args.cells:
            for engine in args.engines:
                inertia = engines.get(engine).planar_inertias[0]
                scene = sc_config.scene_from("bench", "mpi", {**CELLS[label], "engine": engine, "inertia": inertia,
                                                               "time": args.time, "transient": 0.0,
                                                               "transient_method": "fixed"})
                walls: dict[str, list[float]] = {mode: [] for mode, _, _ in MODES[engine]}
                for rep in range(args.repeats):
                    for mode, ranks, threads in MODES[engine]:  # interleaved: drifts of the load hit all alike
                        work = Path(tmp) / f"{engine}{label.replace(' ', '')}{mode.replace(' ', '')}{rep}"
                        work.mkdir()
                        packing = write_run_inputs(scene, work / "deck.lmp", work / "atoms.data",
                                                   work / "scene.json")
                        if threads > 1:
                            walls[mode].append(_run_threaded(engine, work, threads))
                            continue
                        meta = run_engine(engine, work, "deck.lmp", work / "engine.log", n_steps=scene.n_steps,
                                          n_atoms=packing.n, mpi="mpiexec", tasks=ranks)
                        walls[mode].append(meta["wall_time_s"])
                serial = statistics.median(walls["serial"])
                for mode, values in walls.items():
                    wall = statistics.median(values)
                    print(f"{engine:<9} {label:<9} {packing.n:>9} {mode:<10} {wall:>9.1f} {serial / wall:>9.2f}",
                          flush=True)
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
