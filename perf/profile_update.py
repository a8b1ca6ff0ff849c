"""Where one update of the batched learner spends its time, by phase.

The learner marks its phases with ``torch.profiler.record_function`` (replay gather,
target actors, target critic, critic forward, critic backward, critic optimiser, actor
forward, the actor loss's critic pass, actor backward, actor optimiser, soft update,
priorities); this script fills a replay, profiles ``--updates`` updates and prints each
phase's milliseconds per update and share. Usage::

    python -m perf.profile_update [--agents 6] [--batch 256] [--updates 20] [--threads 1]
                                     [--method per_cmaddpg] [--learner KEY=VALUE ...] [--env KEY=VALUE ...]
                                     [--bf16-rounds 3] [--ops 15]

With ``--bf16-rounds R`` it also times the update under ``torch.autocast`` to bfloat16
(which uses AMX or AVX512-BF16 where the CPU has them) against float32, in ``R`` interleaved
blocks of ``--updates`` updates on the same learner: what lower-precision arithmetic would
buy. It changes the numbers the learner computes, so it is a measurement, not an option.
With ``--ops N`` it also prints torch's ``N`` operators of most self time over the profiled
updates (which kernels, across phases, the time is spent in).
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.profiler import ProfilerActivity, profile

from algorithms.maddpg import MADDPG
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.cli import parse_pairs
from runner.pipeline_config import learner_configs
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
    parser.add_argument("--bf16-rounds", type=int, default=0, help="also time bf16 autocast against float32")
    parser.add_argument("--ops", type=int, default=0, help="also print the N operators of most self CPU time")
    args = parser.parse_args()
    from perf.learner import _fill  # the benchmark's own replay filler

    torch.set_num_threads(args.threads)
    env = AUVSearchEnv(EnvConfig.from_mapping({"n_agents": args.agents, "max_cycles": 10_000,
                                               **parse_pairs(args.env, "env")}))
    cfg, speed = learner_configs({"buffer_capacity": 5000, "batch_size": args.batch, "threads": args.threads,
                                  **parse_pairs(args.learner, "learner")}, args.method)
    learner = MADDPG(cfg, agent_spec(env), seed=0, speed=speed)
    _fill(learner, env, 2 * args.batch)
    for _ in range(5):  # compiled kernels, oneDNN primitive caches, allocations
        learner.update(progress=0.5)
    plain = ms_per_update(learner, args.updates)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        profiled = ms_per_update(learner, args.updates)
    totals = {e.key: e.cpu_time_total / 1e3 / args.updates for e in prof.key_averages() if e.key in PHASES}
    # shares are of the profiled update (the profiler's own cost falls on every phase), so
    # that the phases and the rest add up to it; the unprofiled time is the one to quote
    print(f"{args.method}, {args.agents} AUVs, batch {args.batch}, {args.threads} thread(s), torch {torch.__version__}; "
          f"one update {plain:.1f} ms unprofiled, {profiled:.1f} ms profiled")
    print("| phase | ms per update, profiled | share |")
    print("|---|---|---|")
    for phase in PHASES:
        ms = totals.get(phase, 0.0)
        print(f"| {phase} | {ms:.1f} | {ms / profiled:.0%} |")
    rest = profiled - sum(totals.values())
    print(f"| rest (diagnostics, glue) | {rest:.1f} | {rest / profiled:.0%} |")
    if args.ops:
        print(top_operators(prof, args.updates, args.ops))
    if args.bf16_rounds:
        print(bf16_against_fp32(learner, args.updates, args.bf16_rounds))


def top_operators(prof, updates: int, n: int) -> str:
    """The ``n`` torch operators of most self CPU time, in ms per update and share of the
    profiled total (a phase's own self time is the Python between its operators)."""
    ops = list(prof.key_averages())
    total = sum(e.self_cpu_time_total for e in ops)
    ops.sort(key=lambda e: e.self_cpu_time_total, reverse=True)
    lines = ["| operator | calls per update | self ms per update | share of the profiled update |", "|---|---|---|---|"]
    for e in ops[:n]:
        name = e.key if len(e.key) <= 40 else e.key[:37] + "..."  # compiled graphs' names are hashes
        lines.append(f"| `{name}` | {e.count / updates:g} | {e.self_cpu_time_total / 1e3 / updates:.1f} | "
                     f"{e.self_cpu_time_total / total:.0%} |")
    return "\n".join(lines)


def ms_per_update(learner: MADDPG, updates: int, bf16: bool = False) -> float:
    """Milliseconds per update over a block of ``updates``, optionally under bf16 autocast."""
    start = time.perf_counter()
    for _ in range(updates):
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            learner.update(progress=0.5)
    return (time.perf_counter() - start) / updates * 1e3


def bf16_against_fp32(learner: MADDPG, updates: int, rounds: int) -> str:
    """Milliseconds per update in float32 and under bf16 autocast, interleaved blocks."""
    ms_per_update(learner, updates, bf16=True)  # bf16 kernels' primitive caches
    pairs = [(ms_per_update(learner, updates), ms_per_update(learner, updates, bf16=True)) for _ in range(rounds)]
    fp32, bf16 = (sorted(p[i] for p in pairs)[len(pairs) // 2] for i in (0, 1))
    return (f"float32 {fp32:.1f} ms, bf16 autocast {bf16:.1f} ms per update (median of {rounds} interleaved "
            f"blocks of {updates}): {fp32 / bf16:.2f}x; per block: "
            + ", ".join(f"{a:.1f} / {b:.1f}" for a, b in pairs))


if __name__ == "__main__":
    main()
