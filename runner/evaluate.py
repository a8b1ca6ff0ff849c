"""The evaluation protocol every method shares: fixed evaluation seeds, one tidy row per
episode with every section-4 metric, and the per-step metric series for plots."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pandas as pd

from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from benchmark.metrics import METRIC_NAMES

# Two disjoint ranges of episode seeds, neither of which a training episode uses (those come
# from SeedSequence hashes, runner.loop.episode_seed). Test seeds score the report and are
# never used for a choice; validation seeds serve the periodic evaluation during training,
# model selection (the best-on-validation policy) and any tuning.
EVAL_SEED_BASE = 1_000_000  # test seeds: auv-evaluate and the report
VALIDATION_SEED_BASE = 2_000_000  # validation seeds: periodic evaluation, selection, tuning
SEED_RANGE = 1_000_000  # each range holds this many seeds


def evaluation_seeds(n_episodes: int, base: int = EVAL_SEED_BASE, first: int = 0) -> list[int]:
    """The seeds of test episodes ``first..first+n-1``: the same for every method. A study whose
    confirmatory endpoints must meet episodes no earlier study saw starts past them (``first``)."""
    if first < 0 or n_episodes + first > SEED_RANGE:
        raise ValueError(f"episodes: evaluation episodes {first}..{first + n_episodes - 1} must lie in the seed "
                         f"range 0..{SEED_RANGE - 1}")
    return [base + first + k for k in range(n_episodes)]


def validation_seeds(n_episodes: int, first: int = 0) -> list[int]:
    """The seeds of validation episodes ``first..first+n-1`` (disjoint from the test seeds)."""
    return evaluation_seeds(n_episodes, VALIDATION_SEED_BASE, first)


def evaluate_policy(
    policy: Any,
    env_cfg: EnvConfig,
    seeds: list[int],
    labels: dict[str, Any],
    progress=None,
    make_env=AUVSearchEnv,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run one episode per seed (on ``make_env(env_cfg)``). Returns (episodes, series) tidy tables,
    each row labelled.

    ``episodes``: one row per episode (final metrics, team return, wall time).
    ``series``: one row per episode and step (every metric after that step).
    """
    env = make_env(env_cfg)
    rows, series = [], []
    for k, seed in enumerate(seeds):
        obs, _ = env.reset(seed=seed)
        policy.reset(env, seed=seed)
        team_return = 0.0
        start = time.perf_counter()
        while env.agents:
            obs, rewards, *_ = env.step(policy.act(obs))
            team_return += sum(rewards.values())
        final = env.metrics()
        rows.append({**labels, "episode": k, "eval_seed": seed, "team_return": team_return,
                     "steps": env.t, **{m: (np.nan if final[m] is None else final[m]) for m in METRIC_NAMES},
                     **env.auv_figures(), "wall_s": time.perf_counter() - start})
        hist = pd.DataFrame(env.metric_history())
        hist.insert(0, "step", np.arange(len(hist)))
        for col, val in reversed(list({**labels, "episode": k}.items())):
            hist.insert(0, col, val)
        series.append(hist)
        if progress is not None:
            progress(k + 1, len(seeds), rows[-1])
    env.close()
    return pd.DataFrame(rows), pd.concat(series, ignore_index=True)
