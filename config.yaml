# shearcell default study: the thesis's solid-fraction study (figs 4.4-4.5).
# Every key is described in docs/configuration.md (generated from workflow/schemas/config.schema.yaml).
engine: lammps
results: results

# Base scene = the thesis standard case (table 4.1); omitted keys take the
# schema defaults.
scene:
  diameter: 0.01          # d [m]
  density: 964            # [kg/m^3]
  youngs_modulus: 6.0e+8  # E [Pa]
  poisson_ratio: 0.35
  friction: 0.8           # particle-particle
  wall_friction_inner: 1.0
  wall_friction_outer: 1.0
  damping: 0.12           # Tsuji alpha -> restitution 0.79
  inner_radius: 0.1       # R [m] = 10 d
  gap: 0.15               # H [m] = 15 d
  omega: 10               # [rad/s]
  packing: triangular
  agitation: 0.1          # [m/s]
  seed: 1
  n_res: 12
  # accuracy on demand: each run goes in 1 s segments and stops once it is
  # steady and its targets are met (docs/running.md); time is then the budget
  time: 40                # [s], the most a run may simulate
  target_sigma_T: 0.10    # relative standard error of the area-mean sigma_T
  target_torque: 0.05     # ... of the inner ring's mean torque
  min_time: 4             # [s], never stop before
  segment_time: 1         # [s] between two decisions
  transient: 2            # [s] (used with transient_method: fixed only)
  sample_interval: 0.05   # [s]
  n_bins: 13

studies:
  solid_fraction:
    description: Influence of the global solid fraction (thesis 4.2.1, figs 4.4-4.5).
    rheology: true          # also the local mu(I) and Phi(I) over every bin (docs/rheology.md)
    vary:
      solid_fraction: [0.73, 0.77, 0.81]
