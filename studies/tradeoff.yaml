# Speed against accuracy (issue 6): the costly knobs varied one at a time and in
# the combinations users pick, each run against the finest setting (ref).
#   snakemake --cores 2 --configfile studies/tradeoff.yaml
# -> results/tradeoff/{tradeoff.csv, pareto.png, tradeoff_profiles.csv/.png}; numbers in docs/tradeoff-results.md, advice in docs/tradeoff.md.
# The standard cell at alpha = 0.77, 10 s per run, ten seeds per setting (their
# scatter is the error bar), every run averaged over the same window, 5-10 s:
# sigma_T relaxes slowly over the first seconds and an automatic (MSER) cut that
# varies from seed to seed (0.3-4.8 s measured) would add its own scatter.
# Cost measured (shearcell 0.4.1, 2-core AMD EPYC, 16 Dec 2026): 110 simulations,
# 4.04 core-hours of engine time, 2 h 21 min with --cores 2 (run in three parts:
# seeds 1-5, then seeds 6-10 of three settings, then of the other eight); the ten
# reference runs, 8-11 min each, are 39 % of it. With replicas: 5, 1 h 10 min.
engine: lammps
results: results
scene:
  solid_fraction: 0.77
  time: 10
  transient_method: fixed
  transient: 5
studies:
  tradeoff:
    description: Collision resolution, stiffness, sampling, averaging time and bins against the finest setting.
    tradeoff_reference: ref
    replicas: 10
    runs:
      # the reference: 50 steps per collision, the thesis's stiffness, every snapshot, 10 s, 13 bins
      - {name: ref, n_res: 50}
      # collision resolution, one at a time from the reference
      - {name: nres25, n_res: 25}
      - {name: nres12, n_res: 12}
      - {name: nres6, n_res: 6}
      # stiffness softening at the default n_res 12 (the time step grows as E^-2/5)
      - {name: E10_nres12, n_res: 12, youngs_modulus: 6.0e+7}
      - {name: E100_nres12, n_res: 12, youngs_modulus: 6.0e+6}
      - {name: E1000_nres12, n_res: 12, youngs_modulus: 6.0e+5}
      # the cheapest combinations
      - {name: E100_nres6, n_res: 6, youngs_modulus: 6.0e+6}
      - {name: E1000_nres6, n_res: 6, youngs_modulus: 6.0e+5}
      # particle count: the cell scaled by 1/2 (R = 5 d, H = 7.5 d, 1/4 of the particles), bins ~1.1 d wide as in ref
      - {name: cell0.5_nres12, n_res: 12, inner_radius: 0.05, gap: 0.075, n_bins: 7}
      # five times more snapshots at the cheap setting (sigma_T snapshots 0.05 s apart are uncorrelated)
      - {name: E100_nres12_every0.01, n_res: 12, youngs_modulus: 6.0e+6, sample_interval: 0.01}
      # analysis only, from the reference's own simulations: sampling, averaging time (2.5 s, 1 s), bins
      - {name: ref_every2, n_res: 50, snapshot_stride: 2}
      - {name: ref_every4, n_res: 50, snapshot_stride: 4}
      - {name: ref_until7.5, n_res: 50, average_until: 7.5}
      - {name: ref_until6, n_res: 50, average_until: 6}
      - {name: ref_bins6, n_res: 50, n_bins: 6}
      - {name: ref_bins26, n_res: 50, n_bins: 26}
