# Snakemake profile for a Slurm cluster through the Snakemake Slurm executor
# plugin, snakemake-executor-plugin-slurm 2.x (pip install "shearcell[cluster]"):
#   snakemake --profile profiles/slurm --configfile studies/thesis.yaml
# The jobs of render_deck, simulate and bin_run (and plot_packing, which reads
# every snapshot) are submitted with sbatch, named by the Snakemake run's UUID,
# each with a log .snakemake/slurm_logs/rule_<rule>/<study>_<run>/<jobid>.log
# (deleted when the job succeeds, kept when it fails); the cheap rules
# (share_run, copy_run, the study tables, the other figures) are localrules
# (Snakefile) and run in the submitting Snakemake process. Resources come from
# the rules: simulate asks for {resources.tasks} tasks, memory and a runtime
# estimated from its atom-steps (workflow/rules/simulate.smk).
# Your own cluster (docs/running.md "Running on a Slurm cluster"):
#   partition, account, QoS: resources, below or on the command line
#     --default-resources slurm_partition=compute slurm_account=myproj qos=normal
#   MPI: --set-resources simulate:mpi=srun simulate:tasks=8
#   accounting (sacct works): slurm-status-command: sacct, slurm-no-account: false
executor: slurm
jobs: 20
latency-wait: 30
rerun-incomplete: true
# a job that Slurm ends (timeout, out of memory, cancelled, node failure) is submitted
# again this many times; a killed simulation resumes from its latest restart file
retries: 1
# Job states from squeue --states=all, which needs no accounting storage; squeue
# shows a finished job for MinJobAge seconds (Slurm's default 300), and the plugin
# needs at least 3 x 40 s of it (below that it falls back to sacct). With accounting,
# sacct is the more robust choice and gives the failure reason of each job step.
slurm-status-command: squeue
# no account: the plugin's guess of one asks sacct, which fails without accounting
# (with accounts, give one as the slurm_account resource)
slurm-no-account: true
default-resources:
  - mem_mb=1000
  - runtime=30
  - tasks=1
