"""The suite's method names, in one place: the MADDPG family, PS-PPO and the heuristics."""

from __future__ import annotations

from algorithms.config import METHODS
from baselines.heuristics import HEURISTICS

LEARNED = tuple(METHODS) + ("ps_ppo",)  # methods that train
ALL_METHODS = LEARNED + tuple(HEURISTICS)
