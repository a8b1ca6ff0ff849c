"""What ``config/paper.yaml`` would cost, projected from this run's measured times.

Per MADDPG-family method and scenario, a warm-up episode's wall time (no updates) is the
env's cost per step; a learning episode's extra time over it, divided by its updates, is
one update's cost at this run's batch. The paper's run is then ``episodes`` episodes of
env steps plus an update every ``update_every`` steps after the warm-up, at the paper's
batch, its update cost taken as growing in proportion to the batch (an upper bound: the
measured cost per sample falls with the batch, ``perf/learner.py``). PS-PPO's
cost per episode comes from its jobs' ``benchmark:`` files. Figures are core-hours at one
torch thread, the thread count they were measured at.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig
from runner.methods import LEARNERS, PAPER_METHOD
from runner.pipeline_config import PipelineConfig


def _benchmark_seconds(benchmarks: Path, rule: str, method: str, scenario: str) -> list[float]:
    out = []
    for path in sorted((benchmarks / rule / method / scenario).glob("*.tsv")):
        try:
            out.append(float(pd.read_csv(path, sep="\t").s.iloc[0]))
        except Exception:  # noqa: BLE001 - a file from a failed job
            continue
    return out


def measured_costs(curves: pd.DataFrame, cfg: PipelineConfig, benchmarks: Path) -> pd.DataFrame:
    """One row per learned method x scenario: seconds per env step and per update (MADDPG
    family; the batch it was measured at), or per episode (PS-PPO)."""
    rows = []
    defaults = LearnerConfig()
    scenarios = cfg.all_scenarios()
    methods = cfg.method_registry()
    for (method, scenario), g in curves.groupby(["method", "scenario"]):
        steps = EnvConfig.from_mapping(scenarios[scenario]["env"]).max_cycles
        entry = methods.get(method)
        if entry is None or entry.base is not None:
            continue  # an ablation variant: costed as its base method
        if entry.kind == "learner":
            learner = cfg.learner_keys()
            plain = g[g["eval_team_return"].isna()] if "eval_team_return" in g else g  # no periodic evaluation
            if plain.warmup.astype(bool).all() or not plain.warmup.astype(bool).any():
                plain = g  # every episode evaluated (tiny runs): its time counts, an overestimate
            warm, learn = plain[plain.warmup.astype(bool)].wall_s, plain[~plain.warmup.astype(bool)].wall_s
            if warm.empty or learn.empty:
                continue
            updates = steps // learner.get("update_every", defaults.update_every)
            rows.append({"method": method, "scenario": scenario, "env_s_per_step": warm.median() / steps,
                         "update_s": max(learn.median() - warm.median(), 0.0) / max(updates, 1),
                         "batch_size": learner.get("batch_size", defaults.batch_size)})
        elif entry.trains:  # an SB3 learner or a plug-in: its jobs' wall time over the episodes they trained
            seconds = _benchmark_seconds(benchmarks, "train", method, scenario)
            if seconds:
                rows.append({"method": method, "scenario": scenario,
                             "s_per_episode": float(np.median(seconds)) / len(g.episode.unique())})
    return pd.DataFrame(rows)


def projected_run_hours(row: pd.Series, paper: PipelineConfig, steps: int) -> float:
    """Core-hours of one training run at ``paper``'s budget, from one measured row."""
    defaults = LearnerConfig()
    entry = paper.method_registry().get(row["method"])
    if entry is not None and entry.kind != "learner":  # its episodes at the paper config's budget
        blocks = {"learner": paper.learner, "ppo": paper.ppo}
        return row["s_per_episode"] * entry.budget_episodes(blocks) / 3600
    learner = paper.learner
    episodes = learner.get("episodes", defaults.episodes)
    warmup = learner.get("warmup_episodes", defaults.warmup_episodes)
    every = learner.get("update_every", defaults.update_every)
    batch = learner.get("batch_size", defaults.batch_size)
    seconds = episodes * steps * row["env_s_per_step"] \
        + (episodes - warmup) * (steps // every) * row["update_s"] * batch / row["batch_size"]
    return seconds / 3600


def paper_projection(curves: pd.DataFrame, cfg: PipelineConfig, paper: PipelineConfig,
                     benchmarks: Path) -> tuple[pd.DataFrame, float, int, int]:
    """Per measured method x scenario, the projected core-hours of one run at the paper's
    budget; and the whole paper grid's training core-hours, the runs they cover, and the runs
    left out. A pair this run did not train takes its method's default-scenario cost, scaled as
    PER-CMADDPG's cost scales from the default scenario to that one (or unscaled where that is
    unmeasured), or PER-CMADDPG's where its method is unmeasured; a run with neither (a config
    that trained no MADDPG-family learner) is left out, not counted as a number it is not."""
    measured = measured_costs(curves, cfg, benchmarks)
    if measured.empty:
        return measured, float("nan"), 0, 0
    scenarios = paper.all_scenarios()
    own = cfg.all_scenarios()
    measured["paper_core_hours_per_run"] = [
        projected_run_hours(r, paper, EnvConfig.from_mapping(own[r["scenario"]]["env"]).max_cycles)
        for _, r in measured.iterrows()]
    cost = {(r.method, r.scenario): r.paper_core_hours_per_run for r in measured.itertuples()}
    total, runs, left_out = 0.0, 0, 0
    trained = set(paper.trained())
    for job in paper.jobs():
        method, scenario = job["method"], job["scenario"]
        if method not in trained:
            continue
        if (method, scenario) in cost:
            runs += 1
            total += cost[(method, scenario)]
            continue
        base = cost.get((method, "default"), cost.get((PAPER_METHOD, "default"), np.nan))
        if np.isnan(base):
            left_out += 1
            continue
        runs += 1
        ref, ref_default = cost.get((PAPER_METHOD, scenario)), cost.get((PAPER_METHOD, "default"))
        scale = ref / ref_default if ref and ref_default else 1.0
        if scenario not in scenarios:
            continue
        total += base * scale
    return measured, total, runs, left_out


REFERENCE = Path(__file__).resolve().parents[1] / "perf" / "records"
FIRST_RECORD = "bench_learner.json"  # the project's first machine's (Intel Xeon, AVX512)


class MachineKind(NamedTuple):
    """What decides a learner's speed on a CPU: ``/proc/cpuinfo``'s model name alone does not
    (a hypervisor shows "AMD EPYC" for AVX2 and AVX-512 parts, whose updates differ by a
    quarter), torch's kernel capability beside it does."""

    cpu_model: str
    capability: str | None = None

    def describe(self) -> str:
        return f"{self.cpu_model} ({self.capability or 'capability not recorded'})"


def _kind(numerics: dict) -> MachineKind | None:
    model = numerics.get("cpu_model") or None
    return MachineKind(model, numerics.get("torch_cpu_capability") or None) if model else None


def run_machine(results: Path) -> MachineKind | None:
    """The kind of CPU most of a results folder's jobs ran on (their provenance files), or None."""
    kinds = Counter()
    for path in results.rglob("provenance.json"):
        try:
            kind = _kind(json.loads(path.read_text()).get("numerics", {}))
        except (OSError, ValueError, AttributeError):
            continue
        if kind is not None:
            kinds[kind] += 1
    return kinds.most_common(1)[0][0] if kinds else None


def record_machine(record: dict) -> MachineKind | None:
    """The kind of CPU a learner benchmark record was measured on."""
    return _kind(record.get("machine", {}))


def same_kind(record: dict, machine: MachineKind | None) -> bool:
    """Whether a record was measured on ``machine``'s kind of CPU: the same model name, and the
    same torch capability where both are known."""
    measured = record_machine(record)
    if machine is None or measured is None or measured.cpu_model != machine.cpu_model:
        return False
    return measured.capability is None or machine.capability is None or measured.capability == machine.capability


def benchmark_record(machine: MachineKind | None, folder: Path = REFERENCE) -> tuple[Path, dict] | None:
    """The committed quiet learner benchmark (``perf/learner.py --record``) of the
    kind of CPU given, else the first machine's: a run's cost is projected from its own kind
    of machine where one was measured, since the measured kinds differ by half."""
    records = []
    for path in sorted(folder.glob("bench_learner*.json")):
        try:
            records.append((path, json.loads(path.read_text())))
        except (OSError, ValueError):
            continue
    for path, record in records:
        if same_kind(record, machine):
            return path, record
    return next(((p, r) for p, r in records if p.name == FIRST_RECORD), None)


def quiet_projection(record: dict, paper: PipelineConfig) -> tuple[pd.DataFrame, float, int]:
    """The paper grid's MADDPG-family training cost from a quiet benchmark record
    (``perf/learner.py --record``: ms per full training step of PER-CMADDPG at the
    paper's batch, one update per step, per fleet size, on a named machine). One run costs
    ``episodes x steps x ms(n_agents)``; sweep values other than the fleet size are taken at
    their fleet size's cost (speed and sonar radius change the env's work little). PS-PPO is
    not in the record and not counted here."""
    defaults = LearnerConfig()
    episodes = paper.learner.get("episodes", defaults.episodes)
    per_agents = {int(k): v["batched_ms_per_step"] for k, v in record.get("agents", {}).items()}
    rows, total, runs = [], 0.0, 0
    scenarios = paper.all_scenarios()
    for job in paper.jobs():
        if job["method"] not in LEARNERS:
            continue
        env = EnvConfig.from_mapping(scenarios[job["scenario"]]["env"])
        ms = per_agents.get(env.n_agents)
        if ms is None:
            continue
        hours = episodes * env.max_cycles * ms / 3.6e6
        total += hours
        runs += 1
        rows.append({"method": job["method"], "scenario": job["scenario"], "n_agents": env.n_agents,
                     "ms_per_step": ms, "core_hours_per_run": hours})
    table = pd.DataFrame(rows).drop_duplicates(["method", "scenario"]) if rows else pd.DataFrame(rows)
    return table, total, runs

