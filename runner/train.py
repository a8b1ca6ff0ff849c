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
    run = _Training(method, env_cfg, learner_cfg, seeds, [Path(d) for d in out_dirs], checkpoint_path,
                    speed or SpeedConfig())
    run.resume()
    cfg = learner_cfg
    end = cfg.episodes if stop_after is None else min(cfg.episodes, run.start_episode + stop_after)
    progress = Progress(cfg.episodes, run.start_episode, run.label)
    writers = _tensorboard_writers(tensorboard, method, seeds)
    for ep in range(run.start_episode, end):
        run.episode(ep, writers)
        progress.update(ep, run.curves[0][-1])
        if ep + 1 in snapshots:
            run.snapshot(ep + 1)
        if (ep + 1) % checkpoint_every == 0 or ep + 1 == cfg.episodes:
            run.checkpoint(ep + 1)
    progress.close()
    for w in writers:
        w.close()
    frames = [pd.DataFrame(c) for c in run.curves]
    if len(run.curves[0]) == cfg.episodes:
        run.write_outputs(frames)
    return frames


class _Training:
    """One run of :func:`train_learners`: its learner, envs, curves, best policies and the history
    of its sessions, and the named steps of Algorithm 1's loop around them."""

    def __init__(self, method: str, env_cfg: EnvConfig, learner_cfg: LearnerConfig, seeds: list[int],
                 out_dirs: list[Path], checkpoint_path: str | Path | None, speed: SpeedConfig):
        self.session_start = time.time()  # this session's share of the run (see ``sessions``)
        self.method, self.env_cfg, self.cfg, self.seeds, self.out_dirs, self.speed = (
            method, env_cfg, learner_cfg, seeds, out_dirs, speed)
        self.checkpoint_path = Path(checkpoint_path) if checkpoint_path else out_dirs[0] / "checkpoint.pt"
        torch.set_num_threads(learner_cfg.threads)
        self.envs = [AUVSearchEnv(env_cfg) for _ in seeds]
        self.spec = agent_spec(self.envs[0])
        self.learner = MADDPG(learner_cfg, self.spec, seeds, speed)
        self.curves: list[list[dict[str, Any]]] = [[] for _ in seeds]
        self.start_episode = 0
        self.earlier_segments: list[list[float]] = []  # [start, end] (epoch seconds) of the sessions before this one
        self.earlier_machines: list[dict[str, Any]] = []  # the numerics (CPU kind) of each session before this one
        self.earlier_commits: list[str] = []  # the code's commit of each session before this one
        self.identity_seed = seeds[0] if len(seeds) == 1 else list(seeds)
        self.label = f"{method} seed {seeds[0]}" if len(seeds) == 1 else f"{method} seeds {','.join(map(str, seeds))}"
        self.names = self.envs[0].possible_agents
        self.policies = [LearnedPolicy.from_learner(self.learner, method, k) for k in range(len(seeds))]
        self.best = [{"episode": -1, "score": None, "actor": None} for _ in seeds]

    def config(self) -> dict[str, Any]:
        return {"method": self.method, "env": fieldspec.to_dict(self.env_cfg),
                "learner": fieldspec.to_dict(self.cfg), "speed": fieldspec.to_dict(self.speed)}

    def machines(self) -> list[dict[str, Any]]:
        """Each session's CPU kind, this one last: a run resumed on another kind is no longer
        bit-reproducible, and its provenance says so (``resumed_on_other_cpu``)."""
        return [*self.earlier_machines, numerics()]

    def commits(self) -> list[str]:
        """Each session's commit, this one last: a run resumed at another commit says so too."""
        return [*self.earlier_commits, git_commit()]

    def sessions(self) -> list[list[float]]:
        """When the run's sessions ran, this one up to now (analysis.walltime reads it): a run
        resumed from its checkpoint took several."""
        return [*self.earlier_segments, [self.session_start, time.time()]]

    def resume(self) -> None:
        """Continue from the checkpoint where one of this run is; refuse another run's."""
        if not self.checkpoint_path.exists():
            return
        ckpt = load_checkpoint(self.checkpoint_path)
        if "learner_state" not in ckpt:
            raise ValueError(f"checkpoint {self.checkpoint_path} is a policy file (what evaluation reads), not a "
                             "training checkpoint; give a checkpoint.pt, or none to start afresh")
        mine = self.config()
        if ckpt["method"] != self.method or ckpt["seed"] != self.identity_seed or ckpt["learner"] != mine["learner"] \
                or ckpt["env"] != mine["env"] or ckpt["speed"] != mine["speed"]:
            raise ValueError(f"checkpoint {self.checkpoint_path} belongs to a different run; remove it to start afresh")
        self.learner.load_state_dict(ckpt["learner_state"])
        self.curves, self.start_episode = ckpt["curves"], ckpt["episode"]
        self.earlier_segments = ckpt.get("segments", [])
        self.earlier_machines = ckpt.get("machines", [])
        self.earlier_commits = ckpt.get("commits", ["unrecorded"] * len(self.earlier_machines))
        if "best" in ckpt:
            self.best = ckpt["best"]
        print(resumed_line(self.label, self.start_episode, self.machines(), self.commits()), flush=True)

    def episode(self, ep: int, writers: list) -> None:
        """Algorithm 1's episode for every seed at once: act, store, learn; then one curve row per
        seed, with the periodic evaluation where it is due."""
        cfg, learner, steps = self.cfg, self.learner, self.env_cfg.max_cycles

        def learn(t: int) -> list[dict[str, float]] | None:
            return learn_step(learner, cfg, ep, t, steps)

        warm = ep < cfg.warmup_episodes
        started = time.perf_counter()
        starts = [buf.cursor for buf in learner.buffers]  # where this episode's first frame goes
        returns, losses = play_episodes(self.envs, learner, [episode_seed(s, ep) for s in self.seeds], warm,
                                        lambda a: a, learn)
        evaluate = due_for_evaluation(ep, cfg.eval_interval, cfg.episodes, cfg.warmup_episodes)
        for k, seed in enumerate(self.seeds):
            row = self._row(k, ep, warm, returns[k], losses[k], starts[k])
            if evaluate:
                self._evaluate(k, ep, row)
            row["wall_s"] = (time.perf_counter() - started) / len(self.seeds)  # each seed's share of the step
            self.curves[k].append(row)
            if writers:  # the suite's one dialect (runner.tensorboard), against environment steps
                from runner.tensorboard import log_episode

                log_episode(writers[k], row, (ep + 1) * steps, len(self.names))
            warn_if_saturated(row, self.method, seed)

    def _row(self, k: int, ep: int, warm: bool, returns: np.ndarray, losses: list, start: int) -> dict[str, Any]:
        """Seed ``k``'s curve row of episode ``ep``: returns, the update's diagnostics, final metrics, Q's bias."""
        final = self.envs[k].metrics()
        row = {"method": self.method, "seed": self.seeds[k], "episode": ep, "warmup": warm,
               "team_return": float(returns.sum()),
               **{f"return_{n}": float(returns[i]) for i, n in enumerate(self.names)},
               **{d: (float(np.mean([l[d] for l in losses])) if losses else np.nan) for d in DIAGNOSTICS},
               **{m: (np.nan if final[m] is None else final[m]) for m in METRIC_NAMES}}
        row["noise_std"] = self.learner.noise_std()
        row.update(dict.fromkeys(VALUE_COLUMNS, np.nan) if warm else
                   value_diagnostics(self.learner, k, start, self.envs[k].t))
        return row

    def _evaluate(self, k: int, ep: int, row: dict[str, Any]) -> None:
        """The periodic evaluation on the validation seeds; keeps the best actor so far (the earliest wins a tie)."""
        row.update(periodic_evaluation(self.policies[k].refreshed(), self.env_cfg, self.cfg.eval_episodes))
        score = row[f"eval_{SELECTION_METRIC}"]
        if self.best[k]["score"] is None or score > self.best[k]["score"]:
            actor = {n: t.detach().cpu().clone() for n, t in self.learner.policy_state_dict(k)["actor"].items()}
            self.best[k] = {"episode": ep, "score": score, "actor": actor}

    def snapshot(self, episodes_done: int) -> None:
        """The deployed and the best-so-far policy of every seed after ``episodes_done`` episodes."""
        for k, (seed, out_dir) in enumerate(zip(self.seeds, self.out_dirs)):
            write_snapshot(out_dir, episodes_done, {"kind": "maddpg", **self.config(), "seed": seed,
                                                    "spec": self.spec.__dict__},
                           self.learner.policy_state_dict(k)["actor"], self.best[k], self.cfg.eval_episodes)

    def checkpoint(self, episodes_done: int) -> None:
        config = self.config()
        save_checkpoint(self.checkpoint_path, {
            "method": self.method, "seed": self.identity_seed, "episode": episodes_done, "curves": self.curves,
            "learner": config["learner"], "env": config["env"], "speed": config["speed"],
            "learner_state": self.learner.state_dict(), "best": self.best,
            "segments": self.sessions(), "machines": self.machines(), "commits": self.commits(),
        })
        interrupt.note_kept(self.checkpoint_path, episodes_done)

    def write_outputs(self, frames: list[pd.DataFrame]) -> None:
        """Every seed's policy (and best policy), curve and provenance, once training is complete."""
        cfg = self.cfg
        if self.learner.updates == 0:
            raise ValueError(
                f"{self.label}: the run made no update (episodes {cfg.episodes}, warmup_episodes "
                f"{cfg.warmup_episodes}, batch_size {cfg.batch_size}, update_every {cfg.update_every}); "
                "no policy is written for an untrained actor"
            )
        config = self.config()

        def policy_file(path: Path, seed: int, actor: dict, episode: int, **extra) -> None:
            save_checkpoint(path, {"kind": "maddpg", **config, "seed": seed, "spec": self.spec.__dict__,
                                   "policy": {"actor": actor}, "episode": episode, **extra})

        segments = self.sessions()  # one record for every seed of the run
        for k, (seed, out_dir) in enumerate(zip(self.seeds, self.out_dirs)):
            policy_file(out_dir / "policy.pt", seed, self.learner.policy_state_dict(k)["actor"], cfg.episodes - 1)
            if self.best[k]["actor"] is not None:  # the best policy on the validation seeds' periodic evaluation
                policy_file(out_dir / "policy_best.pt", seed, self.best[k]["actor"], self.best[k]["episode"],
                            selection={"metric": SELECTION_METRIC, "validation_score": self.best[k]["score"],
                                       "validation_episodes": cfg.eval_episodes})
            write_table(out_dir / "curve.csv", frames[k])
            prov = provenance(config, seed, cfg.threads)
            prov["segments"] = segments
            mark_sessions(prov, self.machines(), self.commits())
            if len(self.seeds) > 1:
                prov["trained_with_seeds"] = list(self.seeds)  # one learner, one grouped computation
            write_json(out_dir / "provenance.json", prov)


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
