# Snakemake profile for a SLURM cluster through the generic cluster executor
# (pip install "shearcell[cluster]"):
#   snakemake --profile profiles/slurm --configfile studies/thesis.yaml
# The jobs of render_deck, simulate and bin_run (and plot_packing, which reads
# every snapshot) are submitted with sbatch, each with a log
# .snakemake/slurm-<rule>-<jobid>.log; the cheap rules (share_run, copy_run, the study
# tables, the other figures) are localrules (Snakefile) and run in the
# submitting Snakemake process. Resources come from the rules: simulate asks for
# {resources.tasks} tasks (MPI ranks), memory and a runtime estimated from its
# number of atom-steps (workflow/rules/simulate.smk).
# Point it at your cluster by editing the sbatch line: add --partition=...,
# --account=..., and set the MPI launcher, e.g. --set-resources simulate:mpi=srun.
executor: cluster-generic
cluster-generic-submit-cmd: >-
  sbatch --parsable
  --job-name=shearcell-{rule}
  --ntasks={resources.tasks}
  --mem={resources.mem_mb}
  --time={resources.runtime}
  --output=.snakemake/slurm-{rule}-%j.log
jobs: 20
latency-wait: 30
rerun-incomplete: true
default-resources:
  - mem_mb=1000
  - runtime=30
  - tasks=1
