"""What putting each particle's interval means at its mean radius costs against summing at every sample.

Usage::

    python bench/profile_mapping.py [--time 2.0] [--solid-fraction 0.81]

LIGGGHTS 3.8.0 has no chunks, so its deck averages each particle's force and
velocity moments over a snapshot interval (``fix ave/atom``) and shearcell puts
the particle, whole, into the d/10 chunk of its mean distance from the axis
(:func:`shearcell.engines.read_atom_profiles`). LAMMPS's ``fix ave/chunk``
assigns a particle at each sample instead. Both routes can run in one LAMMPS
deck on one trajectory: this renders the standard case (thesis table 4.1, as
``bench/throughput.py``) on LAMMPS, adds the per-particle block of the LIGGGHTS
deck on the LAMMPS deck's own per-particle moments, runs it for ``--time``
simulated seconds, and compares, over the second half of the run, per bin, the
two routes' interval by interval (each interval's two values are paired):

* the mean paired difference of M_rr + M_tt, M_rt, the disc area and the
  particles' u_theta, relative to the chunk route's mean, and in units of that
  route's own block error of the mean (z: what the mapping adds to an error bar);
* the radial motion in an interval: |r at the interval's end - mean r| in
  diameters (median, 99th percentile), and the share of particles whose
  mean-radius chunk differs from their end-of-interval chunk.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from throughput import scene_for

from shearcell import binning, layout, stats
from shearcell.analysis.profiles import SampledBins
from shearcell.decks import write_run_inputs
from shearcell.engines import command, read_atom_profiles, read_profiles
from shearcell.engines.dumps import read_frames

#: The per-particle block of the LIGGGHTS deck, on the LAMMPS deck's cached moments.
PER_ATOM = """variable        q_rad atom sqrt(x*x+y*y)
variable        q_vr2 atom f_p_cache[4]*f_p_cache[4]
variable        q_vrvt atom f_p_cache[4]*f_p_cache[5]
variable        q_vt2 atom f_p_cache[5]*f_p_cache[5]
fix             p_ave {group} ave/atom ${{n_profile}} ${{n_pr_rep}} ${{n_sample}} v_q_rad v_p_mrr v_p_mrt v_p_mtt f_p_cache[4] f_p_cache[5] v_q_vr2 v_q_vrvt v_q_vt2
dump            profile_atoms {group} custom ${{n_sample}} {file} id radius mass {cols}
dump_modify     profile_atoms format float %.10g sort id
"""


def with_per_atom(deck: str) -> str:
    """The LAMMPS deck with the per-particle block after its ``fix profiles`` line."""
    m = re.search(r"(?m)^fix +profiles +(\w+) ave/chunk .*\n", deck)
    if m is None:
        raise SystemExit("profile_mapping: no 'fix profiles ... ave/chunk' line in the LAMMPS deck")
    block = PER_ATOM.format(group=m.group(1), file=layout.PROFILE_ATOMS,
                            cols=" ".join(f"f_p_ave[{k}]" for k in range(1, 10)))
    return deck[:m.end()] + block + deck[m.end():]


def bin_series(table, edges: np.ndarray, scene) -> dict[str, np.ndarray]:
    """Per interval and bin: M_rr + M_tt, M_rt, disc area, mean u_theta of a chunk table."""
    means = {"count": table.count, **table.values}
    sb = SampledBins(table, means, edges, scene.weights, 0.5 * scene.mean_diameter)
    m = sb.stack("m")
    return {"M_rr+M_tt": m[..., 0, 0] + m[..., 1, 1], "M_rt": m[..., 0, 1], "area": sb.stack("area"),
            "u_theta": sb.stack("wu") / sb.stack("w")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time", type=float, default=2.0, help="simulated seconds")
    ap.add_argument("--solid-fraction", type=float, default=0.81)
    args = ap.parse_args(argv)
    scene = scene_for(args.time, args.solid_fraction, "lammps")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        write_run_inputs(scene, work / "deck.lmp", work / "atoms.data", work / "scene.json")
        (work / "mapping.lmp").write_text(with_per_atom((work / "deck.lmp").read_text(encoding="utf-8")),
                                          encoding="utf-8")
        print(f"profile_mapping: {scene.n_steps} steps of the standard case at alpha {args.solid_fraction:g}",
              file=sys.stderr)
        done = subprocess.run(command("lammps", "mapping.lmp") + ["-screen", "none"], cwd=work,
                              capture_output=True, text=True, encoding="utf-8", errors="replace")
        if done.returncode != 0:
            raise SystemExit("profile_mapping: the run failed:\n" + (work / "log.lammps").read_text(
                encoding="utf-8", errors="replace")[-2000:])
        lo, width, n = scene.circle_chunk_lo, scene.circle_chunk_width, scene.circle_chunks
        chunks = read_profiles(work / (layout.PROFILES + ".part"), lo, width)
        atoms = read_atom_profiles(work / layout.PROFILE_ATOMS, lo, width, n)
        if chunks.steps.tolist() != atoms.steps.tolist():
            raise SystemExit("profile_mapping: the two tables hold different intervals")
        edges = binning.bin_edges(scene.inner_radius, scene.outer_radius, scene.n_bins)
        a, b = bin_series(chunks, edges, scene), bin_series(atoms, edges, scene)
        keep = slice(len(chunks.steps) // 2, None)
        print(f"{len(chunks.steps[keep])} intervals of {scene.sample_every} steps; {scene.n_bins} bins")
        for name in a:
            ref = stats.block_mean(a[name][keep])
            diff = stats.block_mean(b[name][keep] - a[name][keep])
            rel = diff.mean / np.abs(ref.mean)
            z = diff.mean / ref.error
            print(f"{name:>10}: relative difference per bin {np.array2string(rel, precision=4)}")
            print(f"{'':>10}  in units of the bin's error     {np.array2string(z, precision=2)}"
                  f"  (rms {np.sqrt(np.nanmean(z ** 2)):.2f})")
        # the radial motion in an interval: the snapshot at its end against its mean radius
        snaps = {s: np.hypot(v[:, cols.index("x")], v[:, cols.index("y")])
                 for s, cols, v in read_frames(work / (layout.ATOMS_DUMP + ".part"))}
        moved, changed, total = [], 0, 0
        for step, cols, v in read_frames(work / layout.PROFILE_ATOMS):
            if step == 0 or step not in snaps:
                continue
            r_end = snaps[step]
            r_mean = v[:, cols.index("f_p_ave[1]")]
            moved.append(np.abs(r_end - r_mean) / scene.mean_diameter)
            changed += int(np.count_nonzero(np.floor((r_end - lo) / width) != np.floor((r_mean - lo) / width)))
            total += r_end.size
        moved_all = np.concatenate(moved)
        print(f"radial motion |r_end - <r>|: median {np.median(moved_all):.3f} d, 99th percentile "
              f"{np.percentile(moved_all, 99):.3f} d; {100 * changed / total:.1f} % of particle-intervals "
              f"in another d/10 chunk at the interval's end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
