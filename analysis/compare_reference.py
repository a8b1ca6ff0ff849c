"""A rerun's report against the committed reference, method by method.

Runs are bit-identical only on the same CPU kind at the same thread count (torch picks its
float kernels by instruction set, and training amplifies the last bit); on another machine
a rerun reproduces the reference statistically. This script says which: for every method x
scenario x metric of both ``summary.csv`` files, whether the rerun's mean lies within the
reference's 95% interval, and whether the two intervals overlap. Usage::

    auv-bench compare-reference [--run reports/default] [--reference reports/historical_v1/default]
                                        [--metrics exploration_rate uncertainty targets_detected] [--out FILE.md]

Exit status 0 always (a comparison, not a test); the last line counts the agreements.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from analysis.reference import METRICS, compare, counts_line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=Path("reports/default"))
    parser.add_argument("--reference", type=Path, default=Path("reports/historical_v1/default"))
    parser.add_argument("--metrics", nargs="+", default=METRICS)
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
    print(counts_line(table))


if __name__ == "__main__":
    main()
