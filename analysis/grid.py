"""The factorial grid: a table and a heat map per metric and method over its cells.

Reads the run's summary (mean and 95% CI per method x scenario x metric) and the config's
grid (which scenario id each cell has); the first grid key runs down the rows, the others
across the columns.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.figures import _save  # noqa: E402
from analysis.tables import COLUMN_TITLES  # noqa: E402
from runner.files import write_table  # noqa: E402
from runner.pipeline_config import PipelineConfig  # noqa: E402

GRID_METRICS = ("exploration_rate", "uncertainty", "targets_detected")


def grid_long(summary: pd.DataFrame, cfg: PipelineConfig) -> pd.DataFrame:
    """One row per method x cell x metric: the cell's key values, its scenario id, mean, CI, n."""
    cells = pd.DataFrame(cfg.grid_cells()).assign(scenario=cfg.grid_scenario_ids())
    rows = summary[summary.metric.isin(GRID_METRICS)].merge(cells, on="scenario")
    keys = list(cfg.grid)
    complete = rows.groupby("method").scenario.nunique() == len(cells)  # methods that ran every cell
    rows = rows[rows.method.isin(complete[complete].index)]
    return rows[["method", "metric", *keys, "scenario", "mean", "ci_low", "ci_high", "n", "unit"]]


def _columns(rows: pd.DataFrame, keys: list[str]) -> pd.Series:
    """The column label of each row: the values of every grid key but the first."""
    return rows[keys[1:]].astype(str).agg(", ".join, axis=1) if len(keys) > 2 else rows[keys[1]]


def grid_tables(long: pd.DataFrame, cfg: PipelineConfig) -> dict[tuple[str, str], pd.DataFrame]:
    """(metric, method) -> the grid as a table of ``mean [lo, hi]``."""
    keys = list(cfg.grid)
    row_key, col_keys = keys[0], keys[1:]
    out = {}
    for (metric, method), g in long.groupby(["metric", "method"], sort=False):
        g = g.assign(text=[f"{m:.3f}" + (f" [{lo:.3f}, {hi:.3f}]" if np.isfinite(lo) else "")
                           for m, lo, hi in zip(g["mean"], g.ci_low, g.ci_high)])
        table = g.assign(column=_columns(g, keys)).pivot(index=row_key, columns="column", values="text")
        table.columns = [f"{', '.join(col_keys)} = {c}" for c in table.columns]
        out[(metric, method)] = table.reset_index()
    return out


def heat_maps(long: pd.DataFrame, cfg: PipelineConfig, out: Path) -> list[str]:
    """One figure per metric, a panel per method; the cell's mean is written in it."""
    keys = list(cfg.grid)
    names = []
    for metric, g in long.groupby("metric", sort=False):
        methods = list(dict.fromkeys(g.method))
        fig, axes = plt.subplots(1, len(methods), figsize=(3.6 * len(methods), 3.2), squeeze=False,
                                 constrained_layout=True)
        lo, hi = g["mean"].min(), g["mean"].max()
        for ax, method in zip(axes[0], methods):
            m = g[g.method == method]
            grid = m.assign(column=_columns(m, keys)).pivot(index=keys[0], columns="column", values="mean")
            image = ax.imshow(grid.to_numpy(dtype=float), vmin=lo, vmax=hi, cmap="viridis", origin="lower",
                              aspect="auto")
            for (i, j), v in np.ndenumerate(grid.to_numpy(dtype=float)):
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", color="white", fontsize=8)
            ax.set_xticks(range(grid.shape[1]), [str(c) for c in grid.columns])
            ax.set_yticks(range(grid.shape[0]), [str(r) for r in grid.index])
            ax.set_xlabel(", ".join(keys[1:]))
            ax.set_ylabel(keys[0])
            ax.set_title(method, fontsize=9)
        fig.colorbar(image, ax=axes[0].tolist(), label=COLUMN_TITLES.get(metric, metric))
        name = f"grid_{metric}"
        _save(fig, out, name)
        names.append(name)
    return names


def grid_lines(summary: pd.DataFrame, cfg: PipelineConfig, out: Path) -> list[str]:
    """The report's section on the grid (empty when the config has none)."""
    if not cfg.grid:
        return []
    long = grid_long(summary, cfg)
    if long.empty:
        return []
    write_table(out / "grid.csv", long)
    lines = ["## Factorial grid: " + " x ".join(f"{k} {cfg.grid[k]}" for k in cfg.grid), "",
             f"Every combination is a scenario ({len(cfg.grid_cells())} cells; a cell that is the default scenario"
             " or a sweep point shares its runs). Mean [95% bootstrap CI] per cell, for the methods that ran every"
             " cell; the aggregates above count the cells among their scenarios. Long table: `grid.csv`.", ""]
    for name in heat_maps(long, cfg, out):
        lines += [f"![{name}]({name}.png)", ""]
    for (metric, method), table in grid_tables(long, cfg).items():
        lines += [f"### {COLUMN_TITLES.get(metric, metric)}: {method}", "", table.to_markdown(index=False), ""]
    return lines
