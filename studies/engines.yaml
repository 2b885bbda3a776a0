# Cross-engine comparison at benchmark size: the standard cell (thesis table 4.1)
# at alpha = 0.81 on LAMMPS and on LIGGGHTS, 4 s each, disc inertia on both
# (LIGGGHTS's 2D integrator uses it); then both under pressure control, the
# outer ring a servo wall at 50 Pa (about the fixed cell's radial stress).
# Compare with:
#   snakemake --cores 2 --configfile studies/engines.yaml
#   python bench/compare_engines.py results/engines_lammps results/engines_liggghts
#   python bench/compare_engines.py results/engines_lammps_pressure results/engines_liggghts_pressure
engine: lammps
results: results
scene:
  solid_fraction: 0.81
  inertia: disc
  time: 4
studies:
  engines_lammps:
    description: Standard case on LAMMPS.
    engine: lammps
  engines_liggghts:
    description: Standard case on LIGGGHTS.
    engine: liggghts
  engines_lammps_pressure:
    description: Standard case on LAMMPS, the outer ring a servo wall at 50 Pa.
    engine: lammps
    scene: {control: pressure, pressure: 50}
  engines_liggghts_pressure:
    description: Standard case on LIGGGHTS, the outer ring a servo wall at 50 Pa.
    engine: liggghts
    scene: {control: pressure, pressure: 50}
