"""Env steps per second with random actions, beside PettingZoo's MPE2 simple_spread_v3.

Usage: ``python scripts/bench_env.py [--steps 20000]``. Runs on one thread (set before
numpy loads) and prints one line per configuration, then the ratio to the reference.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def steps_per_second(env, steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of ``repeats`` timed runs; actions are pre-sampled so only ``step`` is timed."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    agents = list(env.possible_agents)
    spaces = [env.action_space(a) for a in agents]
    pool = [
        {a: rng.uniform(sp.low, sp.high).astype(sp.dtype) for a, sp in zip(agents, spaces)} for _ in range(256)
    ]
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        start = time.perf_counter()
        for i in range(steps):
            if not env.agents:
                env.reset()
            env.step(pool[i % len(pool)])
        best = max(best, steps / (time.perf_counter() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()

    from benchmark import auv_search_v1

    results = {}
    for n in (3, 6, 9):
        results[n] = steps_per_second(auv_search_v1.parallel_env(n_agents=n), args.steps)
        print(f"auv_search_v1      N_A={n}: {results[n]:9.0f} steps/s")
    try:
        from mpe2 import simple_spread_v3
    except ImportError:
        print("mpe2 is not installed (pip install -e '.[bench]'); no reference figure")
        return
    ref = steps_per_second(simple_spread_v3.parallel_env(N=6, continuous_actions=True, max_cycles=500), args.steps)
    print(f"mpe2 simple_spread_v3 N=6: {ref:9.0f} steps/s (reference, continuous actions)")
    print(f"ratio auv_search_v1 N_A=6 / reference: {results[6] / ref:.2f}x")


if __name__ == "__main__":
    main()
