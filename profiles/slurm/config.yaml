# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
# Set slurm_partition (and slurm_account if your site needs one) for your cluster.
executor: slurm
jobs: 200
latency-wait: 60
retries: 1
rerun-incomplete: true
default-resources:
  slurm_partition: "compute"
  runtime: 60          # minutes
  mem_mb: 2000
  cpus_per_task: 1
set-resources:
  train_maddpg_family:
    runtime: 2880      # paper budget: 1000 x 500 steps; see README for measured ms/step
    mem_mb: 12000      # replay of 5e5 transitions (about 3 GiB for 6 AUVs) plus checkpoints
    cpus_per_task: 2
  train_ps_ppo:
    runtime: 720
    mem_mb: 4000
    cpus_per_task: 2
  evaluate_learned:
    runtime: 60
    mem_mb: 2000
  evaluate_heuristic:
    runtime: 30
    mem_mb: 1000
set-threads:
  train_maddpg_family: 2
  train_ps_ppo: 2
