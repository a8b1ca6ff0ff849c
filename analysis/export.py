"""The evaluation results in marl-eval's raw-data JSON (the format BenchMARL writes), so
that marl-eval, BenchMARL's plotting and rliable-based tools load our numbers.

Layout (marl-eval README, "Data Structure for Raw Experiment data")::

    {"auv_search": {<scenario>: {<method>: {"run_<k>": {
        "step_<i>": {"step_count": <env steps>, <metric>: [...]},   # periodic evaluations
        "absolute_metrics": {<metric>: [one value per evaluation episode]}}}}}}

A learner's run is a training seed: its ``step_<i>`` entries are its periodic noise-free
evaluations (``eval_*`` columns of ``curve.csv``, on the validation seeds, each the mean of
``eval_episodes`` episodes: a one-element list), its absolute metrics the final policy's
evaluation episodes (test seeds). A heuristic or plug-in has one run, whose single step at
0 training steps holds its evaluation episodes. Metric names are ours (``return`` is the
team return, marl-eval's usual metric). marl-eval compares only data in which every
algorithm ran every task with the same runs and steps, so besides the file of everything
each comparable set gets a file of its own (:func:`comparable_sets`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from runner.files import atomic_write_bytes

ENV_NAME = "auv_search"
METRICS = {"return": "team_return", "exploration_rate": "exploration_rate", "uncertainty": "uncertainty",
           "detected_cells": "detected_cells", "targets_detected": "targets_detected"}


def _floats(values) -> list[float]:
    return [float(v) for v in values if np.isfinite(v)]


def _run(ep: pd.DataFrame, curve: pd.DataFrame, steps_per_episode: int) -> dict:
    """One run: its periodic evaluations as steps, its final evaluation episodes as absolute metrics."""
    run = {}
    evaluated = curve.dropna(subset=["eval_team_return"]) if "eval_team_return" in curve else curve.iloc[0:0]
    for i, row in enumerate(evaluated.sort_values("episode").itertuples()):
        step = {"step_count": int((row.episode + 1) * steps_per_episode)}
        for name, column in METRICS.items():
            value = getattr(row, f"eval_{column}", np.nan)
            if np.isfinite(value):
                step[name] = [float(value)]
        run[f"step_{i}"] = step
    run["absolute_metrics"] = {name: _floats(ep.sort_values("episode")[column]) for name, column in METRICS.items()}
    return run


def _kinds(curves: pd.DataFrame) -> tuple[set[str], set[str]]:
    """(methods with periodic evaluations, methods trained without them)."""
    if curves.empty:
        return set(), set()
    evaluated = set(curves.dropna(subset=["eval_team_return"]).method) if "eval_team_return" in curves else set()
    return evaluated, set(curves.method) - evaluated


def comparable_sets(episodes: pd.DataFrame,
                    curves: pd.DataFrame) -> dict[str, tuple[list[str], list[str], list[int]]]:
    """Set name -> (methods, scenarios, seeds): groups marl-eval can compare as they are, every
    method of a set having run every scenario of it with the same kind of runs and steps, and
    the same runs: the seeds every cell of the set has (marl-eval's ``DiagnoseData`` refuses a
    task whose algorithms have unequal run counts; the default config trains 5 seeds on the
    default scenario and 3 on the sweeps, so its sweep set holds seeds 0-2).

    ``learners``: the methods with periodic evaluations over the scenarios all of them ran;
    ``learners_grid``: those of them that ran every scenario any of them ran (the sweeps), where
    that is more; ``trained_final``: methods trained without periodic evaluations (PS-PPO: one
    step per seed, its final evaluation at its training steps); ``untrained``: the heuristics
    and plug-ins (one run each, its evaluation as a single step at 0 training steps)."""
    evaluated, trained = _kinds(curves)
    ran = {m: set(g.scenario) for m, g in episodes.groupby("method")}
    sets: dict[str, tuple[list[str], list[str]]] = {}

    def common(methods):
        return sorted(set.intersection(*(ran[m] for m in methods)))

    learners = sorted(m for m in ran if m in evaluated)
    if learners:
        sets["learners"] = (learners, common(learners))
        every = set.union(*(ran[m] for m in learners))
        full = [m for m in learners if ran[m] >= every]
        if len(every) > len(sets["learners"][1]) and full:
            sets["learners_grid"] = (full, sorted(every))
    for name, members in (("trained_final", [m for m in ran if m in trained]),
                          ("untrained", [m for m in ran if m not in evaluated | trained])):
        if members:
            sets[name] = (sorted(members), common(members))
    seeds = {cell: set(g.seed) for cell, g in episodes.groupby(["method", "scenario"])}
    return {name: (methods, scenarios, sorted(set.intersection(*(seeds[(m, sc)] for m in methods for sc in scenarios))))
            for name, (methods, scenarios) in sets.items()}


def marl_eval_json(episodes: pd.DataFrame, curves: pd.DataFrame, max_cycles: dict[str, int],
                   methods: list[str] | None = None, scenarios: list[str] | None = None,
                   seeds: list[int] | None = None) -> dict:
    """marl-eval's raw data of ``methods`` x ``scenarios`` (all by default); ``max_cycles``
    per scenario turns training episodes into env steps (``step_count``). A method without
    periodic evaluations has one step per run holding its final evaluation episodes, at its
    training steps (0 for a heuristic or plug-in, which has one run)."""
    out: dict = {ENV_NAME: {}}
    keep = episodes
    if methods is not None:
        keep = keep[keep.method.isin(methods)]
    if scenarios is not None:
        keep = keep[keep.scenario.isin(scenarios)]
    if seeds is not None:
        keep = keep[keep.seed.isin(seeds)]
    evaluated, _ = _kinds(curves)
    for (scenario, method), ep in keep.groupby(["scenario", "method"], sort=True):
        c = curves[(curves.method == method) & (curves.scenario == scenario)] if not curves.empty else curves
        runs = {}
        for seed, g in ep.groupby("seed", sort=True):
            if method in evaluated:
                runs[f"run_{int(seed)}"] = _run(g, c[c.seed == seed], max_cycles[scenario])
                continue
            values = {name: _floats(g.sort_values("episode")[column]) for name, column in METRICS.items()}
            trained_steps = int(c[c.seed == seed].episode.nunique() * max_cycles[scenario]) if not c.empty else 0
            runs[f"run_{int(seed)}"] = {"step_0": {"step_count": trained_steps, **values}, "absolute_metrics": values}
        out[ENV_NAME].setdefault(scenario, {})[method] = runs
    return out


def write_marl_eval_json(path: Path, episodes: pd.DataFrame, curves: pd.DataFrame, max_cycles: dict[str, int]) -> Path:
    """Every evaluation in one file (``path``), and one file per comparable set beside it
    (``marl_eval_<set>.json``, :func:`comparable_sets`), which marl-eval's own pipeline loads
    and plots as they are."""
    for name, (methods, scenarios, seeds) in comparable_sets(episodes, curves).items():
        data = marl_eval_json(episodes, curves, max_cycles, methods, scenarios, seeds)
        atomic_write_bytes(path.with_name(f"marl_eval_{name}.json"),
                           (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
    data = marl_eval_json(episodes, curves, max_cycles)
    return atomic_write_bytes(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
