"""Where one update of the batched learner spends its time, by phase.

The learner marks its phases with ``torch.profiler.record_function`` (replay gather,
target actors, target critic, critic forward, critic backward, critic optimiser, actor
forward, the actor loss's critic pass, actor backward, actor optimiser, soft update,
priorities); this script fills a replay, profiles ``--updates`` updates and prints each
phase's milliseconds per update and share. Usage::

    python scripts/profile_update.py [--agents 6] [--batch 256] [--updates 20] [--threads 1]
                                     [--method per_cmaddpg] [--learner KEY=VALUE ...] [--env KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.profiler import ProfilerActivity, profile

from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.cli import parse_pairs
from runner.train import agent_spec

PHASES = ("replay_gather", "target_actors", "target_critic", "critic_forward", "critic_backward",
          "critic_optimiser", "actor_forward", "actor_loss_critic", "actor_backward", "actor_optimiser",
          "soft_update", "priorities")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=6)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--updates", type=int, default=20)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--method", default="per_cmaddpg")
    parser.add_argument("--learner", nargs="*", metavar="KEY=VALUE", default=[])
    parser.add_argument("--env", nargs="*", metavar="KEY=VALUE", default=[])
    args = parser.parse_args()
    from scripts.bench_learner import _fill  # the benchmark's own replay filler

    torch.set_num_threads(args.threads)
    env = AUVSearchEnv(EnvConfig.from_mapping({"n_agents": args.agents, "max_cycles": 10_000,
                                               **parse_pairs(args.env, "env")}))
    cfg = LearnerConfig.for_method(args.method, **{"buffer_capacity": 5000, "batch_size": args.batch,
                                                  "threads": args.threads, **parse_pairs(args.learner, "learner")})
    learner = MADDPG(cfg, agent_spec(env), seed=0)
    _fill(learner, env, 2 * args.batch)
    for _ in range(5):  # compiled kernels, oneDNN primitive caches, allocations
        learner.update(progress=0.5)
    start = time.perf_counter()
    for _ in range(args.updates):
        learner.update(progress=0.5)
    plain = (time.perf_counter() - start) / args.updates * 1e3
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(args.updates):
            learner.update(progress=0.5)
    totals = {e.key: e.cpu_time_total / 1e3 / args.updates for e in prof.key_averages() if e.key in PHASES}
    print(f"{args.method}, {args.agents} AUVs, batch {args.batch}, {args.threads} thread(s), torch {torch.__version__}; "
          f"one update {plain:.1f} ms unprofiled")
    print("| phase | ms per update | share |")
    print("|---|---|---|")
    for phase in PHASES:
        ms = totals.get(phase, 0.0)
        print(f"| {phase} | {ms:.1f} | {ms / plain:.0%} |")
    rest = plain - sum(totals.values())
    print(f"| rest (diagnostics, glue) | {rest:.1f} | {rest / plain:.0%} |")


if __name__ == "__main__":
    main()
