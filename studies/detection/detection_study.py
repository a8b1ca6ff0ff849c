"""Which open choices decide detection (f3)? Scripted fleets, one factor at a time.

Usage: ``python studies/detection/detection_study.py [--episodes 5] [--methods formation lawnmower]``.
Prints a Markdown table: for each factor value (all else at the defaults), the mean f3
(detected cells at the final step), distinct targets found, false-positive cells and f1.
Scripted policies keep learning out of the way; the table is the evidence behind the
detection defaults in ``docs/model.md``.
"""

from __future__ import annotations

import argparse

import pandas as pd

from baselines.heuristics import HEURISTICS
from benchmark.config import EnvConfig
from runner.evaluate import evaluate_policy, evaluation_seeds

FACTORS: list[tuple[str, object]] = [
    ("defaults", None),
    ("sensor_model", "constant"),
    ("target_policy", "random"),
    ("target_speed", 0.0),
    ("p_detect", 0.6), ("p_false", 0.2),
    ("eta", 0.95), ("eta", 0.995), ("eta", 1.0),
    ("fusion_weight", 0.01),
    ("fleet_map", "most_informed"),
    ("xi", 0.8),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--methods", nargs="*", default=["formation", "lawnmower"], choices=sorted(HEURISTICS))
    parser.add_argument("--env", nargs="*", default=[], metavar="KEY=VALUE", help="a common base scenario")
    args = parser.parse_args()
    from runner.cli import parse_pairs

    base = parse_pairs(args.env, "env")
    seeds = evaluation_seeds(args.episodes)
    rows = []
    for key, value in FACTORS:
        env = EnvConfig.from_mapping(base if value is None else {**base, key: value})
        for method in args.methods:
            ep, _ = evaluate_policy(HEURISTICS[method](), env, seeds, {})
            rows.append({"factor": "defaults" if value is None else f"{key}={value}", "method": method,
                         "f3": ep.detected_cells.mean(), "targets_found": ep.targets_detected.mean(),
                         "false_positive_cells": ep.false_positive_cells.mean(), "f1": ep.exploration_rate.mean()})
            print(f"  {rows[-1]['factor']:<28} {method:<10} f3 {rows[-1]['f3']:.2f}", flush=True)
    table = pd.DataFrame(rows).pivot(index="factor", columns="method")
    table = table.reindex([r["factor"] for r in rows[:: len(args.methods)]])
    print(f"\n{args.episodes} episodes per cell, evaluation seeds 0..{args.episodes - 1}\n")
    print(table.round(2).to_markdown())


if __name__ == "__main__":
    main()
