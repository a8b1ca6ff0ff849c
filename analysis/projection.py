"""What a pipeline config's training would cost, projected from runs that were measured.

The MADDPG-family jobs dominate a report's time. For each training job of ``--config``, one
run costs its warm-up and learning episodes at the measured seconds per env step and per
update (``analysis.cost.measured_costs``: median episodes of the measured runs, the same
method on the default scenario, the update scaled by the batch), plus its periodic
evaluation episodes at the env's cost per step. Another fleet size scales the run by the
benchmark record's ratio (``perf/records/bench_learner*.json``, the one of the measured
run's CPU where one is committed, else the first machine's: ms per training step at that fleet
size over 6 AUVs); speed and sonar radius are taken at the default's
cost. Evaluation jobs, heuristics and PS-PPO are not projected: the run's report times them.
Usage::

    auv-bench cost --measured .study/results/budget --config config/config.yaml \
        [--learner update_every=10] [--cores 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
import yaml

from algorithms.config import LearnerConfig
from analysis.cost import benchmark_record, measured_costs, record_machine, run_machine
from analysis.load import load_results
from benchmark.config import EnvConfig
from runner.pipeline_config import LEARNERS, PipelineConfig

def run_seconds(row: pd.Series, learner: dict, env: EnvConfig, fleet_scale: float) -> float:
    """One training run's projected seconds (one thread)."""
    d = LearnerConfig()
    episodes, warmup = learner.get("episodes", d.episodes), learner.get("warmup_episodes", d.warmup_episodes)
    every, batch = learner.get("update_every", d.update_every), learner.get("batch_size", d.batch_size)
    interval, evals = learner.get("eval_interval", d.eval_interval), learner.get("eval_episodes", d.eval_episodes)
    steps = env.max_cycles
    evaluated = (episodes // interval) * evals if interval else 0
    seconds = (episodes + evaluated) * steps * row.env_s_per_step \
        + (episodes - warmup) * (steps // every) * row.update_s * batch / row.batch_size
    return seconds * fleet_scale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--measured", type=Path, required=True, help="results/<name> of the measured run")
    ap.add_argument("--config", type=Path, required=True, help="the pipeline config to project")
    ap.add_argument("--learner", nargs="*", default=[], metavar="KEY=VALUE",
                    help="learner keys over the config's, to project a budget before choosing it")
    ap.add_argument("--cores", type=int, default=2, help="cores the jobs share (perfect packing assumed)")
    args = ap.parse_args()
    measured_cfg = PipelineConfig.from_mapping(yaml.safe_load((args.measured / "pipeline_config.yaml").read_text()))
    target = PipelineConfig.from_mapping(yaml.safe_load(args.config.read_text()))
    costs = measured_costs(load_results(args.measured, kind="curves"), measured_cfg, args.measured / "benchmarks")
    costs = costs[costs.scenario == "default"].set_index("method")
    found = benchmark_record(run_machine(args.measured))
    if found is None:
        raise SystemExit("auv-bench cost: no learner benchmark record in perf/records/")
    measured = record_machine(found[1])
    print(f"fleet sizes scaled by perf/records/{found[0].name} ({measured.describe() if measured else '?'})")
    record = found[1]["agents"]
    overrides = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.learner)}
    scenarios = target.all_scenarios()
    rows = []
    for job in target.jobs():
        method = target.base_method(job["method"])
        if method not in LEARNERS:
            continue
        if method not in costs.index:
            raise SystemExit(f"project_cost: {method} was not measured in {args.measured}")
        env = EnvConfig.from_mapping(scenarios[job["scenario"]]["env"])
        scale = record[str(env.n_agents)]["batched_ms_per_step"] / record["6"]["batched_ms_per_step"]
        learner = {**target.learner_keys(job["method"]), **overrides}
        rows.append({"method": job["method"], "scenario": job["scenario"],
                     "minutes": run_seconds(costs.loc[method], learner, env, scale) / 60})
    table = pd.DataFrame(rows)
    per = table.groupby(["method", "scenario"]).minutes.agg(["count", "mean", "sum"]).round(1)
    print(per.to_string())
    total = table.minutes.sum()
    print(f"\nMADDPG-family training: {len(table)} runs, {total:.0f} core-minutes, "
          f"{total / args.cores:.0f} min on {args.cores} cores at perfect packing "
          f"(measured in {args.measured}; fleet sizes scaled by {found[0].name})")


if __name__ == "__main__":
    main()
