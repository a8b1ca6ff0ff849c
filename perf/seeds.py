"""What batching seeds in one learner buys: trained seed-episodes per minute of this machine.

Usage::

    python -m perf.seeds [--method per_cmaddpg] [--seeds 1 3 5] [--threads 1 2]
                                  [--episodes 1] [--config config/config.yaml]

Runs, side by side on the same machine, (a) one process training ``S`` seeds in one
learner (:func:`runner.train.train_learners`) at 1 and 2 torch threads, and (b) ``S``
separate single-seed processes at one thread each, started together, as the pipeline
runs them; each trains ``--episodes`` learning episodes after one warm-up episode, at the
learner settings of ``--config`` (``learner:``). Prints seed-episodes per wall-minute of
the whole machine and per core-minute (cores = the threads each process may use, at most
the machine's), the speed-up over separate processes, and the update's achieved GFLOP/s
(flops counted by ``torch.utils.flop_counter``) against this machine's measured fp32 peak
(a large ``sgemm``). Timings exclude interpreter start and imports (each worker reports
its own training wall time) and include them in the separate processes' wall column.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _learner_cfg(method: str, config: Path, threads: int, episodes: int):
    import yaml

    from runner.pipeline_config import learner_configs

    learner = dict(yaml.safe_load(config.read_text()).get("learner", {}))
    learner.update(episodes=episodes + 1, warmup_episodes=1, threads=threads, eval_interval=0)
    return learner_configs(learner, method)


def worker(method: str, seeds: list[int], threads: int, episodes: int, config: Path, out: Path) -> dict:
    """Train ``seeds`` in one learner; the wall time of the learning episodes alone."""
    from benchmark.config import EnvConfig
    from runner.train import train_learners

    cfg, speed = _learner_cfg(method, config, threads, episodes)
    started = time.perf_counter()
    frames = train_learners(method, EnvConfig(), cfg, seeds, [out / f"s{s}" for s in seeds],
                            checkpoint_path=out / "ckpt.pt", checkpoint_every=10**9, speed=speed)
    total = time.perf_counter() - started
    learn = float(sum(frames[0].wall_s[~frames[0].warmup])) * len(seeds)  # rows hold each seed's share
    return {"total_s": total, "learn_s": learn}


def update_gflops(method: str, config: Path, n_seeds: int, threads: int) -> tuple[float, float]:
    """GFLOP per update of a learner of ``n_seeds`` seeds, and its achieved GFLOP/s."""
    import numpy as np

    from algorithms.flops import count_flops
    from algorithms.maddpg import MADDPG
    from benchmark.env import AUVSearchEnv
    from runner.loop import stack_obs
    from runner.train import agent_spec

    cfg, speed = _learner_cfg(method, config, threads, 1)
    env = AUVSearchEnv()
    learner = MADDPG(cfg, agent_spec(env), list(range(n_seeds)), speed)
    for buf in learner.buffers:
        obs, _ = env.reset(seed=0)
        buf.start_episode(stack_obs(env, obs), env.state())
        for _ in range(max(cfg.batch_size, 200)):
            a = learner.rng.uniform(-0.5, 0.5, (env.cfg.n_agents, 1))
            obs, r, *_ = env.step({n: a[i] for i, n in enumerate(env.possible_agents)})
            buf.add(a, np.array(list(r.values())), False, stack_obs(env, obs), env.state())
    for _ in range(3):
        learner.update_seeds(0.5)
    flops = count_flops(lambda: learner.update_seeds(0.5))
    started = time.perf_counter()
    for _ in range(10):
        learner.update_seeds(0.5)
    per_update = (time.perf_counter() - started) / 10
    return flops / 1e9, flops / per_update / 1e9


def _spawn(args, seeds: list[int], threads: int, out: Path) -> subprocess.Popen:
    cmd = [sys.executable, __file__, "--worker", "--method", args.method, "--episodes", str(args.episodes),
           "--config", str(args.config), "--threads", str(threads), "--seeds", *map(str, seeds), "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True, env=env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="per_cmaddpg")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 3, 5])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--episodes", type=int, default=1, help="learning episodes timed, after one warm-up")
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "config.yaml")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_seeds"))
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.method, args.seeds, args.threads[0], args.episodes, args.config, args.out)))
        return

    import shutil

    cores = os.cpu_count() or 1
    rows = []
    for s in args.seeds:
        seeds = list(range(s))
        # (b) S separate single-seed processes at one thread each, started together
        shutil.rmtree(args.out, ignore_errors=True)
        started = time.perf_counter()
        procs = [_spawn(args, [k], 1, args.out / f"sep{k}") for k in seeds]
        results = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
        wall = time.perf_counter() - started
        learn = max(r["learn_s"] for r in results)
        sep = s * args.episodes / (learn / 60)
        rows.append({"S": s, "how": f"{s} separate processes x 1 thread", "cores": min(s, cores),
                     "learn_s": learn, "wall_s": wall, "per_min": sep, "per_core_min": sep / min(s, cores)})
        for t in args.threads:
            shutil.rmtree(args.out, ignore_errors=True)
            started = time.perf_counter()
            r = json.loads(_spawn(args, seeds, t, args.out / "batched").communicate()[0].strip().splitlines()[-1])
            wall = time.perf_counter() - started
            rate = s * args.episodes / (r["learn_s"] / 60)
            rows.append({"S": s, "how": f"one learner of {s} seeds x {t} thread(s)", "cores": min(t, cores),
                         "learn_s": r["learn_s"], "wall_s": wall, "per_min": rate,
                         "per_core_min": rate / min(t, cores), "vs_separate": rate / sep})
        print(json.dumps(rows[-1 - len(args.threads):]), flush=True)

    import pandas as pd

    from algorithms.flops import sgemm_peak_gflops

    print(f"\n{args.method}, learner settings of {args.config.name}, {args.episodes} learning episode(s) of "
          f"500 steps after one warm-up; {cores} cores\n")
    print(pd.DataFrame(rows).round(2).to_markdown(index=False))
    print()
    for t in args.threads:
        peak = sgemm_peak_gflops(t)
        for s in args.seeds:
            gflop, rate = update_gflops(args.method, args.config, s, t)
            print(f"update of {s} seed(s) at {t} thread(s): {gflop:.2f} GFLOP, {rate:.1f} GFLOP/s "
                  f"= {rate / peak:.0%} of the measured fp32 sgemm peak {peak:.0f} GFLOP/s")


if __name__ == "__main__":
    main()
