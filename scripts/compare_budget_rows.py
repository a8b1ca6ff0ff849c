"""Rows of the budget study side by side: does a change make each learner keep what it learned?

Each row is a committed budget report (``budget_stability.csv``, ``budget_test.csv``, written by
``analysis.budget``) of the same learners and training seeds at one setting. Usage::

    python scripts/compare_budget_rows.py reports/reference/budget reports/reference/budget_lr [...]

Prints, per learner and row: the bar of issue 20 on the validation curves (the mean over seeds
of the last evaluation's f1 over the mean of each seed's best), each seed's last / best, the
final policies' f1 and f2 on the test seeds, and the change of each seed's last f1 against the
first row (the same seeds, so the pairs are the seeds' own).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

BAR = 0.95  # issue 20: the last evaluation at least 0.95 of the best, mean over seeds


def rows(folders: list[Path]) -> str:
    stab = {f.name: pd.read_csv(f / "budget_stability.csv") for f in folders}
    test = {f.name: pd.read_csv(f / "budget_test.csv") for f in folders}
    first = folders[0].name
    lines = ["| learner | row | mean best f1 | mean last f1 | last / best | bar | per seed last / best "
             "| last f1 change per seed (vs " + first + ") | test f1, final | test f2, final |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for method in sorted(stab[first].method.unique()):
        base = stab[first][stab[first].method == method].set_index("seed")
        for name in stab:
            s = stab[name][stab[name].method == method].set_index("seed")
            ratio = s.last_f1.mean() / s.best_f1.mean()
            change = " ".join(f"{d:+.3f}" for d in (s.last_f1 - base.last_f1.reindex(s.index)))
            t = test[name][(test[name].method == method) & (test[name].policy == "final")]
            lines.append(
                f"| {method} | {name} | {s.best_f1.mean():.3f} | {s.last_f1.mean():.3f} | {ratio:.3f} | "
                f"{'holds' if ratio >= BAR else 'fails'} | {' '.join(f'{r:.3f}' for r in s.last_over_best)} | "
                f"{change if name != first else ''} | {t.exploration_rate.iloc[0]:.3f} | {t.uncertainty.iloc[0]:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", type=Path, help="committed budget report folders, the first the base")
    print(rows(parser.parse_args().reports))


if __name__ == "__main__":
    main()
