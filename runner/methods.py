"""The registry of methods: every method the pipeline, the CLI, the config check, the cost
section and the tables know, and how each is trained, loaded and budgeted.

A method is a :class:`Method`: its name, its *kind* (how it trains: one of :data:`KINDS`), the
entry point that trains it, the policy class that evaluation builds, the file its training
writes, the pipeline-config block that sets its budget, and the resources a scheduler is asked
for. Everything downstream asks this module; no other module names a method in a special case.

* Built-in methods are :data:`BUILTIN`: the MADDPG family (``algorithms.config.METHODS``),
  PS-PPO, the heuristics. Adding a built-in method is one entry here and its module.
* A config's plug-ins (``plugins:``) join them through :func:`registry` (a learned plug-in, a
  BenchMARL algorithm, an untrained policy), as do its ablation variants (their base's kind).

Importing this module loads no torch, SB3 or BenchMARL: the Snakefile reads it while parsing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

from algorithms.config import METHODS as MADDPG_FAMILY
from baselines.heuristics import HEURISTICS

if TYPE_CHECKING:
    from benchmark.config import EnvConfig

# How a method trains, and so which pipeline rule runs it and which file it writes:
#   learner   the MADDPG family (runner/train.py): policy.pt, budget in `learner:`
#   sb3       a Stable-Baselines3 learner (runner/train_ppo.py): policy.zip, budget in `ppo:`
#   plugin    a learned plug-in or BenchMARL algorithm (runner/plugin_training.py): plugin.json,
#             budget the learners' episodes x max_cycles in environment steps
#   heuristic a built-in untrained policy (baselines/heuristics.py)
#   policy    an untrained plug-in policy, given by import path (runner/plugins.py)
KINDS = ("learner", "sb3", "plugin", "heuristic", "policy")
TRAINED_KINDS = ("learner", "sb3", "plugin")
POLICY_FILE = {"learner": "policy.pt", "sb3": "policy.zip", "plugin": "plugin.json"}
BUDGET_BLOCK = {"learner": "learner", "sb3": "ppo", "plugin": "learner"}  # the config block of its budget


@dataclass(frozen=True)
class Method:
    """One method of the suite (module docstring)."""

    name: str
    kind: str
    summary: str  # one line: what it is, for tables' legends and --help
    train: str | None = None  # the training entry point, package.module:function (trained kinds)
    policy: str | None = None  # the evaluation policy class, package.module:Class (a heuristic: its name)
    config: str | None = None  # the class of its budget block's keys, package.module:Class
    options: Mapping[str, Any] = field(default_factory=dict)  # a plug-in's options (job.options)
    base: str | None = None  # an ablation variant: the method it varies
    memory_mb: int = 4000  # a job's memory where the kind has no estimate of its own (runner/resources.py)
    searches: bool = True  # False: a baseline that holds a formation and does not search (reports rank it apart)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Method.kind: one of {list(KINDS)}, got {self.kind!r}")

    @property
    def trains(self) -> bool:
        return self.kind in TRAINED_KINDS

    @property
    def policy_file(self) -> str | None:
        """The file its training job writes and its evaluation loads (None: untrained)."""
        return POLICY_FILE.get(self.kind)

    @property
    def budget_block(self) -> str | None:
        """The pipeline config's block that holds its training budget (None: untrained)."""
        return BUDGET_BLOCK.get(self.kind)

    @property
    def trained_method(self) -> str:
        """The method its training command names: itself, or a variant's base."""
        return self.base or self.name

    def budget_episodes(self, blocks: Mapping[str, Mapping[str, Any]]) -> int | None:
        """Training episodes of one run under a config's budget blocks (``{"learner": {...}, "ppo": {...}}``)."""
        if not self.trains:
            return None
        block = dict(blocks.get(self.budget_block, {}))
        if "episodes" in block:
            return int(block["episodes"])
        return int(load(self.config or LEARNER_CONFIG)().episodes)

    def runtime_min(self, env: "EnvConfig", blocks: Mapping[str, Mapping[str, Any]], seeds: int = 1) -> int:
        """Minutes a training job asks a scheduler for (runner/resources.py)."""
        from runner import resources

        if self.kind == "sb3":
            return resources.ppo_runtime_min(env, self.budget_episodes(blocks))
        return resources.train_runtime_min(env, self._steps_config(blocks), seeds)

    def expected_minutes(self, env: "EnvConfig", blocks: Mapping[str, Mapping[str, Any]]) -> float:
        """Minutes a training run is expected to take on the measured machine, one job per core (the
        estimate without the scheduler's margins; runner/progress.py scales it to this machine)."""
        from runner import resources

        if self.kind == "sb3":
            return resources.expected_ppo_minutes(env, self.budget_episodes(blocks))
        return resources.expected_train_minutes(env, self._steps_config(blocks))

    def _steps_config(self, blocks: Mapping[str, Mapping[str, Any]]):
        """The LearnerConfig a run's cost is estimated from: its own, or, for a plug-in, which trains on
        the learners' steps, MADDPG's of the same scenario."""
        return self.learner_config(blocks, None if self.kind == "learner" else PLUGIN_BUDGET_OF)

    def memory(self, env: "EnvConfig", blocks: Mapping[str, Mapping[str, Any]], seeds: int = 1) -> int:
        """Megabytes a training job asks for: the learners' replay estimate, else ``memory_mb``."""
        if self.kind == "learner":
            from runner.resources import train_mem_mb

            return train_mem_mb(env, self.learner_config(blocks), seeds)
        return self.memory_mb

    def learner_config(self, blocks: Mapping[str, Mapping[str, Any]], method: str | None = None):
        """The LearnerConfig of this method (or of ``method``) under the config's ``learner`` block."""
        from algorithms.speed import split_learner_keys

        keys, _ = split_learner_keys(dict(blocks.get("learner", {})))
        return load(LEARNER_CONFIG).for_method(method or self.trained_method, **keys)


LEARNER_CONFIG = "algorithms.config:LearnerConfig"


def load(spec: str):
    """The object ``package.module:Name`` names (the registry's entries are import paths, so that
    reading it loads no learner)."""
    import importlib

    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


HEURISTIC_SUMMARIES = {"lawnmower": "lawnmower: boustrophedon lanes, one strip per AUV",
                       "formation": "spread-and-loiter formation", "greedy": "greedy uncertainty-seeking",
                       "random": "uniformly random turns"}


def _builtin() -> dict[str, Method]:
    out: dict[str, Method] = {}
    for name, parts in MADDPG_FAMILY.items():
        out[name] = Method(name, "learner", f"MADDPG family: {parts['encoder']} critic, {parts['replay']} replay "
                           "(the paper's 2 x 2 ablation)", train="runner.train:train_learner",
                           policy="runner.train:LearnedPolicy", config=LEARNER_CONFIG)
    out["ps_ppo"] = Method("ps_ppo", "sb3", "parameter-sharing PPO (Stable-Baselines3 through SuperSuit)",
                           train="runner.train_ppo:train_ppo", policy="baselines.ppo:PPOPolicy",
                           config="baselines.ppo:PPOConfig")
    for name in HEURISTICS:
        out[name] = Method(name, "heuristic", HEURISTIC_SUMMARIES.get(name, f"heuristic {name}"), policy=name,
                           searches=name != "formation")  # spread-and-loiter: the fleet holds its stations
    return out


BUILTIN: dict[str, Method] = _builtin()
LEARNED = tuple(n for n, m in BUILTIN.items() if m.trains)  # built-in methods that train
ALL_METHODS = tuple(BUILTIN)
LEARNERS = tuple(n for n, m in BUILTIN.items() if m.kind == "learner")  # the MADDPG family
# BenchMARL's algorithms for continuous actions, each a learned plug-in of the pipeline
# (``plugins: [{name, benchmarl: mappo}]``, runner/benchmarl_method.py); importable without BenchMARL.
BENCHMARL_ALGORITHMS = ("mappo", "ippo", "masac", "isac", "maddpg", "iddpg")
BENCHMARL_POLICY = "runner.benchmarl_method:BenchMARLPolicy"
BENCHMARL_TRAIN = "runner.benchmarl_method:train"
PAPER_METHOD = "per_cmaddpg"
# a learned plug-in's budget and validation schedule are this learner's (its episodes x max_cycles in
# environment steps, no warm-up), so every learned method trains on as many fleet steps
PLUGIN_BUDGET_OF = "maddpg"  # the paper's proposed method: a comparison's reference, the sweeps' cost scale
# the order tables list methods in: the paper's method first, its ablation, PS-PPO, the heuristics;
# a built-in method not named here after them, a config's plug-ins and variants last
TABLE_ORDER = ("per_cmaddpg", "cmaddpg", "per_maddpg", "maddpg", "ps_ppo", "formation", "lawnmower", "greedy", "random")


def plugin_method(entry: Mapping[str, Any]) -> Method:
    """A ``plugins:`` entry as a method: an untrained policy, a learned plug-in or a BenchMARL algorithm."""
    name = entry["name"]
    if "benchmarl" in entry:
        return Method(name, "plugin", f"BenchMARL's {entry['benchmarl']}", train=BENCHMARL_TRAIN,
                      policy=BENCHMARL_POLICY, options={**entry.get("options", {}), "algorithm": entry["benchmarl"]})
    if entry.get("train"):
        return Method(name, "plugin", f"learned plug-in {entry['train']}", train=entry["train"],
                      policy=entry["policy"], options=dict(entry.get("options", {})))
    return Method(name, "policy", f"plug-in policy {entry['policy']}", policy=entry["policy"])


def variant_method(name: str, base: str) -> Method:
    """An ablation variant: trained and evaluated as its base method is, under its own name."""
    parent = BUILTIN[base]
    return Method(name, parent.kind, f"ablation of {base}", train=parent.train, policy=parent.policy,
                  config=parent.config, base=base)


def registry(methods: tuple[str, ...] = ALL_METHODS, plugins: tuple[Mapping[str, Any], ...] = (),
             variants: Mapping[str, str] | None = None) -> dict[str, Method]:
    """A config's methods by name: the built-in ones it runs, its plug-ins, its ablation variants
    (``{variant: base method}``), in that order."""
    out = {name: BUILTIN[name] for name in methods}
    out.update({p["name"]: plugin_method(p) for p in plugins})
    out.update({name: variant_method(name, base) for name, base in (variants or {}).items()})
    return out


def of_kind(methods: Mapping[str, Method], *kinds: str) -> tuple[str, ...]:
    """The names of a registry's methods of these kinds, in its order."""
    return tuple(n for n, m in methods.items() if m.kind in kinds)


def table_rank(name: str) -> int:
    """A method's place in the tables: TABLE_ORDER's, then any other built-in method, then a
    config's plug-ins and variants."""
    if name in TABLE_ORDER:
        return TABLE_ORDER.index(name)
    return len(TABLE_ORDER) if name in BUILTIN else 99
