"""Training of parameter-sharing PPO through the same ``train`` command, resumable bit for bit.

Writes ``policy.zip`` (SB3's zip, loadable by SB3, plus the suite's ``auv_search.json``
member; :func:`baselines.ppo.load_ppo` reads it without unpickling anything), ``curve.csv``
(one row per training episode, with SB3's training statistics of the update that followed
it) and ``provenance.json``.

Resume is bit-identical at a fixed thread count: the checkpoint is taken at the start of
a rollout that starts an episode, after SB3 has trained on the previous one, so no
rollout is half-collected; it holds the policy and optimiser, SB3's counters, the global
random streams SB3 draws from (torch, numpy, python) and the curve, in the suite's
checkpoint format (content hash, tensors and plain data only). The env needs no saved
state: every episode is reset with its own seed (:class:`baselines.ppo.SeededEpisodes`).
A checkpoint of another run (method, seed, resolved configs) is refused.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pandas as pd
import torch

import fieldspec
from baselines.ppo import PPOConfig, PPOPolicy, build_ppo, make_vec_env, policy_zip
from benchmark.config import EnvConfig
from runner import interrupt
from runner.files import atomic_write_bytes, load_checkpoint, save_checkpoint, write_json, write_table
from runner.provenance import git_commit, mark_sessions, numerics, provenance, resumed_line
from runner.train import due_for_evaluation, periodic_evaluation

# SB3's statistics of each update (train/*), copied into the curve row of the episode before it
METHOD = "ps_ppo"  # this module's method (runner/methods.py)
SB3_STATS = ("entropy_loss", "policy_gradient_loss", "value_loss", "approx_kl", "clip_fraction", "loss",
             "explained_variance", "std")


def _random_streams() -> dict:
    np_state = np.random.get_state()
    return {"torch": torch.get_rng_state(), "python": list(random.getstate()[1]),
            "numpy": {"key": np_state[1], "pos": int(np_state[2]), "has_gauss": int(np_state[3]),
                      "cached": float(np_state[4])}}


def _restore_streams(s: dict) -> None:
    torch.set_rng_state(s["torch"])
    random.setstate((3, tuple(int(v) for v in s["python"]), None))
    n = s["numpy"]
    np.random.set_state(("MT19937", np.asarray(n["key"], dtype=np.uint32), n["pos"], n["has_gauss"], n["cached"]))


class _Run:
    """What a PS-PPO run's recorder and its session share: identity, budget, curve, sessions."""

    def __init__(self, env_cfg: EnvConfig, cfg: PPOConfig, seed: int, checkpoint_path: Path):
        self.env_cfg, self.cfg, self.seed, self.checkpoint_path = env_cfg, cfg, seed, checkpoint_path
        self.n_agents, self.steps = env_cfg.n_agents, env_cfg.max_cycles
        # how often it checkpoints is no part of what a run computes
        ppo = {k: v for k, v in fieldspec.to_dict(cfg).items() if k != "checkpoint_every"}
        self.identity = {"method": METHOD, "seed": seed, "env": fieldspec.to_dict(env_cfg), "ppo": ppo}
        self.curve: list[dict] = []
        self.pending: list[int] = []  # episodes due for a periodic evaluation whose rollout's update has not run
        self.state = None
        if checkpoint_path.exists():
            self.state = load_checkpoint(checkpoint_path)
            if self.state.get("identity") != self.identity:
                raise ValueError(f"checkpoint {checkpoint_path} belongs to a different run; remove it to start "
                                 "afresh, or use --checkpoint-dir")
        self.start = self.state["episodes"] if self.state else 0
        # each session's CPU kind, this one last (runner.train: a run resumed on another kind says so)
        self.machines = [*(self.state or {}).get("machines", []), numerics()]
        self.commits = [*(self.state or {}).get("commits", ["unrecorded"] * (len(self.machines) - 1)), git_commit()]

    def restore(self, model) -> None:
        """The checkpoint's policy, optimiser, counters, curve and random streams into ``model``."""
        state = self.state
        model.policy.load_state_dict(state["policy"])
        model.policy.optimizer.load_state_dict(state["optimizer"])
        model.num_timesteps, model._n_updates = state["num_timesteps"], state["n_updates"]
        self.curve = state["curve"]
        _restore_streams(state["random"])  # last: building the model drew from them
        print(resumed_line(f"{METHOD} seed {self.seed}", self.start, self.machines, self.commits,
                           of=self.cfg.episodes), flush=True)

    def checkpoint(self, model, done: int) -> None:
        save_checkpoint(self.checkpoint_path, {
            "identity": self.identity, "episodes": done, "curve": self.curve,
            "policy": model.policy.state_dict(), "optimizer": model.policy.optimizer.state_dict(),
            "num_timesteps": int(model.num_timesteps), "n_updates": int(model._n_updates),
            "random": _random_streams(), "machines": self.machines, "commits": self.commits,
        })
        interrupt.note_kept(self.checkpoint_path, done)

    def add_update_statistics(self, stats: dict, tb=None) -> None:
        """SB3's last update's statistics onto the episode they followed (once)."""
        if "train/loss" in stats and "entropy_loss" not in self.curve[-1]:
            self.curve[-1].update({k: float(stats[f"train/{k}"]) for k in SB3_STATS if f"train/{k}" in stats})
            if tb is not None:
                for k in SB3_STATS:
                    if f"train/{k}" in stats:
                        tb.add_scalar(f"train/{k}", float(stats[f"train/{k}"]), len(self.curve) * self.steps)

    def evaluate_pending(self, model, tb=None) -> None:
        """The deterministic policy on the validation seeds, as the MADDPG family's periodic evaluation,
        once the update that followed the episode's rollout has run: the policy that rollout made
        (predict draws no random numbers, so training is unchanged); on the episode's row."""
        while self.pending:
            episode = self.pending.pop(0)
            figures = periodic_evaluation(PPOPolicy.from_model(model, self.env_cfg), self.env_cfg,
                                          self.cfg.eval_episodes)
            self.curve[episode].update(figures)
            if tb is not None:  # the suite's dialect (runner.tensorboard), at the episode's environment steps
                for key, value in figures.items():
                    tb.add_scalar("eval/" + key.removeprefix("eval_"), float(value), (episode + 1) * self.steps)

    def write_outputs(self, model, out_dir: Path) -> pd.DataFrame:
        df = pd.DataFrame(self.curve)
        config = {"method": METHOD, "env": fieldspec.to_dict(self.env_cfg), "ppo": fieldspec.to_dict(self.cfg)}
        atomic_write_bytes(out_dir / "policy.zip", policy_zip(model, config))
        write_table(out_dir / "curve.csv", df)
        prov = provenance(config, self.seed, self.cfg.threads)
        mark_sessions(prov, self.machines, self.commits)
        write_json(out_dir / "provenance.json", prov)
        return df


def _recorder(run: _Run, stop_after: int | None, tensorboard: str | Path | None):
    """The SB3 callback of a run (SB3 is imported only when PS-PPO trains)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Recorder(BaseCallback):
        """Per-episode returns into the curve; SB3's update statistics onto the episode they
        followed; checkpoints at rollout starts on episode boundaries."""

        def __init__(self) -> None:
            super().__init__()
            self.returns = np.zeros(run.n_agents)
            # the suite's TensorBoard dialect (runner.tensorboard): environment steps, shared tags
            self.tb = None
            if tensorboard:
                from runner.tensorboard import writer

                self.tb = writer(tensorboard, f"{METHOD}_seed{run.seed}")

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps % (run.steps * run.n_agents) or not run.curve:
                return  # mid-episode, or nothing done yet
            done = len(run.curve)
            run.add_update_statistics(self.model.logger.name_to_value, self.tb)
            run.evaluate_pending(self.model, self.tb)  # after the update that followed the episode
            if done > run.start and done % run.cfg.checkpoint_every == 0:
                run.checkpoint(self.model, done)

        def _on_step(self) -> bool:
            interrupt.check()  # a Ctrl-C that a callback swallowed stops the run here
            self.returns += self.locals["rewards"]
            if self.locals["dones"].any():
                return self._episode_ended()
            return True

        def _episode_ended(self) -> bool:
            cfg, curve = run.cfg, run.curve
            episode = len(curve)
            curve.append({"method": METHOD, "seed": run.seed, "episode": episode,
                          "team_return": float(self.returns.sum()),
                          **{f"return_auv_{i}": float(r) for i, r in enumerate(self.returns)}})
            if due_for_evaluation(episode, cfg.eval_interval, cfg.episodes):
                run.pending.append(episode)  # evaluated once its rollout's update has run (_on_rollout_start)
            if self.tb is not None:
                from runner.tensorboard import log_episode

                infos = self.locals.get("infos") or [{}]
                final = (infos[0] or {}).get("metrics", {})  # the env's metrics after the episode's last step
                log_episode(self.tb, {**curve[-1], **{m: v for m, v in final.items() if v is not None}},
                            (episode + 1) * run.steps, run.n_agents)
            self.returns[:] = 0.0
            if (episode + 1) % 10 == 0 or episode + 1 == cfg.episodes:
                print(f"[{METHOD} seed {run.seed}] episode {episode + 1}/{cfg.episodes}  "
                      f"return {curve[-1]['team_return']:.1f}", flush=True)
            if stop_after and episode + 1 - run.start >= stop_after and episode + 1 < cfg.episodes:
                return False  # as if killed here: the last checkpoint is the one to resume from
            return True

    return Recorder()


def train_ppo(env_cfg: EnvConfig, cfg: PPOConfig, seed: int, out_dir: str | Path,
              checkpoint_path: str | Path | None = None, stop_after: int | None = None,
              tensorboard: str | Path | None = None) -> pd.DataFrame:
    """Train PS-PPO; ``stop_after`` ends early, as a kill would, after that many new
    episodes (for tests of resume); ``tensorboard`` also writes SB3's own log there."""
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.utils import set_random_seed

    torch.set_num_threads(cfg.threads)
    out_dir = Path(out_dir)
    checkpoint_path = Path(checkpoint_path) if checkpoint_path else out_dir / "checkpoint.pt"
    set_random_seed(seed)
    total = cfg.episodes * env_cfg.max_cycles * env_cfg.n_agents  # SB3 counts AUV-steps
    run = _Run(env_cfg, cfg, seed, checkpoint_path)
    vec = make_vec_env(env_cfg, seed, first_episode=run.start)
    model = build_ppo(vec, cfg)
    if run.state:
        run.restore(model)
    # The curve, SB3's statistics in it and the progress lines are the record; SB3's default
    # logger would leave an empty SB3-<date> folder in the temp dir on every call of learn()
    # (TensorBoard: the Recorder writes SB3's statistics in the suite's dialect, at environment steps)
    model.set_logger(Logger(folder=None, output_formats=[]))
    remaining = total - model.num_timesteps
    recorder = _recorder(run, stop_after, tensorboard)
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=recorder, reset_num_timesteps=False)
    vec.close()
    if run.curve and len(run.curve) == cfg.episodes:  # the last update's, which no rollout start followed
        run.add_update_statistics(model.logger.name_to_value)
        run.evaluate_pending(model, recorder.tb)  # the last episode's: its update ran at the end of learn()
    if len(run.curve) < cfg.episodes:
        if stop_after is None:
            raise RuntimeError(f"{METHOD} seed {seed}: SB3 ended after {len(run.curve)} of {cfg.episodes} episodes")
        return pd.DataFrame(run.curve)  # stopped early (a test of resume): no outputs
    return run.write_outputs(model, out_dir)
