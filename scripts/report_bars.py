"""Issue 21's bars, read from a run: every learner seed against random's f1 interval, and the
sweep learner's every scenario against random's (the closing notes' tables). Usage::

    python scripts/report_bars.py --report reports/reference/default --results results/default
"""

from __future__ import annotations

import argparse

import pandas as pd

from analysis.load import load_results
from baselines.heuristics import HEURISTICS

F1 = "exploration_rate"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--report", required=True, help="a report folder (its summary.csv)")
    ap.add_argument("--results", required=True, help="the run's results folder (its evaluated episodes)")
    ap.add_argument("--sweep-method", default="per_cmaddpg")
    args = ap.parse_args()
    summary = pd.read_csv(f"{args.report}/summary.csv")
    episodes = load_results(args.results)
    rnd = summary[(summary.method == "random") & (summary.metric == F1)].set_index("scenario")
    learned = episodes[~episodes.method.isin(HEURISTICS)]
    print("Every learner seed against random's f1 interval (default scenario):")
    for method, g in learned[learned.scenario == "default"].groupby("method"):
        per_seed = g.groupby("seed")[F1].mean()
        hi = rnd.loc["default", "ci_high"]
        print(f"- {method}: {' '.join(f'{v:.3f}' for v in per_seed)}; above {hi:.3f}: "
              f"{int((per_seed > hi).sum())}/{len(per_seed)}")
    print(f"\n{args.sweep_method} per scenario against random's f1 interval:")
    print("| scenario | mean f1 | per seed | random f1 [CI] | above random's CI |\n|---|---|---|---|---|")
    mine = learned[learned.method == args.sweep_method]
    for scenario, g in mine.groupby("scenario", sort=False):
        per_seed, r = g.groupby("seed")[F1].mean(), rnd.loc[scenario]
        verdict = "yes" if per_seed.mean() > r.ci_high else f"no, by {r.ci_high - per_seed.mean():.3f}"
        print(f"| {scenario} | {per_seed.mean():.3f} | {' '.join(f'{v:.3f}' for v in per_seed)} | "
              f"{r['mean']:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}] | {verdict} |")


if __name__ == "__main__":
    main()
