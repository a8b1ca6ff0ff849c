"""Numbers the docs quote from a committed report are read from it.

A quoted number carries an invisible marker right after it,
``0.783<!--ref:REPORT:METHOD/SCENARIO/METRIC/STAT-->``, naming the row of
``REPORT/summary.csv`` (a committed report folder, from the repository's root) and its column
(``mean``, ``ci_low``, ``ci_high``, ``iqm``, ``n``); this test checks every marker of the
README, docs/ and the studies' pages against that row, at the quoted number's own precision.
A number with no marker is not a quote of a report.
"""

from __future__ import annotations


import pandas as pd
import pytest

from tools.quotes import DOCS, MARKER, summary_path  # the one definition of a quote


def _quotes():
    for path in DOCS:
        for m in MARKER.finditer(path.read_text()):
            yield path.name, *m.groups()


QUOTES = list(_quotes())


def test_the_docs_quote_the_reference_report_through_markers():
    assert QUOTES, "no marked quote found: the marker syntax or the docs changed"


@pytest.mark.parametrize("doc, text, report, method, scenario, metric, stat", QUOTES)
def test_a_quoted_number_equals_the_committed_report(doc, text, report, method, scenario, metric, stat):
    summary = pd.read_csv(summary_path(report))
    row = summary[(summary.method == method) & (summary.scenario == scenario) & (summary.metric == metric)]
    assert len(row) == 1, f"{doc}: {report}/summary.csv has no row {method}/{scenario}/{metric}"
    digits = len(text.split(".")[1]) if "." in text else 0
    expected = f"{float(row[stat].iloc[0]):,.{digits}f}" if "," in text else f"{float(row[stat].iloc[0]):.{digits}f}"
    assert text == expected, f"{doc} quotes {text} for {method}/{scenario}/{metric}/{stat}; the report says {expected}"
