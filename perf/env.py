"""Env steps per second with random actions, beside PettingZoo's MPE2 simple_spread_v3.

Usage: ``python -m perf.env [--steps 20000] [--rounds 3]``. Runs on one thread (set
before numpy loads). Each round times every configuration once, the reference last, so that
the slow drifts of a shared machine fall on all of them alike; each figure is the best of its
rounds. Prints one line per configuration, then the ratio to the reference.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def steps_per_second(env, steps: int, seed: int = 0, repeats: int = 1) -> float:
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
    parser.add_argument("--steps", type=int, default=20000, help="steps per timed run")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; each figure is the best")
    args = parser.parse_args()

    from benchmark import auv_search_v2

    try:
        from mpe2 import simple_spread_v3
    except ImportError:
        simple_spread_v3 = None
        print("mpe2 is not installed (pip install -e '.[bench]'); no reference figure")
    envs = {n: auv_search_v2.parallel_env(n_agents=n) for n in (3, 6, 9)}
    reference = (simple_spread_v3.parallel_env(N=6, continuous_actions=True, max_cycles=500)
                 if simple_spread_v3 is not None else None)
    results = dict.fromkeys(envs, 0.0)
    ref = 0.0
    for _ in range(args.rounds):
        for n, env in envs.items():
            results[n] = max(results[n], steps_per_second(env, args.steps))
        if reference is not None:
            ref = max(ref, steps_per_second(reference, args.steps))
    for n, rate in results.items():
        print(f"auv_search_v2      N_A={n}: {rate:9.0f} steps/s")
    if reference is None:
        return
    print(f"mpe2 simple_spread_v3 N=6: {ref:9.0f} steps/s (reference, continuous actions)")
    print(f"ratio auv_search_v2 N_A=6 / reference: {results[6] / ref:.2f}x")


if __name__ == "__main__":
    main()
