"""How far targets drift under each ``target_reflection``, and how often v1's fault flipped a heading.

Usage: ``python -m tools.target_drift [--targets 2000] [--steps 500]``. Targets start at
uniformly random positions and headings in the default 1 km area and move by the env's own
``move_targets`` at 2 m/s, their headings wandering by ``target_wander`` (0.2 rad) each step,
no AUVs near (the random walk of the evasive policy when unthreatened). Prints the share of
velocity components flipped inside the area (not at an edge) and the median distance from the
start after the last step, for each reflection.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmark.config import TARGET_REFLECTIONS, EnvConfig
from benchmark.targets import move_targets


def drift(reflection: str, n: int, steps: int, seed: int = 0) -> tuple[float, float]:
    cfg = EnvConfig()
    rng = np.random.default_rng(seed)
    bounds = np.array([cfg.area_width, cfg.area_height])
    pos = rng.random((n, 2)) * bounds
    start, heading = pos.copy(), rng.uniform(-np.pi, np.pi, n)
    flipped = 0
    for _ in range(steps):
        heading = heading + cfg.target_wander * rng.standard_normal(n)
        velocity = np.exp(1j * heading).view(np.float64).reshape(-1, 2)
        new = pos + cfg.target_speed * cfg.dt * velocity
        pos, heading = move_targets(pos, heading, cfg.target_speed, cfg.dt, bounds, reflection)
        after = np.exp(1j * heading).view(np.float64).reshape(-1, 2)
        inside = (new > 0) & (new < bounds)
        flipped += int(np.count_nonzero(inside & (np.sign(after) != np.sign(velocity))))
    return flipped / (steps * n * 2), float(np.median(np.hypot(*(pos - start).T)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()
    for reflection in TARGET_REFLECTIONS:
        share, median = drift(reflection, args.targets, args.steps)
        print(f"target_reflection={reflection:8s}: components flipped inside the area {share:.3f} a step; "
              f"median drift after {args.steps} steps {median:.0f} m")


if __name__ == "__main__":
    main()
