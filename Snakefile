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

import os
import shlex
import sys
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import yaml
from snakemake.utils import Paramspace, validate

from baselines.heuristics import HEURISTICS
from benchmark.config import EnvConfig
from runner.pipeline_config import LEARNERS, PipelineConfig, PPOConfig, learner_configs
from runner.resources import ppo_runtime_min, train_mem_mb, train_runtime_min

configfile: "config/config.yaml"
# JSON Schema: types, bounds, unknown keys. Defaults are not written into `config`, so a
# job's parameters hold only the keys a config sets, and a new key with a default does not
# make Snakemake rerun finished jobs.
validate(config, "config/schema.yaml", set_default=False)
PC = PipelineConfig.from_mapping(config)  # the same rules in Python, plus cross-field checks
PC.resolve_plugins()  # plug-ins' modules, classes and options: refused here, before any job runs

NAME = PC.name
RES = f"results/{NAME}"
REP = f"reports/{NAME}"
CKPT = f"checkpoints/{NAME}"
# every job runs under the config's numerics setting, set before numpy and torch load (a SLURM job too);
# native adds nothing to the commands, so results made before the key existed stay current
# a study's fresh test episodes (first_test_episode); 0 adds nothing, so earlier commands stay as they were
FIRST_EPISODE = (f" --first-episode {PC.first_test_episode}" if PC.first_test_episode and PC.evaluate_on == "test"
                 else "")
# snapshots of the MADDPG family's policies part-way (snapshot_episodes); none adds nothing
SNAPSHOTS = f" --snapshot-at {' '.join(map(str, PC.snapshot_episodes))}" if PC.snapshot_episodes else ""
PY = shlex.quote(sys.executable) if PC.numerics == "native" else f"env AUV_NUMERICS={PC.numerics} {shlex.quote(sys.executable)}"
SCENARIOS = PC.all_scenarios()
JOBS = pd.DataFrame(PC.jobs())
EVAL = Paramspace(JOBS[["method", "scenario", "seed"]])
VARIANTS = tuple(PC.variants())  # ablation variants: trained and evaluated like methods
TRAIN = Paramspace(JOBS[JOBS.method.isin(PC.trained())][["method", "scenario", "seed"]])
GIF_METHODS = [*PC.methods, *PC.learned_plugins()] if PC.gif else []
LEARNED_RE = "|".join(LEARNERS + VARIANTS)
PLUGINS = PC.plugin_policies()  # your own evaluation policies, by import path
LEARNED_PLUGINS = PC.learned_plugins()  # your own learned methods and BenchMARL's: trained, then evaluated

wildcard_constraints:
    scenario="[A-Za-z0-9_.=+-]+",
    seed=r"\d+",


TB = (lambda w: f"--tensorboard logs/{NAME}/tensorboard/{w.scenario}") if PC.tensorboard else (lambda w: "")


def _train_configs(w):
    env = EnvConfig.from_mapping({**SCENARIOS[w.scenario]["env"], **PC.variant_env(w.method)})
    return env, learner_configs(PC.learner_keys(w.method), PC.base_method(w.method))[0]


def variant_env(w):
    """`--env` words of an ablation variant's keys over the scenario file (none for a method)."""
    keys = PC.variant_env(w.method)
    return f"--env {pairs(keys)}" if keys else ""


def train_mem(w, seeds=1):
    """Memory of a training job, from its replay's size (runner/resources.py)."""
    return train_mem_mb(*_train_configs(w), seeds)


def train_runtime(w, seeds=1):
    """Minutes a training job asks for: its estimate (runner/resources.py: episodes and measured
    step costs), at most ``max_job_minutes``; a run longer than that is resubmitted (``retries``
    below) and resumes from its checkpoint."""
    return min(train_runtime_min(*_train_configs(w), seeds), PC.max_job_minutes)


def ppo_runtime(w):
    """Minutes a PS-PPO training job asks for: its estimate, at most ``max_job_minutes`` (a longer
    run is resubmitted and resumes from its checkpoint, as the MADDPG family's)."""
    env = EnvConfig.from_mapping(SCENARIOS[w.scenario]["env"])
    return min(ppo_runtime_min(env, PPOConfig.from_mapping(PC.ppo).episodes), PC.max_job_minutes)


def train_segments() -> int:
    """Submissions the longest training job needs at the per-job cap: its ``retries``."""
    seeds = len(PC.train_seeds) if PC.batch_seeds else 1
    longest = max((train_runtime_min(*_train_configs(SimpleNamespace(method=m, scenario=sc)), seeds)
                   for m, sc, _ in TRAIN.dataframe.itertuples(index=False) if m in LEARNERS + VARIANTS), default=0)
    return max(2, -(-longest // PC.max_job_minutes) + 1)  # and one spare, as the profile's retries: 2


def pairs(mapping, extra=None):
    """key=value words for the CLI (values in YAML syntax)."""
    items = {**mapping, **(extra or {})}
    return " ".join(shlex.quote(f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}")
                    for k, v in items.items())


BEST = Paramspace(JOBS[JOBS.method.isin(LEARNERS + VARIANTS)][["method", "scenario", "seed"]]) if PC.evaluate_best else None
# A budget row carried across sessions (PC.carry): the runs its committed reports hold in full
# are not computed again, and only the budget report, which takes them from there, is written.
if PC.carry:
    from analysis.budget_runs import held_runs

    CARRIED = held_runs(PC, config)
    OWN = [(m, s) for m, sc, s in JOBS[["method", "scenario", "seed"]].itertuples(index=False)
           if sc == "default" and (m, s) not in CARRIED]
    print(f"carried from {', '.join(PC.carry_reports())}: {len(CARRIED)} runs; to compute here: {len(OWN)}",
          file=sys.stderr)


def run_files(kind, name, learners_only=False):
    """The result files of the runs a carried row computes itself."""
    return [f"{RES}/{kind}/method~{m}/scenario~default/seed~{s}/{name}" for m, s in OWN
            if not learners_only or m in LEARNERS]


def _dag_outputs() -> set[str] | None:
    """Every output file of the jobs this run was asked for (its targets and what they need), so
    that a run of one target reports on that target alone; None where Snakemake does not say."""
    try:
        return {str(Path(f)) for job in workflow.dag.jobs for f in job.output}
    except AttributeError:
        return None


def _expected_training_minutes(outputs: set[str] | None) -> tuple[int, float]:
    """The run's MADDPG-family training jobs still to run and their summed expected minutes
    (runner/resources.py, without the scheduler's safety factor): what a run's length is made of."""
    from runner.resources import expected_train_minutes

    jobs = [(SimpleNamespace(method=m, scenario=sc), s) for m, sc, s in TRAIN.dataframe.itertuples(index=False)
            if m in LEARNERS + VARIANTS]
    jobs = [(j, s) for j, s in jobs if not os.path.exists(policy_path(j.method, j.scenario, s))
            and (outputs is None or str(Path(policy_path(j.method, j.scenario, s))) in outputs)]
    if PC.batch_seeds:
        groups = {(j.method, j.scenario): j for j, _ in jobs}
        return len(groups), float(sum(expected_train_minutes(*_train_configs(j), len(PC.train_seeds))
                                      for j in groups.values()))
    return len(jobs), float(sum(expected_train_minutes(*_train_configs(j)) for j, _ in jobs))


def _dry_run() -> bool:
    """Whether this is `snakemake -n` (the executor is not known while the Snakefile is read)."""
    return any(a in ("--dry-run", "--dryrun") or (a.startswith("-") and not a.startswith("--") and "n" in a[1:])
               for a in sys.argv[1:])


if _dry_run() and TRAIN.dataframe.size:
    _asks = [(train_runtime(SimpleNamespace(method=m, scenario=sc)), train_mem(SimpleNamespace(method=m, scenario=sc)))
             for m, sc, _ in TRAIN.dataframe.drop_duplicates(["method", "scenario"]).itertuples(index=False)
             if m in LEARNERS + VARIANTS]
    if _asks:
        print(f"auv-search-bench: the longest training job asks for {max(a for a, _ in _asks)} min (max_job_minutes "
              f"{PC.max_job_minutes}: a longer run is resubmitted and resumes from its checkpoint) and at most "
              f"{max(b for _, b in _asks)} MB; every job's resources: --workflow-profile none, or "
              "python -m tools.job_resources CONFIG", file=sys.stderr)


onstart:
    _outputs = _dag_outputs()
    n, minutes = _expected_training_minutes(_outputs)
    if n:
        cores = max(1, workflow.cores or 1)
        def _length(m: float) -> str:
            return "under a minute" if m < 1 else f"about {m:.0f} min" if m < 90 else f"about {m / 60:.1f} h"

        print(f"auv-search-bench: {n} training job{'s' if n != 1 else ''} of the MADDPG family to run, expected to "
              f"take {_length(minutes)} of job time on the machine the estimates were measured on "
              f"(runner/resources.py), {_length(minutes / cores)} on {cores} core{'s' if cores != 1 else ''}, "
              "plus the evaluations; finished jobs are skipped. "
              f"A training job's progress: tail -f logs/{NAME}/train/<method>/<scenario>/seed<k>.log",
              file=sys.stderr)
    if PC.progress_minutes > 0:
        from runner.progress import pipeline_jobs, report_periodically

        report_periodically([j for j in pipeline_jobs(PC) if _outputs is None or str(j.done) in _outputs],
                            PC.progress_minutes)
        print(f"auv-search-bench: a progress line every {PC.progress_minutes:g} min (progress_minutes), weighted by "
              "the jobs' expected time; Ctrl-C stops the run and its jobs, and the same command resumes it",
              file=sys.stderr)
    plugin_jobs = [(p, s) for p in LEARNED_PLUGINS for s in PC.train_seeds
                   if not os.path.exists(policy_path(p, "default", s))
                   and (_outputs is None or str(Path(policy_path(p, "default", s))) in _outputs)]
    if plugin_jobs:
        names = ", ".join(dict.fromkeys(p for p, _ in plugin_jobs))
        print(f"auv-search-bench: and {len(plugin_jobs)} training job{'s' if len(plugin_jobs) != 1 else ''} of "
              f"learned plug-ins ({names}), whose length the suite cannot estimate", file=sys.stderr)


onsuccess:
    _outputs = _dag_outputs()
    if not PC.carry and (_outputs is None or str(Path(f"{REP}/report.md")) in _outputs):
        print(f"auv-search-bench: the report is {REP}/report.md", file=sys.stderr)


onerror:
    # an interrupted or failed run: what is kept and how to go on, after Snakemake's own lines
    print(f"auv-search-bench: stopped before the report. Finished jobs are kept, and each training job keeps its "
          f"last checkpoint ({CKPT}/); the same command resumes (a failed job's reason is in its log under "
          f"logs/{NAME}/)", file=sys.stderr)


rule all:
    input:
        f"{REP}/MANIFEST.json",


rule report_manifest:
    """The report folder's hashes, written last: a reference or a carried report is read only
    whole (runner/manifest.py)."""
    input:
        [] if PC.carry else f"{REP}/report.md",
        [f"{REP}/budget.md"] if PC.evaluate_best else [],
    output:
        f"{REP}/MANIFEST.json",
    localrule: True
    shell:
        "{PY} -m tools.manifest write {REP} > /dev/null"


rule resolved_config:
    output:
        f"{RES}/pipeline_config.yaml",
    params:
        config=lambda w: yaml.safe_dump(dict(config), sort_keys=True),
    localrule: True
    run:
        with open(output[0], "w") as f:
            f.write(params.config)


rule scenario_file:
    output:
        f"{RES}/scenarios/{{scenario}}.yaml",
    params:
        env=lambda w: SCENARIOS[w.scenario]["env"],
    localrule: True
    run:
        with open(output[0], "w") as f:
            yaml.safe_dump(dict(params.env), f)


if not PC.batch_seeds:

    rule train_maddpg_family:
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            policy=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/policy.pt",
            curve=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
        wildcard_constraints:
            method=LEARNED_RE,
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seed{{seed}}.tsv"
        retries: train_segments()
        threads: PC.threads
        resources:
            runtime=train_runtime,
            mem_mb=train_mem,
            cpus_per_task=PC.threads,
        params:
            out=lambda w, output: str(output.policy).rsplit("/", 1)[0],
            ckpt=lambda w: f"{CKPT}/{w.method}/{w.scenario}/seed{w.seed}",
            learner=lambda w: pairs(PC.learner_keys(w.method), {"threads": PC.threads}),
            every=PC.checkpoint_every,
            tb=TB,
            base=lambda w: PC.base_method(w.method),
            env=variant_env,
        shell:
            "{PY} -m runner.cli train --method {params.base} --scenario {input.scenario} {params.env} --seed {wildcards.seed}"
            " --out {params.out} --checkpoint-dir {params.ckpt} --checkpoint-every {params.every} {params.tb}"
            " --learner {params.learner}" + SNAPSHOTS + " >> {log} 2>&1"

else:  # batch_seeds: one job, one learner of every training seed (runner.train.train_learners)

    rule train_maddpg_family_seeds:
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            policy=[f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{s}/policy.pt" for s in PC.train_seeds],
            curve=[f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{s}/curve.csv" for s in PC.train_seeds],
        wildcard_constraints:
            method=LEARNED_RE,
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seeds.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seeds.tsv"
        retries: train_segments()
        threads: PC.threads
        resources:
            runtime=lambda w: train_runtime(w, len(PC.train_seeds)),
            mem_mb=lambda w: train_mem(w, len(PC.train_seeds)),
            cpus_per_task=PC.threads,
        params:
            out=lambda w: shlex.quote(f"{RES}/train/method~{w.method}/scenario~{w.scenario}/seed~{{seed}}"),
            seeds=" ".join(map(str, PC.train_seeds)),
            ckpt=lambda w: f"{CKPT}/{w.method}/{w.scenario}/seeds",
            learner=lambda w: pairs(PC.learner_keys(w.method), {"threads": PC.threads}),
            every=PC.checkpoint_every,
            tb=TB,
            base=lambda w: PC.base_method(w.method),
            env=variant_env,
        shell:
            "{PY} -m runner.cli train --method {params.base} --scenario {input.scenario} {params.env} --seeds {params.seeds}"
            " --out {params.out} --checkpoint-dir {params.ckpt} --checkpoint-every {params.every} {params.tb}"
            " --learner {params.learner}" + SNAPSHOTS + " >> {log} 2>&1"


rule train_ps_ppo:
    input:
        scenario=f"{RES}/scenarios/{{scenario}}.yaml",
    output:
        policy=f"{RES}/train/method~ps_ppo/scenario~{{scenario}}/seed~{{seed}}/policy.zip",
        curve=f"{RES}/train/method~ps_ppo/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
    log:
        f"logs/{NAME}/train/ps_ppo/{{scenario}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/train/ps_ppo/{{scenario}}/seed{{seed}}.tsv"
    retries: train_segments()
    threads: PC.threads
    resources:
        runtime=ppo_runtime,
        mem_mb=4000,
        cpus_per_task=PC.threads,
    params:
        out=lambda w, output: str(output.policy).rsplit("/", 1)[0],
        ckpt=lambda w: f"{CKPT}/ps_ppo/{w.scenario}/seed{w.seed}",
        ppo=pairs(PC.ppo, {"threads": PC.threads, "checkpoint_every": PC.checkpoint_every}),
        tb=TB,
    shell:
        "{PY} -m runner.cli train --method ps_ppo --scenario {input.scenario} --seed {wildcards.seed}"
        " --out {params.out} --checkpoint-dir {params.ckpt} {params.tb} --learner {params.ppo} >> {log} 2>&1"


if LEARNED_PLUGINS:

    rule train_plugin:
        """A learned plug-in (runner/plugin_training.py): its training function, given the
        scenario's counted env and the learners' budget in environment steps."""
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            plugin=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/plugin.json",
            curve=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
        wildcard_constraints:
            method="|".join(LEARNED_PLUGINS),
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seed{{seed}}.tsv"
        threads: PC.threads
        resources:
            runtime=lambda w: train_runtime(SimpleNamespace(method="maddpg", scenario=w.scenario)),
            mem_mb=4000,
            cpus_per_task=PC.threads,
        params:
            out=lambda w, output: str(output.plugin).rsplit("/", 1)[0],
            ckpt=lambda w: f"{CKPT}/{w.method}/{w.scenario}/seed{w.seed}",
            train=lambda w: shlex.quote(LEARNED_PLUGINS[w.method]["train"]),
            policy=lambda w: shlex.quote(LEARNED_PLUGINS[w.method]["policy"]),
            options=lambda w: ("--option " + pairs(LEARNED_PLUGINS[w.method]["options"])
                               if LEARNED_PLUGINS[w.method]["options"] else ""),
            learner=lambda w: pairs(PC.learner_keys()),
        shell:
            "{PY} -m runner.cli train --method {params.policy} --train {params.train} --method-name {wildcards.method}"
            " --scenario {input.scenario} --seed {wildcards.seed} --out {params.out} --checkpoint-dir {params.ckpt}"
            " --threads {PC.threads} {params.options} --learner {params.learner} >> {log} 2>&1"


def policy_path(method, scenario, seed):
    if method in LEARNED_PLUGINS:
        return f"{RES}/train/method~{method}/scenario~{scenario}/seed~{seed}/plugin.json"
    ext = "zip" if method == "ps_ppo" else "pt"
    return f"{RES}/train/method~{method}/scenario~{scenario}/seed~{seed}/policy.{ext}"


def policy_file(w):
    return policy_path(w.method, w.scenario, w.seed)


rule evaluate_learned:
    """A trained policy on the test seeds (or, with evaluate_on: validation, the validation seeds):
    the final one (``eval/``), or, with evaluate_best, the
    best on the validation seeds (``eval_best/``, MADDPG family)."""
    input:
        scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        policy=policy_file,
    output:
        episodes=f"{RES}/{{evaluation}}/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/episodes.csv",
        series=f"{RES}/{{evaluation}}/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/series.csv.gz",
    wildcard_constraints:
        method="|".join([LEARNED_RE, "ps_ppo", *LEARNED_PLUGINS]),
        evaluation="eval|eval_best",
    log:
        f"logs/{NAME}/{{evaluation}}/{{method}}/{{scenario}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/{{evaluation}}/{{method}}/{{scenario}}/seed{{seed}}.tsv"
    threads: 1
    resources:
        runtime=60,
        mem_mb=2000,
        cpus_per_task=1,
    params:
        out=lambda w, output: str(output.episodes).rsplit("/", 1)[0],
        policy=lambda w, input: (str(input.policy).removesuffix("policy.pt") + "policy_best.pt"
                                 if w.evaluation == "eval_best" else input.policy),
        episodes=PC.eval_episodes,
        seeds=PC.evaluate_on,
        first=FIRST_EPISODE,
        base=lambda w: (shlex.quote(LEARNED_PLUGINS[w.method]["policy"]) if w.method in LEARNED_PLUGINS
                        else PC.base_method(w.method)),
        env=variant_env,
    shell:
        "{PY} -m runner.cli evaluate --method {params.base} --method-name {wildcards.method} --policy {params.policy}"
        " {params.env}"
        " --scenario {input.scenario} --scenario-name {wildcards.scenario} --seed {wildcards.seed}"
        " --episodes {params.episodes} --on {params.seeds}{params.first} --out {params.out} > {log} 2>&1"


rule evaluate_heuristic:
    """An untrained policy on the test (or validation) seeds: a heuristic, or a plug-in given by import path."""
    input:
        scenario=f"{RES}/scenarios/{{scenario}}.yaml",
    output:
        episodes=f"{RES}/eval/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/episodes.csv",
        series=f"{RES}/eval/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/series.csv.gz",
    wildcard_constraints:
        method="|".join([*HEURISTICS, *PLUGINS]),
    log:
        f"logs/{NAME}/eval/{{method}}/{{scenario}}/seed{{seed}}.log",
    benchmark:
        f"{RES}/benchmarks/eval/{{method}}/{{scenario}}/seed{{seed}}.tsv"
    threads: 1
    resources:
        runtime=60,
        mem_mb=2000,
        cpus_per_task=1,
    params:
        out=lambda w, output: str(output.episodes).rsplit("/", 1)[0],
        policy=lambda w: shlex.quote(PLUGINS.get(w.method, w.method)),
        episodes=PC.eval_episodes,
        seeds=PC.evaluate_on,
        first=FIRST_EPISODE,
    shell:
        "{PY} -m runner.cli evaluate --method {params.policy} --method-name {wildcards.method}"
        " --scenario {input.scenario} --scenario-name {wildcards.scenario} --seed {wildcards.seed}"
        " --episodes {params.episodes} --on {params.seeds}{params.first} --out {params.out} > {log} 2>&1"


rule aggregate:
    input:
        episodes=expand(f"{RES}/eval/{EVAL.wildcard_pattern}/episodes.csv", zip, **EVAL.dataframe.to_dict("list")),
        series=expand(f"{RES}/eval/{EVAL.wildcard_pattern}/series.csv.gz", zip, **EVAL.dataframe.to_dict("list")),
        curves=expand(f"{RES}/train/{TRAIN.wildcard_pattern}/curve.csv", zip, **TRAIN.dataframe.to_dict("list")),
        config=f"{RES}/pipeline_config.yaml",
    output:
        episodes=f"{RES}/aggregate/episodes.csv",
        series=f"{RES}/aggregate/series_mean.csv",
        curves=f"{RES}/aggregate/curves.csv",
    log:
        f"logs/{NAME}/aggregate.log",
    benchmark:
        f"{RES}/benchmarks/aggregate.tsv"
    shell:
        "{PY} -m analysis.aggregate --config {input.config} --results {RES}"
        " --out-episodes {output.episodes} --out-series {output.series} --out-curves {output.curves} > {log} 2>&1"


rule gif:
    input:
        scenario=f"{RES}/scenarios/default.yaml",
        policy=lambda w: ([] if w.method in HEURISTICS or w.method in PLUGINS
                          else policy_path(w.method, "default", PC.train_seeds[0])),
    output:
        f"{REP}/gifs/{{method}}.gif",
    log:
        f"logs/{NAME}/gif/{{method}}.log",
    params:
        policy=lambda w, input: f"--policy {input.policy}" if input.policy else "",
        method=lambda w: shlex.quote({**PLUGINS, **{n: p["policy"] for n, p in LEARNED_PLUGINS.items()}}.get(
            w.method, w.method)),
    shell:
        "{PY} -m analysis.gif --method {params.method} --label {wildcards.method} {params.policy} --scenario {input.scenario}"
        " --out {output} > {log} 2>&1"


rule report:
    input:
        episodes=rules.aggregate.output.episodes,
        series=rules.aggregate.output.series,
        curves=rules.aggregate.output.curves,
        gifs=expand(f"{REP}/gifs/{{method}}.gif", method=GIF_METHODS),
        config=f"{RES}/pipeline_config.yaml",
    output:
        report=f"{REP}/report.md",
    log:
        f"logs/{NAME}/report.log",
    benchmark:
        f"{RES}/benchmarks/report.tsv"
    shell:
        "{PY} -m analysis.report --config {input.config} --results {RES} --reports {REP} > {log} 2>&1"


if PC.evaluate_best:

    rule budget_report:
        input:
            episodes=run_files("eval", "episodes.csv") if PC.carry else rules.aggregate.output.episodes,
            curves=run_files("train", "curve.csv", True) if PC.carry else rules.aggregate.output.curves,
            best=run_files("eval_best", "episodes.csv", True) if PC.carry else
                 expand(f"{RES}/eval_best/{BEST.wildcard_pattern}/episodes.csv", zip, **BEST.dataframe.to_dict("list")),
            config=f"{RES}/pipeline_config.yaml",
        output:
            report=f"{REP}/budget.md",
            stability=f"{REP}/budget_stability.csv",
            curves=f"{REP}/budget_curves.csv.gz",
            episodes=f"{REP}/budget_episodes.csv.gz",
            settings=f"{REP}/budget_config.yaml",
        log:
            f"logs/{NAME}/budget_report.log",
        benchmark:
            f"{RES}/benchmarks/budget_report.tsv"
        shell:
            "{PY} -m analysis.budget --config {input.config} --results {RES} --reports {REP}"
            + "".join(f" --carry {shlex.quote(c)}" for c in PC.carry_reports()) + " > {log} 2>&1"
