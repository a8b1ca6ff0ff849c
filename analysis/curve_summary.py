"""What a training run's ``curve.csv`` says about learning, beyond its return.

Prints, for one or more runs (a training folder, or its ``curve.csv``):

* every periodic noise-free evaluation on the validation seeds: f1, f2, targets found, the
  worst AUV's own coverage and the share of turns at the limit;
* per block of ``--every`` learning episodes, the means of what the actions and the critics
  did: ``saturation`` (actions within 10% of the turn limit), ``preact_abs``, ``q_abs``,
  ``q_episode`` and ``return_episode`` (the critics' Q against the returns the same steps
  collected) and their difference ``q_bias``, the exploration noise, and seconds per episode.

The docs' learning rows are printed by this script. Usage::

    auv-bench curve runs/X [runs/Y ...] [--every 20]

A run stopped before its end has no ``curve.csv`` yet: give its ``checkpoint.pt``, whose
curve holds every episode up to the last checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

EVALUATED = {"eval_exploration_rate": "f1", "eval_uncertainty": "f2", "eval_targets_detected": "targets",
             "eval_auv_coverage_min": "worst AUV coverage", "eval_turn_limit_share": "turns at limit"}
BLOCKS = ("saturation", "preact_abs", "q_abs", "q_episode", "return_episode", "q_bias", "noise_std", "wall_s")


def summary(curve: pd.DataFrame, every: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(the periodic evaluations, the per-block means of the learning episodes)."""
    evaluated = curve.dropna(subset=["eval_exploration_rate"]) if "eval_exploration_rate" in curve else curve.iloc[:0]
    evals = evaluated[["episode", *[c for c in EVALUATED if c in curve]]].rename(columns=EVALUATED)
    evals["episode"] += 1
    # a learned plug-in's or BenchMARL's curve has no warm-up column: every episode is a learning one
    learning = curve[~curve.warmup.astype(bool)] if "warmup" in curve else curve
    first = int(learning.episode.min()) if len(learning) else 0
    block = (learning.episode - first) // every
    means = learning.groupby(block)[[c for c in BLOCKS if c in curve]].mean()
    means.index = [f"{first + every * b + 1}-{min(first + every * (b + 1), int(learning.episode.max()) + 1)}"
                   for b in means.index]
    means.index.name = "episodes"
    return evals.reset_index(drop=True), means


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="training folders, curve.csv or checkpoint.pt files")
    parser.add_argument("--every", type=int, default=20, help="learning episodes per block")
    args = parser.parse_args()
    for run in args.runs:
        path = run / "curve.csv" if run.is_dir() else run
        if path.suffix == ".pt":  # a run stopped early: the curve its last checkpoint holds
            from runner.files import load_checkpoint

            curve = pd.DataFrame(load_checkpoint(path)["curves"][0])
        else:
            from runner.files import TableError, read_table

            try:
                curve = read_table(path)
            except (OSError, TableError) as err:
                raise SystemExit(f"auv-bench curve: {err}") from None
        evals, means = summary(curve, args.every)
        print(f"## {path}\n\nperiodic evaluations (validation seeds, noise-free):\n")
        print(evals.round(3).to_markdown(index=False))
        print(f"\nlearning episodes, means per block of {args.every}:\n")
        print(means.round(3).to_markdown())
        print()


if __name__ == "__main__":
    main()
