"""Milliseconds per training step of a learner of ``S`` batched seeds on a device (CPU or CUDA).

Usage::

    python -m perf.device --device cuda [--seeds 1 5 10] [--agents 6] [--method per_cmaddpg]
                                   [--updates 20] [--threads 1] [--learner KEY=VALUE ...] [--record JSON]

For each ``S``: one learner of seeds ``0 .. S-1`` (:class:`algorithms.maddpg.MADDPG`, batch 256
unless overridden), each seed's replay filled with random-action transitions of the env, then
timed over ``--updates`` steps after a warm-up: the update alone (every agent of every seed on
its own minibatch) and the full training step (every seed's env step, acting, storing, the
update). On CUDA the clock waits for the device (``torch.cuda.synchronize``) before it starts
and stops, so queued kernels are counted. Prints ms per step, ms per seed-step, the
megabytes of minibatches an update copies to the device, and the projected hours of ``S``
paper-scale runs (1000 x 500 steps each) done together; with ``--record``, also writes them
with the device's name. The update reads nothing back from the device but prioritized
replay's TD errors (``tests/test_learner.py`` checks it), so ``per_maddpg`` and ``per_cmaddpg``
wait for the device once per update and the uniform methods never do.
"""

from __future__ import annotations

import argparse
import time
from typing import Callable

import numpy as np
import torch

from algorithms.config import LearnerConfig
from algorithms.speed import SpeedConfig
from algorithms.maddpg import MADDPG
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.cli import parse_pairs
from runner.pipeline_config import learner_configs
from runner.loop import stack_obs
from runner.train import agent_spec


def device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    from runner.provenance import numerics

    cpu = numerics()
    return f"{cpu.get('cpu_model', 'cpu')} ({cpu.get('torch_cpu_capability', '?')})"


def _synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def timed_ms(step: Callable[[], None], device: torch.device, steps: int, warmup: int = 5) -> float:
    """Milliseconds per call of ``step``, the device's queue drained at both ends."""
    for _ in range(warmup):  # compiled kernels, allocator caches, cuDNN's algorithm choice
        step()
    _synchronize(device)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    _synchronize(device)
    return (time.perf_counter() - start) / steps * 1e3


def filled_learner(cfg: LearnerConfig, n_agents: int, n_seeds: int,
                   speed: SpeedConfig | None = None) -> tuple[MADDPG, list[AUVSearchEnv], np.ndarray]:
    """A learner of ``n_seeds`` seeds whose replays each hold ``2 x batch`` transitions, and
    the seeds' envs with their current joint observations ``(S, A, *obs)``."""
    envs = [AUVSearchEnv(EnvConfig(n_agents=n_agents, max_cycles=10_000)) for _ in range(n_seeds)]
    learner = MADDPG(cfg, agent_spec(envs[0]), list(range(n_seeds)), speed)
    obs = []
    for k, (env, buf) in enumerate(zip(envs, learner.buffers)):
        o, _ = env.reset(seed=k)
        o = stack_obs(env, o)
        buf.start_episode(o, env.state())
        for _ in range(2 * cfg.batch_size):
            a = learner.rngs[k].uniform(-1, 1, (n_agents, 1)) * learner.spec.act_high
            o, r, *_ = env.step({n: a[i] for i, n in enumerate(env.possible_agents)})
            o = stack_obs(env, o)
            buf.add(a, np.array([r[n] for n in env.possible_agents]), False, o, env.state())
        obs.append(o)
    return learner, envs, np.stack(obs)


def full_stepper(learner: MADDPG, envs: list[AUVSearchEnv], obs: np.ndarray) -> Callable[[], None]:
    """One training step of every seed: act (with noise), step its env, store, update."""
    names = envs[0].possible_agents

    def step() -> None:
        a = learner.act(obs, explore=True)
        for k, (env, buf) in enumerate(zip(envs, learner.buffers)):
            o, r, *_ = env.step({n: a[k, i] for i, n in enumerate(names)})
            obs[k] = stack_obs(env, o)
            buf.add(a[k], np.array([r[n] for n in names]), False, obs[k], env.state())
        learner.update_seeds(0.5)

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 5, 10])
    parser.add_argument("--agents", type=int, default=6)
    parser.add_argument("--method", default="per_cmaddpg")
    parser.add_argument("--updates", type=int, default=20, help="timed steps per measurement, after 5 untimed")
    parser.add_argument("--threads", type=int, default=1, help="torch's CPU threads")
    parser.add_argument("--learner", nargs="*", metavar="KEY=VALUE", help="LearnerConfig overrides")
    parser.add_argument("--record", metavar="JSON", help="also write the figures, with the device, to this file")
    args = parser.parse_args()
    if any(s < 1 for s in args.seeds) or args.updates < 1:
        parser.error("--seeds and --updates must be positive")
    overrides = parse_pairs(args.learner, "learner")
    cfg, speed = learner_configs({"batch_size": 256, "buffer_capacity": 5000, "threads": args.threads, **overrides,
                                  "device": args.device}, args.method)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda: this torch sees no CUDA device (a CPU build, or no GPU)")
    name = device_name(device)
    print(f"{args.method}, {args.agents} AUVs, batch {cfg.batch_size}, {name}, {args.threads} CPU thread(s), "
          f"torch {torch.__version__}, {args.updates} timed steps after 5" + (f", overrides {overrides}" if overrides else ""))
    rows = []
    for s in args.seeds:
        learner, envs, obs = filled_learner(cfg, args.agents, s, speed)
        batch = learner.buffer.sample(learner.rng, cfg.batch_size, beta=0.5)
        moved = s * sum(a.nbytes for f, a in batch._asdict().items() if f != "slots" and a is not None) / 1e6
        update = timed_ms(lambda: learner.update_seeds(0.5), device, args.updates)
        full = timed_ms(full_stepper(learner, envs, obs), device, args.updates)
        hours = full * 1000 * 500 / 3.6e6
        rows.append({"seeds": s, "update_ms": update, "full_step_ms": full, "full_step_ms_per_seed": full / s,
                     "paper_scale_hours_for_all_seeds": hours, "minibatch_mb_to_device": moved})
        print(f"S={s:3d}: update {update:8.1f} ms | full step {full:8.1f} ms ({full / s:7.1f} ms per seed) | "
              f"{s} paper-scale runs together {hours:6.1f} h | minibatches {moved:.1f} MB per update", flush=True)
        del learner, envs
        if device.type == "cuda":
            torch.cuda.empty_cache()
    if args.record:
        from datetime import datetime, timezone

        from runner.files import write_json
        from runner.provenance import git_commit, numerics

        write_json(args.record, {"script": "perf/device.py", "method": args.method, "agents": args.agents,
                                 "device": args.device, "device_name": name, "threads": args.threads,
                                 "batch_size": cfg.batch_size, "overrides": overrides, "rows": rows,
                                 "machine": numerics(), "git_commit": git_commit(),
                                 "date": datetime.now(timezone.utc).isoformat(timespec="seconds")})
        print(f"wrote {args.record}")


if __name__ == "__main__":
    main()
