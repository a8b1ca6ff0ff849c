# The workflow profile Snakemake reads on every run of this Snakefile (a general --profile such
# as profiles/slurm adds its own keys): a compact console. Each job's rule, wildcards and
# input list are not printed (the aggregate job's input list alone is about 20 KB); the
# console shows Snakemake's step count, the pipeline's own progress lines (the share of the
# expected job time done and each training job's episode, every progress_minutes) and any
# error. Every job's output is in logs/<name>/; `--workflow-profile none` prints everything.
quiet: [rules]
