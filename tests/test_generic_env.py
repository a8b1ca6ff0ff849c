"""The learner on another continuous PettingZoo task: MPE's simple_spread (mpe2)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces

from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG
from runner.loop import BoxActions, evaluate_parallel_env, spec_of, train_parallel_env

simple_spread_v3 = pytest.importorskip("mpe2.simple_spread_v3")


def _env():
    return simple_spread_v3.parallel_env(N=3, continuous_actions=True, max_cycles=25)


def test_actions_map_onto_an_asymmetric_box():
    box = BoxActions(spaces.Box(0.0, 1.0, (5,), np.float32))
    assert np.array_equal(box.to_env(np.full(5, -1.0)), np.zeros(5, np.float32))
    assert np.array_equal(box.to_env(np.full(5, 1.0)), np.ones(5, np.float32))
    assert np.allclose(box.to_env(np.zeros(5)), 0.5)
    with pytest.raises(ValueError, match="bounded"):
        BoxActions(spaces.Box(-np.inf, np.inf, (2,), np.float32))


def test_maddpg_learns_mpe_simple_spread():
    """The MLP learner, which imports nothing of the AUV task, trains on MPE's continuous
    simple_spread: 100 episodes raise the evaluated team return (fixed seed, one thread)."""
    torch.set_num_threads(1)
    env = _env()
    cfg = LearnerConfig.for_method("maddpg", episodes=100, warmup_episodes=5, batch_size=64,
                                   buffer_capacity=5000, threads=1)
    spec, _ = spec_of(env, cfg.encoder)
    assert (spec.n_agents, spec.obs_shape, spec.act_dim) == (3, (18,), 5)
    before = evaluate_parallel_env(env, MADDPG(cfg, spec, seed=1), episodes=10, seed=10_000)
    learner, rows = train_parallel_env(env, cfg, seed=1)
    after = evaluate_parallel_env(env, learner, episodes=10, seed=10_000)
    assert len(rows) == 100 and np.isfinite([r["critic_loss"] for r in rows[5:]]).all()
    assert after > before + 5.0, (before, after)
