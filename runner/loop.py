"""The MADDPG family on any PettingZoo ``ParallelEnv`` with Box spaces and a ``state()``.

:func:`play_episode` is Algorithm 1's episode loop; the task's training (:mod:`runner.train`)
runs it with its metrics, checkpoints and curves around it, :func:`train_parallel_env` with
nothing around it, to show and test that the learner knows nothing of the task. The
actor's ``tanh`` output in ``[-1, 1]`` is mapped affinely onto each action box, so
asymmetric bounds (MPE's ``[0, 1]``) work too. Every agent must stay in the episode until
it ends (the learner's agent axis is fixed).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces

from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG, AgentSpec
from runner import interrupt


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
        obs_box, act_box = env.observation_space(agent), env.action_space(agent)
        if not (isinstance(obs_box, spaces.Box) and isinstance(act_box, spaces.Box)):
            raise ValueError(f"agent {agent!r}: the MADDPG family needs Box observation and action spaces")
        if obs_box.shape != obs_space.shape or act_box != act_space:
            raise ValueError(f"agent {agent!r}: every agent must share one observation shape and action space")
    state_shape = tuple(env.state_space.shape) if encoder == "cnn" else None
    spec = AgentSpec(n_agents=len(agents), obs_shape=tuple(obs_space.shape), act_dim=int(np.prod(act_space.shape)),
                     act_high=1.0, state_shape=state_shape)
    return spec, BoxActions(act_space)


def episode_seed(seed: int, episode: int) -> int:
    """Independent, reproducible env seeds per training episode, never one of the test or
    validation seeds (a 32-bit hash lands in their 2e6 seeds about once in 2,000 episodes;
    such a seed moves up past them)."""
    from runner.evaluate import EVAL_SEED_BASE, SEED_RANGE, VALIDATION_SEED_BASE

    value = int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])
    low, high = min(EVAL_SEED_BASE, VALIDATION_SEED_BASE), max(EVAL_SEED_BASE, VALIDATION_SEED_BASE) + SEED_RANGE
    return value + (high - low) if low <= value < high else value


def stack_obs(env, obs: dict) -> np.ndarray:
    """The joint observation ``(A, *obs_shape)`` in ``possible_agents`` order, float32."""
    return np.stack([obs[a] for a in env.possible_agents]).astype(np.float32, copy=False)


def learning_progress(cfg: LearnerConfig, episode: int, t: int, steps: int) -> float:
    """Share of the learning steps done after step ``t`` (1-based) of ``episode``: the clock of
    PER's beta annealing and of the noise and learning-rate schedules."""
    learn_steps = max(1, (cfg.episodes - cfg.warmup_episodes) * steps)
    return ((episode - cfg.warmup_episodes) * steps + t) / learn_steps


def learn_step(learner: MADDPG, cfg: LearnerConfig, episode: int, t: int, steps: int) -> list[dict] | None:
    """Algorithm 1's update after step ``t`` of an episode of ``steps`` steps: every
    ``update_every`` steps once the replay holds a minibatch. The one schedule of every
    training loop of the suite (:func:`train_parallel_env` and :mod:`runner.train`)."""
    if t % cfg.update_every or not learner.ready():
        return None
    return learner.update_seeds(progress=learning_progress(cfg, episode, t, steps))


def episode_steps(env) -> int:
    """The fixed episode length of a PettingZoo env (``max_cycles``, as MPE and ours name it)."""
    for holder in (env, getattr(env, "unwrapped", env), getattr(env, "aec_env", env)):
        steps = getattr(holder, "max_cycles", None)
        if isinstance(steps, int) and steps > 0:
            return steps
    raise ValueError("the env needs a fixed episode length (a max_cycles attribute) for the learner's schedules")


def play_episodes(envs: list, learner: MADDPG, seeds: list[int], warm: bool, to_env: Callable[[np.ndarray], Any],
                  learn: Callable[[int], list[dict[str, float]] | None]) -> tuple[np.ndarray, list[list[dict]]]:
    """One episode of Algorithm 1 in each of the learner's seeds' envs, in lockstep: act
    (uniformly at random while ``warm``), store every transition in that seed's replay, and
    after each step ``t`` past the warm-up call ``learn(t)``, which updates the learner when
    one is due and returns one dict of diagnostics per seed (or None).

    Returns the per-agent returns ``(S, A)`` and, per seed, the diagnostics of its updates.
    """
    if len(envs) != learner.n_seeds or len(seeds) != learner.n_seeds:
        raise ValueError(f"{learner.n_seeds} learner seeds, {len(envs)} envs and {len(seeds)} episode seeds")
    names = envs[0].possible_agents
    keeps_state = learner.buffer.state is not None  # only the CNN critic reads the global state
    o = np.empty((len(envs), len(names), *learner.spec.obs_shape), dtype=np.float32)
    for k, (env, buf, seed) in enumerate(zip(envs, learner.buffers, seeds)):
        obs, _ = env.reset(seed=seed)
        o[k] = stack_obs(env, obs)
        buf.start_episode(o[k], env.state() if keeps_state else None)
    returns = np.zeros((len(envs), len(names)))
    losses: list[list[dict[str, float]]] = [[] for _ in envs]
    t = 0
    while envs[0].agents:
        interrupt.check()  # a Ctrl-C that a callback swallowed stops the run here (runner/interrupt.py)
        # (S, A, act) for the (S, A, *obs) joint observations; a one-seed learner's random
        # actions come as (A, act)
        a = (learner.random_actions() if warm else learner.act(o, explore=True)).reshape(len(envs), len(names), -1)
        for k, (env, buf) in enumerate(zip(envs, learner.buffers)):
            obs, rewards, terms, _, _ = env.step({n: to_env(a[k, i]) for i, n in enumerate(names)})
            if len(env.agents) != (len(names) if envs[0].agents else 0):
                raise ValueError("an agent left the episode early; the learner needs every agent until the end, "
                                 "and every seed's episode must last as long")
            o[k] = stack_obs(env, obs)
            r = np.array([rewards[n] for n in names], dtype=np.float64)
            returns[k] += r
            buf.add(a[k], r, bool(any(terms.values())), o[k], env.state() if keeps_state else None)
        t += 1
        if not warm:
            out = learn(t)
            if out is not None:
                for k in range(len(envs)):
                    losses[k].append(out[k])
    return returns, losses


def play_episode(env, learner: MADDPG, seed: int, warm: bool, to_env: Callable[[np.ndarray], Any],
                 learn: Callable[[int], dict[str, float] | None]) -> tuple[np.ndarray, list[dict[str, float]]]:
    """:func:`play_episodes` for a learner of one seed: per-agent returns and the
    diagnostics of the episode's updates."""
    def learn_one(t: int) -> list[dict[str, float]] | None:
        out = learn(t)
        return None if out is None else [out]

    returns, losses = play_episodes([env], learner, [seed], warm, to_env, learn_one)
    return returns[0], losses[0]


def train_parallel_env(env, cfg: LearnerConfig, seed: int,
                       after_episode: Callable[[int, MADDPG], dict[str, Any] | None] | None = None,
                       ) -> tuple[MADDPG, list[dict[str, Any]]]:
    """Algorithm 1 on ``env`` for ``cfg.episodes`` episodes; returns the learner and one row
    per episode (team return, mean critic loss and mean |Q|), with whatever
    ``after_episode(episode, learner)`` returns (a periodic evaluation, say) merged in."""
    spec, actions = spec_of(env, cfg.encoder)
    learner = MADDPG(cfg, spec, seed)
    rows: list[dict[str, Any]] = []
    steps = episode_steps(env)
    for ep in range(cfg.episodes):

        def learn(t: int) -> dict[str, float] | None:
            out = learn_step(learner, cfg, ep, t, steps)
            return None if out is None else out[0]

        warm = ep < cfg.warmup_episodes
        returns, losses = play_episode(env, learner, episode_seed(seed, ep), warm, actions.to_env, learn)
        row = {"episode": ep, "warmup": warm, "team_return": float(returns.sum()),
               **{k: float(np.mean([l[k] for l in losses])) if losses else float("nan")
                  for k in ("critic_loss", "q_abs")}}
        if after_episode is not None:
            row.update(after_episode(ep, learner) or {})
        rows.append(row)
    return learner, rows


def evaluate_parallel_env(env, learner: MADDPG, episodes: int, seed: int) -> float:
    """Mean team return of the deterministic policy over ``episodes`` seeded episodes."""
    _, actions = spec_of(env, learner.cfg.encoder)
    names = list(env.possible_agents)
    total = 0.0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        while env.agents:
            a = learner.act(stack_obs(env, obs), explore=False)
            obs, rewards, *_ = env.step({n: actions.to_env(a[i]) for i, n in enumerate(names)})
            total += float(sum(rewards.values()))
    return total / episodes
