"""Learning checks that fail on a learner that runs without learning.

The toy task has a known optimum (``tests/toy_reach.py``); the AUV check trains briefly and
asserts the actor has not saturated at the turn limit, the collapse of the learners before
the stabilisers (a constant full turn within a few hundred updates).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import torch

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig
from runner.generic import train_parallel_env, evaluate_parallel_env
from runner.train import train_learner
from toy_reach import ToyReach, mean_team_return, random_policy, scripted_optimum


def test_maddpg_gets_most_of_the_way_to_the_optimum_of_a_toy_task():
    torch.set_num_threads(1)
    env = ToyReach()
    optimum = mean_team_return(env, scripted_optimum, 20, 10_000)
    floor = mean_team_return(env, random_policy(), 20, 10_000)
    cfg = LearnerConfig.for_method("maddpg", episodes=150, warmup_episodes=10, batch_size=64,
                                   buffer_capacity=20_000, threads=1, eval_interval=0)
    learner, _ = train_parallel_env(env, cfg, seed=0)
    learned = evaluate_parallel_env(env, learner, 20, 10_000)
    share = (learned - floor) / (optimum - floor)
    assert share > 0.75, (floor, learned, optimum)


def test_short_auv_training_keeps_the_actor_off_the_turn_limit(tmp_path):
    """Within a few hundred updates the unregularised actor of the old defaults sat at the
    turn limit on nearly every action; the default stabilisers keep it off."""
    env = EnvConfig(n_agents=3, max_cycles=100)
    cfg = LearnerConfig.for_method("maddpg", episodes=8, warmup_episodes=2, batch_size=64, update_every=2,
                                   buffer_capacity=20_000, threads=1, eval_interval=3, eval_episodes=1)
    train_learner("maddpg", env, cfg, 0, tmp_path)
    curve = pd.read_csv(tmp_path / "curve.csv")
    learning = curve[~curve.warmup]
    assert np.isfinite(learning.saturation).all() and np.isfinite(learning.q_abs).all()
    assert learning.saturation.mean() < 0.3, learning.saturation.tolist()
    # periodic noise-free evaluations: the untrained actor at the end of the warm-up, then
    # every eval_interval episodes and after the last
    assert curve.dropna(subset=["eval_exploration_rate"]).episode.tolist() == [1, 4, 7]


def test_a_run_that_made_no_update_writes_no_policy(tmp_path):
    env = EnvConfig(n_agents=2, max_cycles=10)
    cfg = LearnerConfig.for_method("maddpg", episodes=2, warmup_episodes=2, batch_size=16, buffer_capacity=100,
                                   threads=1)
    try:
        train_learner("maddpg", env, cfg, 0, tmp_path)
    except ValueError as err:
        assert "made no update" in str(err)
    else:
        raise AssertionError("a run without a single update wrote a policy")
    assert not (tmp_path / "policy.pt").exists()
