"""Milliseconds per full training step of PER-CMADDPG, batched vs a per-agent loop.

A full step is: env step, action selection, storing the transition, and one update of
every agent (critic, actor, soft targets, priorities). Usage::

    python -m perf.learner [--steps 10] [--rounds 5] [--threads 2] [--agents 3 6 9]
                                    [--learner KEY=VALUE ...]

Prints, per fleet size: the batched learner with per-agent minibatches (the paper's
Algorithm 1, the default),
the reference written like most public MADDPG code (a Python loop over per-agent
modules, :class:`algorithms.per_agent.PerAgentMADDPG`), and that loop given the batched
learner's memory layout and layer order (what batching and the batched learner's other
choices buy: fused Adam, compiled pooling, ...); the speed-up; the projected hours of a
paper-scale run (1000 x 500 steps); and the replay buffer's memory at the paper's
capacity (5e5). With ``--flops``, also the batched update's GFLOP (matrix products and
convolutions, :func:`algorithms.flops.count_flops`) and its achieved GFLOP/s against this
machine's fp32 ``sgemm`` peak at the same thread count, measured beside it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from algorithms.flops import count_flops, sgemm_peak_gflops
from algorithms.maddpg import MADDPG
from algorithms.per_agent import PerAgentMADDPG
from algorithms.replay import ReplayBuffer
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner.cli import parse_pairs
from runner.loop import stack_obs
from runner.pipeline_config import learner_configs
from runner.train import agent_spec


def _fill(learner, env, steps: int) -> np.ndarray:
    """Every seed's replay with the same ``steps`` transitions of one random-action episode
    (the first seed's actions)."""
    obs, _ = env.reset(seed=0)
    o = stack_obs(env, obs)
    for buf in learner.buffers:
        buf.start_episode(o, env.state())
    for _ in range(steps):
        a = learner.random_actions()
        a = a if learner.n_seeds == 1 else a[0]
        obs, r, *_ = env.step({n: a[i] for i, n in enumerate(env.possible_agents)})
        o = stack_obs(env, obs)
        for buf in learner.buffers:
            buf.add(a, np.array(list(r.values())), False, o, env.state())
    return o


def interleaved_ms(steppers: dict, steps: int, rounds: int) -> dict[str, float]:
    """Median ms per step of each stepper, timed in interleaved blocks of ``steps`` steps.

    Interleaving gives every variant the same share of this machine's slow drifts (other
    tenants, clocks), so their ratio is fairer than that of back-to-back timings.
    """
    for one_step in steppers.values():  # allocations, oneDNN primitive caches
        one_step()
    blocks: dict[str, list[float]] = {name: [] for name in steppers}
    for _ in range(rounds):
        for name, one_step in steppers.items():
            start = time.perf_counter()
            for _ in range(steps):
                one_step()
            blocks[name].append((time.perf_counter() - start) / steps * 1e3)
    return {name: float(np.median(b)) for name, b in blocks.items()}


def batched_stepper(env, cfg, speed, whole_frames: bool = False):
    """With ``whole_frames`` the replay stores every observation whole, its constant pose
    planes included, as it did before the pose was stored once per frame (the same
    minibatches, bit for bit: what storing the pose apart costs or saves in time)."""
    learner = MADDPG(cfg, agent_spec(env), seed=0, speed=speed)
    if whole_frames:
        spec, buf = agent_spec(env), learner.buffer
        learner.buffer = learner.buffers[0] = ReplayBuffer(
            cfg.buffer_capacity, spec.n_agents, spec.obs_shape, spec.act_dim,
            spec.state_shape if buf.state is not None else None, groups=spec.n_agents,
            prioritized=buf.trees is not None, alpha=buf.alpha, eps=buf.eps,
            state_binary_channels=spec.state_binary_channels)
    o = _fill(learner, env, 2 * cfg.batch_size)
    names = env.possible_agents

    def one_step():
        nonlocal o
        a = learner.act(o)
        obs, r, *_ = env.step({n: a[i] for i, n in enumerate(names)})
        o = stack_obs(env, obs)
        learner.buffer.add(a, np.array([r[n] for n in names]), False, o, env.state())
        learner.update(progress=0.5)

    return one_step


def update_rate(env, cfg, speed, updates: int = 10) -> dict[str, float]:
    """GFLOP of one batched update, its milliseconds (mean of ``updates`` after a warm-up)
    and the GFLOP/s they make."""
    learner = MADDPG(cfg, agent_spec(env), seed=0, speed=speed)
    _fill(learner, env, 2 * cfg.batch_size)
    for _ in range(5):  # compiled kernels, oneDNN primitive caches, allocations
        learner.update(progress=0.5)
    gflop = count_flops(lambda: learner.update(progress=0.5)) / 1e9
    start = time.perf_counter()
    for _ in range(updates):
        learner.update(progress=0.5)
    ms = (time.perf_counter() - start) / updates * 1e3
    return {"update_gflop": gflop, "update_ms": ms, "update_gflops_per_s": gflop / ms * 1e3}


def reference_stepper(env, cfg, tuned: bool):
    batched = MADDPG(cfg, agent_spec(env), seed=0)  # only for its replay buffer
    ref = PerAgentMADDPG(cfg, agent_spec(env), seed=0, tuned=tuned)
    o = _fill(batched, env, 2 * cfg.batch_size)
    names = env.possible_agents
    rng = np.random.default_rng(0)
    high = agent_spec(env).act_high

    def one_step():
        nonlocal o
        with torch.no_grad():
            a = np.stack([ref.actors[i](torch.as_tensor(o[i : i + 1])).numpy()[0] for i in range(len(names))])
        a = np.clip(a + rng.normal(0, cfg.noise_std * high, a.shape), -high, high)
        obs, r, *_ = env.step({n: a[i] for i, n in enumerate(names)})
        o = stack_obs(env, obs)
        batched.buffer.add(a, np.array([r[n] for n in names]), False, o, env.state())
        batch = batched.buffer.sample(rng, cfg.batch_size, beta=0.7)
        td = ref.update_on_batch(batch)
        batched.buffer.update_priorities(batch.slots, torch.stack(td).numpy())

    return one_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10, help="steps per timed block")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved blocks per variant")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--agents", type=int, nargs="+", default=[3, 6, 9])
    parser.add_argument("--method", default="per_cmaddpg")
    parser.add_argument("--learner", nargs="*", metavar="KEY=VALUE",
                        help="LearnerConfig overrides, e.g. forward_chunk=100000000 or keep_freed_memory=false")
    parser.add_argument("--record", metavar="JSON", help="also write the figures, with the machine and date, to this "
                        "file (the reports project the paper's cost from perf/records/bench_learner*.json, "
                        "the one of their machine's CPU)")
    parser.add_argument("--conditions", default=None, help="what else ran on the machine, kept in the record "
                        "and quoted by the reports (e.g. 'beside one single-thread training job')")
    parser.add_argument("--flops", action="store_true", help="also the update's GFLOP/s against the sgemm peak")
    args = parser.parse_args()
    record = {"script": "perf/learner.py", "method": args.method, "threads": args.threads,
              "steps": args.steps, "rounds": args.rounds, "overrides": None, "agents": {}}
    overrides = parse_pairs(args.learner, "learner")
    peak = sgemm_peak_gflops(args.threads) if args.flops else None  # sets the thread count too
    torch.set_num_threads(args.threads)
    if peak:
        record["sgemm_peak_gflops_per_s"] = peak
    print(f"{args.method}, batch 256, L_o 7, {args.threads} threads, torch {torch.__version__}, "
          f"median of {args.rounds} interleaved blocks of {args.steps} steps"
          + (f", overrides {overrides}" if overrides else ""))
    for n in args.agents:
        env = AUVSearchEnv(EnvConfig(n_agents=n, max_cycles=10_000))
        cfg, speed = learner_configs({"buffer_capacity": 5000, "threads": args.threads, **overrides}, args.method)
        spec = agent_spec(env)
        ms = interleaved_ms({
            "batched": batched_stepper(env, cfg, speed),
            "whole frames": batched_stepper(env, cfg, speed, whole_frames=True),
            "reference": reference_stepper(env, cfg, tuned=False),
            "tuned loop": reference_stepper(env, cfg, tuned=True),
        }, args.steps, args.rounds)
        batched, ref = ms["batched"], ms["reference"]
        hours = batched * 1000 * 500 / 3.6e6
        print(f"N_A={n}: batched {batched:8.1f} ms/step | reference loop {ref:8.1f} ms/step | "
              f"speed-up {ref / batched:4.2f}x | paper-scale run {hours:5.1f} h")
        print(f"N_A={n}: the replay storing whole observations (each pose plane 49 times), otherwise the same: "
              f"{ms['whole frames']:8.1f} ms/step")
        print(f"N_A={n}: per-agent loop with the batched learner's layout and layer order, not batched: "
              f"{ms['tuned loop']:8.1f} ms/step (batching and the other choices: {ms['tuned loop'] / batched:4.2f}x)")
        buf = ReplayBuffer(500_000, n, spec.obs_shape, spec.act_dim, spec.state_shape, groups=n, prioritized=True,
                           pose_channels=spec.pose_channels,
                           state_binary_channels=spec.state_binary_channels)
        print(f"N_A={n}: replay buffer at capacity 5e5 (pose once per frame, state positions as bytes, priorities): "
              f"{buf.nbytes() / 2**30:.2f} GiB")
        entry = {}
        if args.flops:
            entry = update_rate(env, cfg, speed)
            print(f"N_A={n}: one update {entry['update_gflop']:.2f} GFLOP in {entry['update_ms']:.1f} ms: "
                  f"{entry['update_gflops_per_s']:.1f} GFLOP/s = {entry['update_gflops_per_s'] / peak:.0%} of the "
                  f"fp32 sgemm peak {peak:.0f} GFLOP/s")
        record["agents"][str(n)] = entry | {"batched_ms_per_step": batched, "reference_ms_per_step": ref,
                                    "whole_frames_ms_per_step": ms["whole frames"],
                                    "tuned_loop_ms_per_step": ms["tuned loop"],
                                    "paper_scale_hours": hours, "replay_gib_at_5e5": buf.nbytes() / 2**30}
    if args.record:
        from datetime import datetime, timezone

        from runner.files import write_json
        from runner.provenance import git_commit, numerics

        record.update(overrides=overrides, batch_size=cfg.batch_size, machine=numerics(), git_commit=git_commit(),
                      date=datetime.now(timezone.utc).isoformat(timespec="seconds"))
        if args.conditions:
            record["conditions"] = args.conditions
        write_json(args.record, record)
        print(f"wrote {args.record}")


if __name__ == "__main__":
    main()
