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
from algorithms.networks import BatchedActor
from algorithms.speed import SpeedConfig, split_learner_keys, without_retired
from benchmark.config import EnvConfig
from benchmark.env import POSE_CHANNELS, STATE_BINARY_CHANNELS, AUVSearchEnv
from benchmark.metrics import METRIC_NAMES
from runner import interrupt
from runner.files import load_checkpoint, save_checkpoint, write_json, write_table
from runner.loop import episode_seed, learn_step, play_episodes, stack_obs
from runner.provenance import git_commit, mark_sessions, numerics, provenance, resumed_line


# Per-episode means of the update's diagnostics (MADDPG.update_on_batch): losses, the share
# of the actor's actions within 10% of the turn limit, its mean |pre-tanh| output, mean |Q|.
DIAGNOSTICS = ("critic_loss", "actor_loss", "saturation", "preact_abs", "q_abs")
# Overestimation check per training episode (after the warm-up): the critics' mean Q(s_t, a_t)
# over the episode's first half and the mean discounted return actually observed from the
# same steps (truncated at the episode's end, which the first half keeps below gamma^(T/2)).
VALUE_COLUMNS = ("q_episode", "return_episode", "q_bias")
SELECTION_METRIC = "exploration_rate"  # the best-on-validation policy maximises the evaluated f1
# The periodic evaluation's columns in curve.csv (NaN on episodes without one).
EVAL_COLUMNS = ("team_return", "exploration_rate", "uncertainty", "detected_cells", "targets_detected",
                "auv_coverage_min", "auv_coverage_mean", "turn_limit_share")
SATURATION_WARNING = 0.5  # warn when over half the training actions sit at the turn limit


def due_for_evaluation(episode: int, interval: int, episodes: int, warmup: int = 0) -> bool:
    """Every ``interval`` episodes from the end of the warm-up, and after the last (0: never);
    the MADDPG family's and PS-PPO's periodic evaluation."""
    if interval <= 0:
        return False
    done = episode + 1
    return done == episodes or (done >= warmup and (done - warmup) % interval == 0)


def periodic_evaluation(policy: "LearnedPolicy", env_cfg: EnvConfig, episodes: int, make_env=None) -> dict[str, float]:
    """The noise-free policy on the first ``episodes`` validation seeds (never the test seeds
    of ``auv-evaluate``: the periodic curve also selects the best policy)."""
    from runner.evaluate import evaluate_policy, validation_seeds

    rows, _ = evaluate_policy(policy, env_cfg, validation_seeds(episodes), {},
                              **({"make_env": make_env} if make_env is not None else {}))
    return {f"eval_{c}": float(rows[c].mean()) for c in EVAL_COLUMNS}


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = sum_u gamma^(u-t) r_u`` to the end of the sequence, along axis 0."""
    out = np.zeros_like(rewards, dtype=np.float64)
    running = np.zeros(rewards.shape[1:])
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def value_diagnostics(learner: MADDPG, k: int, start: int, steps: int) -> dict[str, float]:
    """Seed ``k``'s critics against the returns its last episode (``steps`` transitions from
    replay slot ``start``) actually collected: the mean of Q, of the discounted return, and
    their difference, over the episode's first half."""
    buf = learner.buffers[k]
    slots = (start + np.arange(steps)) % buf.capacity
    returns = discounted_returns(buf.rewards[slots].astype(np.float64), learner.cfg.gamma)  # (T, A)
    half = slots[: max(1, steps // 2)]
    q = learner.critic_values(k, half)  # (A, T/2)
    q_mean, g_mean = float(q.mean()), float(returns[: len(half)].mean())
    return {"q_episode": q_mean, "return_episode": g_mean, "q_bias": q_mean - g_mean}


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
        pose_channels=len(POSE_CHANNELS) if env.cfg.obs_pose else 0,
        state_binary_channels=STATE_BINARY_CHANNELS,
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


def _tensorboard_writers(folder: str | Path | None, method: str, seeds: list[int]) -> list:
    if folder is None:
        return []
    from runner.tensorboard import writer

    return [writer(folder, f"{method}_seed{s}") for s in seeds]


def write_snapshot(out_dir: Path, k: int, config: dict[str, Any], actor: dict, best: dict, eval_episodes: int) -> None:
    """The deployed policy and the best-so-far one at the end of episode ``k``, as policy files
    that ``auv-evaluate --policy`` reads (the same format as ``policy.pt``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out_dir / f"policy_ep{k}.pt", {**config, "policy": {"actor": actor}, "episode": k - 1})
    if best["actor"] is not None:
        save_checkpoint(out_dir / f"policy_best_ep{k}.pt", {
            **config, "policy": {"actor": best["actor"]}, "episode": best["episode"],
            "selection": {"metric": SELECTION_METRIC, "validation_score": best["score"],
                          "validation_episodes": eval_episodes}})


def train_learner(
    method: str,
    env_cfg: EnvConfig,
    learner_cfg: LearnerConfig,
    seed: int,
    out_dir: str | Path,
    checkpoint_path: str | Path | None = None,
    checkpoint_every: int = 5,
    stop_after: int | None = None,
    tensorboard: str | Path | None = None,
    speed: SpeedConfig | None = None,
    snapshots: tuple[int, ...] = (),
) -> pd.DataFrame:
    """Train one learner; ``stop_after`` ends early after that many episodes (for tests)."""
    return train_learners(method, env_cfg, learner_cfg, [seed], [out_dir], checkpoint_path, checkpoint_every,
                          stop_after, tensorboard, speed, snapshots)[0]


def train_learners(
    method: str,
    env_cfg: EnvConfig,
    learner_cfg: LearnerConfig,
    seeds: list[int],
    out_dirs: list[str | Path],
    checkpoint_path: str | Path | None = None,
    checkpoint_every: int = 5,
    stop_after: int | None = None,
    tensorboard: str | Path | None = None,
    speed: SpeedConfig | None = None,
    snapshots: tuple[int, ...] = (),
) -> list[pd.DataFrame]:
    """Train ``len(seeds)`` independent seeds in one learner (one grouped computation,
    :class:`MADDPG` with several seeds), each seed's outputs in its own ``out_dirs`` entry,
    the same files a single-seed run writes; one checkpoint holds them all. With
    ``tensorboard``, every numeric curve column also goes to ``<tensorboard>/<method>_seed<k>``
    (TensorBoard scalars, one step per episode). At the end of each episode ``K`` of ``snapshots``
    the deployed policy and the best-so-far one are written too (``policy_ep<K>.pt``,
    ``policy_best_ep<K>.pt``): files only, learning is unchanged."""
    if len(seeds) != len(out_dirs) or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds: {len(seeds)} distinct seeds need as many output folders, got {seeds}, {out_dirs}")
    session_start = time.time()  # this session's share of the run (see ``segments`` below)
    out_dirs = [Path(d) for d in out_dirs]
    checkpoint_path = Path(checkpoint_path) if checkpoint_path else out_dirs[0] / "checkpoint.pt"
    torch.set_num_threads(learner_cfg.threads)
    envs = [AUVSearchEnv(env_cfg) for _ in seeds]
    spec = agent_spec(envs[0])
    speed = speed or SpeedConfig()
    learner = MADDPG(learner_cfg, spec, seeds, speed)
    curves: list[list[dict[str, Any]]] = [[] for _ in seeds]
    start_episode = 0
    earlier_segments: list[list[float]] = []  # [start, end] (epoch seconds) of the sessions before this one
    earlier_machines: list[dict[str, Any]] = []  # the numerics (CPU kind) of each session before this one
    earlier_commits: list[str] = []  # the code's commit of each session before this one

    def machines() -> list[dict[str, Any]]:
        """Each session's CPU kind, this one last: a run resumed on another kind is no longer
        bit-reproducible, and its provenance says so (``resumed_on_other_cpu``)."""
        return [*earlier_machines, numerics()]

    def commits() -> list[str]:
        """Each session's commit, this one last: a run resumed at another commit says so too."""
        return [*earlier_commits, git_commit()]

    def sessions() -> list[list[float]]:
        """When the run's sessions ran, this one up to now (analysis.walltime reads it): a run
        resumed from its checkpoint took several."""
        return [*earlier_segments, [session_start, time.time()]]

    identity_seed = seeds[0] if len(seeds) == 1 else list(seeds)
    label = f"{method} seed {seeds[0]}" if len(seeds) == 1 else f"{method} seeds {','.join(map(str, seeds))}"
    if checkpoint_path.exists():
        ckpt = load_checkpoint(checkpoint_path)
        if "learner_state" not in ckpt:
            raise ValueError(f"checkpoint {checkpoint_path} is a policy file (what evaluation reads), not a training "
                             "checkpoint; give a checkpoint.pt, or none to start afresh")
        if ckpt["method"] != method or ckpt["seed"] != identity_seed \
                or ckpt["learner"] != fieldspec.to_dict(learner_cfg) or ckpt["env"] != fieldspec.to_dict(env_cfg) \
                or ckpt["speed"] != fieldspec.to_dict(speed):
            raise ValueError(f"checkpoint {checkpoint_path} belongs to a different run; remove it to start afresh")
        learner.load_state_dict(ckpt["learner_state"])
        curves, start_episode = ckpt["curves"], ckpt["episode"]
        earlier_segments = ckpt.get("segments", [])
        earlier_machines = ckpt.get("machines", [])
        earlier_commits = ckpt.get("commits", ["unrecorded"] * len(earlier_machines))
        print(resumed_line(label, start_episode, machines(), commits()), flush=True)

    cfg = learner_cfg
    steps = env_cfg.max_cycles
    progress = Progress(cfg.episodes, start_episode, label)
    names = envs[0].possible_agents
    end = cfg.episodes if stop_after is None else min(cfg.episodes, start_episode + stop_after)
    policies = [LearnedPolicy.from_learner(learner, method, k) for k in range(len(seeds))]
    best = ckpt["best"] if checkpoint_path.exists() and "best" in ckpt else [
        {"episode": -1, "score": None, "actor": None} for _ in seeds]
    writers = _tensorboard_writers(tensorboard, method, seeds)
    for ep in range(start_episode, end):

        def learn(t: int) -> list[dict[str, float]] | None:
            return learn_step(learner, cfg, ep, t, steps)

        warm = ep < cfg.warmup_episodes
        started = time.perf_counter()
        starts = [buf.cursor for buf in learner.buffers]  # where this episode's first frame goes
        returns, losses = play_episodes(envs, learner, [episode_seed(s, ep) for s in seeds], warm, lambda a: a, learn)
        evaluate = due_for_evaluation(ep, cfg.eval_interval, cfg.episodes, cfg.warmup_episodes)
        for k, (seed, env) in enumerate(zip(seeds, envs)):
            final = env.metrics()
            row = {"method": method, "seed": seed, "episode": ep, "warmup": warm,
                   "team_return": float(returns[k].sum()),
                   **{f"return_{n}": float(returns[k, i]) for i, n in enumerate(names)},
                   **{d: (float(np.mean([l[d] for l in losses[k]])) if losses[k] else np.nan) for d in DIAGNOSTICS},
                   **{m: (np.nan if final[m] is None else final[m]) for m in METRIC_NAMES}}
            row["noise_std"] = learner.noise_std()
            row.update(dict.fromkeys(VALUE_COLUMNS, np.nan) if warm else
                       value_diagnostics(learner, k, starts[k], envs[k].t))
            if evaluate:
                row.update(periodic_evaluation(policies[k].refreshed(), env_cfg, cfg.eval_episodes))
                score = row[f"eval_{SELECTION_METRIC}"]
                if best[k]["score"] is None or score > best[k]["score"]:  # the earliest evaluation wins a tie
                    actor = {n: t.detach().cpu().clone() for n, t in learner.policy_state_dict(k)["actor"].items()}
                    best[k] = {"episode": ep, "score": score, "actor": actor}
            row["wall_s"] = (time.perf_counter() - started) / len(seeds)  # each seed's share of the step
            curves[k].append(row)
            if writers:  # the suite's one dialect (runner.tensorboard), against environment steps
                from runner.tensorboard import log_episode

                log_episode(writers[k], row, (ep + 1) * steps, len(names))
            warn_if_saturated(row, method, seed)
        progress.update(ep, curves[0][-1])
        if ep + 1 in snapshots:
            for k, (seed, out_dir) in enumerate(zip(seeds, out_dirs)):
                write_snapshot(out_dir, ep + 1, {"kind": "maddpg", "method": method, "env": fieldspec.to_dict(env_cfg),
                                                 "learner": fieldspec.to_dict(learner_cfg),
                                                 "speed": fieldspec.to_dict(speed), "seed": seed,
                                                 "spec": spec.__dict__},
                               learner.policy_state_dict(k)["actor"], best[k], cfg.eval_episodes)
        if (ep + 1) % checkpoint_every == 0 or ep + 1 == cfg.episodes:
            save_checkpoint(checkpoint_path, {
                "method": method, "seed": identity_seed, "episode": ep + 1, "curves": curves,
                "learner": fieldspec.to_dict(learner_cfg), "env": fieldspec.to_dict(env_cfg),
                "speed": fieldspec.to_dict(speed),
                "learner_state": learner.state_dict(), "best": best,
                "segments": sessions(), "machines": machines(), "commits": commits(),
            })
            interrupt.note_kept(checkpoint_path, ep + 1)
    progress.close()
    for w in writers:
        w.close()
    frames = [pd.DataFrame(c) for c in curves]
    if len(curves[0]) == cfg.episodes:
        if learner.updates == 0:
            raise ValueError(
                f"{label}: the run made no update (episodes {cfg.episodes}, warmup_episodes "
                f"{cfg.warmup_episodes}, batch_size {cfg.batch_size}, update_every {cfg.update_every}); "
                "no policy is written for an untrained actor"
            )
        config = {"method": method, "env": fieldspec.to_dict(env_cfg), "learner": fieldspec.to_dict(learner_cfg),
                  "speed": fieldspec.to_dict(speed)}

        def policy_file(path: Path, seed: int, actor: dict, episode: int, **extra) -> None:
            save_checkpoint(path, {"kind": "maddpg", **config, "seed": seed, "spec": spec.__dict__,
                                   "policy": {"actor": actor}, "episode": episode, **extra})

        segments = sessions()  # one record for every seed of the run
        for k, (seed, out_dir) in enumerate(zip(seeds, out_dirs)):
            policy_file(out_dir / "policy.pt", seed, learner.policy_state_dict(k)["actor"], cfg.episodes - 1)
            if best[k]["actor"] is not None:  # the best policy on the validation seeds' periodic evaluation
                policy_file(out_dir / "policy_best.pt", seed, best[k]["actor"], best[k]["episode"],
                            selection={"metric": SELECTION_METRIC, "validation_score": best[k]["score"],
                                       "validation_episodes": cfg.eval_episodes})
            write_table(out_dir / "curve.csv", frames[k])
            prov = provenance(config, seed, learner_cfg.threads)
            prov["segments"] = segments
            mark_sessions(prov, machines(), commits())
            if len(seeds) > 1:
                prov["trained_with_seeds"] = list(seeds)  # one learner, one grouped computation
            write_json(out_dir / "provenance.json", prov)
    return frames


class LearnedPolicy:
    """A trained actor as an evaluation policy: deterministic, no exploration noise."""

    @classmethod
    def from_learner(cls, learner: MADDPG, method: str, k: int = 0) -> "LearnedPolicy":
        """Seed ``k``'s actors of a learner in training (see :meth:`refreshed`)."""
        policy = cls.__new__(cls)
        policy.learner, policy.method, policy.k = learner, method, k
        policy.spec, policy.actor = learner.spec, learner.seed_actor(k)
        policy.device = learner.device  # the learner's actor acts where it sits (CUDA, say)
        return policy

    def refreshed(self) -> "LearnedPolicy":
        """Itself, holding the learner's current weights (a learner of several seeds hands
        out copies of each seed's actors, taken afresh here)."""
        if self.learner.n_seeds > 1:
            self.actor = self.learner.seed_actor(self.k)
        return self

    def __init__(self, path: str | Path, threads: int = 1):
        payload = load_checkpoint(path)
        if "spec" not in payload or "policy" not in payload:
            what = "a training checkpoint" if "learner_state" in payload else "not a policy file"
            raise ValueError(f"--policy {path} is {what}; give the policy.pt (or policy_best.pt) a training run "
                             "wrote")
        self.method = payload["method"]
        self.spec = AgentSpec(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in payload["spec"].items()})
        # a policy of an earlier release holds the speed keys among the learner's (algorithms.speed)
        stored, speed_keys = split_learner_keys(without_retired(payload["learner"], f"--policy {path}"))
        cfg = LearnerConfig.from_mapping({**stored, "buffer_capacity": stored["batch_size"], "threads": threads})
        speed = SpeedConfig.from_mapping({**speed_keys, **payload.get("speed", {}), "device": "cpu"})
        torch.set_num_threads(threads)
        self.actor = BatchedActor(self.spec.n_agents, cfg.encoder, self.spec.obs_shape, self.spec.act_dim,
                                  cfg.hidden, self.spec.act_high, speed.channels_last, conv_apart=speed.conv_apart)
        self.actor.load_state_dict(payload["policy"]["actor"])
        self.device = torch.device("cpu")
        self.env_cfg = payload["env"]

    def reset(self, env, seed: int | None = None) -> None:
        spec = self.spec
        obs_shape = tuple(env.observation_space(env.possible_agents[0]).shape)
        if len(env.possible_agents) != spec.n_agents or obs_shape != tuple(spec.obs_shape):
            raise ValueError(
                f"this {self.method} policy was trained for {spec.n_agents} AUVs with observations "
                f"{tuple(spec.obs_shape)}; the scenario has {len(env.possible_agents)} AUVs with {obs_shape}: "
                "evaluate it on the scenario it was trained on (n_agents, obs_size, obs_pose)"
            )
        self.env = env

    @torch.no_grad()
    def act(self, obs: dict) -> dict:
        x = torch.as_tensor(stack_obs(self.env, obs), dtype=torch.float32, device=self.device)[:, None]
        a = self.actor(x)[:, 0].cpu().numpy().astype(np.float64)
        return {n: a[i] for i, n in enumerate(self.env.possible_agents)}
