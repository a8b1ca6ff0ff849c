# The benchmark pipeline: train every learned method, evaluate every method on shared
# evaluation seeds over the scenario grid, aggregate, and write the paper's tables and
# figures to reports/<name>/.
#
#   snakemake --cores 2                                  # config/config.yaml
#   snakemake --cores 2 --configfile config/tiny.yaml    # CI smoke run
#   snakemake --profile profiles/slurm --configfile config/paper.yaml   # a SLURM cluster
#
# A killed run: `snakemake --unlock`, then run again with `--rerun-incomplete`; training
# resumes from checkpoints/<name>/, which lies outside every declared output. Checkpoint
# files are keyed by the run's identity (auv-train --checkpoint-dir), so a run whose config
# changed starts afresh instead of meeting another run's checkpoint.
#
# The rules are in rules/*.smk (Snakemake's recommended layout); what they compute from the
# config (paths, commands, resources, a run's expected length) is runner/workflow.py, and every
# method reaches them through the registry of methods (runner/methods.py).

from snakemake.utils import validate

configfile: "config/config.yaml"
# JSON Schema: types, bounds, unknown keys. Defaults are not written into `config`, so a
# job's parameters hold only the keys a config sets, and a new key with a default does not
# make Snakemake rerun finished jobs.
validate(config, "config/schema.yaml", set_default=False)


include: "rules/common.smk"
include: "rules/train.smk"
include: "rules/evaluate.smk"
include: "rules/report.smk"


rule all:  # the default target: the first rule of this file (included files never set it)
    default_target: True
    input:
        f"{REP}/MANIFEST.json",
        W.best_evaluations(),  # evaluate_best: the best-on-validation policies on the test seeds
