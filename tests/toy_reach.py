"""A small continuous cooperative task with a known optimum, for learning checks.

Each of ``n`` agents starts at a random point of the unit square and must reach its own
goal, drawn at random each episode and shown in its observation. The action is a velocity
in ``[-1, 1]^2`` whose length is capped at 1, scaled by ``speed``; the reward of every agent is minus the fleet's mean
distance to its goals, so the task is cooperative in its reward. The scripted optimum
heads straight for the goal at full speed; a uniformly random policy stays where it started,
on average. A correct MADDPG gets most of the way from one to the other in minutes.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv


class ToyReach(ParallelEnv):
    metadata = {"name": "toy_reach_v0", "render_modes": []}

    def __init__(self, n_agents: int = 2, max_cycles: int = 20, speed: float = 0.1):
        self.possible_agents = [f"agent_{i}" for i in range(n_agents)]
        self.agents: list[str] = []
        self.max_cycles, self.speed = max_cycles, speed
        self._obs = spaces.Box(-2.0, 2.0, (4,), np.float32)
        self._act = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.state_space = spaces.Box(-2.0, 2.0, (4 * n_agents,), np.float32)
        self._rng = np.random.default_rng()

    def observation_space(self, agent):
        return self._obs

    def action_space(self, agent):
        return self._act

    def reset(self, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        n = len(self.possible_agents)
        self.pos = self._rng.random((n, 2))
        self.goal = self._rng.random((n, 2))
        self.t = 0
        self.agents = list(self.possible_agents)
        return self._observe(), {a: {} for a in self.agents}

    def _observe(self):
        o = np.concatenate([self.pos, self.goal - self.pos], axis=1).astype(np.float32)
        return {a: o[i] for i, a in enumerate(self.agents)}

    def state(self):
        return np.concatenate([self.pos, self.goal - self.pos], axis=1).astype(np.float32).ravel()

    def step(self, actions):
        v = np.stack([np.clip(np.asarray(actions[a], dtype=np.float64), -1, 1) for a in self.agents])
        v /= np.maximum(1.0, np.linalg.norm(v, axis=1, keepdims=True))
        self.pos = np.clip(self.pos + self.speed * v, 0.0, 1.0)
        self.t += 1
        reward = -float(np.linalg.norm(self.goal - self.pos, axis=1).mean())
        done = self.t >= self.max_cycles
        names = self.agents
        obs = self._observe()
        if done:
            self.agents = []
        return (obs, dict.fromkeys(names, reward), dict.fromkeys(names, False), dict.fromkeys(names, done),
                {a: {} for a in names})


def scripted_optimum(env: ToyReach, obs: dict) -> dict:
    """Straight at the goal, at full speed until the last step lands on it."""
    out = {}
    for a in env.agents:
        d = obs[a][2:].astype(np.float64)
        dist = np.linalg.norm(d)
        out[a] = (d / max(dist, 1e-9) * min(1.0, dist / env.speed)).astype(np.float32)
    return out


def random_policy(seed: int = 0):
    """Uniform velocities from a stream of its own, so the floor does not depend on call order."""
    rng = np.random.default_rng(seed)
    return lambda env, obs: {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}


def mean_team_return(env: ToyReach, policy, episodes: int, seed: int) -> float:
    total = 0.0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            obs, rewards, *_ = env.step(policy(env, obs))
            total += sum(rewards.values())
    return total / episodes
