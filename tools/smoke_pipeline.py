"""CI smoke run: the whole pipeline on config/tiny.yaml, then checks that the report holds
what it must (every table with a row per method and sweep value, every figure, the report).

Usage: ``python -m tools.smoke_pipeline [--record tests/data/identity.json]`` (from the
repository root; a few minutes, README). Its tables must equal the ones recorded for this CPU
kind; ``--record`` stores them instead, for a change that is meant to move them (say why in
its commit). ``AUV_NUMERICS=portable python -m tools.smoke_pipeline`` runs every job under the
portable numerics (the config's ``numerics`` key) and checks or records the AVX2 kind's tables.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import runner  # noqa: F401  (first: it applies AUV_NUMERICS before numpy loads; runner/numerics_setting.py)
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from baselines.heuristics import HEURISTICS
from benchmark.env import AUVSearchEnv

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests/data/identity.json"
# the tables whose digests the record holds (runner.identity.table_digest: every column but wall times)
TABLES = ("reports/tiny/ablations.csv", "reports/tiny/aggregate_iqm.csv", "reports/tiny/grid.csv",
          "reports/tiny/probability_of_improvement.csv", "reports/tiny/summary.csv",
          "reports/tiny/table3_fleet_size.csv", "results/tiny/aggregate/curves.csv",
          "results/tiny/aggregate/episodes.csv", "results/tiny/aggregate/series_mean.csv")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--record", type=Path, help="store this CPU kind's tables in this record instead of comparing")
    args = ap.parse_args(argv)
    cfg = yaml.safe_load((ROOT / "config/tiny.yaml").read_text())
    name = cfg["name"]
    for path in (ROOT / "results" / name, ROOT / "reports" / name, ROOT / "checkpoints" / name):
        shutil.rmtree(path, ignore_errors=True)
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", "--configfile", "config/tiny.yaml"]
    setting = os.environ.get("AUV_NUMERICS", "native")
    env = {k: v for k, v in os.environ.items() if k != "AUV_NUMERICS"}  # Snakemake loads numpy first:
    if setting != "native":  # the jobs get the setting from the config, before their numpy loads
        cmd += ["--config", f"numerics={setting}"]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True, env=env)

    reports = ROOT / "reports" / name
    for f in ["report.md", "summary.csv", "fig5_training_curves.png", "fig5_training_curves.pdf",
              "fig6_fleet_size.png", "table3_fleet_size.md", "table3_fleet_size.tex", "sensitivity.png"]:
        assert (reports / f).exists(), f"missing {f}"
    version = AUVSearchEnv.metadata["name"]
    for page in sorted(set(reports.glob("*.md")) - {reports / "report.md"}):  # the tables, read apart
        assert page.read_text().startswith(f"Env version `{version}`"), f"{page.name} does not name its env version"
    assert f"Env version **{version}**" in (reports / "report.md").read_text()
    episodes = pd.read_csv(ROOT / "results" / name / "aggregate" / "episodes.csv")
    n_learned = len(cfg["train_seeds"])
    swept = sum(len(v) - 1 for v in cfg["sweeps"].values())
    learned = [m for m in cfg["methods"] if m not in HEURISTICS]
    swept_learned = [m for m in learned if m in cfg.get("sweep_learners", learned)]
    heuristics = [m for m in cfg["methods"] if m in HEURISTICS]
    sens = sum(len(s["values"]) for s in cfg["sensitivity"]["sweeps"]) * len(cfg["sensitivity"]["methods"])
    variants = cfg.get("ablations", [])
    runs = (len(learned) * n_learned + len(heuristics)) + swept * (len(swept_learned) * n_learned + len(heuristics))
    runs += len(variants) * n_learned  # ablation variants: the default scenario, every seed
    from runner.pipeline_config import PipelineConfig

    pipeline = PipelineConfig.from_mapping(cfg)
    grid_only = [s for s, v in pipeline.scenarios().items() if v["sweep"] == "grid"]  # cells that are no sweep point
    runs += len(grid_only) * (len(swept_learned) * n_learned + len(heuristics))
    plugins = cfg.get("plugins", [])
    learned_plugins = [p for p in plugins if "train" in p or "benchmarl" in p]
    runs += (len(plugins) - len(learned_plugins)) * (1 + swept + len(grid_only))  # every scenario but sensitivity
    runs += len(learned_plugins) * n_learned  # learned plug-ins: the default scenario, every training seed
    expected = (runs + sens) * cfg["eval_episodes"]
    assert len(episodes) == expected, f"aggregate has {len(episodes)} rows, expected {expected}"
    table = pd.read_csv(reports / "table3_fleet_size.csv")
    for method in heuristics + swept_learned:
        for value in cfg["sweeps"]["n_agents"]:
            rows = table[(table.method == method) & (table.value == value)]
            assert len(rows) > 0, f"table3 has no row for {method} at n_agents={value}"
    for method in cfg["methods"] + [p["name"] for p in learned_plugins]:
        assert (reports / "gifs" / f"{method}.gif").exists(), f"missing GIF of {method}"
    summary = pd.read_csv(reports / "summary.csv")
    # the report's numbers are an aggregation of the evaluated episodes: recompute every mean
    for (method, scenario), g in episodes.groupby(["method", "scenario"]):
        by_run = g.groupby("seed") if g.seed.nunique() > 1 else None
        for metric in ("exploration_rate", "uncertainty", "targets_detected"):
            expected = (by_run[metric].mean().mean() if by_run is not None else g[metric].mean())
            row = summary[(summary.method == method) & (summary.scenario == scenario) & (summary.metric == metric)]
            assert len(row) == 1 and abs(float(row["mean"].iloc[0]) - expected) < 1e-9, (method, scenario, metric)
    for plugin in plugins:
        assert plugin["name"] in set(summary.method), f"the summary has no row of plug-in {plugin['name']}"
    curves = pd.read_csv(ROOT / "results" / name / "aggregate" / "curves.csv")
    for plugin in learned_plugins:  # trained on every seed, its curve ending in a validation
        mine = curves[curves.method == plugin["name"]]
        assert set(mine.seed) == set(cfg["train_seeds"]), f"curves of {plugin['name']}: seeds {set(mine.seed)}"
        assert mine.groupby("seed").eval_exploration_rate.last().notna().all(), plugin["name"]
    if cfg.get("grid"):
        assert (reports / "grid.csv").exists() and "## Factorial grid" in (reports / "report.md").read_text()
        for metric in ("exploration_rate", "uncertainty"):
            assert (reports / f"grid_{metric}.png").exists(), f"missing the grid's heat map of {metric}"
    if variants:
        import json

        for variant in variants:  # a variant's run differs from its base's in its own keys only
            def config(method):
                folder = ROOT / "results" / name / "train" / f"method~{method}" / "scenario~default" / "seed~0"
                return json.loads((folder / "provenance.json").read_text())["config"]

            mine, base = config(variant["name"]), config(variant["method"])
            for part in ("learner", "env"):
                changed = {k for k in mine[part] if mine[part][k] != base[part].get(k)}
                assert changed == set(variant.get(part, {})), (variant["name"], part, changed)
        ablations = pd.read_csv(reports / "ablations.csv")
        assert set(ablations.variant) == {v["name"] for v in variants}, "ablations.csv misses a variant"
        assert "## Ablations" in (reports / "report.md").read_text(), "the report has no ablation section"
    swept = [m for m in cfg.get("sweep_learners", []) if m in cfg.get("methods", [])]
    if swept and any(len(values) > 1 for values in cfg.get("sweeps", {}).values()):
        trends = (reports / "report.md").read_text().partition("## The paper's trends along the sweeps")[2]
        assert trends, "the report has no section on the paper's trends"
        sections = {part.split("\n", 1)[0]: part for part in trends.split("### ")[1:]}
        for method in swept:  # each its own table and its count beside random's and the lawnmower's
            assert "signs agreeing" in sections.get(method, "") and "random" in sections[method], method
    if args.record:
        record_tables(name, args.record)
    else:
        same_tables(name)
    print(f"smoke pipeline ok: {len(episodes)} episode rows, report at {reports / 'report.md'}")


def record_tables(name: str, path: Path) -> None:
    """Store the tiny pipeline's table digests for this CPU kind in ``path`` (its other entries kept)."""
    from runner.identity import add_to_record, cpu_kind, table_digest

    if name != "tiny":
        raise SystemExit(f"--record: the record holds config/tiny.yaml's tables, not {name!r}'s")
    add_to_record(path, {"tiny_pipeline": {t: table_digest(ROOT / t) for t in TABLES}})
    print(f"smoke pipeline: {len(TABLES)} tables recorded for {cpu_kind()} in {path}")


def same_tables(name: str) -> None:
    """The tiny pipeline's tables are the ones recorded for this CPU kind (tests/data/identity.json):
    a change that moves them computes something else."""
    from runner.identity import cpu_kind, recorded_entry, table_digest

    recorded = recorded_entry(json.loads(RECORD.read_text())) or {}
    tables = recorded.get("tiny_pipeline") if name == "tiny" else None
    if not tables:
        print(f"smoke pipeline: no recorded tables for CPU kind {cpu_kind()!r}; identity not checked")
        return
    moved = [t for t, digest in tables.items() if table_digest(ROOT / t) != digest]
    assert not moved, f"the tiny pipeline's tables differ from the recorded ones on this CPU kind: {moved}"
    print(f"smoke pipeline: {len(tables)} tables identical to the record for {cpu_kind()}")


if __name__ == "__main__":
    main()
