"""What the Snakefile's rules compute from the config: paths, commands' words, resources and a
run's expected length, for every method through the registry (runner/methods.py).

The rules (``rules/*.smk``) hold only Snakemake's declarations; each asks a :class:`Workflow`
for the rest, so the rules name kinds of method (learner, sb3, plugin, heuristic, policy),
never a method.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Mapping

import pandas as pd
import yaml

from benchmark.config import EnvConfig
from runner.methods import Method, of_kind
from runner.pipeline_config import PipelineConfig


def pairs(mapping: Mapping[str, Any], extra: Mapping[str, Any] | None = None) -> str:
    """key=value words for the CLI (values in YAML syntax)."""
    items = {**mapping, **(extra or {})}
    return " ".join(shlex.quote(f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}")
                    for k, v in items.items())


def dry_run(argv: list[str] | None = None) -> bool:
    """Whether this is `snakemake -n` (the executor is not known while the Snakefile is read)."""
    argv = sys.argv[1:] if argv is None else argv
    return any(a in ("--dry-run", "--dryrun") or (a.startswith("-") and not a.startswith("--") and "n" in a[1:])
               for a in argv)


class Workflow:
    """One pipeline config as the rules need it."""

    def __init__(self, pc: PipelineConfig, python: str = sys.executable):
        self.pc = pc
        self.name = pc.name
        self.res, self.rep, self.ckpt = f"results/{pc.name}", f"reports/{pc.name}", f"checkpoints/{pc.name}"
        self.methods: dict[str, Method] = pc.method_registry()
        self.scenarios = pc.all_scenarios()
        self.jobs = pd.DataFrame(pc.jobs())
        # every job runs under the config's numerics setting, set before numpy and torch load (a SLURM
        # job too); native adds nothing to the commands, so results made before the key existed stay current
        self.py = shlex.quote(python) if pc.numerics == "native" else f"env AUV_NUMERICS={pc.numerics} {shlex.quote(python)}"
        # a study's fresh test episodes (first_test_episode); 0 adds nothing, so earlier commands stay as they were
        self.first_episode = (f" --first-episode {pc.first_test_episode}"
                              if pc.first_test_episode and pc.evaluate_on == "test" else "")
        # snapshots of the MADDPG family's policies part-way (snapshot_episodes); none adds nothing
        self.snapshots = f" --snapshot-at {' '.join(map(str, pc.snapshot_episodes))}" if pc.snapshot_episodes else ""

    # -- names ---------------------------------------------------------------------------

    def names(self, *kinds: str) -> tuple[str, ...]:
        """The config's methods of these kinds (runner/methods.py's KINDS)."""
        return of_kind(self.methods, *kinds)

    def pattern(self, *kinds: str) -> str:
        """A wildcard constraint matching exactly the methods of these kinds (none: matches nothing)."""
        names = self.names(*kinds)
        return "|".join(names) if names else "(?!)"

    def trained_jobs(self) -> pd.DataFrame:
        """method, scenario, seed of every training run."""
        return self.jobs[self.jobs.method.isin(self.names("learner", "sb3", "plugin"))][["method", "scenario", "seed"]]

    def best_evaluations(self) -> list[str]:
        """With evaluate_best, the test-seed evaluation of every MADDPG-family run's best-on-validation
        policy (``eval_best/``), which a study's report reads beside the final policy's."""
        if not self.pc.evaluate_best:
            return []
        learners = set(self.names("learner"))
        return [f"{self.run_folder('eval_best', m, sc, s)}/episodes.csv"
                for m, sc, s in self.jobs[["method", "scenario", "seed"]].itertuples(index=False) if m in learners]

    def gif_methods(self) -> list[str]:
        """Methods with a rendered episode: every one but the untrained plug-ins."""
        return [n for n, m in self.methods.items() if m.kind != "policy" and m.base is None] if self.pc.gif else []

    # -- files ---------------------------------------------------------------------------

    def run_folder(self, kind: str, method: str, scenario: str, seed: int | str) -> str:
        return f"{self.res}/{kind}/method~{method}/scenario~{scenario}/seed~{seed}"

    def policy_path(self, method: str, scenario: str, seed: int | str) -> str:
        """The file a method's training run writes (its kind's: policy.pt, policy.zip, plugin.json)."""
        return f"{self.run_folder('train', method, scenario, seed)}/{self.methods[method].policy_file}"

    def checkpoint(self, method: str, scenario: str, seed: int | str) -> str:
        return f"{self.ckpt}/{method}/{scenario}/seed{seed}"

    # -- commands' words ------------------------------------------------------------------

    def env_of(self, method: str, scenario: str) -> EnvConfig:
        return EnvConfig.from_mapping({**self.scenarios[scenario]["env"], **self.pc.variant_env(method)})

    def blocks(self, method: str) -> dict[str, dict[str, Any]]:
        """The budget blocks a method's training reads: ``learner`` (a variant's keys over it) and ``ppo``."""
        return {"learner": self.pc.learner_keys(method), "ppo": dict(self.pc.ppo)}

    def variant_env_words(self, method: str) -> str:
        """`--env` words of an ablation variant's keys over the scenario file (none for a method)."""
        keys = self.pc.variant_env(method)
        return f"--env {pairs(keys)}" if keys else ""

    def learner_words(self, method: str) -> str:
        """``--learner`` words of a training job: its budget block, with the job's threads (and an
        SB3 learner's checkpoint interval, which its config holds)."""
        entry = self.methods[method]
        if entry.kind == "learner":
            return pairs(self.pc.learner_keys(method), {"threads": self.pc.threads})
        if entry.kind == "sb3":
            return pairs(self.pc.ppo, {"threads": self.pc.threads, "checkpoint_every": self.pc.checkpoint_every})
        return pairs(self.pc.learner_keys())

    def evaluated_as(self, method: str) -> str:
        """What an evaluation's ``--method`` names: a built-in method (a variant's base), or a
        plug-in's policy class by import path."""
        entry = self.methods[method]
        return shlex.quote(entry.policy if entry.kind in ("plugin", "policy") else entry.trained_method)

    def plugin_options(self, method: str) -> str:
        options = self.methods[method].options
        return "--option " + pairs(options) if options else ""

    # -- resources -----------------------------------------------------------------------

    def runtime(self, w, seeds: int = 1) -> int:
        """Minutes a training job asks for: its estimate (runner/resources.py), at most
        ``max_job_minutes``; a longer run is resubmitted and resumes from its checkpoint."""
        env = self.env_of(w.method, w.scenario)
        return min(self.methods[w.method].runtime_min(env, self.blocks(w.method), seeds), self.pc.max_job_minutes)

    def memory(self, w, seeds: int = 1) -> int:
        """Megabytes a training job asks for (the learners': from its replay's size)."""
        return self.methods[w.method].memory(self.env_of(w.method, w.scenario), self.blocks(w.method), seeds)

    def train_segments(self) -> int:
        """Submissions the longest training job needs at the per-job cap: its ``retries``."""
        seeds = len(self.pc.train_seeds) if self.pc.batch_seeds else 1
        learners = set(self.names("learner"))
        longest = max((self.methods[m].runtime_min(self.env_of(m, sc), self.blocks(m), seeds)
                       for m, sc, _ in self.trained_jobs().itertuples(index=False) if m in learners), default=0)
        return max(2, -(-longest // self.pc.max_job_minutes) + 1)  # and one spare, as the profile's retries: 2

    def largest_asks(self) -> tuple[int, int] | None:
        """The longest runtime and the most memory any MADDPG-family training job asks for."""
        learners = set(self.names("learner"))
        asks = [(self.runtime(w), self.memory(w)) for w in
                (SimpleNamespace(method=m, scenario=sc) for m, sc, _ in
                 self.trained_jobs().drop_duplicates(["method", "scenario"]).itertuples(index=False))
                if w.method in learners]
        return (max(a for a, _ in asks), max(b for _, b in asks)) if asks else None

    # -- a run's length ------------------------------------------------------------------

    def pending(self, jobs: list, outputs: set[str] | None) -> list:
        """The jobs of :func:`runner.progress.pipeline_jobs` this run still has to do: not done, and
        among the outputs it was asked for (None: every job)."""
        return [j for j in jobs if not os.path.exists(j.done) and (outputs is None or str(Path(j.done)) in outputs)]


def length(minutes: float) -> str:
    """A duration as a person says it."""
    return "under a minute" if minutes < 1 else f"about {minutes:.0f} min" if minutes < 90 else f"about {minutes / 60:.1f} h"
