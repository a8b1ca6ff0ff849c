"""The one definition of a checked quote: which documents hold quotes, the marker after a quoted
number, and the committed summary a marker names (tests/test_docs.py checks every quote;
tools/refresh_quotes.py rewrites them after a report is regenerated).

A quoted number carries an invisible marker right after it,
``0.783<!--ref:REPORT:METHOD/SCENARIO/METRIC/STAT-->``, naming the row of ``REPORT/summary.csv``
(a committed report folder, from the repository's root) and its column (``mean``, ``ci_low``,
``ci_high``, ``iqm``, ``n``).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "studies").glob("*/README.md"))]
MARKER = re.compile(r"([\d,]*\d(?:\.\d+)?)<!--ref:([\w./-]+):([\w.+=-]+)/([\w.+=-]+)/(\w+)/(\w+)-->")


def summary_path(report: str) -> Path:
    """The summary.csv a marker's REPORT names (a folder from the repository's root)."""
    return ROOT / report / "summary.csv"
