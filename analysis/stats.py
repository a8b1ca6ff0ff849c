"""Interval estimates over runs, with the actual number of runs.

A "run" is a training seed for learned methods. Heuristics have no training seed, so
their runs are the evaluation episodes; every table says which unit and how many.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from baselines.heuristics import HEURISTICS

N_BOOTSTRAP = 2000


def runs_are_episodes(df: pd.DataFrame) -> bool:
    """Whether one method's runs are its evaluation episodes (a heuristic, a plug-in, anything
    with a single seed) rather than its training seeds: the one rule every statistic uses."""
    return df.method.iloc[0] in HEURISTICS or df.seed.nunique() == 1


def run_values(df: pd.DataFrame, metric: str) -> tuple[np.ndarray, str]:
    """One value per run of one method and scenario: seed means, or episodes for heuristics."""
    if runs_are_episodes(df):
        return df[metric].to_numpy(dtype=float), "episodes"
    return df.groupby("seed")[metric].mean().to_numpy(dtype=float), "seeds"


def iqm(x: np.ndarray) -> float:
    """Interquartile mean (the mean of the middle 50%), rliable's estimator."""
    from rliable.metrics import aggregate_iqm

    x = x[np.isfinite(x)]
    return float(aggregate_iqm(x[:, None])) if len(x) else float("nan")


def bootstrap_ci(x: np.ndarray, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean; NaN when fewer than two finite runs."""
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return float("nan"), float("nan")
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    res = stats.bootstrap((x,), np.mean, n_resamples=N_BOOTSTRAP, confidence_level=level, method="percentile",
                          random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(df: pd.DataFrame, metrics: tuple[str, ...]) -> pd.DataFrame:
    """Mean, 95% CI, IQM and n per method x scenario x metric."""
    rows = []
    for (method, scenario), group in df.groupby(["method", "scenario"], sort=False):
        for metric in metrics:
            x, unit = run_values(group, metric)
            lo, hi = bootstrap_ci(x)
            finite = x[np.isfinite(x)]
            rows.append({"method": method, "scenario": scenario, "sweep": group.sweep.iloc[0],
                         "value": group.value.iloc[0], "metric": metric,
                         "mean": float(finite.mean()) if len(finite) else float("nan"),
                         "ci_low": lo, "ci_high": hi, "iqm": iqm(x), "n": int(len(finite)), "unit": unit})
    return pd.DataFrame(rows)
