"""A digest of everything the env hands out: a change to the step is bit-identical when the
digest is the same before and after it, on one CPU kind (numpy's kernels differ between CPUs).

It steps two episodes of each of several scenarios (3, 6, 9 AUVs; random targets; no pose
planes; the ``most_informed`` fleet map; the exponential sonar; random starts; one AUV) with
seeded random actions and hashes every observation, reward, info and global state, and the
per-AUV figures at the end of each episode. ``python -m tools.env_digest`` prints it, and
``auv-bench identity`` prints it beside the learners' digests.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from benchmark import auv_search_v2

SCENARIOS: tuple[tuple[int, dict[str, Any]], ...] = (
    (3, {}), (6, {}), (9, {}),
    (6, {"target_policy": "random"}), (6, {"obs_pose": False}), (6, {"fleet_map": "most_informed"}),
    (6, {"sensor_model": "exponential"}), (6, {"start_layout": "random"}), (1, {}),
)


def env_digest(episodes: int = 2, common: dict[str, Any] | None = None) -> str:
    """The hash over every scenario, each with ``common``'s keys set too."""
    h = hashlib.sha256()
    for n_agents, overrides in SCENARIOS:
        env = auv_search_v2.parallel_env(n_agents=n_agents, **{**overrides, **(common or {})})
        rng = np.random.default_rng(1)
        for episode in range(episodes):
            obs, _ = env.reset(seed=10 + episode)
            for agent in sorted(obs):
                h.update(obs[agent].tobytes())
            while env.agents:
                high = env.action_space(env.agents[0]).high
                actions = {a: rng.uniform(-high, high).astype(np.float32) for a in env.agents}
                obs, rewards, _, _, infos = env.step(actions)
                for agent in sorted(obs):
                    h.update(obs[agent].tobytes())
                    h.update(np.float64(rewards[agent]).tobytes())
                h.update(repr(sorted(infos[env.possible_agents[0]]["metrics"].items())).encode())
                h.update(env.state().tobytes())
            h.update(repr(sorted(env.auv_figures().items())).encode())
            h.update(env.state().tobytes())
    return h.hexdigest()
