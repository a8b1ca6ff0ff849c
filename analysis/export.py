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
from runner.methods import LEARNERS, PAPER_METHOD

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
    default scenario and 1 on each other sweep point, so its sweep set holds seed 0).

    ``learners``: the methods with periodic evaluations on the schedule the suite's learners
    share (the paper's method's), over the scenarios all of them ran: a learned plug-in that
    calls ``job.validate`` every ``job.validate_every`` steps joins them; methods validated on
    another schedule form ``learners_<method>`` sets; ``learners_grid``: those of ``learners`` that
    ran every scenario any of them ran (the sweeps), where that is more; ``learned_final``: every
    trained method, whatever its schedule, one step per run holding its final test evaluation
    (a user's method beside ours however it validates); ``trained_final``: methods trained
    without periodic evaluations (PS-PPO); ``untrained``: the heuristics and plug-in policies
    (one run each, its evaluation as a single step at 0 training steps)."""
    evaluated, trained = _kinds(curves)
    ran = {m: set(g.scenario) for m, g in episodes.groupby("method")}
    sets: dict[str, tuple[list[str], list[str]]] = {}

    def common(methods):
        return sorted(set.intersection(*(ran[m] for m in methods)))

    # marl-eval compares runs step by step: methods validated on another schedule (a learned
    # plug-in that validates when it chooses) form a set of their own, named after its first method
    flagged = curves.dropna(subset=["eval_team_return"]) if evaluated else curves
    schedule = {m: tuple(sorted(set(g.episode))) for m, g in flagged.groupby("method")} if evaluated else {}
    groups: dict[tuple, list[str]] = {}
    for m in sorted(m for m in ran if m in evaluated):
        groups.setdefault(schedule[m], []).append(m)
    ours = set(LEARNERS)  # the schedule of the suite's learners names the main set, whatever its size
    ordered = sorted(groups.values(), key=lambda ms: (PAPER_METHOD not in ms, -len(set(ms) & ours), -len(ms), ms))
    for k, learners in enumerate(ordered):
        name = "learners" if k == 0 else f"learners_{learners[0]}"
        sets[name] = (learners, common(learners))
        every = set.union(*(ran[m] for m in learners))
        full = [m for m in learners if ran[m] >= every]
        if k == 0 and len(every) > len(sets[name][1]) and full:
            sets["learners_grid"] = (full, sorted(every))
    if len([m for m in ran if m in evaluated | trained]) > 1:
        members = sorted(m for m in ran if m in evaluated | trained)
        sets["learned_final"] = (members, common(members))
    for name, members in (("trained_final", [m for m in ran if m in trained]),
                          ("untrained", [m for m in ran if m not in evaluated | trained])):
        if members:
            sets[name] = (sorted(members), common(members))
    seeds = {cell: set(g.seed) for cell, g in episodes.groupby(["method", "scenario"])}
    return {name: (methods, scenarios, sorted(set.intersection(*(seeds[(m, sc)] for m in methods for sc in scenarios))))
            for name, (methods, scenarios) in sets.items()}


def marl_eval_json(episodes: pd.DataFrame, curves: pd.DataFrame, max_cycles: dict[str, int],
                   methods: list[str] | None = None, scenarios: list[str] | None = None,
                   seeds: list[int] | None = None, final_only: bool = False) -> dict:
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
                run = _run(g, c[c.seed == seed], max_cycles[scenario])
                runs[f"run_{int(seed)}"] = _final(run) if final_only else run
                continue
            values = {name: _floats(g.sort_values("episode")[column]) for name, column in METRICS.items()}
            trained_steps = int(c[c.seed == seed].episode.nunique() * max_cycles[scenario]) if not c.empty else 0
            runs[f"run_{int(seed)}"] = {"step_0": {"step_count": trained_steps, **values}, "absolute_metrics": values}
        out[ENV_NAME].setdefault(scenario, {})[method] = runs
    return out


def diagnose(raw: dict) -> dict[str, bool]:
    """marl-eval's ``DiagnoseData.check_data`` checks of raw data, for the one environment of this
    suite (marl-eval 0.0.4 cannot be installed beside this project's pandas; analysis/marl_eval_check.py
    runs the library itself): the same algorithms in every task, names without commas, the same number
    of runs for every algorithm and task, of steps in every run, and the same metrics in every step."""
    tasks = raw[ENV_NAME]
    algorithms = [sorted(t) for t in tasks.values()]
    runs = [len(r) for t in tasks.values() for r in t.values()]
    steps = [len(run) for t in tasks.values() for r in t.values() for run in r.values()]
    metrics = [sorted(set(step) - {"step_count", "elapsed_time"}) for t in tasks.values() for r in t.values()
               for run in r.values() for step in run.values()]
    return {"valid_algorithms": all(a == algorithms[0] for a in algorithms),
            "valid_algorithm_names": not any("," in a for a in algorithms[0]) if algorithms else True,
            "valid_runs": len(set(runs)) <= 1, "valid_steps": len(set(steps)) <= 1,
            "valid_metrics": all(m == metrics[0] for m in metrics)}


def write_marl_eval_json(path: Path, episodes: pd.DataFrame, curves: pd.DataFrame,
                         max_cycles: dict[str, int]) -> dict[str, str]:
    """Every evaluation in one file (``path``: the raw export, whose units marl-eval does not
    compare as they are), and one file per comparable set beside it (``marl_eval_<set>.json``,
    :func:`comparable_sets`), which marl-eval's own pipeline loads and plots as they are. A set
    that fails :func:`diagnose` is not written; returns those set names with the checks they fail."""
    refused = {}
    for old in path.parent.glob("marl_eval_*.json"):
        old.unlink()  # a set of an earlier run that this one does not write
    for name, (methods, scenarios, seeds) in comparable_sets(episodes, curves).items():
        data = marl_eval_json(episodes, curves, max_cycles, methods, scenarios, seeds, final_only=name == "learned_final")
        failed = [k for k, ok in diagnose(data).items() if not ok] if data[ENV_NAME] else ["no runs in common"]
        if failed:
            refused[name] = ", ".join(failed)
            continue
        atomic_write_bytes(path.with_name(f"marl_eval_{name}.json"),
                           (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
    data = marl_eval_json(episodes, curves, max_cycles)
    atomic_write_bytes(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
    return refused


def split_marl_eval(data: dict) -> dict[str, dict]:
    """The comparable sets of a raw marl-eval file (a committed report's ``marl_eval.json``), by
    the rules of :func:`comparable_sets`, each as raw data of its own: what the report writes
    beside it, recomputed from the file alone."""
    rows, flags = [], []
    for scenario, methods in data[ENV_NAME].items():
        for method, runs in methods.items():
            for run, entry in runs.items():
                seed = int(run.removeprefix("run_"))
                rows.append({"method": method, "scenario": scenario, "seed": seed})
                steps = [v for k, v in entry.items() if k.startswith("step_")]
                periodic = any({k: v for k, v in st.items() if k != "step_count"} != entry["absolute_metrics"]
                               for st in steps)
                for st in steps:
                    if periodic or st["step_count"] > 0:  # a heuristic's single step at 0 is no training
                        flags.append({"method": method, "scenario": scenario, "seed": seed,
                                      "episode": st["step_count"],
                                      "eval_team_return": 1.0 if periodic else np.nan})
    episodes = pd.DataFrame(rows)
    curves = pd.DataFrame(flags, columns=["method", "scenario", "seed", "episode", "eval_team_return"])
    out = {}
    for name, (methods, scenarios, seeds) in comparable_sets(episodes, curves).items():
        keep = {f"run_{s}" for s in seeds}
        part = {ENV_NAME: {sc: {m: {r: (_final(v) if name == "learned_final" else v)
                                    for r, v in data[ENV_NAME][sc][m].items() if r in keep}
                                for m in methods} for sc in scenarios}}
        if part[ENV_NAME] and all(diagnose(part).values()):
            out[name] = part
    return out


def _final(run: dict) -> dict:
    """A run as one step: its final evaluation at its last step's training steps."""
    steps = [v for k, v in run.items() if k.startswith("step_")]
    count = max((st["step_count"] for st in steps), default=0)
    return {"step_0": {"step_count": count, **run["absolute_metrics"]}, "absolute_metrics": run["absolute_metrics"]}


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description="Write a report's marl-eval set files again from its "
                                     "marl_eval.json alone (the sets marl-eval compares as they are).")
    parser.add_argument("report", type=Path, help="a report folder holding marl_eval.json")
    args = parser.parse_args()
    path = args.report / "marl_eval.json"
    try:
        data = json.loads(path.read_text())
        sets = split_marl_eval(data)
    except OSError as err:
        raise SystemExit(f"auv-bench marl-eval-sets: {path}: {err.strerror.lower() if err.strerror else err}") from None
    except ValueError as err:
        raise SystemExit(f"auv-bench marl-eval-sets: {path}: not whole JSON ({err}); write the report again") from None
    except (KeyError, TypeError, AttributeError) as err:
        raise SystemExit(f"auv-bench marl-eval-sets: {path}: not a marl-eval export of this suite (no "
                         f"{err} where one was expected)") from None
    for old in args.report.glob("marl_eval_*.json"):
        if old.stem.removeprefix("marl_eval_") not in sets:
            old.unlink()
    for name, part in sets.items():
        atomic_write_bytes(args.report / f"marl_eval_{name}.json",
                           (json.dumps(part, indent=1, sort_keys=True) + "\n").encode())
        print(f"{args.report / f'marl_eval_{name}.json'}: {len(part[ENV_NAME])} scenario(s)")


if __name__ == "__main__":
    main()
