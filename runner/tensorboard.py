"""One TensorBoard dialect for every learned method of the suite.

Every learned method logs against **environment steps** (one step of the whole fleet; SB3
counts AUV-steps for PS-PPO, the MADDPG family once counted episodes), with the same tags
for what they share:

* ``rollout/ep_rew_mean``: the episode's mean return per AUV (SB3's tag and meaning),
  ``rollout/team_return``: the fleet's return;
* ``episode/<metric>``: the training episode's final metrics (f1 ``exploration_rate``, f2
  ``uncertainty``, ``targets_detected``, ...), with exploration noise for the MADDPG family;
* ``eval/<metric>``: the MADDPG family's periodic noise-free evaluation on validation seeds;
* ``train/<statistic>``: each learner's own update statistics (losses, saturation, |Q|;
  SB3's entropy, approx. KL, clip fraction, explained variance).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from benchmark.metrics import METRIC_NAMES

SHARED = frozenset({"seed", "episode", "method", "warmup", "team_return", "wall_s"})


def writer(folder: str | Path, run: str):
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(log_dir=str(Path(folder) / run))


def _finite(value: Any) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
            and bool(np.isfinite(value)))


def log_episode(w, row: dict[str, Any], env_steps: int, n_agents: int) -> None:
    """One curve row (an episode) at ``env_steps`` environment steps, in the shared tags."""
    w.add_scalar("rollout/ep_rew_mean", float(row["team_return"]) / n_agents, env_steps)
    w.add_scalar("rollout/team_return", float(row["team_return"]), env_steps)
    for key, value in row.items():
        if key in SHARED or key.startswith("return_") or not _finite(value):
            continue
        if key.startswith("eval_"):
            tag = "eval/" + key[5:]
        elif key in METRIC_NAMES:
            tag = "episode/" + key
        else:
            tag = "train/" + key
        w.add_scalar(tag, float(value), env_steps)
