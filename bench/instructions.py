"""What each optional piece of the pipeline deck costs, counted in instructions instead of timed.

Usage::

    python bench/instructions.py [--steps 4500] [--settle 2] [--solid-fraction 0.81] [--engine lammps] [--top 8]

On a shared machine single timings of the same deck scatter by ±15 %, more
than the few percent the outputs cost (``bench/deck_pieces.py``). The number
of instructions a deterministic run executes does not depend on the machine's
load: this script renders the decks of ``bench/deck_pieces.py`` (the pipeline
deck, each optional piece removed in turn, the bare deck), from the packing or
(``--settle S``, default 2 s) from a sheared restart, runs each once under
valgrind's callgrind for ``--steps`` steps and counts the instructions
executed inside the time-step loop (``Verlet::run``: the set-up of the run and
the regroupings between its segments, the same in every deck, are left out).
Printed per deck: instructions per atom-step, the bare deck's count over the
deck's (the throughput ratio, if time were proportional to instructions) and,
per deck, the functions that account for most of its excess over the bare
deck.

Instructions are not time: memory traffic (the per-atom arrays a piece
writes) costs more per instruction than the pair loop's arithmetic, so this is
the attribution, the timings are the verdict. The decks run the same
trajectory for these few thousand steps (they part after about 9000, see
``bench/deck_pieces.py``), so the pair work is the same in all and the
differences are the pieces'. Callgrind runs about 50x slower than the engine:
the default 4500 steps (one snapshot interval of the standard case, 1704
particles) take about 2 minutes per deck on a 2 GHz core.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from deck_pieces import timed_decks, variants
from throughput import scene_for

from shearcell import engines
from shearcell.engines import engine_environment

#: callgrind counts only inside this function (and what it calls): the time-step loop
LOOP_FUNCTION = "*Verlet::run*"


def engine_binary(engine: str) -> tuple[list[str], dict[str, str]]:
    """The engine's native executable and its environment (valgrind cannot follow the ``lmp`` Python wrapper)."""
    try:
        return engines.get(engine).native_executable(), engine_environment()
    except engines.EngineError as err:
        raise SystemExit(f"bench: {err}") from None


def count(deck: str, data: bytes, work: Path, engine: str) -> tuple[int, dict[str, int]]:
    """Run ``deck`` under callgrind in ``work``; the loop's total instructions and those per function (self cost)."""
    work.mkdir()
    (work / "atoms.data").write_bytes(data)
    (work / "deck.in").write_text(deck, encoding="utf-8")
    binary, env = engine_binary(engine)
    out = work / "callgrind.out"
    proc = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                           f"--toggle-collect={LOOP_FUNCTION}", *binary, "-in", "deck.in", "-log", "log.bench",
                           "-screen", "none"], cwd=work, env=env, capture_output=True, text=True, encoding="utf-8",
                          errors="replace")
    log = (work / "log.bench").read_text(encoding="utf-8", errors="replace") if (work / "log.bench").exists() else ""
    if not out.exists() or "Loop time" not in log:
        raise SystemExit(f"bench: the deck in {work.name} did not run under valgrind (exit {proc.returncode}):\n"
                         + (log or proc.stderr)[-2000:])
    total = re.search(r"^(?:summary|totals): +(\d+)", out.read_text(encoding="utf-8", errors="replace"), re.M)
    table = subprocess.run(["callgrind_annotate", "--threshold=100", str(out)], capture_output=True,
                           text=True, encoding="utf-8", errors="replace").stdout
    functions: dict[str, int] = {}
    for ir, name in re.findall(r"^\s*([\d,]+) \([ \d.]+%\)\s+(\S.*?)(?: \[.*\])?$", table, re.M):
        if name != "PROGRAM TOTALS":
            key = name.split(":", 1)[-1]
            functions[key] = functions.get(key, 0) + int(ir.replace(",", ""))
    return int(total.group(1)), functions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=4500, help="time steps per run")
    ap.add_argument("--settle", type=float, default=2.0,
                    help="simulated seconds of shear before the counted runs (0: from the packing)")
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    ap.add_argument("--engine", choices=("lammps", "liggghts"), default="lammps")
    ap.add_argument("--top", type=int, default=6, help="functions listed per deck")
    args = ap.parse_args(argv)
    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        raise SystemExit("bench: valgrind not found (apt-get install valgrind)")
    scene = scene_for(1.0, args.solid_fraction, args.engine)
    with tempfile.TemporaryDirectory() as tmp:
        inputs = Path(tmp) / "inputs"
        packing, start, pipeline, bare = timed_decks(scene, inputs, args.steps, args.settle)
        decks = variants(args.engine, pipeline, bare)
        data = (inputs / "atoms.data").read_bytes()
        counts = {}
        for name, deck in decks.items():
            print(f"  {name}: callgrind, {args.steps} steps", file=sys.stderr)
            counts[name] = count(deck, data, Path(tmp) / name, args.engine)
    atom_steps = packing.n * args.steps
    base_total, base_functions = counts["bare"]
    print(f"{args.engine}: {packing.n} particles, {args.steps} steps from step {start}, instructions in the loop")
    print(f"{'deck':<10} {'instructions':>14} {'per atom-step':>14} {'bare / deck':>12}")
    for name, (total, _) in counts.items():
        print(f"{name:<10} {total:14.4e} {total / atom_steps:14.1f} {base_total / total:12.4f}")
    for name, (total, functions) in counts.items():
        if name == "bare":
            continue
        excess = {f: n - base_functions.get(f, 0) for f, n in functions.items()}
        top = sorted(excess.items(), key=lambda kv: -kv[1])[:args.top]
        print(f"\n{name}: {total - base_total:+.4e} instructions against bare ({100 * (total / base_total - 1):+.2f} %); "
              "largest excesses by function (self cost):")
        for f, n in top:
            print(f"  {100 * n / base_total:+6.2f} %  {f[:110]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
