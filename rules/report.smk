# The aggregate, the rendered episodes, the report, and the report folder's manifest (written
# last: a reference or a carried report is read only whole, runner/manifest.py).

rule report_manifest:
    """The report folder's hashes, written last: a reference or a carried report is read only
    whole (runner/manifest.py)."""
    input:
        f"{REP}/report.md",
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
