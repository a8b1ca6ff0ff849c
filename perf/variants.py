"""One learner update under several learner configurations, interleaved in one process, and
whether each gives the first one's numbers bit for bit.

Separate processes on a shared machine differ by 10% and more from minute to minute, so a
change meant for speed is timed here against its baseline in the same process, blocks of
updates alternating. Every variant's learner starts from the same seed and its replay is
filled from the same env episode, so each draws the same minibatches; after the same
updates every parameter is compared with the first variant's, which says whether a change
that should keep the function also keeps the rounding on this CPU. Usage::

    python -m perf.variants [--agents 3 6 9] [--batch 256] [--rounds 5] [--method per_cmaddpg]
        [--seeds 1] [--variant KEY=VALUE[,KEY=VALUE ...] ...] [--flops]

Each ``--variant`` is one configuration (comma-separated LearnerConfig overrides; ``default``
for none); the default is ``conv_apart=false`` against ``conv_apart=true``. One thread; median
ms per update over ``--rounds`` blocks of 3 updates each. With ``--seeds S`` each learner
trains ``S`` seeds as one grouped computation (``S x N`` groups), every seed's replay filled
with the same transitions.

With ``--flops``, also each variant's arithmetic: the GFLOP of one update
(:func:`algorithms.flops.count_flops`), the milliseconds it would take at 100% of this
machine's measured fp32 ``sgemm`` peak (a floor no kernel tuning goes below), and the share
of that peak its timed update reached. A step target below a configuration's floor can only
be met by fewer FLOPs (studies/speed/log-compact-inputs.md, "The floor of each configuration").
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from algorithms.flops import count_flops, sgemm_peak_gflops
from algorithms.maddpg import MADDPG
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.cli import parse_pairs
from runner.pipeline_config import learner_configs
from runner.train import agent_spec

NETWORKS = ("actor", "critic", "target_actor", "target_critic")


def parse_variant(text: str) -> dict:
    return {} if text == "default" else parse_pairs(text.split(","), "learner")


def same_parameters(a: MADDPG, b: MADDPG) -> bool:
    return all(torch.equal(p, q) for name in NETWORKS
               for p, q in zip(getattr(a, name).parameters(), getattr(b, name).parameters(), strict=True))


def compare(agents: int, batch: int, rounds: int, method: str, variants: list[str],
            seeds: int = 1, flops: bool = False) -> dict[str, dict]:
    """Median ms per update of each variant, whether its parameters equal the first's after
    the same updates, and with ``flops`` the GFLOP of one more update (counted after the
    comparison, so it moves neither)."""
    from perf.learner import _fill  # the benchmark's own replay filler

    learners = {}
    for text in variants:
        env = AUVSearchEnv(EnvConfig.from_mapping({"n_agents": agents, "max_cycles": 10_000}))
        cfg, speed = learner_configs({"buffer_capacity": 5000, "batch_size": batch, "threads": 1,
                                      **parse_variant(text)}, method)
        learner = MADDPG(cfg, agent_spec(env), seed=0 if seeds == 1 else list(range(seeds)), speed=speed)
        _fill(learner, env, 2 * batch)
        for _ in range(3):  # compiled pooling, oneDNN primitive caches, allocations
            learner.update_seeds(0.5)
        learners[text] = learner
    times: dict[str, list[float]] = {text: [] for text in variants}
    for _ in range(rounds):
        for text, learner in learners.items():
            start = time.perf_counter()
            for _ in range(3):
                learner.update_seeds(0.5)
            times[text].append((time.perf_counter() - start) / 3 * 1e3)
    first = learners[variants[0]]
    result = {text: {"ms": float(np.median(times[text])), "bit_identical": same_parameters(first, learner)}
              for text, learner in learners.items()}
    if flops:
        for text, learner in learners.items():
            result[text]["gflop"] = count_flops(lambda: learner.update_seeds(0.5)) / 1e9
    return result | {"updates": 3 * (rounds + 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[3, 6, 9])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--method", default="per_cmaddpg")
    parser.add_argument("--seeds", type=int, default=1, help="seeds trained as one grouped learner")
    parser.add_argument("--variant", action="append", metavar="KEY=VALUE[,...]",
                        help="one learner configuration (repeat; 'default' for none)")
    parser.add_argument("--flops", action="store_true",
                        help="also each variant's GFLOP per update, its floor at the sgemm peak and the share reached")
    args = parser.parse_args()
    variants = args.variant or ["conv_apart=false", "conv_apart=true"]
    if len(variants) < 2:
        parser.error("give at least two --variant configurations")
    for text in variants:
        parse_variant(text)  # a bad key fails before anything runs
    peak = sgemm_peak_gflops(1) if args.flops else None  # sets the thread count too
    torch.set_num_threads(1)
    print(f"{args.method}, batch {args.batch}, {args.seeds} seed(s) a learner, 1 thread, torch {torch.__version__}, CPU capability "
          f"{torch.backends.cpu.get_cpu_capability()}; median of {args.rounds} interleaved blocks of 3 updates")
    print(f"| AUVs | {' | '.join(variants)} | speed-up, last against first | parameters as the first's after |")
    print(f"|---|{'---|' * len(variants)}---|---|")
    floors = []
    for n in args.agents:
        r = compare(n, args.batch, args.rounds, args.method, variants, args.seeds, flops=args.flops)
        floors += [(n, v, r[v]) for v in variants] if args.flops else []
        cells = [f"{r[v]['ms']:.1f} ms" for v in variants]
        same = ", ".join(f"{v}: {'bit-identical' if r[v]['bit_identical'] else 'not bit-identical'}"
                         for v in variants[1:])
        print(f"| {n} | {' | '.join(cells)} | {r[variants[0]]['ms'] / r[variants[-1]]['ms']:.2f}x | "
              f"{same} ({r['updates']} updates) |", flush=True)
    if floors:
        print(f"\nfp32 sgemm peak at 1 thread: {peak:.1f} GFLOP/s (2048 x 2048)\n")
        print("| AUVs | variant | GFLOP per update | ms at 100% of the peak | timed ms | share of the peak reached |")
        print("|---|---|---|---|---|---|")
        for n, v, e in floors:
            print(f"| {n} | {v} | {e['gflop']:.2f} | {e['gflop'] / peak * 1e3:.1f} | {e['ms']:.1f} | "
                  f"{e['gflop'] / e['ms'] * 1e3 / peak:.0%} |")


if __name__ == "__main__":
    main()
