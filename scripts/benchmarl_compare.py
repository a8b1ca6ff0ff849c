"""BenchMARL's MADDPG on the default scenario at our budget, evaluated as ours is.

Usage::

    python scripts/benchmarl_compare.py [--seeds 0] [--episodes 40] [--eval-episodes 10]

An independent MADDPG (BenchMARL 1.5 on TorchRL: its own networks, replay, exploration and
update loop) trained at the default config's budget for our MADDPG: ``--episodes`` episodes
of 500 steps, the first 5 with random actions, 100 optimiser steps of batch 128 after each
episode (our update every 5 steps), then evaluated deterministically on our fixed
evaluation seeds with our evaluator (the same rows ``auv-evaluate`` writes). Prints f1, f2,
targets found and team return per seed, beside the same figures of the lawnmower and the
random policy. Its observations and state are ours, flattened (runner.benchmarl_task).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
import torch

FIGURES = ["exploration_rate", "uncertainty", "targets_detected", "team_return", "auv_coverage_min"]


class BenchMARLPolicy:
    """A trained BenchMARL policy as an evaluation policy of ours (deterministic)."""

    def __init__(self, experiment):
        self.policy, self.group = experiment.policy, "auv"

    def reset(self, env, seed=None) -> None:
        self.env = env

    @torch.no_grad()
    def act(self, obs: dict) -> dict:
        from tensordict import TensorDict
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        names = self.env.possible_agents
        x = torch.as_tensor(np.stack([obs[a].reshape(-1) for a in names]), dtype=torch.float32)
        td = TensorDict({self.group: TensorDict({"observation": x}, batch_size=[len(names)])}, batch_size=[])
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            out = self.policy(td)
        a = out[self.group, "action"].numpy().astype(np.float64)
        return {n: a[i] for i, n in enumerate(names)}


def train(seed: int, episodes: int, warmup: int, steps: int, folder: str):
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from runner.benchmarl_task import AUVSearchTask

    exp = ExperimentConfig.get_from_yaml()
    exp.sampling_device = exp.train_device = exp.buffer_device = "cpu"
    exp.off_policy_collected_frames_per_batch = steps  # one episode per iteration
    exp.off_policy_n_envs_per_worker = 1
    exp.off_policy_n_optimizer_steps = steps // 5  # our update every 5 steps
    exp.off_policy_train_batch_size = 128
    exp.off_policy_memory_size = 100_000
    exp.off_policy_init_random_frames = warmup * steps
    exp.max_n_frames = episodes * steps
    exp.max_n_iters = None
    exp.evaluation = False
    exp.loggers = []
    exp.create_json = False
    exp.checkpoint_interval = 0
    exp.render = False
    exp.save_folder = folder
    experiment = Experiment(task=AUVSearchTask.AUV_SEARCH.get_task({}), algorithm_config=MaddpgConfig.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                            seed=seed, config=exp)
    experiment.run()
    return experiment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    import pandas as pd

    from baselines.heuristics import LawnmowerPolicy, RandomPolicy
    from benchmark.config import EnvConfig
    from runner.benchmarl_task import FlatObservations  # noqa: F401 - the task's import check
    from runner.evaluate import evaluate_policy, evaluation_seeds

    cfg, seeds = EnvConfig(), evaluation_seeds(args.eval_episodes)
    rows = []
    for seed in args.seeds:
        started = time.perf_counter()
        experiment = train(seed, args.episodes, args.warmup, cfg.max_cycles, tempfile.mkdtemp())
        minutes = (time.perf_counter() - started) / 60
        ep, _ = evaluate_policy(BenchMARLPolicy(experiment), cfg, seeds, {})
        rows.append({"method": f"benchmarl maddpg seed {seed}", "train_min": round(minutes, 1),
                     **ep[FIGURES].mean().to_dict()})
        print(rows[-1], flush=True)
    for name, policy in (("lawnmower", LawnmowerPolicy()), ("random", RandomPolicy())):
        ep, _ = evaluate_policy(policy, cfg, seeds, {})
        rows.append({"method": name, **ep[FIGURES].mean().to_dict()})
    print(pd.DataFrame(rows).set_index("method").round(3).to_markdown())


if __name__ == "__main__":
    main()
