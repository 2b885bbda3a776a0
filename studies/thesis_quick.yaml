# Quick look at the thesis's parameter studies: studies/thesis.yaml with 2 s per
# run instead of 10 s, into results/quick (tests/test_config.py checks that the
# two files hold the same studies).
#   snakemake --cores 2 --configfile studies/thesis_quick.yaml
engine: lammps
results: results/quick

# The standard case of thesis table 4.1 (the schema defaults), 2 s per run.
scene:
  solid_fraction: 0.81
  packing: triangular
  friction: 0.8
  omega: 10
  time: 2

studies:
  initial_packing:
    description: Triangular lattice vs concentric rings at alpha = 0.77, the densest both reach (thesis 4.1, figs 4.2-4.3).
    thesis_figures: {deviatoric_fraction: "4.2", sigma_T: "4.3"}
    scene: {solid_fraction: 0.77}
    vary:
      packing: [triangular, circular]
  solid_fraction:
    description: Influence of the global solid fraction (thesis 4.2.1, figs 4.4-4.5; time development fig 4.1).
    thesis_figures: {deviatoric_fraction: "4.4", sigma_T: "4.5", timeseries: "4.1"}
    vary:
      solid_fraction: [0.73, 0.77, 0.81]
  friction:
    description: Influence of the particle friction at alpha = 0.81 (thesis 4.2.2, figs 4.6-4.7).
    thesis_figures: {deviatoric_fraction: "4.6", sigma_T: "4.7"}
    vary:
      friction: [0.2, 0.4, 0.6, 0.8]
  size_distribution:
    description: >
      Monodisperse triangular lattice vs a bimodal random packing (small/large diameter 0.8,
      half of the particles small) at alpha = 0.81 (thesis 4.2.3, figs 4.8-4.10).
    thesis_figures: {deviatoric_fraction: "4.9", sigma_T: "4.10", packing: "4.8"}
    snapshots: true
    runs:
      - {name: monodisperse}
      - {name: bimodal, size_distribution: bimodal, packing: random}
  quasi_2d:
    description: >
      The bimodal packing in the thesis's quasi-2D cell - spheres on a floor under gravity below a
      lid (floor/lid friction 0.1) - without and with the artificial force that holds every centre
      at its resting height, next to the true 2D mode (figs 4.11-4.13).
    thesis_figures: {deviatoric_fraction: "4.12", sigma_T: "4.13", packing: "4.11"}
    snapshots: true
    scene: {size_distribution: bimodal, packing: random}
    runs:
      - {name: monolayer_free, mode: monolayer}
      - {name: monolayer_confined, mode: monolayer, confine: true}
      - {name: planar}
  shear_rate:
    description: Omega over two decades for alpha = 0.73, 0.77, 0.81 (thesis 4.3, fig 4.14; spikes fig 4.15).
    thesis_figures: {shear_rate: "4.14", timeseries: "4.15"}
    shear_rate_curve: true
    vary:
      solid_fraction: [0.73, 0.77, 0.81]
      omega: [1, 3, 10, 30, 100]
