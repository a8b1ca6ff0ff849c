# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
# Set slurm_partition (and slurm_account, or pass --slurm-no-account) for your cluster; on a
# cluster without job accounting (no slurmdbd) add --slurm-status-command squeue.
# With no account, snakemake-executor-plugin-slurm 2.8.0 warns "sacct: invalid option -- '1'"
# once per run (its account guess hands a shell pipe to sacct as arguments, and it ignores
# --slurm-no-account) and then submits without an account: harmless (README, SLURM section).
# Tested end to end against a live single-node cluster: tools/local_slurm.sh, tools/slurm_e2e.py.
#
# Resources:
#   training, MADDPG family: not set here; each job's mem_mb and runtime are computed from its
#     own config by the Snakefile (runner/resources.py: the replay's frames at its capacity x
#     the seeds of the job, plus a measured base; episodes x steps x measured step and update
#     costs), so the tiny config asks for little and config/paper.yaml for what it needs. A
#     run over `runtime` is ended by SLURM (TIMEOUT) and resubmitted (`retries`), resuming
#     from its checkpoint. One thread: two threads per process measured slower per core
#     (perf/seeds.py: 0.76x), so cpus_per_task is 1.
# The others come from the measured `benchmark:` files of a default run
# (results/default/benchmarks/, config/config.yaml at commit c58c463, one thread per job):
#   training, PS-PPO: 148 s and 390 MB for 100 episodes; its runtime is the Snakefile's estimate
#     from that (runner/resources.py), at most max_job_minutes, as the MADDPG family's.
#   evaluation: at most 18 s and 368 MB for 10 episodes -> 20 episodes in well under 10 min.
executor: slurm
jobs: 200
latency-wait: 60
retries: 2
rerun-incomplete: true
default-resources:
  slurm_partition: "compute"
  runtime: 30          # minutes
  mem_mb: 2000
  cpus_per_task: 1
set-resources:
  train_sb3:
    mem_mb: 2000
    cpus_per_task: 1
  evaluate_learned:
    runtime: 10
    mem_mb: 1000
  evaluate_heuristic:
    runtime: 10
    mem_mb: 1000
set-threads:
  train_maddpg_family: 1
  train_maddpg_family_seeds: 1
  train_sb3: 1
