"""The suite's method names, in one place: the MADDPG family, PS-PPO and the heuristics."""

from __future__ import annotations

from algorithms.config import METHODS
from baselines.heuristics import HEURISTICS

LEARNED = tuple(METHODS) + ("ps_ppo",)  # methods that train
ALL_METHODS = LEARNED + tuple(HEURISTICS)
# BenchMARL's algorithms for continuous actions, each a learned plug-in of the pipeline
# (``plugins: [{name, benchmarl: mappo}]``, runner/benchmarl_method.py); importable without BenchMARL.
BENCHMARL_ALGORITHMS = ("mappo", "ippo", "masac", "isac", "maddpg", "iddpg")
