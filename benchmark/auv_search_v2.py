"""Public, versioned face of the task (PettingZoo convention).

Any change of behaviour (dynamics, rewards, observations, metrics) bumps the suffix so that
published numbers stay tied to the code that produced them; the older version then refuses
to load, naming this one (as PettingZoo's deprecated environments do).

``v2`` (this version), against ``v1``: a target's velocity reflects only off an edge it
crossed. v1 reflected it also wherever the reflection formula's rounding moved a coordinate
inside the area, about a third of the components each step, so targets' headings were
mirrored at random most steps and they drifted about 120 m in an episode where v2's wander
about 300 m (docs/model.md, "Env versions"). ``parallel_env(target_reflection="rounding")`` is
v1's task, and every result under a ``historical_v1/`` folder was computed on it.

``v1`` against ``v0``, the paper's model as first implemented:

* the observation gained four pose planes after the four maps, ``(8, L_o, L_o)``
  (``obs_pose``; ``obs_pose=False`` gives v0's and the paper's ``(4, L_o, L_o)``);
* the bottom-edge start line moved 50 m into the area (``start_margin``; 0 gives v0's);
* the true sonar returns with the filter's constant ``P_D`` (``sensor_model="constant"``;
  ``"exponential"`` gives v0's Eq. 6);
* the penalty weights ``w4``, ``w5`` fell from 5 to 1 (``w_collision``, ``w_boundary``);
* episodes count per-AUV figures (own coverage, path, turns at the limit).

``parallel_env(obs_pose=False, start_margin=0.0, sensor_model="exponential", w_collision=5.0,
w_boundary=5.0, target_reflection="rounding")`` is v0's task.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils import parallel_to_aec, wrappers

from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv

__all__ = ["EnvConfig", "env", "parallel_env", "raw_env"]


def parallel_env(**kwargs: Any) -> AUVSearchEnv:
    """The task as a ``ParallelEnv``; keywords are :class:`EnvConfig` fields plus ``render_mode``."""
    return AUVSearchEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The task as an AEC env, for tools that want PettingZoo's turn-based API."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC env with PettingZoo's standard input checks."""
    return wrappers.OrderEnforcingWrapper(raw_env(**kwargs))
