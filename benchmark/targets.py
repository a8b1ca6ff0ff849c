"""Moving targets (section 3.1, assumption 3): constant speed, wandering heading, evasive.

A policy maps the current target and AUV positions to new target headings. Both built-in
policies share the same integrator: constant-speed motion that reflects off the boundary.
"""

from __future__ import annotations

from typing import Callable, Protocol

import numpy as np

from benchmark.config import EnvConfig
from benchmark.geometry import as_complex, wrap_angle


class TargetPolicy(Protocol):
    def __call__(
        self, rng: np.random.Generator, pos: np.ndarray, heading: np.ndarray, auv_pos: np.ndarray
    ) -> np.ndarray: ...


def random_policy(cfg: EnvConfig) -> TargetPolicy:
    """A random walk of the heading; targets ignore the fleet."""

    def policy(rng, pos, heading, auv_pos):
        return heading + cfg.target_wander * rng.standard_normal(heading.shape)

    return policy


def evasive_policy(cfg: EnvConfig) -> TargetPolicy:
    """Wander, but turn away from the nearest AUV within ``R_s`` and from targets that are
    closer than ``target_separation``, at most ``target_turn_rate`` per step."""

    idx = np.arange(cfg.n_targets)
    turn_rate = cfg.target_turn_rate

    def policy(rng, pos, heading, auv_pos):
        wander = heading + cfg.target_wander * rng.standard_normal(heading.shape)
        target = as_complex(pos)
        away = target[:, None] - as_complex(auv_pos)[None, :]  # (T, A): from each AUV to each target
        dist = np.abs(away)
        nearest = dist.argmin(axis=1)
        d_nearest = dist[idx, nearest]
        threatened = d_nearest <= cfg.sonar_radius
        sep = target[:, None] - target[None, :]
        d_sep = np.abs(sep)
        close = (d_sep < cfg.target_separation) & (d_sep > 0)
        crowded = np.logical_or.reduce(close, axis=None)
        steer = (threatened | np.logical_or.reduce(close, axis=1)) if crowded else threatened
        if not np.logical_or.reduce(steer):  # every target wanders (the same values as the general case)
            return wander
        # unit vector away from the nearest AUV, plus unit vectors away from crowding targets
        push = away[idx, nearest] * (threatened / np.maximum(d_nearest, 1e-9))
        if crowded:
            push = push + np.add.reduce(sep * (close / np.where(close, d_sep, 1.0)), axis=1)
        else:  # the sum above is exactly +0 then (each row holds its own +0 + 0j): adding it
            push = push + 0j  # only turns a -0 into +0, which arctan2 would tell apart
        turn = np.minimum(np.maximum(wrap_angle(np.arctan2(push.imag, push.real) - heading), -turn_rate), turn_rate)
        return np.where(steer, heading + turn, wander)

    return policy


TARGET_POLICIES: dict[str, Callable[[EnvConfig], TargetPolicy]] = {
    "random": random_policy,
    "evasive": evasive_policy,
}


def make_target_policy(cfg: EnvConfig) -> TargetPolicy:
    return TARGET_POLICIES[cfg.target_policy](cfg)


def move_targets(
    pos: np.ndarray, heading: np.ndarray, speed: float, dt: float, bounds: np.ndarray, reflection: str = "edges"
) -> tuple[np.ndarray, np.ndarray]:
    """Advance at constant speed; reflect position and heading off the area's edges.

    ``L - |L - |x||`` folds a position that overshot either edge back inside (one step is
    always shorter than the area), and the velocity component normal to that edge flips.
    ``reflection="rounding"`` is auv_search_v1's fault: it applied the fold to every
    coordinate and flipped each component the fold moved, and inside the area the fold's two
    subtractions move about a third of them by rounding, so a target's heading was mirrored
    at random most steps instead of wandering (docs/model.md, "Env versions").
    """
    velocity = np.exp(1j * heading).view(np.float64).reshape(-1, 2)
    new = pos + (speed * dt) * velocity
    if reflection == "rounding":
        folded = _fold(new, bounds)
        bounced = folded != new
        if np.logical_or.reduce(bounced, axis=None):
            velocity = np.where(bounced, -velocity, velocity)
        return folded, np.arctan2(velocity[:, 1], velocity[:, 0])
    bounced = (new < 0.0) | (new > bounds)
    if not np.logical_or.reduce(bounced, axis=None):  # the common step: no target reached an edge
        return new, np.arctan2(velocity[:, 1], velocity[:, 0])
    velocity = np.where(bounced, -velocity, velocity)
    return np.where(bounced, _fold(new, bounds), new), np.arctan2(velocity[:, 1], velocity[:, 0])


def _fold(x: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """``L - |L - |x||``: a coordinate that overshot either edge, folded back inside."""
    return bounds - np.abs(bounds - np.abs(x))
