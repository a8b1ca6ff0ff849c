# The aggregate, the rendered episodes, the report, and the report folder's manifest (written
# last: a reference or a carried report is read only whole, runner/manifest.py).

BEST = (Paramspace(W.jobs[W.jobs.method.isin(W.names("learner"))][["method", "scenario", "seed"]])
        if PC.evaluate_best else None)
# A budget row carried across sessions (PC.carry): the runs its committed reports hold in full
# are not computed again, and only the budget report, which takes them from there, is written.
if PC.carry:
    from analysis.budget_runs import held_runs

    CARRIED = held_runs(PC, config)
    OWN = [(m, s) for m, sc, s in W.jobs[["method", "scenario", "seed"]].itertuples(index=False)
           if sc == "default" and (m, s) not in CARRIED]
    print(f"carried from {', '.join(PC.carry_reports())}: {len(CARRIED)} runs; to compute here: {len(OWN)}",
          file=sys.stderr)


def run_files(kind, name, learners_only=False):
    """The result files of the runs a carried row computes itself."""
    return [f"{RES}/{kind}/method~{m}/scenario~default/seed~{s}/{name}" for m, s in OWN
            if not learners_only or (W.methods[m].kind == "learner" and W.methods[m].base is None)]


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
        policy=lambda w: ([] if not W.methods[w.method].trains
                          else W.policy_path(w.method, "default", PC.train_seeds[0])),
    output:
        f"{REP}/gifs/{{method}}.gif",
    log:
        f"logs/{NAME}/gif/{{method}}.log",
    params:
        policy=lambda w, input: f"--policy {input.policy}" if input.policy else "",
        method=lambda w: W.evaluated_as(w.method),
    shell:
        "{PY} -m analysis.gif --method {params.method} --label {wildcards.method} {params.policy} --scenario {input.scenario}"
        " --out {output} > {log} 2>&1"


rule report:
    input:
        episodes=rules.aggregate.output.episodes,
        series=rules.aggregate.output.series,
        curves=rules.aggregate.output.curves,
        gifs=expand(f"{REP}/gifs/{{method}}.gif", method=W.gif_methods()),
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
