"""One learner update with the CNN critic's backward skipping the observations' gradient,
against autograd's backward of the same layer, interleaved in one process.

Both paths compute the same gradients bit for bit (tests/test_learner.py); this times what
skipping saves. Usage: ``python -m perf.critic_backward [--agents 6] [--batch 256]
[--rounds 6]`` (one thread; median ms per update over rounds of 3 updates each).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import algorithms.networks as networks
from algorithms.config import LearnerConfig
from algorithms.maddpg import MADDPG, AgentSpec

OBS, STATE = (8, 7, 7), (4, 10, 10)  # the default scenario's observation (pose planes) and state


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=6)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=6)
    args = parser.parse_args()
    torch.set_num_threads(1)
    n = args.agents
    spec = AgentSpec(n_agents=n, obs_shape=OBS, act_dim=1, act_high=np.pi / 6, state_shape=STATE,
                     pose_channels=4, state_binary_channels=1)
    cfg = LearnerConfig.for_method("per_cmaddpg", batch_size=args.batch, buffer_capacity=2000, threads=1,
                                   episodes=2, warmup_episodes=0)
    learner = MADDPG(cfg, spec, 0)
    rng = np.random.default_rng(0)

    def frame():
        obs = rng.random((n, *OBS), dtype=np.float32)
        obs[:, 4:] = rng.random((n, 4, 1, 1), dtype=np.float32)  # constant pose planes
        state = rng.random(STATE, dtype=np.float32)
        state[-1] = rng.random(STATE[1:]) < 0.1  # the 0/1 position channel
        return obs, state

    learner.buffer.start_episode(*frame())
    for _ in range(1000):
        obs, state = frame()
        learner.buffer.add(rng.uniform(-0.5, 0.5, (n, 1)), rng.normal(size=n), False, obs, state)
    skipping = networks._ExtraWithoutGradient.apply

    def autograd_path(base, x, extra, w):  # the layer as it was: autograd's backward of the join
        return torch.baddbmm(base, torch.cat([x, extra], dim=-1), w)

    for _ in range(3):  # warm-up (compilation of the pooling)
        learner.update(0.5)
    times = {"skipping the observations' gradient": [], "autograd's backward": []}
    try:
        for _ in range(args.rounds):
            for name, path in zip(times, (skipping, autograd_path)):
                networks._ExtraWithoutGradient.apply = path
                start = time.perf_counter()
                for _ in range(3):
                    learner.update(0.5)
                times[name].append((time.perf_counter() - start) / 3 * 1e3)
    finally:
        networks._ExtraWithoutGradient.apply = skipping
    for name, ms in times.items():
        print(f"N_A={n}, batch {args.batch}: {name}: {np.median(ms):.1f} ms per update")


if __name__ == "__main__":
    main()
