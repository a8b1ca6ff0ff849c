"""The multi-AUV cooperative search task: environment, maps, sensing, targets, metrics.

This package knows nothing of learners or baselines; they reach it through the
PettingZoo API and the documented accessors of :class:`benchmark.env.AUVSearchEnv`.
"""

from benchmark import auv_search_v2
from benchmark.config import EnvConfig

__all__ = ["auv_search_v2", "EnvConfig"]
