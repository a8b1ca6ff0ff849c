# Evaluation: a trained method's policy, or an untrained one (a heuristic, a plug-in policy), on
# the test seeds (or, with evaluate_on: validation, the validation seeds).


def policy_file(w):
    return W.policy_path(w.method, w.scenario, w.seed)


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
        method=W.pattern("learner", "sb3", "plugin"),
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
        first=W.first_episode,
        base=lambda w: W.evaluated_as(w.method),
        env=lambda w: W.variant_env_words(w.method),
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
        method=W.pattern("heuristic", "policy"),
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
        policy=lambda w: W.evaluated_as(w.method),
        episodes=PC.eval_episodes,
        seeds=PC.evaluate_on,
        first=W.first_episode,
    shell:
        "{PY} -m runner.cli evaluate --method {params.policy} --method-name {wildcards.method}"
        " --scenario {input.scenario} --scenario-name {wildcards.scenario} --seed {wildcards.seed}"
        " --episodes {params.episodes} --on {params.seeds}{params.first} --out {params.out} > {log} 2>&1"
