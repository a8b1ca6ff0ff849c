"""The evaluation results in marl-eval's raw-data JSON (the format BenchMARL writes), so
that marl-eval, BenchMARL's plotting and rliable-based tools load our numbers.

Layout (marl-eval README, "Data Structure for Raw Experiment data")::

    {"auv_search": {<scenario>: {<method>: {"run_<k>": {
        "step_<i>": {"step_count": <env steps>, <metric>: [...]},   # periodic evaluations
        "absolute_metrics": {<metric>: [one value per evaluation episode]}}}}}}

A learner's run is a training seed: its ``step_<i>`` entries are its periodic noise-free
evaluations (``eval_*`` columns of ``curve.csv``, each the mean of ``eval_episodes``
episodes: a one-element list), its absolute metrics the final policy's evaluation
episodes. A heuristic has one run, its evaluation episodes, and no steps. Metric names
are ours (``return`` is the team return, marl-eval's usual metric).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from runner.files import atomic_write_bytes

ENV_NAME = "auv_search"
METRICS = {"return": "team_return", "exploration_rate": "exploration_rate", "uncertainty": "uncertainty",
           "detected_cells": "detected_cells", "targets_detected": "targets_detected"}


def _floats(values) -> list[float]:
    return [float(v) for v in values if np.isfinite(v)]


def marl_eval_json(episodes: pd.DataFrame, curves: pd.DataFrame, max_cycles: dict[str, int]) -> dict:
    """``max_cycles`` per scenario turns training episodes into env steps (step_count)."""
    out: dict = {ENV_NAME: {}}
    for (scenario, method), ep in episodes.groupby(["scenario", "method"], sort=True):
        runs = {}
        for seed, g in ep.groupby("seed", sort=True):
            run = {}
            c = curves[(curves.method == method) & (curves.scenario == scenario) & (curves.seed == seed)] \
                if not curves.empty else curves
            evaluated = c.dropna(subset=["eval_team_return"]) if "eval_team_return" in c else c.iloc[0:0]
            for i, row in enumerate(evaluated.sort_values("episode").itertuples()):
                step = {"step_count": int((row.episode + 1) * max_cycles[scenario])}
                for name, column in METRICS.items():
                    value = getattr(row, f"eval_{column}", np.nan)
                    if np.isfinite(value):
                        step[name] = [float(value)]
                run[f"step_{i}"] = step
            run["absolute_metrics"] = {name: _floats(g.sort_values("episode")[column]) for name, column in METRICS.items()}
            runs[f"run_{int(seed)}"] = run
        out[ENV_NAME].setdefault(scenario, {})[method] = runs
    return out


def write_marl_eval_json(path: Path, episodes: pd.DataFrame, curves: pd.DataFrame, max_cycles: dict[str, int]) -> Path:
    data = marl_eval_json(episodes, curves, max_cycles)
    return atomic_write_bytes(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
