# Accuracy on demand for any study file: laid over it, every run goes until it
# is steady and its targets are met instead of a fixed time (docs/running.md).
#   snakemake --cores 2 --configfile studies/thesis.yaml studies/accuracy.yaml
# The keys below replace the study file's (Snakemake merges the files key by
# key); the results go to their own folder, beside the fixed-time ones.
results: results/accuracy
scene:
  time: 40                # [s]: the budget, the most a run may simulate
  target_sigma_T: 0.10    # relative standard error of the area-mean sigma_T
  target_torque: 0.05     # ... of the inner ring's mean torque
  min_time: 4             # [s]
  segment_time: 1         # [s] between two decisions
