# Snakemake profile for a SLURM cluster through the generic cluster executor
# (pip install "shearcell[cluster]"):
#   snakemake --profile profiles/slurm --configfile studies/thesis.yaml
# Each job is submitted with sbatch; its resources come from the rules:
# simulate asks for {resources.tasks} tasks (MPI ranks), memory and a runtime
# estimated from its number of atom-steps (workflow/rules/simulate.smk).
# Point it at your cluster by editing the sbatch line: add --partition=...,
# --account=..., and set the MPI launcher, e.g. --set-resources simulate:mpi=srun.
executor: cluster-generic
cluster-generic-submit-cmd: >-
  sbatch --parsable
  --job-name=shearcell-{rule}
  --ntasks={resources.tasks}
  --mem={resources.mem_mb}
  --time={resources.runtime}
  --output=.snakemake/slurm-%j.log
jobs: 20
latency-wait: 30
rerun-incomplete: true
default-resources:
  - mem_mb=1000
  - runtime=30
  - tasks=1
