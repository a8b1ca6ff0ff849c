"""The MADDPG family on any PettingZoo ``ParallelEnv`` with Box spaces and a ``state()``.

The task's own loop (:mod:`runner.train`) adds its metrics, checkpoints and curves; this one
is the learner and Algorithm 1's loop alone, to show and test that the learner knows
nothing of the task. The actor's ``tanh`` output in ``[-1, 1]`` is mapped affinely onto each
action box, so asymmetric bounds (MPE's ``[0, 1]``) work too. Every agent must stay in the
episode until it ends (the learner's agent axis is fixed).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG, AgentSpec


class BoxActions:
    """The affine map from the learner's ``[-1, 1]`` actions onto an env's action box."""

    def __init__(self, box: spaces.Box):
        self.low = np.asarray(box.low, dtype=np.float64).reshape(-1)
        self.high = np.asarray(box.high, dtype=np.float64).reshape(-1)
        if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
            raise ValueError("the action space must be a bounded Box for a deterministic tanh policy")
        self.shape = box.shape
        self.dtype = box.dtype

    def to_env(self, a: np.ndarray) -> np.ndarray:
        x = self.low + (np.clip(a, -1.0, 1.0) + 1.0) * 0.5 * (self.high - self.low)
        return x.reshape(self.shape).astype(self.dtype)


def spec_of(env, encoder: str) -> tuple[AgentSpec, BoxActions]:
    """The learner's view of ``env``: its agents' spaces, checked to be the same Box for all."""
    agents = list(env.possible_agents)
    obs_space, act_space = env.observation_space(agents[0]), env.action_space(agents[0])
    for agent in agents:
        if not isinstance(env.observation_space(agent), spaces.Box) or not isinstance(env.action_space(agent), spaces.Box):
            raise ValueError(f"agent {agent!r}: the MADDPG family needs Box observation and action spaces")
        if env.observation_space(agent).shape != obs_space.shape or env.action_space(agent) != act_space:
            raise ValueError(f"agent {agent!r}: every agent must share one observation shape and action space")
    state_shape = tuple(env.state_space.shape) if encoder == "cnn" else None
    spec = AgentSpec(n_agents=len(agents), obs_shape=tuple(obs_space.shape), act_dim=int(np.prod(act_space.shape)),
                     act_high=1.0, state_shape=state_shape)
    return spec, BoxActions(act_space)


def train_parallel_env(env, cfg: LearnerConfig, seed: int) -> tuple[MADDPG, list[dict[str, Any]]]:
    """Algorithm 1 on ``env`` for ``cfg.episodes`` episodes; returns the learner and one row
    per episode (team return and mean losses)."""
    spec, actions = spec_of(env, cfg.encoder)
    learner = MADDPG(cfg, spec, seed)
    names = list(env.possible_agents)
    keeps_state = cfg.encoder == "cnn"
    rows: list[dict[str, Any]] = []
    total_steps = 0
    learn_episodes = max(1, cfg.episodes - cfg.warmup_episodes)
    for ep in range(cfg.episodes):
        obs, _ = env.reset(seed=int(np.random.SeedSequence([seed, ep]).generate_state(1)[0]))
        o = np.stack([obs[n] for n in names]).astype(np.float32)
        learner.buffer.start_episode(o, env.state() if keeps_state else None)
        warm, team, losses = ep < cfg.warmup_episodes, 0.0, []
        while env.agents:
            a = learner.random_actions() if warm else learner.act(o, explore=True)
            obs, rewards, terms, truncs, _ = env.step({n: actions.to_env(a[i]) for i, n in enumerate(names)})
            if env.agents and set(env.agents) != set(names):
                raise ValueError("an agent left the episode early; the learner needs every agent until the end")
            o = np.stack([obs[n] for n in names]).astype(np.float32)
            r = np.array([rewards[n] for n in names], dtype=np.float64)
            team += float(r.sum())
            learner.buffer.add(a, r, bool(any(terms.values())), o, env.state() if keeps_state else None)
            if not warm:
                total_steps += 1
                if total_steps % cfg.update_every == 0 and learner.ready():
                    progress = (ep - cfg.warmup_episodes) / learn_episodes  # anneals PER's beta
                    losses.append(learner.update(progress=progress)["critic_loss"])
        rows.append({"episode": ep, "warmup": warm, "team_return": team,
                     "critic_loss": float(np.mean(losses)) if losses else float("nan")})
    return learner, rows


def evaluate_parallel_env(env, learner: MADDPG, episodes: int, seed: int) -> float:
    """Mean team return of the deterministic policy over ``episodes`` seeded episodes."""
    _, actions = spec_of(env, learner.cfg.encoder)
    names = list(env.possible_agents)
    total = 0.0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            o = np.stack([obs[n] for n in names]).astype(np.float32)
            a = learner.act(o, explore=False)
            obs, rewards, *_ = env.step({n: actions.to_env(a[i]) for i, n in enumerate(names)})
            total += float(sum(rewards.values()))
    return total / episodes
