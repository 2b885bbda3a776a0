# Does a longer run average the sigma_D/sigma_T profile shape, or only more seeds?
# (issue 6; docs/tradeoff-results.md, "How the noise falls with the averaging time").
#   snakemake --cores 2 --configfile studies/averaging_time.yaml
# -> results/averaging_time{,_stiff}/summary.csv and each run's bins.csv, and
#    results/long_{stiffness,resolution}/ (trade-off tables and figures, below)
# Ten seeds of one long run each, re-analysed over windows of 2.5 s up to the
# whole run after the 5 s transient (analysis only: one simulation per seed).
# The seed-to-seed scatter of each window's profiles says how the noise falls
# with the averaging time. Two stiffnesses at n_res 6: E/100 (the trade-off
# study's cheap setting; its shapes scatter 0.14-0.16 per seed over 5 s) and
# the thesis's E (0.27-0.30 per seed, like the reference's 0.26).
# Cost measured (shearcell 0.4.1, 2-core AMD EPYC, 16 Dec 2026), --cores 2:
# E/100 for 60 s 0.41 core-hours, 20 min 34 s; E for 40 s 1.23 core-hours,
# 44 min 43 s (beside a CI run for part of it).
# long_stiffness, long_resolution, long_sampling (the shape at 5 %,
# docs/tradeoff-results.md, "Long runs"): build them alone with their targets,
#   snakemake --cores 2 --configfile studies/averaging_time.yaml \
#       results/long_{stiffness,resolution,sampling}/tradeoff_profiles.png
# 17 Dec 2026, same machine, from a fresh clone: 2.74 core-hours for 42
# simulations (the E runs shared with averaging_time_stiff), 43 min 29 s for
# long_resolution then 49 min 40 s for long_stiffness; long_sampling (analysis
# only) 7 min 11 s.
engine: lammps
results: results
scene:
  solid_fraction: 0.77
  transient_method: fixed
  transient: 5
  n_res: 6
studies:
  averaging_time:
    description: E/100 at n_res 6 for 60 s, ten seeds, averaged over windows from 2.5 s to 55 s.
    replicas: 10
    scene: {time: 60, youngs_modulus: 6.0e+6}
    runs:
      - {name: until7.5, average_until: 7.5}
      - {name: until10, average_until: 10}
      - {name: until15, average_until: 15}
      - {name: until25, average_until: 25}
      - {name: until35, average_until: 35}
      - {name: full}
  averaging_time_stiff:
    description: The thesis's E at n_res 6 for 40 s, ten seeds, averaged over windows from 2.5 s to 35 s.
    replicas: 10
    scene: {time: 40}
    runs:
      - {name: until7.5, average_until: 7.5}
      - {name: until10, average_until: 10}
      - {name: until15, average_until: 15}
      - {name: until25, average_until: 25}
      - {name: full}
  # The same long windows for the trade-off's shape question: does softening or a
  # coarse collision resolution move the sigma_D/sigma_T profile by 5 %? With 10 s
  # runs (studies/tradeoff.yaml) the shape's noise was 9-12 %; averaged over 5-40 s
  # the seeds scatter about half as much. Every run is 40 s and averaged from 5 s.
  long_stiffness:
    description: Softening at n_res 6 against the thesis's E, averaged over 5-40 s, ten seeds.
    tradeoff_reference: E
    replicas: 10
    scene: {time: 40}
    runs:
      - {name: E}
      - {name: E100, youngs_modulus: 6.0e+6}
      - {name: E1000, youngs_modulus: 6.0e+5}
  long_resolution:
    description: Collision resolution at E/100 against n_res 50, averaged over 5-40 s, six seeds.
    tradeoff_reference: nres50
    replicas: 6
    scene: {time: 40, youngs_modulus: 6.0e+6}
    runs:
      - {name: nres50, n_res: 50}
      - {name: nres12, n_res: 12}
      - {name: nres6}
  # The sampling interval over the same long windows: every 2nd and 4th snapshot
  # of long_stiffness's E runs (0.1 s and 0.2 s; analysis only, no engine run).
  long_sampling:
    description: Every 2nd and 4th snapshot of the long E runs (n_res 6), averaged over 5-40 s, ten seeds.
    tradeoff_reference: E
    replicas: 10
    scene: {time: 40}
    runs:
      - {name: E}
      - {name: every2, snapshot_stride: 2}
      - {name: every4, snapshot_stride: 4}
