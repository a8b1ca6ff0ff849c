"""Does any of the budget study's diagnostics tell which runs decay? Rank correlations over runs.

Reads committed budget reports (``budget_behaviour.csv``: the critic's bias against the
returns collected, the training actions' saturation, the last evaluation's turns at the
limit and worst AUV's coverage; ``budget_stability.csv``: each run's best and last evaluated
f1) and prints, over all their runs pooled, Spearman's rank correlation of each diagnostic
with the run's last / best and its last f1, with its p-value. Usage::

    python studies/budget/decay_correlates.py studies/budget/historical_v1/budget studies/budget/historical_v1/budget_lr

A diagnostic that drives the decay should rank the runs by it; with 3 seeds per learner and
row, only a strong one can show.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from scipy.stats import spearmanr

DIAGNOSTICS = {"q_bias": "Q - collected (overestimation)", "saturation": "training actions near the limit",
               "turns_at_limit": "evaluated turns at the limit", "worst_coverage": "worst AUV's coverage"}
OUTCOMES = {"last_over_best": "last / best", "last_f1": "last f1"}


def pooled_runs(reports: list[Path]) -> pd.DataFrame:
    """One row per run (row, method, seed): its diagnostics beside its stability figures."""
    frames = []
    for folder in reports:
        behaviour = pd.read_csv(folder / "budget_behaviour.csv")
        stability = pd.read_csv(folder / "budget_stability.csv")
        frames.append(behaviour.merge(stability, on=["method", "seed"]).assign(row=folder.name))
    return pd.concat(frames, ignore_index=True)


def correlations(runs: pd.DataFrame) -> str:
    lines = [f"Spearman's rank correlation over {len(runs)} runs ({', '.join(sorted(runs.row.unique()))}):", "",
             "| diagnostic | " + " | ".join(f"with {name} (p)" for name in OUTCOMES.values()) + " |",
             "|---|" + "---|" * len(OUTCOMES)]
    for column, name in DIAGNOSTICS.items():
        cells = []
        for outcome in OUTCOMES:
            rho, p = spearmanr(runs[column], runs[outcome])
            cells.append(f"{rho:+.2f} ({p:.2f})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", type=Path, help="committed budget report folders")
    print(correlations(pooled_runs(parser.parse_args().reports)))


if __name__ == "__main__":
    main()
