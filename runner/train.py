"""Training of the MADDPG family on the task: Algorithm 1's loop, resumable and logged.

Outputs in ``out_dir``: ``curve.csv`` (one row per episode: returns per agent and team,
losses, final metrics), ``policy.pt`` (what evaluation needs) and ``provenance.json``.
The checkpoint (networks, optimisers, replay with priorities, RNG states, counters) goes
to ``checkpoint_path``; a run started again with the same paths resumes from it.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

import fieldspec
from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG, AgentSpec
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from benchmark.metrics import METRIC_NAMES
from runner.files import load_checkpoint, save_checkpoint, write_json, write_table
from runner.generic import episode_seed, play_episode, stack_obs
from runner.provenance import provenance


# Per-episode means of the update's diagnostics (MADDPG.update_on_batch): losses, the share
# of the actor's actions within 10% of the turn limit, its mean |pre-tanh| output, mean |Q|.
DIAGNOSTICS = ("critic_loss", "actor_loss", "saturation", "preact_abs", "q_abs")
# The periodic evaluation's columns in curve.csv (NaN on episodes without one).
EVAL_COLUMNS = ("team_return", "exploration_rate", "uncertainty", "detected_cells", "targets_detected",
                "auv_coverage_min", "auv_coverage_mean", "turn_limit_share")
SATURATION_WARNING = 0.5  # warn when over half the training actions sit at the turn limit


def due_for_evaluation(episode: int, cfg: LearnerConfig) -> bool:
    """Every ``eval_interval`` episodes from the end of the warm-up, and after the last."""
    if cfg.eval_interval <= 0:
        return False
    done = episode + 1
    return done == cfg.episodes or (done >= cfg.warmup_episodes and (done - cfg.warmup_episodes)
                                    % cfg.eval_interval == 0)


def periodic_evaluation(policy: "LearnedPolicy", env_cfg: EnvConfig, episodes: int) -> dict[str, float]:
    """The noise-free policy on the first ``episodes`` fixed evaluation seeds (those of
    ``auv-evaluate``, so the last one is comparable with the final evaluation)."""
    from runner.evaluate import evaluate_policy, evaluation_seeds

    rows, _ = evaluate_policy(policy, env_cfg, evaluation_seeds(episodes), {})
    return {f"eval_{c}": float(rows[c].mean()) for c in EVAL_COLUMNS}


def warn_if_saturated(row: dict, method: str, seed: int) -> None:
    share = row.get("saturation", np.nan)
    if share == share and share > SATURATION_WARNING:
        print(f"warning: [{method} seed {seed}] episode {row['episode'] + 1}: {share:.0%} of the actor's actions "
              f"sit within 10% of the turn limit (mean |pre-tanh| {row['preact_abs']:.1f}); the policy is "
              f"saturating and its gradient vanishes", file=sys.stderr, flush=True)


def agent_spec(env: AUVSearchEnv) -> AgentSpec:
    agent = env.possible_agents[0]
    return AgentSpec(
        n_agents=len(env.possible_agents),
        obs_shape=tuple(env.observation_space(agent).shape),
        act_dim=int(np.prod(env.action_space(agent).shape)),
        act_high=float(env.action_space(agent).high.max()),
        state_shape=tuple(env.state_space.shape),
    )


class Progress:
    """A progress bar on a terminal, plain periodic lines otherwise (logs, CI, Snakemake)."""

    def __init__(self, total: int, start: int, label: str, every: int = 10, seconds: float = 30.0):
        self.total, self.label, self.every, self.seconds = total, label, every, seconds
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start, desc=label, unit="ep")
        self.start = self.last = time.perf_counter()

    def update(self, episode: int, row: dict) -> None:
        msg = f"return {row['team_return']:.1f}  explore {row['exploration_rate']:.3f}"
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(msg)
        else:  # every `every` episodes, and at least every `seconds` however long an episode takes
            now = time.perf_counter()
            if (episode + 1) % self.every == 0 or episode + 1 == self.total or now - self.last >= self.seconds:
                self.last = now
                print(f"[{self.label}] episode {episode + 1}/{self.total}  {msg}  ({now - self.start:.0f}s)",
                      flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def train_learner(
    method: str,
    env_cfg: EnvConfig,
    learner_cfg: LearnerConfig,
    seed: int,
    out_dir: str | Path,
    checkpoint_path: str | Path | None = None,
    checkpoint_every: int = 5,
    stop_after: int | None = None,
) -> pd.DataFrame:
    """Train one learner; ``stop_after`` ends early after that many episodes (for tests)."""
    out_dir = Path(out_dir)
    checkpoint_path = Path(checkpoint_path) if checkpoint_path else out_dir / "checkpoint.pt"
    torch.set_num_threads(learner_cfg.threads)
    env = AUVSearchEnv(env_cfg)
    spec = agent_spec(env)
    learner = MADDPG(learner_cfg, spec, seed)
    curve: list[dict[str, Any]] = []
    start_episode = 0
    if checkpoint_path.exists():
        ckpt = load_checkpoint(checkpoint_path)
        if ckpt["method"] != method or ckpt["seed"] != seed or ckpt["learner"] != fieldspec.to_dict(learner_cfg) \
                or ckpt["env"] != fieldspec.to_dict(env_cfg):
            raise ValueError(f"checkpoint {checkpoint_path} belongs to a different run; remove it to start afresh")
        learner.load_state_dict(ckpt["learner_state"])
        curve, start_episode = ckpt["curve"], ckpt["episode"]
        print(f"resuming {method} seed {seed} from episode {start_episode}", flush=True)

    cfg = learner_cfg
    steps = env_cfg.max_cycles
    learn_steps = max(1, (cfg.episodes - cfg.warmup_episodes) * steps)
    progress = Progress(cfg.episodes, start_episode, f"{method} seed {seed}")
    names = env.possible_agents
    end = cfg.episodes if stop_after is None else min(cfg.episodes, start_episode + stop_after)
    policy = LearnedPolicy.from_learner(learner, method)
    for ep in range(start_episode, end):

        def learn(t: int) -> dict[str, float] | None:
            if t % cfg.update_every or not learner.ready():
                return None
            return learner.update(progress=((ep - cfg.warmup_episodes) * steps + t) / learn_steps)

        warm = ep < cfg.warmup_episodes
        started = time.perf_counter()
        returns, losses = play_episode(env, learner, episode_seed(seed, ep), warm, lambda a: a, learn)
        final = env.metrics()
        row = {"method": method, "seed": seed, "episode": ep, "warmup": warm, "team_return": float(returns.sum()),
               **{f"return_{n}": float(returns[i]) for i, n in enumerate(names)},
               **{k: (float(np.mean([l[k] for l in losses])) if losses else np.nan) for k in DIAGNOSTICS},
               **{m: (np.nan if final[m] is None else final[m]) for m in METRIC_NAMES}}
        if due_for_evaluation(ep, cfg):
            row.update(periodic_evaluation(policy, env_cfg, cfg.eval_episodes))
        row["wall_s"] = time.perf_counter() - started
        curve.append(row)
        warn_if_saturated(row, method, seed)
        progress.update(ep, row)
        if (ep + 1) % checkpoint_every == 0 or ep + 1 == cfg.episodes:
            save_checkpoint(checkpoint_path, {
                "method": method, "seed": seed, "episode": ep + 1, "curve": curve,
                "learner": fieldspec.to_dict(learner_cfg), "env": fieldspec.to_dict(env_cfg),
                "learner_state": learner.state_dict(),
            })
    progress.close()
    df = pd.DataFrame(curve)
    if len(curve) == cfg.episodes:
        if learner.updates == 0:
            raise ValueError(
                f"{method} seed {seed}: the run made no update (episodes {cfg.episodes}, warmup_episodes "
                f"{cfg.warmup_episodes}, batch_size {cfg.batch_size}, update_every {cfg.update_every}); "
                "no policy is written for an untrained actor"
            )
        config = {"method": method, "env": fieldspec.to_dict(env_cfg), "learner": fieldspec.to_dict(learner_cfg)}
        save_checkpoint(out_dir / "policy.pt", {"kind": "maddpg", **config, "seed": seed, "spec": spec.__dict__,
                                               "policy": learner.policy_state_dict()})
        write_table(out_dir / "curve.csv", df)
        write_json(out_dir / "provenance.json", provenance(config, seed, learner_cfg.threads))
    return df


class LearnedPolicy:
    """A trained actor as an evaluation policy: deterministic, no exploration noise."""

    @classmethod
    def from_learner(cls, learner: MADDPG, method: str) -> "LearnedPolicy":
        policy = cls.__new__(cls)
        policy.learner, policy.method = learner, method
        return policy

    def __init__(self, path: str | Path, threads: int = 1):
        payload = load_checkpoint(path)
        self.method = payload["method"]
        spec = AgentSpec(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in payload["spec"].items()})
        # acting needs no replay: the smallest buffer the config allows
        cfg = LearnerConfig.from_mapping({**payload["learner"], "buffer_capacity": payload["learner"]["batch_size"],
                                          "threads": threads, "device": "cpu"})
        self.learner = MADDPG(cfg, spec, seed=0)
        self.learner.actor.load_state_dict(payload["policy"]["actor"])
        self.env_cfg = payload["env"]

    def reset(self, env, seed: int | None = None) -> None:
        spec = self.learner.spec
        obs_shape = tuple(env.observation_space(env.possible_agents[0]).shape)
        if len(env.possible_agents) != spec.n_agents or obs_shape != tuple(spec.obs_shape):
            raise ValueError(
                f"this {self.method} policy was trained for {spec.n_agents} AUVs with observations "
                f"{tuple(spec.obs_shape)}; the scenario has {len(env.possible_agents)} AUVs with {obs_shape}: "
                "evaluate it on the scenario it was trained on (n_agents, obs_size, obs_pose)"
            )
        self.env = env

    def act(self, obs: dict) -> dict:
        a = self.learner.act(stack_obs(self.env, obs), explore=False)
        return {n: a[i] for i, n in enumerate(self.env.possible_agents)}
