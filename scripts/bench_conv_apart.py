"""One learner update with each agent's convolutions apart (``conv_apart``) against one
grouped convolution over the agents, interleaved in one process, and whether the two give
the same numbers.

Both compute the same function from the same parameters; whether they round alike is up to
oneDNN's kernels on this CPU, so the script says so: two copies of one learner, one per
mode, make the same updates on the same minibatches, and every parameter of theirs is
compared bit for bit at the end. Usage::

    python -m scripts.bench_conv_apart [--agents 3 6 9] [--batch 256] [--rounds 5] [--method per_cmaddpg]

(one thread; median ms per update over rounds of 3 updates each, the modes alternating).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
import torch

from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.train import agent_spec

MODES = {"grouped": False, "apart": True}


def set_apart(learner: MADDPG, apart: bool) -> None:
    """Every CNN of the learner (actor, critic, their targets, the deployed policy) in one mode."""
    for net in (learner.actor, learner.critic, learner.target_actor, learner.target_critic, learner.policy_actor):
        if net.cnn is not None:
            net.cnn.apart = apart


def same_parameters(a: MADDPG, b: MADDPG) -> bool:
    nets = ("actor", "critic", "target_actor", "target_critic")
    return all(torch.equal(p, q) for name in nets
               for p, q in zip(getattr(a, name).parameters(), getattr(b, name).parameters()))


def compare(agents: int, batch: int, rounds: int, method: str) -> dict[str, float | bool]:
    from scripts.bench_learner import _fill  # the benchmark's own replay filler

    env = AUVSearchEnv(EnvConfig.from_mapping({"n_agents": agents, "max_cycles": 10_000}))
    cfg = LearnerConfig.for_method(method, buffer_capacity=5000, batch_size=batch, threads=1)
    base = MADDPG(cfg, agent_spec(env), seed=0)
    _fill(base, env, 2 * batch)
    learners = {name: copy.deepcopy(base) for name in MODES}
    for name, learner in learners.items():
        set_apart(learner, MODES[name])
        for _ in range(3):  # compiled pooling, oneDNN primitive caches, allocations
            learner.update(0.5)
    times: dict[str, list[float]] = {name: [] for name in MODES}
    for _ in range(rounds):
        for name, learner in learners.items():
            start = time.perf_counter()
            for _ in range(3):
                learner.update(0.5)
            times[name].append((time.perf_counter() - start) / 3 * 1e3)
    grouped, apart = (float(np.median(times[name])) for name in MODES)
    return {"grouped_ms": grouped, "apart_ms": apart, "bit_identical": same_parameters(*learners.values()),
            "updates": 3 * (rounds + 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[3, 6, 9])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--method", default="per_cmaddpg")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"{args.method}, batch {args.batch}, 1 thread, torch {torch.__version__}, "
          f"CPU capability {torch.backends.cpu.get_cpu_capability()}")
    print("| AUVs | grouped, ms per update | apart, ms per update | speed-up | parameters bit-identical after |")
    print("|---|---|---|---|---|")
    for n in args.agents:
        r = compare(n, args.batch, args.rounds, args.method)
        same = f"yes, {r['updates']} updates" if r["bit_identical"] else f"no ({r['updates']} updates)"
        print(f"| {n} | {r['grouped_ms']:.1f} | {r['apart_ms']:.1f} | {r['grouped_ms'] / r['apart_ms']:.2f}x | {same} |",
              flush=True)


if __name__ == "__main__":
    main()
