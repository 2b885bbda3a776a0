# Seed scatter against the difference of the engines (issue 33): the standard
# case (thesis table 4.1) at alpha = 0.81 with disc inertia (LIGGGHTS's 2D
# integrator uses it), three seeds per engine, the default study's accuracy
# targets. Each run's own error bar against the scatter of its engine's seeds,
# and the engines' ensemble means against each other, in summary.csv
# (sigma_T_mean_ensemble, torque_inner_ensemble and their scatter ratios).
#   snakemake --cores 2 --configfile studies/engine_replicas.yaml
# About 30 minutes on 2 cores.
engine: lammps
results: results
scene:
  diameter: 0.01
  density: 964
  youngs_modulus: 6.0e+8
  poisson_ratio: 0.35
  friction: 0.8
  wall_friction_inner: 1.0
  wall_friction_outer: 1.0
  damping: 0.12
  inner_radius: 0.1
  gap: 0.15
  omega: 10
  packing: triangular
  agitation: 0.1
  seed: 1
  n_res: 12
  solid_fraction: 0.81
  inertia: disc
  time: 40
  target_sigma_T: 0.10
  target_torque: 0.05
  min_time: 4
  segment_time: 1
  transient: 2
  sample_interval: 0.05
  n_bins: 13
studies:
  replicas_lammps:
    description: The standard case at alpha 0.81 on LAMMPS, three seeds.
    engine: lammps
    replicas: 3
  replicas_liggghts:
    description: The standard case at alpha 0.81 on LIGGGHTS, three seeds.
    engine: liggghts
    replicas: 3
