"""Rewrite every marked quote of a committed report in the README and docs/ from its summary.

A quote is ``NUMBER<!--ref:REPORT:METHOD/SCENARIO/METRIC/STAT-->`` (tests/test_docs.py checks
them). After a report is regenerated, this puts each row's new value in place at the quote's
own precision and lists what changed, so the prose around the numbers can be re-read: the
script changes numbers, never the sentences that draw conclusions from them. Usage::

    python -m tools.refresh_quotes [--check]      # --check: only list, exit 1 if any differ
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tools.quotes import DOCS, MARKER, summary_path  # noqa: E402  (the one definition of a marker)


def formatted(value: float, like: str) -> str:
    """``value`` at the precision (and thousands separator) of the quoted text ``like``."""
    digits = len(like.split(".")[1]) if "." in like else 0
    return f"{value:,.{digits}f}" if "," in like else f"{value:.{digits}f}"


def refresh(text: str, summaries: dict[str, pd.DataFrame], where: str) -> tuple[str, list[str]]:
    changes: list[str] = []

    def one(m) -> str:
        quoted, report, method, scenario, metric, stat = m.groups()
        if report not in summaries:
            summaries[report] = pd.read_csv(summary_path(report))
        s = summaries[report]
        row = s[(s.method == method) & (s.scenario == scenario) & (s.metric == metric)]
        if len(row) != 1:
            raise SystemExit(f"{where}: {report}/summary.csv has no row {method}/{scenario}/{metric}")
        new = formatted(float(row[stat].iloc[0]), quoted)
        if new != quoted:
            changes.append(f"{where}: {method}/{scenario}/{metric}/{stat} {quoted} -> {new}")
        return m.group(0).replace(quoted, new, 1)

    return MARKER.sub(one, text), changes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="list the stale quotes, write nothing")
    args = ap.parse_args()
    summaries: dict[str, pd.DataFrame] = {}
    stale = []
    for path in DOCS:
        text = path.read_text()
        new, changes = refresh(text, summaries, path.name)
        stale += changes
        if changes and not args.check:
            path.write_text(new)
    print("\n".join(stale) if stale else "every quote matches its report")
    if args.check and stale:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
