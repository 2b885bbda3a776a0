"""What each optional piece of the pipeline deck costs: the deck taken apart.

Usage::

    python bench/deck_pieces.py [--steps 18000] [--repeats 3] [--solid-fraction 0.81] [--engine lammps]

Renders the standard case (thesis table 4.1, as ``bench/throughput.py``) with
the pipeline's outputs (``stress``) and bare (``none``), and derives from the
rendered pipeline deck, by removing lines and keywords, the decks in between:

1. ``pipeline``   the deck the workflow runs;
2. ``-profiles``  without the time-averaged radial profiles (LAMMPS ``profiles.dat``,
   LIGGGHTS ``profile_atoms.dump``);
3. ``-circle``    and without the circle torque's chunk sums (``circle_torque.dat``; LAMMPS only);
4. ``-torque``    and without the ring-torque sampling (``ring_torque.dat``);
5. ``-contacts``  and without the walls' per-atom contact data (LAMMPS
   ``contacts``, LIGGGHTS ``store_force``) and its dump columns;
6. ``-stress``    and without stress/atom, the pair computes and the contact
   dump (an atom dump of positions and restart files are left);
7. ``bare``       the renderer's ``none`` deck.

Each is run ``--repeats`` times for ``--steps`` steps, interleaved, with the
engine's own command line in the rendered folder. Printed per deck: the median
loop time (the engine's ``Loop time``, summed over the segments in which the
LAMMPS deck runs), atom-steps/s and its ratio to the bare deck, and the ranges
of the output and pair-force shares of the loop time from the engine's timing
breakdown (for the LAMMPS deck, which runs in segments, summed over the
segments). With ``--settle S`` the pipeline deck first shears the cell for S
simulated seconds and writes a restart file; every deck (the renderer's
resume decks, edited as above) then continues from it: the sheared state
production runs spend their time in. The shares are read inside each run, so a
drift of the machine's speed does not move them; but the decks' trajectories
part after a few thousand steps (round-off at a dump or restart step, in a
chaotic flow), so the pair work differs a little between decks and the pair
share is an estimate, not a bound. Every removal must match the rendered deck,
or the script stops: a template change cannot silently leave a piece in.
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from throughput import scene_for

from shearcell.decks import render_deck, write_run_inputs
from shearcell.packing import Packing
from shearcell import engines
from shearcell.engines import command, resume

#: (pattern, replacement) edits per engine and step, applied cumulatively to the
#: pipeline deck; a pattern that matches nothing is an error.
EDITS: dict[str, list[tuple[str, list[tuple[str, str]]]]] = {
    "lammps": [
        # the time-averaged radial profiles (profiles.dat)
        ("-profiles", [(r"(?m)^(variable +(R_mid|p_\w+)|fix +(p_cache|profiles)) .*\n", "")]),
        # the circle torque's chunk sums (circle_torque.dat)
        ("-circle", [(r"(?m)^(variable +(n_chunk|tz_axis)|compute +chunk_\w+|fix +circle) .*\n", "")]),
        ("-torque", [(r"(?m)^variable +tz_\w+ atom .*\n", ""), (r"(?m)^compute +ring_torque\w* .*\n", ""),
                     (r"(?m)^fix +ring_torque\w* .*\n", "")]),
        # the rings' forces (fix store/force, in place of the walls' per-atom contact arrays)
        ("-contacts", [(r"(?m)^fix +ring_f0 .*\n", ""), (r"(?m)^variable +f[xy]_ring .*\n", ""),
                       (r" v_f[xy]_ring", "")]),
        ("-stress", [(r"(?m)^compute +(stress|pair_ids|pair_f) .*\n", ""),
                     (r"(?m)^dump(_modify)? +contacts .*\n", ""), (r" c_stress\[\d\]", ""), (r" tqz", "")]),
    ],
    "liggghts": [
        # the time-averaged radial profiles per particle (profile_atoms.dump)
        ("-profiles", [(r"(?m)^(variable +(n_profile|n_pr_rep|R_mid|p_\w+)|fix +(p_cache|p_ave)"
                         r"|dump(_modify)? +profile_atoms|run +0 post no)( .*)?\n", "")]),
        ("-torque", [(r"(?m)^variable +tz_\w+ atom .*\n", ""), (r"(?m)^compute +(ring_torque|radius) .*\n", ""),
                     (r"(?m)^fix +ring_torque .*\n", "")]),
        # the atom dump's explicit format (one per column) goes with the columns
        ("-contacts", [(r" store_force yes", ""), (r" f_force_wall_\w+\[\d\]", ""),
                       (r'(?m)^(dump_modify +atoms) format "[^"]*"', r"\1")]),
        ("-stress", [(r"(?m)^compute +(stress|pair_f) .*\n", ""),
                     (r"(?m)^dump(_modify)? +contacts .*\n", ""), (r" c_stress\[\d\]", ""), (r" tqz", "")]),
    ],
}

_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+)", re.M)


def _share(log: str, section: str) -> float:
    """Percent of the loop time in one row of the timing breakdown (LAMMPS or LIGGGHTS format).

    A LAMMPS run in segments prints a breakdown per segment (with ``post
    yes``): their average-time column is summed against the summed loop time.
    """
    rows = {"Output": ("Output", "Outpt"), "Pair": ("Pair", "Pair")}[section]
    new = re.findall(rf"^{rows[0]}\s*\|\s*[0-9.eE+-]+\s*\|\s*([0-9.eE+-]+)\s*\|", log, re.M)
    if new:
        return 100.0 * sum(map(float, new)) / loop_time(log)
    old = re.findall(rf"^{rows[1]}\s+time \(%\) = [0-9.eE+-]+ \(([0-9.]+)\)", log, re.M)
    return float(old[-1]) if old else float("nan")


def settle(scene, inputs: Path, seconds: float) -> int:
    """Shear the packed cell in ``inputs`` for ``seconds`` with its pipeline deck; the step of the restart file.

    The restart file is ``inputs/restart.<step>.bin``; the renderer's resume
    decks continue from it (see :func:`resumed`).
    """
    steps = scene.sample_every * max(1, math.ceil(seconds / (scene.sample_every * scene.timestep)))
    deck = with_steps((inputs / "deck.lmp").read_text(encoding="utf-8"), steps)
    deck, n = re.subn(r"(?m)^(variable +n_restart +equal) +\d+", rf"\g<1> {steps}", deck)
    if n != 1:
        raise SystemExit("bench: no 'variable n_restart equal' line in the deck")
    (inputs / "settle.lmp").write_text(deck, encoding="utf-8")
    print(f"  settling: {steps} steps ({seconds:g} s)", file=sys.stderr)
    subprocess.run(command(scene.engine, "settle.lmp", log="log.settle") + ["-screen", "none"], cwd=inputs,
                   capture_output=True, text=True, encoding="utf-8", errors="replace")
    resume.seal_restarts(inputs)  # the deck writes its restart files as parts; the engine has ended
    if not (inputs / resume.restart_name(steps)).exists():
        raise SystemExit("bench: the settling run wrote no restart file; see its log:\n"
                         + (inputs / "log.settle").read_text(encoding="utf-8", errors="replace")[-2000:])
    return steps


def resumed(scene, outputs: str, inputs: Path, start: int, steps: int) -> str:
    """The resume deck of ``outputs`` that runs ``steps`` steps on from ``inputs/restart.<start>.bin``."""
    deck = with_steps(render_deck(scene, outputs, resume=True), start + steps)
    return deck.replace("${restart_file}", str(inputs / resume.restart_name(start)))


def timed_decks(scene, inputs: Path, steps: int, seconds: float) -> tuple[Packing, int, str, str]:
    """Pack ``scene`` into ``inputs`` and render the pipeline and bare decks to time for ``steps`` steps.

    With ``seconds`` > 0 the cell is first sheared that long (:func:`settle`)
    and both decks continue from the restart; otherwise they start from the
    packing. Returns the packing, the start step and the two decks.
    """
    segment = engines.get(scene.engine).run_segment(scene)
    if steps % segment:
        raise SystemExit(f"bench: --steps must be a multiple of {segment} (the deck's run segment)")
    packing = write_run_inputs(scene, inputs / "deck.lmp", inputs / "atoms.data", inputs / "scene.json")
    if seconds > 0:
        start = settle(scene, inputs, seconds)
        return packing, start, *(resumed(scene, out, inputs, start, steps) for out in ("stress", "none"))
    return packing, 0, *(with_steps(deck, steps) for deck in
                         ((inputs / "deck.lmp").read_text(encoding="utf-8"), render_deck(scene, "none")))


def with_steps(deck: str, steps: int) -> str:
    """The deck with its run length set to ``steps``."""
    out, n = re.subn(r"(?m)^(variable +n_steps +equal) +\d+", rf"\g<1> {steps}", deck)
    if n != 1:
        raise SystemExit("bench: no 'variable n_steps equal' line in the deck")
    return out


def variants(engine: str, pipeline: str, bare: str) -> dict[str, str]:
    """The decks between the pipeline deck and the bare one, each piece removed in turn."""
    out = {"pipeline": pipeline}
    deck = pipeline
    for name, edits in EDITS[engine]:
        for pattern, repl in edits:
            deck, n = re.subn(pattern, repl, deck)
            if n == 0:
                raise SystemExit(f"deck_pieces: '{pattern}' ({name}) matches nothing in the {engine} deck")
        out[name] = deck
    out["bare"] = bare
    return out


def _span(values: list[float], digits: int) -> str:
    """'min-max' of the shares, or '-' where the runs gave none."""
    if any(math.isnan(v) for v in values):
        return "-"
    return f"{min(values):.{digits}f}-{max(values):.{digits}f}"


def loop_time(log: str) -> float | None:
    """The engine's loop time [s], summed over the segments of a ``run ... every`` run; None if it did not run."""
    found = _LOOP.findall(log)
    return sum(map(float, found)) if found else None


def time_decks(engine: str, decks: dict[str, str], data: bytes, repeats: int, tmp: Path
               ) -> tuple[dict[str, list[float]], dict[str, list[float]], dict[str, list[float]]]:
    """Run each deck ``repeats`` times, interleaved; per deck the loop times [s] and output and pair shares [%].

    The shares come from the engine's timing breakdown: the LAMMPS deck's
    ``run ... every`` is switched to ``post yes``, so that every segment
    prints its own (the same few lines per segment in every deck).
    """
    for name, deck in decks.items():
        work = tmp / name
        work.mkdir()
        (work / "atoms.data").write_bytes(data)
        (work / "deck.lmp").write_text(deck.replace(" pre no post no every ", " pre no post yes every "),
                                       encoding="utf-8")
    loop: dict[str, list[float]] = {k: [] for k in decks}
    output: dict[str, list[float]] = {k: [] for k in decks}
    pair: dict[str, list[float]] = {k: [] for k in decks}
    for rep in range(repeats):
        for name in decks:  # interleaved, so drifts in machine load hit all alike
            work = tmp / name
            for old in work.glob("restart.*"):
                old.unlink()
            proc = subprocess.run(command(engine, "deck.lmp", log="log.bench") + ["-screen", "none"],
                                  cwd=work, capture_output=True, text=True, encoding="utf-8", errors="replace")
            log = (work / "log.bench").read_text(encoding="utf-8", errors="replace")
            seconds = loop_time(log)
            if seconds is None:  # LIGGGHTS may exit 1 at the end; a missing loop time is the failure
                raise SystemExit(f"bench: {name} did not run (exit {proc.returncode}); see its log:\n"
                                 + log[-2000:])
            loop[name].append(seconds)
            output[name].append(_share(log, "Output"))
            pair[name].append(_share(log, "Pair"))
            print(f"  {name:<10} repeat {rep + 1}: {seconds:.2f} s", file=sys.stderr)
    return loop, output, pair


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=18000, help="time steps per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    ap.add_argument("--engine", choices=("lammps", "liggghts"), default="lammps")
    ap.add_argument("--settle", type=float, default=0.0,
                    help="simulated seconds of shear before the timed runs, which then start from a restart")
    args = ap.parse_args(argv)
    scene = scene_for(1.0, args.solid_fraction, args.engine)
    with tempfile.TemporaryDirectory() as tmp:
        # one packing for all decks; the bare deck is rendered from the same scene
        inputs = Path(tmp) / "inputs"
        packing, start, pipeline, bare = timed_decks(scene, inputs, args.steps, args.settle)
        runs = variants(args.engine, pipeline, bare)
        loop, output, pair = time_decks(args.engine, runs, (inputs / "atoms.data").read_bytes(), args.repeats,
                                        Path(tmp))
    bare = statistics.median(loop["bare"])
    print(f"{args.engine}: {packing.n} particles, {args.steps} steps from step {start}, {args.repeats} repeats "
          f"(median loop time)")
    print(f"{'deck':<10} {'loop s':>8} {'atom-steps/s':>13} {'vs bare':>8} {'output %':>12} {'pair %':>12}")
    for name in runs:
        med = statistics.median(loop[name])
        print(f"{name:<10} {med:8.2f} {packing.n * args.steps / med:13.4g} {bare / med:8.3f} "
              f"{_span(output[name], 2):>12} {_span(pair[name], 1):>12}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
