"""BenchMARL's MADDPG on the default scenario at our budget, evaluated as ours is.

Usage::

    python studies/benchmarl/compare.py --preset benchmarl --seeds 0 1 2   # or any other --preset
    python studies/benchmarl/compare.py --summarise                        # studies/benchmarl/historical_v1/summary.md

An independent MADDPG (BenchMARL 1.5 on TorchRL: its own networks, replay, exploration and
update loop) trained at the default config's budget for our MADDPG: ``--episodes`` episodes
of 500 steps, the first 5 with random actions, 100 optimiser steps of batch 128 after each
episode (our update every 5 steps), then evaluated deterministically on our fixed
evaluation seeds with our evaluator (the same rows ``auv-evaluate`` writes). The presets
(``--help``) walk from BenchMARL's defaults to our design choices one group at a time, so
the comparison says which of them makes MADDPG learn this task. Each run writes a tidy
per-episode table and its provenance to ``--out``; ``--summarise`` tabulates them per
training seed beside our MADDPG's runs from the committed report (its marl_eval.json).
Observations and state are ours, flattened (runner.benchmarl_task).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # BLAS pools: one thread (torch: --threads)
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # `python studies/benchmarl/compare.py` from the root
import torch  # noqa: E402
from benchmarl.algorithms import MaddpgConfig  # noqa: E402

from studies.benchmarl.regularised_maddpg import RegularisedMaddpgConfig  # noqa: E402
from runner.benchmarl_method import BenchMARLPolicy  # noqa: E402

FIGURES = ["exploration_rate", "uncertainty", "targets_detected", "team_return", "auv_coverage_min",
           "turn_limit_share"]


class Preset(NamedTuple):
    """One step of the walk from BenchMARL's defaults to our design choices."""

    description: str
    level: int  # how many of the groups ours, ours_reg, matched it takes (each adds to the one before)
    obs_critics: bool = False  # critics read every AUV's observation (AUV_SEARCH_NO_STATE), not the state
    every5: bool = False  # one optimiser step after every 5 env steps (ours), not 100 after each episode
    own_q: bool = False  # openai/maddpg's actor objective (ours), not BenchMARL's


PRESETS = {
    "benchmarl": Preset("BenchMARL's defaults (lr 5e-5, tau 0.005, noise 0.8 annealed to 0.01 over a third of "
                        "the frames, shared 256x256 tanh MLPs, one critic on the global state)", 0),
    "ours": Preset("+ our lr 1e-3, tau 0.01, gradient-norm clip 0.5 and constant noise 0.5 x the turn limit", 1),
    "ours_reg": Preset("+ our actor regulariser (policy_reg 1e-2, absent from BenchMARL)", 2),
    "matched": Preset("+ our networks: one 64x64 ReLU actor and one critic per AUV, each critic on all AUVs' "
                      "observations and actions (no global state)", 3, obs_critics=True),
    "matched_state": Preset("matched, but each critic on the global state and all actions (BenchMARL's critic "
                            "input when a task has a state)", 3),
    "benchmarl_no_state": Preset("benchmarl (all BenchMARL's defaults), but its one shared critic on all AUVs' "
                                 "observations and actions (the AUV_SEARCH_NO_STATE task)", 0, obs_critics=True),
    "ours_reg_no_state": Preset("ours_reg (BenchMARL's shared 256x256 tanh networks), its one shared critic on "
                                "all AUVs' observations and actions", 2, obs_critics=True),
    "matched_every5": Preset("matched, on our schedule: one optimiser step after every 5 env steps instead of "
                             "100 after each episode (the same number of updates)", 3, obs_critics=True,
                             every5=True),
    "matched_own_q": Preset("matched, with openai/maddpg's actor objective (ours): each AUV ascends its own "
                            "critic, the others' actions from the replay (BenchMARL: the mean of every critic, "
                            "every action from the current policies)", 3, obs_critics=True, own_q=True),
}


def train(seed: int, episodes: int, warmup: int, steps: int, folder: str, preset: str, high: float):
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from algorithms.config import LearnerConfig
    from runner.benchmarl_task import AUVSearchTask

    setting = PRESETS[preset]
    level = setting.level
    learner = LearnerConfig()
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
    algorithm = MaddpgConfig.get_from_yaml()
    model, critic = MlpConfig.get_from_yaml(), MlpConfig.get_from_yaml()
    task = (AUVSearchTask.AUV_SEARCH_NO_STATE if setting.obs_critics else AUVSearchTask.AUV_SEARCH).get_task({})
    if level >= 1:
        exp.lr = learner.actor_lr  # = critic_lr; BenchMARL has one rate
        exp.polyak_tau = learner.tau
        exp.gamma = learner.gamma
        exp.clip_grad_val = learner.grad_clip
        exp.exploration_eps_init = exp.exploration_eps_end = learner.noise_std * high  # constant, as ours
    if level >= 2:
        algorithm = RegularisedMaddpgConfig(**dataclasses.asdict(algorithm), policy_reg=learner.policy_reg,
                                            own_q=setting.own_q)
    if level >= 3:
        exp.share_policy_params = False
        algorithm.share_param_critic = False
        for m in (model, critic):
            m.num_cells, m.activation_class = [learner.hidden, learner.hidden], torch.nn.ReLU
    if setting.every5:
        exp.off_policy_collected_frames_per_batch, exp.off_policy_n_optimizer_steps = 5, 1
    experiment = Experiment(task=task, algorithm_config=algorithm, model_config=model, critic_model_config=critic,
                            seed=seed, config=exp)
    loss = experiment.losses["auv"]
    sizes = {name: sum(p.numel() for p in params.values(True, True))
             for name, params in (("actor", loss.actor_network_params), ("critic", loss.value_network_params))}
    print(f"{preset} seed {seed}: actor parameters {sizes['actor']}, critic parameters {sizes['critic']}; "
          f"critic reads {'all observations' if task.name == 'AUV_SEARCH_NO_STATE' else 'the global state'}",
          flush=True)
    experiment.run()
    return experiment


OURS_HERE = "ours: maddpg (auv-train, auv-evaluate)"


def summarise(out, ours: str) -> None:
    """One row per method x training seed (its evaluation means), then each method's mean over
    seeds, from every ``episodes_*.csv`` under ``out`` (``auv-evaluate``'s ``episodes.csv`` of
    our own runs too: method ``maddpg``) and our MADDPG's runs in ``ours`` (the report's
    marl_eval.json); written to ``out/summary.md``."""
    import json

    import pandas as pd

    from runner.files import atomic_write_bytes

    out = Path(out)
    rows = pd.concat([pd.read_csv(f) for f in sorted(out.glob("episodes_*.csv"))], ignore_index=True)
    scripted = rows.method.isin(["lawnmower", "random"])  # every run evaluates them again: keep one copy
    learned, heuristics = rows[~scripted], rows[scripted].drop_duplicates(["method", "episode"])
    parts = [learned, heuristics]
    if Path(ours).exists():
        runs = json.loads(Path(ours).read_text())["auv_search"]["default"]["maddpg"]
        for run, data in sorted(runs.items()):
            m = data["absolute_metrics"]
            parts.append(pd.DataFrame({"method": "ours: maddpg (committed report)", "seed": int(run.split("_")[1]),
                                       **{k: m[k] for k in ("exploration_rate", "uncertainty", "targets_detected")},
                                       "team_return": m["return"]}))
    rows = pd.concat(parts, ignore_index=True).replace({"method": {"maddpg": OURS_HERE}})
    order = [f"benchmarl_maddpg_{p}" for p in PRESETS] + ["ours: maddpg (committed report)", OURS_HERE,
                                                           "lawnmower", "random"]
    rows = rows.sort_values("method", key=lambda m: m.map(order.index), kind="stable")
    cols = [c for c in ["exploration_rate", "uncertainty", "targets_detected", "team_return", "turn_limit_share",
                        "train_min"] if c in rows]
    per_seed = rows.groupby(["method", "seed"], sort=False)[cols].mean()
    by_method = per_seed.groupby(level="method", sort=False)
    table = pd.DataFrame({
        "seeds": by_method.size(),
        **by_method.mean().round(3),
        "f1 per seed": per_seed["exploration_rate"].groupby(level="method", sort=False).apply(
            lambda x: ", ".join(f"{v:.3f}" for v in x)),
    })
    text = ("BenchMARL's MADDPG on the default scenario, 40 episodes, evaluated on our 10 fixed seeds "
            "(`python studies/benchmarl/compare.py --summarise`; presets in the script's `--help`). "
            "f1 = exploration_rate, f2 = uncertainty; learners: mean over training seeds of each seed's "
            "evaluation mean; heuristics: over episodes. train_min: wall minutes of training, on a 2-core "
            "machine shared by two such runs.\n\n" + table.to_markdown() + "\n")
    atomic_write_bytes(out / "summary.md", text.encode())
    print(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--preset", choices=list(PRESETS), default="benchmarl",
                        help="; ".join(f"{k}: {v.description}" for k, v in PRESETS.items()))
    parser.add_argument("--out", default="studies/benchmarl/historical_v1",
                        help="folder of the tidy per-episode table and its provenance")
    parser.add_argument("--ours", default="reports/historical_v1/default/summary.csv",
                        help="our report's summary, whose default-scenario rows are printed beside")
    parser.add_argument("--summarise", action="store_true",
                        help="train nothing: write OUT/summary.md from the tables already in OUT")
    args = parser.parse_args()
    if args.summarise:
        return summarise(args.out, str(Path(args.ours).with_name("marl_eval.json")))
    torch.set_num_threads(args.threads)

    import pandas as pd

    from baselines.heuristics import LawnmowerPolicy, RandomPolicy
    from benchmark.config import EnvConfig
    from benchmark.env import AUVSearchEnv
    from runner.evaluate import evaluate_policy, evaluation_seeds
    from runner.files import write_json, write_table
    from runner.provenance import provenance

    cfg, seeds = EnvConfig(), evaluation_seeds(args.eval_episodes)
    env = AUVSearchEnv(cfg)
    high = float(env.action_space(env.possible_agents[0]).high[0])
    method = f"benchmarl_maddpg_{args.preset}"
    episodes, rows = [], []
    for seed in args.seeds:
        started = time.perf_counter()
        experiment = train(seed, args.episodes, args.warmup, cfg.max_cycles, tempfile.mkdtemp(), args.preset, high)
        minutes = (time.perf_counter() - started) / 60
        ep, _ = evaluate_policy(BenchMARLPolicy(module=experiment.policy), cfg, seeds, {"method": method, "seed": seed})
        ep["train_min"] = minutes
        episodes.append(ep)
        rows.append({"method": f"{method} seed {seed}", "train_min": round(minutes, 1),
                     **ep[FIGURES].mean().to_dict()})
        print(rows[-1], flush=True)
    for name, policy in (("lawnmower", LawnmowerPolicy()), ("random", RandomPolicy())):
        ep, _ = evaluate_policy(policy, cfg, seeds, {"method": name, "seed": 0})
        episodes.append(ep)
        rows.append({"method": name, **ep[FIGURES].mean().to_dict()})
    out = Path(args.out)
    tag = f"{args.preset}_seeds{'-'.join(map(str, args.seeds))}"
    write_table(out / f"episodes_{tag}.csv", pd.concat(episodes, ignore_index=True))
    write_json(out / f"provenance_{tag}.json", provenance(
        {"env": dataclasses.asdict(cfg), "preset": args.preset,
         "episodes": args.episodes, "warmup": args.warmup, "eval_seeds": seeds}, None, args.threads))
    print(pd.DataFrame(rows).set_index("method").round(3).to_markdown())
    if Path(args.ours).exists():
        ours = pd.read_csv(args.ours)
        ours = ours[(ours.scenario == "default") & ours.metric.isin(FIGURES)]
        print("\nour report (default scenario; learners: mean over training seeds):")
        print(ours.pivot(index="method", columns="metric", values="mean").round(3).to_markdown())


if __name__ == "__main__":
    main()
