"""One seeded episode of a method at a scenario, rendered to a GIF by the env's renderer."""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmark.env import AUVSearchEnv
from benchmark.render import save_gif
from runner.cli import load_scenario, make_policy
from runner.evaluate import evaluation_seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", required=True)
    parser.add_argument("--policy", type=Path)
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--every", type=int, default=10, help="render every n-th step")
    parser.add_argument("--label", help="the method's name in the caption (default: --method)")
    args = parser.parse_args()
    env = AUVSearchEnv(load_scenario(args.scenario, None), render_mode="rgb_array")
    policy = make_policy(args.method, args.policy)
    seed = evaluation_seeds(1)[0]
    save_gif(env, policy.act, args.out, seed=seed, every=args.every, on_reset=lambda: policy.reset(env, seed=seed),
             caption=f"{args.label or args.method} (test seed {seed})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
