"""Public, versioned face of the task (PettingZoo convention).

``v0``: the model of MODEL.md as first implemented. Any change of behaviour (dynamics,
rewards, observations, metrics) bumps the suffix so that published numbers stay tied to
the code that produced them.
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
