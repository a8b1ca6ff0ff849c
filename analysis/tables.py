"""The paper's Tables 3-5 regenerated for every method, beside the paper's PER-CMADDPG row."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from runner.methods import table_rank

from analysis.paper_numbers import PAPER_TABLE, TABLE_METRICS
from benchmark.metrics import PAPER_METRICS
from runner.files import atomic_write_bytes, write_table

COLUMN_TITLES = {
    "detected_cells": "f3 detected cells",
    "exploration_rate": "f1 exploration",
    "uncertainty": "f2 uncertainty",
    "targets_detected": "targets found (truth; the paper's 'detected targets')",
    "detection_recall": "recall (truth)",
    "false_positive_cells": "false-positive cells",
    "first_detection_step": "first detection (step, truth)",
    "true_coverage": "coverage (truth)",
    "auv_coverage_min": "worst AUV's own coverage",
    "collisions": "d_safe violations (pair-steps)",
    "team_return": "team return",
}
# The default scenario's headline: what a user of a search system cares about first
# (ground truth), then the paper's objectives and the reward.
HEADLINE_METRICS = ("targets_detected", "detection_recall", "first_detection_step", "false_positive_cells",
                    "true_coverage", "auv_coverage_min", "collisions", "exploration_rate", "uncertainty",
                    "detected_cells", "team_return")
PAPER_METHOD = "per_cmaddpg (paper)"


def _fmt(mean: float, lo: float, hi: float, iqm: float | None = None) -> str:
    """``mean [lo, hi]``, plus ``(IQM x)`` where given."""
    if not np.isfinite(mean):
        return "n/a"
    digits = 3 if abs(mean) < 10 else 1
    text = f"{mean:.{digits}f}"
    if np.isfinite(lo) and np.isfinite(hi):
        text += f" [{lo:.{digits}f}, {hi:.{digits}f}]"
    if iqm is not None and np.isfinite(iqm):
        text += f" (IQM {iqm:.{digits}f})"
    return text


def sweep_rows(summary: pd.DataFrame, key: str, centre: float) -> pd.DataFrame:
    """Summary rows of one sweep axis; the default scenario stands at its centre value."""
    rows = summary[(summary.sweep == key) | (summary.sweep == "default")].copy()
    rows.loc[rows.sweep == "default", "value"] = centre
    return rows


def sweep_table(summary: pd.DataFrame, key: str, centre: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(display table, numeric long table) for one sweep axis."""
    rows = sweep_rows(summary, key, centre)
    numeric = rows[rows.metric.isin(TABLE_METRICS)].sort_values(["value", "method", "metric"])
    display = []
    for (value, method), g in numeric.groupby(["value", "method"], sort=True):
        by = g.set_index("metric")
        line = {key: value, "method": method, "n": f"{int(by.n.iloc[0])} {by.unit.iloc[0]}"}
        for m in TABLE_METRICS:
            iqm = by.loc[m, "iqm"] if m in PAPER_METRICS and m in by.index else None
            line[COLUMN_TITLES[m]] = _fmt(by.loc[m, "mean"], by.loc[m, "ci_low"], by.loc[m, "ci_high"], iqm) \
                if m in by.index else "n/a"
        display.append(line)
    for value in sorted(numeric.value.unique()):
        paper = PAPER_TABLE.get((key, float(value) if key != "n_agents" else int(value)))
        if paper is not None:
            # the paper's "detected targets" never exceed N_T = 6: distinct targets found, which
            # is our targets_detected, not Eq. 24's literal f3 (cells at TPM >= xi; docs/model.md)
            targets, f1, f2 = paper
            display.append({key: value, "method": PAPER_METHOD, "n": "5 scenarios",
                            **{COLUMN_TITLES[m]: "not reported" for m in TABLE_METRICS},
                            COLUMN_TITLES["targets_detected"]: f"{targets:.1f}",
                            COLUMN_TITLES["exploration_rate"]: f"{f1:.4f}",
                            COLUMN_TITLES["uncertainty"]: f"{f2:.2f}"})
    table = pd.DataFrame(display).sort_values([key, "method"], kind="stable").reset_index(drop=True)
    return table, numeric


def table_page(table: pd.DataFrame, caption: str) -> bytes:
    """A table's own Markdown page: the caption (env version, CPU kind) above it, since a
    table file is read apart from the report that holds it."""
    return ((caption + "\n\n" if caption else "") + table.to_markdown(index=False) + "\n").encode()


def write_sweep_tables(summary: pd.DataFrame, centres: dict[str, float], out: Path,
                       caption: str = "") -> dict[str, pd.DataFrame]:
    """Markdown, CSV and LaTeX per sweep axis (table3 fleet size, table4 speed, table5 sonar);
    the Markdown and LaTeX files carry ``caption`` (the LaTeX as a comment line)."""
    names = {"n_agents": "table3_fleet_size", "auv_speed": "table4_auv_speed", "sonar_radius": "table5_sonar_radius"}
    written = {}
    for key, name in names.items():
        if key not in centres or not ((summary.sweep == key).any() or (summary.sweep == "default").any()):
            continue
        table, numeric = sweep_table(summary, key, centres[key])
        atomic_write_bytes(out / f"{name}.md", table_page(table, caption))
        write_table(out / f"{name}.csv", numeric)
        latex = table.to_latex(index=False, escape=True)
        atomic_write_bytes(out / f"{name}.tex", ((f"% {caption}\n" if caption else "") + latex).encode())
        written[name] = table
    return written


def headline_table(summary: pd.DataFrame) -> pd.DataFrame:
    """Every method at the default scenario: ground truth first, then f1-f3 and the return,
    each as mean [95% CI] with the unit of its runs."""
    rows = summary[summary.scenario == "default"]
    display = []
    for method, g in rows.groupby("method", sort=False):
        by = g.set_index("metric")
        line = {"method": method, "n": f"{int(by.n.iloc[0])} {by.unit.iloc[0]}"}
        for m in HEADLINE_METRICS:
            line[COLUMN_TITLES[m]] = _fmt(by.loc[m, "mean"], by.loc[m, "ci_low"], by.loc[m, "ci_high"]) \
                if m in by.index else "n/a"
        display.append(line)
    table = pd.DataFrame(display)
    return table.sort_values("method", key=lambda c: c.map(table_rank)).reset_index(drop=True)
