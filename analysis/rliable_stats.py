"""Statistics across scenarios after Agarwal et al. (2021), with rliable's estimators.

Point estimates (IQM, mean, probability of improvement) are rliable's own
(``rliable.metrics``); performance profiles are drawn with ``rliable.plot_utils``. The
stratified bootstrap is ours, a dozen lines: rliable's (``rliable.library``) is built on
``arch``, and no ``arch`` that rliable 1.2.0 admits (< 8) imports under the pinned pandas
3.1 (``deprecate_kwarg`` changed), while ``arch`` 8 breaks rliable's pin (docs/tools.md).

Units stay honest: a learner's runs are its training seeds (each seed's evaluation mean);
a heuristic's runs are its evaluation episodes (it has no training seed). The two are
never pooled into one comparison: probabilities of improvement compare learners with
learners only, and the performance profiles draw the two kinds in separate panels.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd
from rliable import metrics as rly

from analysis.stats import runs_are_episodes

N_BOOTSTRAP = 2000
FEW_SEEDS = 5  # below this many seeds a CI or a probability of improvement carries no weight; the report says so


def score_matrix(episodes: pd.DataFrame, method: str, metric: str, scenarios: list[str],
                 lower_is_better: bool = False) -> np.ndarray:
    """``(runs, tasks)`` scores of one method over ``scenarios``: rows are training seeds
    (seed means) for a learner, evaluation episodes for a heuristic; negated where lower is
    better, so that higher is always better."""
    columns = []
    by_episode = runs_are_episodes(episodes[(episodes.method == method) & episodes.scenario.isin(scenarios)])
    for scenario in scenarios:  # one unit for the whole matrix, decided over all its scenarios
        g = episodes[(episodes.method == method) & (episodes.scenario == scenario)]
        if by_episode:
            columns.append(pd.Series(g.sort_values("episode")[metric].to_numpy(dtype=float)))
        else:
            columns.append(g.groupby("seed")[metric].mean().sort_index())
    # a learner's runs are the seeds every scenario has (sweep_seeds can leave the centre with more)
    common = sorted(set.intersection(*(set(c.index) for c in columns)))
    matrix = np.stack([c.loc[common].to_numpy(dtype=float) for c in columns], axis=1)
    return -matrix if lower_is_better else matrix


def stratified_bootstrap(statistic: Callable[..., float], *matrices: np.ndarray, reps: int = N_BOOTSTRAP,
                         seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile CI of ``statistic(*matrices)``, resampling runs within each task of each
    matrix independently (rliable's stratified bootstrap)."""
    rng = np.random.default_rng(seed)
    values = np.empty(reps)
    for r in range(reps):
        drawn = [np.take_along_axis(m, rng.integers(0, m.shape[0], size=m.shape), axis=0) for m in matrices]
        values[r] = statistic(*drawn)
    half = (1 - level) / 2 * 100
    lo, hi = np.percentile(values, [half, 100 - half])
    return float(lo), float(hi)


def aggregate_table(episodes: pd.DataFrame, tasks: dict[str, list[str]], metrics: dict[str, bool]) -> pd.DataFrame:
    """Per method and metric: IQM and mean over its runs and tasks, each with a stratified
    bootstrap CI. ``tasks`` maps a method to the scenarios it ran; ``metrics`` maps a
    metric to whether lower is better (reported in its own sign)."""
    rows = []
    for method, scenarios in tasks.items():
        for metric, lower in metrics.items():
            m = score_matrix(episodes, method, metric, scenarios, lower)
            sign = -1.0 if lower else 1.0
            iqm_lo, iqm_hi = sorted(sign * v for v in stratified_bootstrap(rly.aggregate_iqm, m))
            mean_lo, mean_hi = sorted(sign * v for v in stratified_bootstrap(rly.aggregate_mean, m))
            unit = "episodes" if runs_are_episodes(episodes[episodes.method == method]) else "seeds"
            rows.append({"method": method, "metric": metric, "unit": unit,
                         "runs": m.shape[0], "tasks": m.shape[1], "iqm": sign * rly.aggregate_iqm(m),
                         "iqm_low": iqm_lo, "iqm_high": iqm_hi, "mean": sign * rly.aggregate_mean(m),
                         "mean_low": mean_lo, "mean_high": mean_hi})
    return pd.DataFrame(rows)


def improvement_table(episodes: pd.DataFrame, reference: str, others: list[str], scenario: str,
                      metrics: dict[str, bool]) -> pd.DataFrame:
    """P(reference > other) on one scenario over training seeds (rliable's definition, ties
    half), with its stratified bootstrap CI; learners only."""
    rows = []
    for other in others:
        for metric, lower in metrics.items():
            x = score_matrix(episodes, reference, metric, [scenario], lower)
            y = score_matrix(episodes, other, metric, [scenario], lower)
            lo, hi = stratified_bootstrap(rly.probability_of_improvement, x, y)
            rows.append({"scenario": scenario, "method": reference, "other": other, "metric": metric,
                         "runs": x.shape[0], "other_runs": y.shape[0],
                         "p_improvement": rly.probability_of_improvement(x, y), "ci_low": lo, "ci_high": hi})
    return pd.DataFrame(rows)


def performance_profile(matrix: np.ndarray, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of runs (all tasks) scoring above each tau, and its stratified 95% CI."""
    def profile(m: np.ndarray) -> np.ndarray:
        return (m.reshape(-1)[:, None] > taus[None, :]).mean(axis=0)

    rng = np.random.default_rng(0)
    draws = np.stack([profile(np.take_along_axis(matrix, rng.integers(0, matrix.shape[0], size=matrix.shape),
                                                 axis=0)) for _ in range(N_BOOTSTRAP)])
    return profile(matrix), np.percentile(draws, [2.5, 97.5], axis=0)
