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
from runner.loop import train_parallel_env, evaluate_parallel_env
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


def _toy_run(tmp_seed: int = 0, episodes: int = 240, every: int = 20, **keys):
    """MADDPG on the toy task past its peak, evaluated noise-free every ``every`` episodes."""
    torch.set_num_threads(1)
    env, probe = ToyReach(), ToyReach()
    cfg = LearnerConfig.for_method("maddpg", episodes=episodes, warmup_episodes=10, batch_size=64,
                                   buffer_capacity=20_000, threads=1, eval_interval=0, **keys)

    def evaluate(ep, learner):
        if (ep + 1) % every == 0:
            return {"evaluated": evaluate_parallel_env(probe, learner, 10, 20_000)}
        return None

    learner, rows = train_parallel_env(env, cfg, seed=tmp_seed, after_episode=evaluate)
    return env, learner, pd.DataFrame(rows)


def test_learning_holds_past_its_peak_on_the_toy_task():
    """Trained well past the point where it first nears the optimum, the final policy keeps
    what the best periodic evaluation had: at least 90% of its gain over the random floor."""
    env, _, rows = _toy_run(noise_final=0.2)
    floor = mean_team_return(env, random_policy(), 10, 20_000)
    evaluated = rows.dropna(subset=["evaluated"]).evaluated.to_numpy()
    best, last = evaluated.max(), evaluated[-1]
    assert last - floor >= 0.9 * (best - floor), (floor, evaluated.round(2).tolist())


def test_critic_values_stay_within_the_returns_scale():
    """Q divergence shows as |Q| far beyond anything the rewards can add up to: at most
    max|r| / (1 - gamma) (the toy's reward lies in [-sqrt(2), 0] per step)."""
    _, learner, rows = _toy_run(episodes=120, every=1000)
    bound = np.sqrt(2.0) / (1.0 - learner.cfg.gamma)
    learning = rows[~rows.warmup]
    assert np.isfinite(learning.q_abs).all()
    assert learning.q_abs.max() <= bound, (learning.q_abs.max(), bound)
    # and the check is not vacuous: an undiscounted critic without a slow target network
    # (bootstrapping from itself) runs away past it
    _, _, runaway = _toy_run(episodes=40, every=1000, gamma=1.0, tau=1.0, critic_lr=0.01)
    values = runaway[~runaway.warmup].q_abs
    assert not (np.isfinite(values).all() and values.max() <= bound), values.max()
