"""Are the snapshot steps ordinary steps of the trajectory? (issue 32, item 5)

Usage::

    python bench/snapshot_steps.py [--time 4] [--seeds 1 2 3] [--out DIR]

Every snapshot step of a planar LAMMPS run ends a ``run ... pre no every
${n_band}`` segment (the ring bands' regrouping) and is a dump step. This
renders a small dense cell (288 monodisperse grains, R_in 0.05 m, gap 0.06 m,
alpha 0.75 triangular, Omega 10 rad/s; a snapshot and a segment end every 156
steps, a profile sample every 12), adds to each deck an every-step record of
the whole gap's force-moment trace (``trace.dat``: the pair virial of
``stress/atom`` plus the ring contacts' f_r times lever, what the two routes
compare), and runs the pipeline deck for each seed and, for the first seed,
the deck in one piece (both ring walls over every atom, no regrouping, no band
alarm), with segment ends every 100 steps (off the snapshot steps), with
``pre yes``, with the contacts dump every 312 steps, and with the walls over
every atom but segmented. It prints

1. for each variant, the first step at which its trace differs from the
   pipeline deck's (same seed) by more than 0, 1e-9, 1e-6, 1e-3 of the mean
   trace (the file has 12 digits);
2. for each run, after the first second, each snapshot step's trace against
   the mean of all 156 steps of its interval and against its 13 profile
   samples (block mean in % of the mean |trace|, positive = the snapshot
   reads higher), and summary.json's ``routes`` (the pipeline's paired test);
3. how heavy-tailed the every-step trace is (relative sd, skewness, median
   over mean, the share of the mean carried by the top 1 % of steps).

With ``--reuse`` the runs already in ``--out`` are analysed again, not run.

One run of 4 s takes 0.5-1.5 min on one core.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow"))

from shearcell import atomic, load_run, stats  # noqa: E402
from shearcell import config as sc_config  # noqa: E402
from shearcell.analysis.run import RunAnalysis  # noqa: E402
from shearcell.decks import write_run_inputs  # noqa: E402
from shearcell.engines import run as run_engine  # noqa: E402

SCENE = dict(inner_radius=0.05, gap=0.06, solid_fraction=0.75, omega=10.0, sample_interval=0.002, n_bins=6)

TRACE = """# every-step record of the whole gap's force-moment trace (bench/snapshot_steps.py)
compute         d_vir all reduce sum c_stress[1] c_stress[2]
variable        d_ring atom v_p_fr*v_p_lev
compute         d_ring all reduce sum v_d_ring
fix             d_tr all ave/time 1 1 1 c_d_vir[1] c_d_vir[2] c_d_ring format " %.12g" file trace.dat
"""

WALLS_ON_ALL = (re.compile(r"(?m)^(fix +wall_(?:in|out)) ring_(?:in|out) "), r"\1 all ")


def edit(deck: str, variant: str) -> str:
    """The pipeline deck changed as the variant says, with the every-step trace before its run line."""
    if variant in ("whole", "walls_on_all"):
        deck, n = WALLS_ON_ALL[0].subn(WALLS_ON_ALL[1], deck)
        assert n == 2
    if variant == "whole":
        deck, n = re.subn(r"(?m)^fix +bands .*\n", "", deck)
        assert n == 1
        deck, n = re.subn(r"(?m)^(run +\$\{n_steps\}) pre no post no every .*$", r"\1", deck)
        assert n == 1
    elif variant == "every100":
        deck = deck.replace("every ${n_band} ", "every 100 ")
    elif variant == "pre_yes":
        deck = deck.replace(" pre no post no every ", " pre yes post no every ")
    elif variant == "contacts312":
        deck = deck.replace("local ${n_sample} contacts.dump.part", "local 312 contacts.dump.part")
    lines = deck.splitlines()
    i = max(k for k, line in enumerate(lines) if line.startswith("run "))
    return "\n".join(lines[:i] + TRACE.splitlines() + lines[i:]) + "\n"


def simulate(run_dir: Path, time: float, seed: int, variant: str) -> bool:
    """Render, edit and run one deck; whether the run ended as planned (the contacts312 dump does not)."""
    scene = sc_config.scene_from("bench", "r", {**SCENE, "time": time, "seed": seed})
    run_dir.mkdir(parents=True, exist_ok=True)
    packing = write_run_inputs(scene, run_dir / "deck.lmp", run_dir / "atoms.data", run_dir / "scene.json")
    deck = run_dir / "deck.lmp"
    deck.write_text(edit(deck.read_text(encoding="utf-8"), variant), encoding="utf-8")
    record = json.loads((run_dir / "scene.json").read_text(encoding="utf-8"))
    for name in record.get("rendered", {}):
        record["rendered"][name] = atomic.sha256(run_dir / name)
    (run_dir / "scene.json").write_text(json.dumps(record), encoding="utf-8")
    try:
        run_engine(scene.engine, run_dir, "deck.lmp", run_dir / "simulate.log", n_steps=scene.n_steps,
                   n_atoms=packing.n, meta_path=run_dir / "run.json")
    except Exception as exc:  # noqa: BLE001 - a dump schedule other than the plan: the trace is still written
        print(f"  {run_dir.name}: {str(exc)[:120]}")
        return False
    return True


def trace(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    a = np.loadtxt(run_dir / "trace.dat", comments="#")
    return a[:, 0].astype(int), -(a[:, 1] + a[:, 2] + a[:, 3])


def first_difference(a: Path, b: Path) -> str:
    (sa, ta), (sb, tb) = trace(a), trace(b)
    n = min(len(ta), len(tb))
    rel = np.abs(ta[:n] - tb[:n]) / np.abs(ta[:n]).mean()
    out = []
    for thr in (0.0, 1e-9, 1e-6, 1e-3):
        k = np.flatnonzero(rel > thr)
        out.append(f"> {thr:g}: {sa[k[0]] if k.size else 'never'}")
        if not k.size:
            break
    return ", ".join(out)


def paired(run_dir: Path, every: int, period: int, start: int) -> str:
    """Each step at a multiple of period minus the mean of its period's steps (those at multiples of every)."""
    step, tr = trace(run_dir)
    d = []
    for k in np.flatnonzero((step % period == 0) & (step - period >= start)):
        window = slice(k - period + 1, k + 1)
        keep = step[window] % every == 0
        d.append(tr[k] - tr[window][keep].mean())
    m = tr[step >= start].mean()
    b = stats.block_mean(np.array(d))
    return f"{100 * float(b.mean) / m:+.2f} ± {100 * float(b.error) / m:.2f} % (z {float(b.mean / b.error):+.2f})"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--time", type=float, default=4.0, help="simulated time per run [s]")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--out", type=Path, default=None, help="folder for the runs (default: a temporary one)")
    p.add_argument("--reuse", action="store_true", help="analyse the runs in --out again instead of running them")
    args = p.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="snapshot_steps_"))
    runs = [(f"pipeline_seed{s}", s, "pipeline") for s in args.seeds]
    runs += [(f"{v}_seed{args.seeds[0]}", args.seeds[0], v)
             for v in ("whole", "every100", "pre_yes", "contacts312", "walls_on_all")]
    planned = {}
    for name, seed, variant in runs:
        if args.reuse and (out / name / "trace.dat").exists():
            planned[name] = (out / name / "run.json").exists()
            continue
        print(f"running {name} in {out / name}", flush=True)
        planned[name] = simulate(out / name, args.time, seed, variant)
    scene = sc_config.scene_from("bench", "r", {**SCENE, "time": args.time})
    every, period = scene.profile_every, scene.sample_every
    start = int(round(1.0 / scene.timestep))
    base = out / runs[0][0]
    print(f"\nfirst step differing from {base.name} (relative to the mean |trace|):")
    for name, _, variant in runs[len(args.seeds):]:
        print(f"  {variant:<13} {first_difference(base, out / name)}")
    print(f"\nafter step {start}: a snapshot step (every {period}) minus its interval's steps | its profile samples"
          f" (every {every}) | summary routes")
    for name, _, _ in runs:
        routes = "n/a (dumps not as planned)"
        if planned[name]:
            r = RunAnalysis(load_run(out / name)).run().summary.routes
            routes = f"sigma_T z {r['sigma_T']['z']:+.2f} over {r['n_intervals']} intervals"
        print(f"  {name:<22} {paired(out / name, 1, period, start)} | "
              f"{paired(out / name, every, period, start)} | {routes}")
    print(f"\nafter step {start}, the every-step |trace|: relative sd, skewness, median / mean, top 1 % of steps' share")
    for name, _, _ in runs:
        step, tr = trace(out / name)
        x = tr[step >= start]
        z = x / x.mean() - 1
        top = np.sort(x)[-max(1, x.size // 100):].sum() / x.sum()
        print(f"  {name:<22} {z.std():.2f}  {np.mean(z**3) / z.std()**3:.1f}  {np.median(x) / x.mean():.2f}  {100 * top:.0f} %")


if __name__ == "__main__":
    main()
