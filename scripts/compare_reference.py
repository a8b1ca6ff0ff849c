"""A rerun's report against the committed reference, method by method.

Runs are bit-identical only on the same CPU kind at the same thread count (torch picks its
float kernels by instruction set, and training amplifies the last bit); on another machine
a rerun reproduces the reference statistically. This script says which: for every method x
scenario x metric of both ``summary.csv`` files, whether the rerun's mean lies within the
reference's 95% interval, and whether the two intervals overlap. Usage::

    python scripts/compare_reference.py [--run reports/default] [--reference reports/reference/default]
                                        [--metrics exploration_rate uncertainty targets_detected] [--out FILE.md]

Exit status 0 always (a comparison, not a test); the last line counts the agreements.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

KEY = ["method", "scenario", "metric"]


def compare(run: pd.DataFrame, reference: pd.DataFrame, metrics: list[str]) -> pd.DataFrame:
    """One row per method x scenario x metric present in both summaries."""
    cols = KEY + ["mean", "ci_low", "ci_high", "n"]
    both = run[run.metric.isin(metrics)][cols].merge(reference[reference.metric.isin(metrics)][cols], on=KEY,
                                                     suffixes=("_run", "_ref"))
    both["identical"] = np.isclose(both.mean_run, both.mean_ref, rtol=0, atol=1e-12)
    # a reference without an interval (one run) is met only by the identical value
    both["within_reference_ci"] = both.identical | ((both.mean_run >= both.ci_low_ref)
                                                    & (both.mean_run <= both.ci_high_ref))
    both["intervals_overlap"] = (both.ci_low_run <= both.ci_high_ref) & (both.ci_low_ref <= both.ci_high_run)
    return both[KEY + ["mean_ref", "ci_low_ref", "ci_high_ref", "n_ref", "mean_run", "ci_low_run", "ci_high_run",
                       "n_run", "identical", "within_reference_ci", "intervals_overlap"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=Path("reports/default"))
    parser.add_argument("--reference", type=Path, default=Path("reports/reference/default"))
    parser.add_argument("--metrics", nargs="+", default=["exploration_rate", "uncertainty", "targets_detected"])
    parser.add_argument("--out", type=Path, help="also write the table as Markdown here")
    args = parser.parse_args()
    for folder in (args.run, args.reference):
        if not (folder / "summary.csv").is_file():
            raise SystemExit(f"{folder}: no summary.csv (a report folder of the pipeline)")
    table = compare(pd.read_csv(args.run / "summary.csv"), pd.read_csv(args.reference / "summary.csv"), args.metrics)
    if table.empty:
        raise SystemExit("the two reports share no method x scenario x metric")
    text = table.round(4).to_markdown(index=False)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    n = len(table)
    print(f"{int(table.identical.sum())}/{n} identical, {int(table.within_reference_ci.sum())}/{n} within the "
          f"reference's 95% interval, {int(table.intervals_overlap.sum())}/{n} with overlapping intervals")


if __name__ == "__main__":
    main()
