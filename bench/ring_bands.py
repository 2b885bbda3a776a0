"""What the ring bands save: LAMMPS walls that see only their bands' atoms against walls that see every atom.

Usage::

    python bench/ring_bands.py [--steps 18000] [--repeats 3] [--solid-fraction 0.81] [--settle 0]

The LAMMPS deck hands each ring's ``fix wall/gran/region`` only the atoms
within ``Lammps.band_width(scene)`` of it, regrouped every ``Lammps.band_every(scene)`` steps
(docs/engines.md). This renders the standard case (as ``bench/deck_pieces.py``)
with the pipeline's outputs and bare, derives from each the deck of shearcell
0.3 (both walls over ``all`` atoms, one unsegmented ``run``), runs the four
``--repeats`` times, interleaved, and prints the median loop time of each, the
speed-up of the bands (of the medians, and the median and range of each
repeat's ratio to its neighbour), and the pipeline/bare ratio with and without
the bands. It also checks that a banded and an every-atom deck print the same
progress line after the start (their trajectories are the same up to
round-off).

By default the timed runs start from the packing, whose first steps are not
the sheared steady state of a production run. With ``--settle S`` the
banded pipeline deck first shears the cell for S simulated seconds and
writes a restart file, and the four decks (the renderer's resume decks,
edited as above) each continue from it for ``--steps`` steps.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
from pathlib import Path

from deck_pieces import time_decks, timed_decks
from throughput import scene_for

from shearcell import engines


def every_atom(deck: str) -> str:
    """The deck with both ring walls over all atoms and one plain ``run`` (shearcell 0.3's deck)."""
    deck, n_fix = re.subn(r"(?m)^(fix +wall_(?:in|out)) ring_(?:in|out) ", r"\1 all ", deck)
    deck, n_run = re.subn(r"(?m)^(run +\$\{n_steps\}(?: upto)?) .*$", r"\1", deck)
    deck, n_halt = re.subn(r"(?m)^fix +bands .*\n", "", deck)
    if (n_fix, n_run, n_halt) != (2, 1, 1):
        raise SystemExit("ring_bands: the deck's ring walls, halt fix or run line are not where expected")
    return deck


def _first_progress(tmp: Path, name: str) -> str:
    """Step, time and kinetic energy of the first progress line after the start (a multiple of n_thermo)."""
    log = (tmp / name / "log.bench").read_text(encoding="utf-8")
    every = int(re.search(r"(?m)^variable +n_thermo +equal +(\d+)", log).group(1))
    first = None
    for ln in log.splitlines():
        parts = ln.split()
        if len(parts) == 4 and parts[0].isdigit():
            step = int(parts[0])
            first = step if first is None else first
            if step > first and step % every == 0:
                return " ".join(parts[:3])
    return f"- (no progress line at a multiple of {every} steps)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=18000, help="time steps per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    ap.add_argument("--settle", type=float, default=0.0,
                    help="simulated seconds of shear before the timed runs, which then start from a restart")
    args = ap.parse_args(argv)
    scene = scene_for(1.0, args.solid_fraction, "lammps")
    with tempfile.TemporaryDirectory() as tmp:
        inputs = Path(tmp) / "inputs"
        packing, start, pipeline, bare = timed_decks(scene, inputs, args.steps, args.settle)
        decks = {"pipeline": pipeline, "pipeline-all": every_atom(pipeline), "bare": bare, "bare-all": every_atom(bare)}
        loop, _, _ = time_decks("lammps", decks, (inputs / "atoms.data").read_bytes(), args.repeats, Path(tmp))
        same = {k: _first_progress(Path(tmp), k) for k in decks}
    med = {k: statistics.median(v) for k, v in loop.items()}
    print(f"lammps: {packing.n} particles, {args.steps} steps from step {start}, bands regrouped every "
          f"{engines.get('lammps').band_every(scene)} steps, {args.repeats} repeats (median loop time)")
    print(f"{'deck':<13} {'loop s':>8} {'atom-steps/s':>13}   first progress line (step time KE)")
    for k in decks:
        print(f"{k:<13} {med[k]:8.2f} {packing.n * args.steps / med[k]:13.4g}   {same[k]}")
    for out in ("pipeline", "bare"):
        paired = [a / b for a, b in zip(loop[f"{out}-all"], loop[out])]
        print(f"bands speed-up, {out}: {med[f'{out}-all'] / med[out]:.2f} (paired median {statistics.median(paired):.2f},"
              f" range {min(paired):.2f}-{max(paired):.2f})")
    print(f"pipeline/bare throughput: with bands {med['bare'] / med['pipeline']:.3f}, "
          f"every atom {med['bare-all'] / med['pipeline-all']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
