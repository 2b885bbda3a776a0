# Shear-rate sweep (thesis fig 4.14), quick-look variant: Omega over two decades
# for three solid fractions, 2 s per run (the thesis ran 10 s).
#   snakemake --cores 2 --configfile studies/shear_rate.yaml
# -> results/shear_rate/{curves.csv, fits.json, shear_rate.png, mu_I.png}
engine: lammps
results: results
scene:
  time: 2
studies:
  shear_rate:
    description: Omega from 1 to 100 rad/s for alpha = 0.73, 0.77, 0.81.
    shear_rate_curve: true
    vary:
      solid_fraction: [0.73, 0.77, 0.81]
      omega: [1, 3, 10, 30, 100]
