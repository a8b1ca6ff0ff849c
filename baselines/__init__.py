"""Baselines evaluated by the same protocol as the learners.

A policy has ``reset(env, seed)`` (called after each ``env.reset``) and
``act(observations) -> actions``, both in PettingZoo's per-agent dicts.
"""

from baselines.heuristics import HEURISTICS, FormationPolicy, GreedyPolicy, LawnmowerPolicy, RandomPolicy

__all__ = ["HEURISTICS", "FormationPolicy", "GreedyPolicy", "LawnmowerPolicy", "RandomPolicy"]
