"""A policy written outside the package, as a user would: every AUV turns at a constant rate
proportional to its index (a fan of spirals). Plugged in by import path in the tests and
the tiny pipeline (``tests/plugin_policy.py:SpiralPolicy``)."""

import numpy as np


class SpiralPolicy:
    def reset(self, env, seed=None):
        self.env = env
        n = len(env.possible_agents)
        self.turn = env.cfg.max_turn * (np.arange(n) + 1) / (4.0 * n)

    def act(self, obs):
        return {a: self.turn[i : i + 1] for i, a in enumerate(self.env.agents)}
