"""Milliseconds of the three kernels the batched learner chose over the obvious call.

At the shapes of one 6-agent PER-CMADDPG update (batch 256, L_o 7, 10 x 10 state), prints
each pair side by side, median of interleaved blocks:

- the replay's minibatch gather: torch ``index_select`` on the shared memory against
  numpy fancy indexing (:func:`algorithms.replay._gather`);
- interleaving the agents' critic inputs into ``(N, H, W, G*C)``: an element-wise copy
  against the copy of 16-byte runs (:func:`algorithms.layers._wide_contiguous`);
- the last pool, ReLU and flatten of a no-gradient pass: eager against compiled
  (``compile_pooling``; the first call compiles, and is not timed);
- and one cost, not a choice between two calls: a minibatch of observations with the pose
  planes, gathered whole (as the replay stored it before) against the maps gathered and the
  planes rebuilt from 4 stored numbers per AUV (:meth:`algorithms.replay.ReplayBuffer.frames`,
  bit for bit the same arrays; it saves 41% of the replay's bytes at 6 AUVs).

Usage::

    python -m perf.kernels [--threads 2] [--agents 6] [--rounds 7]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from algorithms import layers
from algorithms.allocator import keep_freed_memory
from algorithms.replay import ReplayBuffer
from perf.learner import interleaved_ms


def _line(what: str, ms: dict[str, float]) -> str:
    (a, ta), (b, tb) = ms.items()
    return f"{what}: {a} {ta:6.3f} ms | {b} {tb:6.3f} ms | {ta / tb:4.2f}x"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--agents", type=int, default=6)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    keep_freed_memory()  # as the learner does
    g, b, c, h = args.agents, 256, 4, 10
    rng = np.random.default_rng(0)
    print(f"{g} agents, batch {b}, {args.threads} threads, torch {torch.__version__}, "
          f"median of {args.rounds} interleaved blocks")

    frames = rng.random((5000, 7, 7, g, c), dtype=np.float32)  # the replay's (H, W, A, C) obs store
    slots = rng.integers(0, len(frames), size=(g, b))
    rows = torch.from_numpy(slots.reshape(-1))
    print(_line("replay gather of G x B observation frames", interleaved_ms({
        "numpy fancy indexing": lambda: frames[slots],
        "torch index_select": lambda: torch.from_numpy(frames).index_select(0, rows),
    }, 20, args.rounds)))

    state = torch.rand(g, b, h, h, c).permute(0, 1, 4, 2, 3)  # logical (G, B, C, H, W), as gathered
    interleave = state.permute(1, 3, 4, 0, 2)  # (B, H, W, G, C): not contiguous
    print(_line("critic input interleaved into (B, H, W, G*C)", interleaved_ms({
        "element copy": lambda: interleave.contiguous(),
        "16-byte runs": lambda: layers._wide_contiguous(interleave),
    }, 20, args.rounds)))

    conv2_out = torch.randn(b, g * 32, h // 2, h // 2).contiguous(memory_format=torch.channels_last)
    compiled = layers._CompiledOnUse(layers._pool_relu_flatten)
    with torch.no_grad():
        eager_out = layers._pool_relu_flatten(conv2_out, g)
        assert torch.equal(compiled(conv2_out, g), eager_out) and not compiled.failed
        print(_line("critic's last pool, ReLU and flatten, no gradient", interleaved_ms({
            "eager": lambda: layers._pool_relu_flatten(conv2_out, g),
            "compiled": lambda: compiled(conv2_out, g),
        }, 20, args.rounds)))

    obs = (8, 7, 7)  # four maps, four constant pose planes
    whole, apart = (ReplayBuffer(5000, g, obs, 1, (c, h, h), groups=g, prioritized=False, pose_channels=k)
                     for k in (0, 4))
    for buf in (whole, apart):
        buf.start_episode(np.zeros((g, *obs), np.float32), np.zeros((c, h, h), np.float32))
    for _ in range(len(frames)):
        o = rng.random((g, *obs), dtype=np.float32)
        o[:, 4:] = rng.random((g, 4, 1, 1), dtype=np.float32)
        for buf in (whole, apart):
            buf.add(np.zeros((g, 1)), np.zeros(g), False, o, np.zeros((c, h, h), np.float32))
    assert np.array_equal(whole.frames(slots), apart.frames(slots))
    print(_line("G x B observations with their pose planes", interleaved_ms({
        "whole frames stored": lambda: whole.frames(slots),
        "planes rebuilt": lambda: apart.frames(slots),
    }, 20, args.rounds)))


if __name__ == "__main__":
    main()
