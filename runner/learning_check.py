"""Does a learner learn the task? Train it on a few seeds, evaluate it noise-free, and put
it beside the heuristics on the same evaluation seeds.

Usage::

    auv-bench learning-check --method maddpg --seeds 0 1 --episodes 60 \\
        [--env KEY=VALUE ...] [--learner KEY=VALUE ...] [--eval-episodes 10] [--jobs 2]

Prints, per seed, the periodic evaluated f1 (``eval_exploration_rate`` of ``curve.csv``),
the share of saturated actions, and the final policy's f1 / f2 / team return / worst AUV's
own coverage on ``--eval-episodes`` fixed seeds; then the same figures for every heuristic.
Runs go to ``--out`` (default ``runs/learning_check``); seeds train in parallel processes.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ["exploration_rate", "uncertainty", "targets_detected", "team_return", "auv_coverage_min", "auv_path_min",
           "turn_limit_share", "turn_limit_share_max"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--env", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--learner", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2, help="seeds trained at once (one thread each)")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "learning_check")
    args = parser.parse_args()

    from runner.cli import load_scenario, make_policy
    from runner.evaluate import evaluate_policy, evaluation_seeds
    from baselines.heuristics import HEURISTICS

    env_cfg = load_scenario(None, args.env)
    learner = ["threads=1", f"episodes={args.episodes}", *args.learner]
    procs: list[tuple[int, subprocess.Popen]] = []
    pending = list(args.seeds)
    while pending or procs:
        while pending and len(procs) < args.jobs:
            seed = pending.pop(0)
            out = args.out / f"{args.method}-s{seed}"
            cmd = [sys.executable, "-m", "runner.cli", "train", "--method", args.method, "--seed", str(seed),
                   "--out", str(out), "--checkpoint-every", "10", "--env", *args.env, "--learner", *learner]
            print("+", " ".join(cmd), flush=True)
            out.parent.mkdir(parents=True, exist_ok=True)
            log = open(out.with_suffix(".log"), "w")  # noqa: SIM115 - closed with the process
            procs.append((seed, subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)))
        seed, proc = procs.pop(0)
        if proc.wait() != 0:
            raise SystemExit(f"training seed {seed} failed; see {args.out / f'{args.method}-s{seed}.log'}")

    seeds = evaluation_seeds(args.eval_episodes)
    rows = []
    for seed in args.seeds:
        out = args.out / f"{args.method}-s{seed}"
        curve = pd.read_csv(out / "curve.csv").dropna(subset=["eval_exploration_rate"])
        trace = "  ".join(f"{int(e) + 1}:{f:.2f}" for e, f in zip(curve.episode, curve.eval_exploration_rate))
        print(f"seed {seed} evaluated f1 by episode: {trace}")
        print(f"seed {seed} saturated actions by evaluation: " + "  ".join(f"{s:.2f}" for s in curve.saturation))
        ep, _ = evaluate_policy(make_policy(args.method, out / "policy.pt"), env_cfg, seeds, {})
        rows.append({"method": f"{args.method} seed {seed}", **ep[FIGURES].mean().to_dict()})
    for name, cls in HEURISTICS.items():
        ep, _ = evaluate_policy(cls(), env_cfg, seeds, {})
        rows.append({"method": name, **ep[FIGURES].mean().to_dict()})
    print(f"\nfinal policies on {args.eval_episodes} evaluation episodes:\n")
    print(pd.DataFrame(rows).set_index("method").round(3).to_markdown())


if __name__ == "__main__":
    main()
