# Training: one rule per kind of method (runner/methods.py's KINDS), each for every method of
# that kind the config runs; what the commands say comes from runner/workflow.py.

LEARNER = W.pattern("learner")  # the MADDPG family and its ablation variants


if not PC.batch_seeds:

    rule train_maddpg_family:
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            policy=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/policy.pt",
            curve=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
        wildcard_constraints:
            method=LEARNER,
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seed{{seed}}.tsv"
        retries: W.train_segments()
        threads: PC.threads
        resources:
            runtime=W.runtime,
            mem_mb=W.memory,
            cpus_per_task=PC.threads,
        params:
            out=lambda w, output: str(output.policy).rsplit("/", 1)[0],
            ckpt=lambda w: W.checkpoint(w.method, w.scenario, w.seed),
            learner=lambda w: W.learner_words(w.method),
            every=PC.checkpoint_every,
            tb=TB,
            base=lambda w: W.methods[w.method].trained_method,
            env=lambda w: W.variant_env_words(w.method),
        shell:
            "{PY} -m runner.cli train --method {params.base} --scenario {input.scenario} {params.env} --seed {wildcards.seed}"
            " --out {params.out} --checkpoint-dir {params.ckpt} --checkpoint-every {params.every} {params.tb}"
            " --learner {params.learner}" + W.snapshots + " >> {log} 2>&1"

else:  # batch_seeds: one job, one learner of every training seed (runner.train.train_learners)

    rule train_maddpg_family_seeds:
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            policy=[f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{s}/policy.pt" for s in PC.train_seeds],
            curve=[f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{s}/curve.csv" for s in PC.train_seeds],
        wildcard_constraints:
            method=LEARNER,
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seeds.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seeds.tsv"
        retries: W.train_segments()
        threads: PC.threads
        resources:
            runtime=lambda w: W.runtime(w, len(PC.train_seeds)),
            mem_mb=lambda w: W.memory(w, len(PC.train_seeds)),
            cpus_per_task=PC.threads,
        params:
            out=lambda w: shlex.quote(f"{RES}/train/method~{w.method}/scenario~{w.scenario}/seed~{{seed}}"),
            seeds=" ".join(map(str, PC.train_seeds)),
            ckpt=lambda w: f"{CKPT}/{w.method}/{w.scenario}/seeds",
            learner=lambda w: W.learner_words(w.method),
            every=PC.checkpoint_every,
            tb=TB,
            base=lambda w: W.methods[w.method].trained_method,
            env=lambda w: W.variant_env_words(w.method),
        shell:
            "{PY} -m runner.cli train --method {params.base} --scenario {input.scenario} {params.env} --seeds {params.seeds}"
            " --out {params.out} --checkpoint-dir {params.ckpt} --checkpoint-every {params.every} {params.tb}"
            " --learner {params.learner}" + W.snapshots + " >> {log} 2>&1"


if W.names("sb3"):

    rule train_sb3:
        """A Stable-Baselines3 learner (PS-PPO): its budget block and the job's threads."""
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            policy=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/policy.zip",
            curve=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
        wildcard_constraints:
            method=W.pattern("sb3"),
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seed{{seed}}.tsv"
        retries: W.train_segments()
        threads: PC.threads
        resources:
            runtime=W.runtime,
            mem_mb=W.memory,
            cpus_per_task=PC.threads,
        params:
            out=lambda w, output: str(output.policy).rsplit("/", 1)[0],
            ckpt=lambda w: W.checkpoint(w.method, w.scenario, w.seed),
            learner=lambda w: W.learner_words(w.method),
            tb=TB,
        shell:
            "{PY} -m runner.cli train --method {wildcards.method} --scenario {input.scenario} --seed {wildcards.seed}"
            " --out {params.out} --checkpoint-dir {params.ckpt} {params.tb} --learner {params.learner} >> {log} 2>&1"


if W.names("plugin"):

    rule train_plugin:
        """A learned plug-in (runner/plugin_training.py): its training function, given the
        scenario's counted env and the learners' budget in environment steps."""
        input:
            scenario=f"{RES}/scenarios/{{scenario}}.yaml",
        output:
            plugin=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/plugin.json",
            curve=f"{RES}/train/method~{{method}}/scenario~{{scenario}}/seed~{{seed}}/curve.csv",
        wildcard_constraints:
            method=W.pattern("plugin"),
        log:
            f"logs/{NAME}/train/{{method}}/{{scenario}}/seed{{seed}}.log",
        benchmark:
            f"{RES}/benchmarks/train/{{method}}/{{scenario}}/seed{{seed}}.tsv"
        threads: PC.threads
        resources:
            runtime=W.runtime,
            mem_mb=W.memory,
            cpus_per_task=PC.threads,
        params:
            out=lambda w, output: str(output.plugin).rsplit("/", 1)[0],
            ckpt=lambda w: W.checkpoint(w.method, w.scenario, w.seed),
            train=lambda w: shlex.quote(W.methods[w.method].train),
            policy=lambda w: W.evaluated_as(w.method),
            options=lambda w: W.plugin_options(w.method),
            learner=lambda w: W.learner_words(w.method),
        shell:
            "{PY} -m runner.cli train --method {params.policy} --train {params.train} --method-name {wildcards.method}"
            " --scenario {input.scenario} --seed {wildcards.seed} --out {params.out} --checkpoint-dir {params.ckpt}"
            " --threads {PC.threads} {params.options} --learner {params.learner} >> {log} 2>&1"
