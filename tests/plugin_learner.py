"""A learned method written outside the package, as a user would: each AUV holds a constant
turn rate, and training searches those rates by (1+1) hill climbing on the training
episodes' team return, within the budget it is given. Plugged into the tiny pipeline by
import path (``plugins: [{name: hillclimb, train: "tests/plugin_learner.py:train", policy:
"tests/plugin_learner.py:ConstantTurnPolicy"}]``; runner/plugin_training.py)."""

import json
from pathlib import Path

import numpy as np


class ConstantTurnPolicy:
    """Every AUV turns at its own constant fraction of the turn limit, read from ``turns.json``."""

    def __init__(self, folder):
        self.turn = np.asarray(json.loads((Path(folder) / "turns.json").read_text())["turn"], dtype=np.float32)

    def reset(self, env, seed=None):
        self.env = env

    def act(self, obs):
        limit = self.env.cfg.max_turn
        return {a: np.array([self.turn[i % len(self.turn)] * limit], dtype=np.float32)
                for i, a in enumerate(self.env.agents)}


def train(job):
    """(1+1) hill climbing over constant turn rates, one training episode per candidate."""
    rng = np.random.default_rng(job.seed)
    env = job.make_env()
    n, steps = len(env.possible_agents), job.env_config.max_cycles
    best, best_return = np.zeros(n), -np.inf
    next_validation = job.validate_every
    while job.steps_left >= steps:
        candidate = np.clip(best + rng.normal(0.0, 0.3, n), -1.0, 1.0)
        env.reset(seed=int(rng.integers(2**31)))
        team_return = 0.0
        while env.agents:
            actions = {a: np.array([candidate[i] * job.env_config.max_turn], dtype=np.float32)
                       for i, a in enumerate(env.agents)}
            _, rewards, *_ = env.step(actions)
            team_return += sum(rewards.values())
        if team_return > best_return:
            best, best_return = candidate, team_return
            (job.out_dir / "turns.json").write_text(json.dumps({"turn": best.tolist()}))
        if job.validate_every and job.steps_used >= next_validation:
            job.validate(ConstantTurnPolicy(job.out_dir))
            next_validation += job.validate_every
