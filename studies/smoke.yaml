# Smoke study: a small cell (~300 particles) for a few hundredths of a second.
# Runs through exactly the same rules as the default study; CI runs it.
#   snakemake --cores 2 --configfile studies/smoke.yaml
engine: lammps
results: results
scene:
  inner_radius: 0.05
  gap: 0.06
  time: 0.04
  transient: 0.01
  sample_interval: 0.005
  n_bins: 6
  solid_fraction: 0.75
studies:
  smoke:
    description: Two solid fractions on a small cell.
    rheology: true
    vary:
      solid_fraction: [0.70, 0.75]
