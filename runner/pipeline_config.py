"""The pipeline's config: one validated object, and the JSON Schema Snakemake checks it with.

The schema is generated from the same declarations as the Python checks
(:mod:`fieldspec` on :class:`PipelineConfig`, :class:`EnvConfig`, :class:`LearnerConfig`
and :class:`PPOConfig`), written to ``config/schema.yaml`` by
``python -m runner.pipeline_config --write-schema``; a test fails if the committed file
drifts from the code.

Scenarios follow the paper's Tables 3-5: the default scenario, then one factor at a time
(fleet size, AUV speed, sonar radius); an optional sensitivity sweep varies one of the
values the paper leaves open (docs/model.md).
"""

from __future__ import annotations

import argparse
import copy
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

import fieldspec
from algorithms.config import LearnerConfig
from algorithms.speed import SpeedConfig, split_learner_keys
from baselines.ppo import PPOConfig
from benchmark.config import EnvConfig
from fieldspec import spec
from runner import methods as registry
from runner.methods import ALL_METHODS, BENCHMARL_ALGORITHMS, LEARNED, LEARNERS, Method

SWEEP_KEYS = ("n_agents", "auv_speed", "sonar_radius")
SENSITIVITY_KEYS = ("eta", "xi", "obs_size", "start_margin", "w_uncertainty", "w_exploration", "w_detection",
                    "w_collision", "w_boundary")
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "config" / "schema.yaml"


NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
ABLATION_KEYS = ("name", "method", "learner", "env")
PLUGIN_KEYS = ("name", "policy", "train", "options", "benchmarl")
# Keys that change what the paper's method is (its networks' inputs, its loss, its sampling)
# rather than a setting the paper leaves open; an ablation setting one is labelled so.
METHOD_KEYS = frozenset({"critic_reads_obs", "target_noise", "critic_loss"})
# Env keys that change what the agents observe, rather than the scenario.
OBSERVATION_KEYS = frozenset({"obs_pose", "obs_size"})


def learner_configs(mapping: Mapping[str, Any], method: str | None = None) -> tuple[LearnerConfig, SpeedConfig]:
    """A ``learner:`` block as its learner and speed configs (a named method's, or the block's alone)."""
    learner, speed = split_learner_keys(mapping)
    cfg = LearnerConfig.for_method(method, **learner) if method else LearnerConfig.from_mapping(learner)
    return cfg, SpeedConfig.from_mapping(speed)


def is_path_component(name: Any) -> bool:
    """A name usable as one folder of results/ and reports/ (no separator, not . or ..)."""
    return isinstance(name, str) and bool(NAME_RE.fullmatch(name)) and name not in (".", "..")


def change_kind(learner: Mapping[str, Any], env: Mapping[str, Any]) -> str:
    """How an ablation departs from the paper: 'method' (the networks' inputs, the loss,
    the sampling), 'observation' (what the agents see), 'task' (other env keys), else
    'setting' (a value the paper leaves open)."""
    if set(learner) & METHOD_KEYS:
        return "method"
    if set(env) & OBSERVATION_KEYS:
        return "observation"
    if env:
        return "task"
    return "setting"


def json_key(env: Mapping[str, Any]) -> str:
    """A scenario's identity: its resolved EnvConfig as sorted JSON."""
    import json

    return json.dumps(fieldspec.to_dict(EnvConfig.from_mapping(dict(env))), sort_keys=True)


def _unique(where: str, values: list) -> None:
    seen, repeated = set(), []
    for v in values:
        if v in seen and v not in repeated:
            repeated.append(v)
        seen.add(v)
    if repeated:
        raise ValueError(f"{where}: each entry must appear once; repeated: {repeated}")


@dataclass(frozen=True)
class PipelineConfig(fieldspec.Config):
    name: str = spec("default", "run name: results/<name>/ and reports/<name>/")
    study: str = spec("", "the study a base config belongs to (studies/<study>/); its overlays name it in overlay_of")
    overlay_of: str = spec("", "set in an overlay: the study whose base config must come before it (--configfile "
                               "BASE OVERLAY); alone, over config/config.yaml, it is refused")
    methods: tuple[str, ...] = spec(ALL_METHODS, "methods to train and evaluate", enum=ALL_METHODS, min_items=1)
    train_seeds: tuple[int, ...] = spec((0, 1, 2), "training seeds of learned methods", minimum=0, min_items=1)
    sweep_seeds: tuple[int, ...] = spec((), "training seeds of the sweep_learners on every scenario but the default "
                                            "one (sweep and grid points), a subset of train_seeds, so the centre "
                                            "holds every seed a sweep point has; empty: train_seeds. Fewer seeds "
                                            "buy a budget, at the cost the report states: below 5 a row's CI "
                                            "carries no weight", minimum=0)
    eval_episodes: int = spec(10, "evaluation episodes per method, scenario and seed (seeds shared)", minimum=1)
    threads: int = spec(1, "torch threads per job (results are bit-identical only at a fixed count)", minimum=1)
    numerics: str = spec("native", "float kernels of every job: native (the machine's fastest; bit-identical on "
                                   "one CPU kind) or portable (capped at AVX2, so every x86-64 machine with AVX2 "
                                   "computes the same bits; slower on AVX-512; runner/numerics_setting.py)",
                         enum=("native", "portable"))
    checkpoint_every: int = spec(10, "training episodes between checkpoints", minimum=1)
    max_job_minutes: int = spec(1440, "the longest runtime a training job asks a scheduler for (a site's per-job "
                                      "limit); a longer run is resubmitted and resumes from its checkpoint",
                                minimum=10)
    batch_seeds: bool = spec(False, "train all train_seeds of a MADDPG-family method x scenario in one job, one "
                                    "learner of S seeds (perf/seeds.py: 1.05x per core at S = 3 on a "
                                    "2-core machine, so off by default; it cuts the job count)")
    progress_minutes: float = spec(5.0, "minutes between the run's progress lines (the share of the expected job "
                                        "time done, the training jobs in flight; runner/progress.py); 0: none",
                                   minimum=0)
    gif: bool = spec(True, "render one seeded episode per method at the default scenario")
    tensorboard: bool = spec(False, "training jobs also log their curves to TensorBoard under "
                                    "logs/<name>/tensorboard/<scenario>/ (tensorboard --logdir logs/<name>/tensorboard)")
    evaluate_on: str = spec("test", "the seeds every evaluation job scores on: the held-out test seeds (a report's "
                                    "numbers), or the validation seeds (a tuning study, whose choice must never "
                                    "see the test seeds; runner.evaluate)", enum=("test", "validation"))
    first_test_episode: int = spec(0, "index of the first test episode every evaluation job scores (0: seeds "
                                      "1_000_000..; a study whose confirmatory endpoints must meet episodes no "
                                      "earlier run saw starts past them; evaluate_on: validation starts at 0 "
                                      "whatever this says; runner.evaluate)", minimum=0,
                                   maximum=999_000)
    snapshot_episodes: tuple[int, ...] = spec((), "MADDPG family: also write the deployed and the best-so-far "
                                                  "policy at the end of these training episodes "
                                                  "(policy_ep<K>.pt, policy_best_ep<K>.pt), to score a run "
                                                  "part-way; learning is unchanged", minimum=1)
    evaluate_best: bool = spec(False, "MADDPG-family runs also evaluate their best-on-validation policy "
                                      "(policy_best.pt, chosen on the periodic evaluation's validation seeds) on "
                                      "the test seeds, beside the final policy (results/<name>/eval_best/; a "
                                      "study's report reads them, e.g. studies/budget/report.py)")
    scenario: dict = spec({}, "EnvConfig keys common to every scenario")
    sweeps: dict = spec({"n_agents": [3, 6, 9], "auv_speed": [1.0, 2.0, 3.0], "sonar_radius": [100.0, 200.0, 300.0]},
                        "one-factor-at-a-time sweeps around the scenario (Tables 3-5)")
    sweep_learners: tuple[str, ...] = spec(
        LEARNED, "learned methods also trained on the sweep and grid scenarios (heuristics and untrained "
        "plug-ins run on every scenario): built-in ones, and a learned plug-in's or BenchMARL plug-in's name; "
        "the paper tabulates PER-CMADDPG alone over the sweeps")
    only_default_scenario: bool = spec(False, "every method on the default scenario alone: no sweep, grid or "
                                              "sensitivity scenario, whatever sweeps, grid and sensitivity say")
    learner: dict = spec({}, "LearnerConfig keys for every MADDPG-family method (the training budget)")
    ppo: dict = spec({}, "PPOConfig keys for ps_ppo (its training budget)")
    sensitivity: dict = spec({}, "optional: {methods: [...], sweeps: [{key, values}]} over keys the paper leaves open (docs/model.md)")
    grid: dict = spec({}, "a factorial grid, {EnvConfig key: [values], ...}: every combination is a scenario "
                          "(sharing ids with the sweeps' and the default scenario where they coincide), run by the "
                          "heuristics and sweep_learners, with a table and heat map per metric and method")
    plugins: tuple[dict, ...] = spec((), "your own methods: {name, policy: 'package.module:Class' or "
                                         "'path/to/file.py:Class'} is evaluated on every scenario, as a heuristic "
                                         "is (runner/plugins.py); with train: 'package.module:function' (and "
                                         "options: {...}) it is a learned method, trained on the default scenario "
                                         "at every training seed on the learners' budget in environment steps "
                                         "(runner/plugin_training.py); {name, benchmarl: mappo} trains one of "
                                         "BenchMARL's algorithms so (runner/benchmarl_method.py)")
    ablations: tuple[dict, ...] = spec((), "learner and env variants, each {name, method, learner: {...}, env: "
                                           "{...}}: trained and evaluated like methods on the default scenario "
                                           "(same seeds, budget, tables), and set against their base method")

    def check(self) -> None:
        if not is_path_component(self.name):
            raise ValueError(f"PipelineConfig.name: must be one path component of letters, digits, '.', '_' or "
                             f"'-' (it names results/<name>/ and reports/<name>/), got {self.name!r}")
        if self.evaluate_best and self.evaluate_on == "validation":
            raise ValueError("PipelineConfig.evaluate_best: the best policy is chosen on the validation seeds, so it "
                             "must be scored on the test seeds; set evaluate_on: test, or evaluate_best: false")
        if self.overlay_of and self.overlay_of != self.study:
            raise ValueError(f"PipelineConfig.overlay_of: this config is an overlay on the base config of "
                             f"studies/{self.overlay_of}/ (study: {self.overlay_of}); give that base first: "
                             f"--configfile studies/{self.overlay_of}/<base>.yaml THIS.yaml")
        for field in ("methods", "train_seeds", "sweep_seeds", "sweep_learners"):
            _unique(f"PipelineConfig.{field}", list(getattr(self, field)))
        outside = [s for s in self.sweep_seeds if s not in self.train_seeds]
        if outside:
            raise ValueError(f"PipelineConfig.sweep_seeds: {outside} not among train_seeds {list(self.train_seeds)}; a "
                             "sweep's centre (the default scenario) must hold every seed its other points have")
        if self.batch_seeds and self.sweep_seeds and set(self.sweep_seeds) != set(self.train_seeds):
            raise ValueError("PipelineConfig.sweep_seeds: batch_seeds trains every train_seed in one job per scenario; "
                             "set sweep_seeds to [] (or to train_seeds), or batch_seeds: false")
        for key, values in self.sweeps.items():
            if isinstance(values, list):
                _unique(f"PipelineConfig.sweeps.{key}", values)
        if self.sensitivity:
            _unique("PipelineConfig.sensitivity.methods", list(self.sensitivity.get("methods", [])))
            for i, entry in enumerate(self.sensitivity.get("sweeps", [])):
                if isinstance(entry, dict) and isinstance(entry.get("values"), list):
                    _unique(f"PipelineConfig.sensitivity.sweeps[{i}].values", entry["values"])
        EnvConfig.from_mapping(self.scenario)
        self._check_grid()
        self._check_ablations()
        self._check_plugins()
        trained = [n for n, m in self.method_registry().items() if m.trains and m.base is None]
        unknown = [m for m in self.sweep_learners if m not in (*LEARNED, *trained)]
        if unknown:
            raise ValueError(f"PipelineConfig.sweep_learners: {unknown} not a learned method; built-in: {list(LEARNED)}"
                             + (f", this config's learned plug-ins: {[n for n in trained if n not in LEARNED]}"
                                if set(trained) - set(LEARNED) else ""))
        for key, values in self.sweeps.items():
            if key not in SWEEP_KEYS:
                raise ValueError(f"PipelineConfig.sweeps.{key}: not a sweep axis; use one of {list(SWEEP_KEYS)}")
            if not isinstance(values, list) or not values:
                raise ValueError(f"PipelineConfig.sweeps.{key}: needs a non-empty list of values")
            for v in values:
                EnvConfig.from_mapping({**self.scenario, key: v})  # each value must make a valid scenario
        learner_cfg, _ = learner_configs(self.learner)
        late = [k for k in self.snapshot_episodes if k >= learner_cfg.episodes]
        if late:
            raise ValueError(f"PipelineConfig.snapshot_episodes: {late} not before the end of training (learner "
                             f"episodes {learner_cfg.episodes}); the last episode's policy is policy.pt")
        _unique("PipelineConfig.snapshot_episodes", list(self.snapshot_episodes))
        if self.first_test_episode + self.eval_episodes > 1_000_000:
            raise ValueError(f"PipelineConfig.first_test_episode: episodes {self.first_test_episode}.."
                             f"{self.first_test_episode + self.eval_episodes - 1} leave the seed range of 1,000,000")
        PPOConfig.from_mapping(self.ppo)
        if self.sensitivity:
            unknown = set(self.sensitivity) - {"methods", "sweeps"}
            if unknown:
                raise ValueError(f"PipelineConfig.sensitivity: unknown key(s) {sorted(unknown)}")
            for m in self.sensitivity.get("methods", []):
                if m not in self.methods:
                    raise ValueError(f"PipelineConfig.sensitivity.methods: {m!r} is not among methods")
            for i, entry in enumerate(self.sensitivity.get("sweeps", [])):
                where = f"PipelineConfig.sensitivity.sweeps[{i}]"
                if not isinstance(entry, dict) or set(entry) != {"key", "values"}:
                    raise ValueError(f"{where}: expected {{key: ..., values: [...]}}, got {entry!r}")
                if entry["key"] not in SENSITIVITY_KEYS:
                    raise ValueError(f"{where}.key: not one of {list(SENSITIVITY_KEYS)}, got {entry['key']!r}")
                if not isinstance(entry["values"], list) or not entry["values"]:
                    raise ValueError(f"{where}.values: needs a non-empty list")
                for v in entry["values"]:
                    EnvConfig.from_mapping({**self.scenario, entry["key"]: v})


    def _check_ablations(self) -> None:
        names = [a.get("name") if isinstance(a, dict) else None for a in self.ablations]
        _unique("PipelineConfig.ablations[].name", [n for n in names if n is not None])
        for i, variant in enumerate(self.ablations):
            where = f"PipelineConfig.ablations[{i}]"
            unknown = set(variant) - set(ABLATION_KEYS)
            if unknown:
                raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; known: {list(ABLATION_KEYS)}")
            name, method = variant.get("name"), variant.get("method")
            if not is_path_component(name):
                raise ValueError(f"{where}.name: one path component of letters, digits, '.', '_' or '-', got {name!r}")
            if name in ALL_METHODS:
                raise ValueError(f"{where}.name: {name!r} is a method's name; give the variant its own")
            if method not in LEARNERS:
                raise ValueError(f"{where}.method: one of the MADDPG family {list(LEARNERS)}, got {method!r}")
            if method not in self.methods:
                raise ValueError(f"{where}.method: {method!r} is not among methods, so there is no base to compare with")
            for part in ("learner", "env"):
                if not isinstance(variant.get(part, {}), dict):
                    raise ValueError(f"{where}.{part}: expected a mapping of keys")
            clash = set(variant.get("learner", {})) & {"encoder", "replay"}
            if clash:
                raise ValueError(f"{where}.learner: {sorted(clash)} are fixed by the method; choose another method")
            try:
                learner_configs({**self.learner, **variant.get("learner", {})}, method)
                EnvConfig.from_mapping({**self.scenario, **variant.get("env", {})})
            except ValueError as err:
                raise ValueError(f"{where}: {err}") from None
            if not variant.get("learner") and not variant.get("env"):
                raise ValueError(f"{where}: changes nothing (no learner or env keys)")

    def _check_grid(self) -> None:
        for key, values in self.grid.items():
            where = f"PipelineConfig.grid.{key}"
            if key not in EnvConfig.__dataclass_fields__:
                raise ValueError(f"{where}: not an EnvConfig key")
            if not isinstance(values, list) or len(values) < 2:
                raise ValueError(f"{where}: needs a list of at least two values")
            _unique(where, values)
        if self.grid and len(self.grid) < 2:
            raise ValueError("PipelineConfig.grid: a factorial grid crosses at least two keys (one key is a sweep)")
        for cell in self.grid_cells():
            EnvConfig.from_mapping({**self.scenario, **cell})  # every cell must be a valid scenario

    def grid_cells(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values, ``{key: value}``, in row-major order."""
        import itertools

        keys = list(self.grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(self.grid[k] for k in keys))]

    def grid_scenario_ids(self) -> list[str]:
        """The scenario id of each grid cell (:meth:`grid_cells` order): an existing scenario's
        (the default, a sweep point) where the cell is the same scenario, else its own."""
        known = {json_key({**self.scenario, **s["env"]}): sid for sid, s in self._base_scenarios().items()}
        ids = []
        for cell in self.grid_cells():
            env = {**self.scenario, **cell}
            ids.append(known.get(json_key(env), "grid-" + "+".join(f"{k}-{v:g}" for k, v in cell.items())))
        return ids

    def _check_plugins(self) -> None:
        taken = set(ALL_METHODS) | {a.get("name") for a in self.ablations if isinstance(a, dict)}
        names = [p.get("name") if isinstance(p, dict) else None for p in self.plugins]
        _unique("PipelineConfig.plugins[].name", [n for n in names if n is not None])
        for i, plugin in enumerate(self.plugins):
            where = f"PipelineConfig.plugins[{i}]"
            if not isinstance(plugin, dict) or "name" not in plugin or set(plugin) - set(PLUGIN_KEYS) or not (
                    ("policy" in plugin) ^ ("benchmarl" in plugin)):
                raise ValueError(f"{where}: expected {{name, policy: 'package.module:Class'}}, a learned plug-in "
                                 f"{{name, train: 'package.module:function', policy, options: {{...}}}} or "
                                 f"{{name, benchmarl: <algorithm>, options: {{...}}}}, got {plugin!r}")
            name = plugin["name"]
            if not is_path_component(name) or name in taken:
                raise ValueError(f"{where}.name: one path component, not a method's or variant's name, got {name!r}")
            for key in ("policy", "train"):
                value = plugin.get(key)
                if key in plugin and (not isinstance(value, str) or ":" not in value):
                    raise ValueError(f"{where}.{key}: package.module:Name or path/to/file.py:Name, got {value!r}")
            if "benchmarl" in plugin and plugin["benchmarl"] not in BENCHMARL_ALGORITHMS:
                raise ValueError(f"{where}.benchmarl: one of {list(BENCHMARL_ALGORITHMS)} (BenchMARL's algorithms for "
                                 f"continuous actions), got {plugin['benchmarl']!r}")
            if not isinstance(plugin.get("options", {}), dict):
                raise ValueError(f"{where}.options: a mapping of the training function's options")
            if "options" in plugin and "train" not in plugin and "benchmarl" not in plugin:
                raise ValueError(f"{where}.options: only a learned plug-in (train: or benchmarl:) takes options")

    def resolve_plugins(self) -> None:
        """Import every plug-in's policy class and training function, and check a BenchMARL
        plug-in's options against BenchMARL's configs, now (the Snakefile calls it, so `snakemake
        -n` refuses a missing module, class or option in one line before any job runs)."""
        from runner.plugins import resolve

        for i, plugin in enumerate(self.plugins):
            where = f"PipelineConfig.plugins[{i}]"
            if "policy" in plugin:
                resolve(plugin["policy"], f"{where}.policy", "class")
            if "train" in plugin:
                resolve(plugin["train"], f"{where}.train", "function")
            if "benchmarl" in plugin:
                from runner.benchmarl_method import check_options

                check_options(plugin["benchmarl"], plugin.get("options", {}), f"{where}.options")

    def method_registry(self) -> dict[str, Method]:
        """Every method this config runs, by name (runner/methods.py): the built-in ones of
        ``methods``, the plug-ins, the ablation variants."""
        return registry.registry(self.methods, self.plugins, {a["name"]: a["method"] for a in self.ablations})

    def plugin_specs(self) -> dict[str, dict[str, Any]]:
        """Plug-in name -> ``{"policy", "train", "options"}`` (``train`` None: evaluated untrained);
        ``benchmarl: <algorithm>`` is the learned plug-in runner/benchmarl_method.py provides."""
        return {m.name: {"policy": m.policy, "train": m.train, "options": dict(m.options)}
                for m in map(registry.plugin_method, self.plugins)}

    def plugin_policies(self) -> dict[str, str]:
        """Untrained plug-in name -> its import path (evaluated as a heuristic is)."""
        return {name: p["policy"] for name, p in self.plugin_specs().items() if p["train"] is None}

    def learned_plugins(self) -> dict[str, dict[str, Any]]:
        """Learned plug-ins (``train:`` or ``benchmarl:``): trained on the learners' budget."""
        return {name: p for name, p in self.plugin_specs().items() if p["train"] is not None}

    # -- ablations ------------------------------------------------------------------------

    def variants(self) -> dict[str, dict[str, Any]]:
        """Variant name -> ``{"method", "learner", "env", "changes"}``: its base method, the keys
        it sets over the pipeline's, and what kind of change it is (see :func:`change_kind`)."""
        return {a["name"]: {"method": a["method"], "learner": dict(a.get("learner", {})), "env": dict(a.get("env", {})),
                            "changes": change_kind(a.get("learner", {}), a.get("env", {}))} for a in self.ablations}

    def base_method(self, label: str) -> str:
        """The method a label trains: itself, or an ablation variant's base method."""
        return self.variants().get(label, {}).get("method", label)

    def trained(self) -> tuple[str, ...]:
        """Every label with a training run (and a curve): the MADDPG family, PS-PPO and the
        ablation variants and the learned plug-ins; heuristics and other plug-ins are evaluated untrained."""
        return tuple(n for n, m in self.method_registry().items() if m.trains)

    def variant_env(self, label: str) -> dict:
        """EnvConfig keys a variant sets over the scenario's (none for a method)."""
        return self.variants().get(label, {}).get("env", {})

    # -- the grid ----------------------------------------------------------------------

    def _one_factor(self, key: str, values: list, prefix: str, sweep: str) -> dict[str, dict[str, Any]]:
        """Scenarios that change ``key`` alone; the centre value is the default scenario."""
        centre = getattr(EnvConfig.from_mapping(self.scenario), key)
        return {f"{prefix}{key}-{v:g}": {"sweep": sweep, "value": v, "env": {**self.scenario, key: v}}
                for v in values if v != centre}

    def _base_scenarios(self) -> dict[str, dict[str, Any]]:
        out = {"default": {"sweep": "default", "value": None, "env": dict(self.scenario)}}
        if self.only_default_scenario:
            return out
        for key, values in self.sweeps.items():
            out.update(self._one_factor(key, values, "", key))
        return out

    def scenarios(self) -> dict[str, dict[str, Any]]:
        """Scenario id -> ``{"sweep", "value", "env"}``; ``default`` is the centre point; the
        grid's own cells (those that are no sweep point) have sweep ``grid``."""
        out = self._base_scenarios()
        if self.only_default_scenario:
            return out
        for cell, sid in zip(self.grid_cells(), self.grid_scenario_ids()):
            if sid not in out:
                out[sid] = {"sweep": "grid", "value": None, "env": {**self.scenario, **cell}}
        return out

    def sensitivity_scenarios(self) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for entry in ([] if self.only_default_scenario else self.sensitivity.get("sweeps", [])):
            out.update(self._one_factor(entry["key"], entry["values"], "sens-", f"sensitivity:{entry['key']}"))
        return out

    def all_scenarios(self) -> dict[str, dict[str, Any]]:
        return {**self.scenarios(), **self.sensitivity_scenarios()}

    def learner_keys(self, label: str | None = None) -> dict:
        """The ``learner`` keys of a method's runs (an ablation variant's over them), the same on
        every scenario: every point of a sweep, its centre included, trains at one budget."""
        return {**self.learner, **self.variants().get(label, {}).get("learner", {})}

    def seeds_for(self, scenario_id: str) -> tuple[int, ...]:
        """Training seeds of a learned method on a scenario: sweep_seeds off the default one."""
        return self.train_seeds if scenario_id == "default" or not self.sweep_seeds else self.sweep_seeds

    def jobs(self) -> list[dict[str, Any]]:
        """One row per evaluation job: method, scenario, seed (heuristics: seed 0 only)."""
        rows = []
        sens_methods = set(self.sensitivity.get("methods", []))
        for scen_id, scen in self.all_scenarios().items():
            sensitivity = scen["sweep"].startswith("sensitivity:")
            swept = scen["sweep"] != "default" and not sensitivity
            for method in self.methods:
                if sensitivity and method not in sens_methods:
                    continue
                trains = registry.BUILTIN[method].trains
                if swept and trains and method not in self.sweep_learners:
                    continue
                seeds = self.seeds_for(scen_id) if trains else (0,)
                rows += [{"method": method, "scenario": scen_id, "seed": s} for s in seeds]
        for name in self.plugin_policies():  # plug-ins: every non-sensitivity scenario, as a heuristic
            rows += [{"method": name, "scenario": s, "seed": 0} for s in self.scenarios()]
        for name in self.learned_plugins():  # learned plug-ins: the default scenario, and the sweeps if listed
            swept = name in self.sweep_learners
            rows += [{"method": name, "scenario": sid, "seed": s} for sid in self.scenarios()
                     if sid == "default" or swept for s in self.seeds_for(sid)]
        for name in self.variants():  # ablation variants: the default scenario, every training seed
            rows += [{"method": name, "scenario": "default", "seed": s} for s in self.train_seeds]
        return rows


def json_schema() -> dict[str, Any]:
    """The pipeline schema, with the scenario, learner and PPO keys and their bounds."""
    schema = fieldspec.json_schema(PipelineConfig)
    props = schema["properties"]
    props["scenario"] = {**fieldspec.json_schema(EnvConfig), "description": props["scenario"]["description"],
                         "default": {}}
    for key in ("learner", "ppo"):
        cls = PPOConfig if key == "ppo" else LearnerConfig
        sub = fieldspec.json_schema(cls)
        sub["properties"].pop("encoder", None)  # fixed by the method name
        sub["properties"].pop("replay", None)
        if key == "learner":  # the speed knobs ride in the same block (algorithms.speed)
            sub["properties"].update(fieldspec.json_schema(SpeedConfig)["properties"])
        props[key] = {**sub, "description": props[key]["description"], "default": {}}
    env_props = fieldspec.json_schema(EnvConfig)["properties"]
    props["sweeps"] = {
        "type": "object", "additionalProperties": False, "description": props["sweeps"]["description"],
        "default": props["sweeps"]["default"],
        "properties": {k: {"type": "array", "minItems": 1, "items": {k2: v for k2, v in env_props[k].items()
                                                                     if k2 not in ("description", "default")}}
                       for k in SWEEP_KEYS},
    }
    props["sensitivity"] = {
        "type": "object", "additionalProperties": False, "description": props["sensitivity"]["description"],
        "default": {},
        "properties": {
            "methods": {"type": "array", "items": {"type": "string", "enum": list(ALL_METHODS)}},
            "sweeps": {"type": "array", "items": {
                "type": "object", "additionalProperties": False, "required": ["key", "values"],
                "properties": {"key": {"type": "string", "enum": list(SENSITIVITY_KEYS)},
                               "values": {"type": "array", "minItems": 1, "items": {"type": "number"}}}}},
        },
    }
    # the Python checks' rules on names and lists, so `snakemake -n` refuses them too
    props["name"]["pattern"] = rf"^(?!\.\.?$){NAME_RE.pattern}$"
    for key in ("methods", "train_seeds", "sweep_seeds", "sweep_learners"):
        props[key]["uniqueItems"] = True
    for axis in props["sweeps"]["properties"].values():
        axis["uniqueItems"] = True
    sens = props["sensitivity"]["properties"]
    sens["methods"]["uniqueItems"] = True
    sens["sweeps"]["items"]["properties"]["values"]["uniqueItems"] = True
    props["grid"] = {
        "type": "object", "additionalProperties": False, "description": props["grid"]["description"], "default": {},
        "properties": {k: {"type": "array", "minItems": 2, "uniqueItems": True,
                           "items": {k2: v for k2, v in env_props[k].items() if k2 not in ("description", "default")}}
                       for k in env_props},
    }
    props["plugins"] = {
        "type": "array", "description": props["plugins"]["description"], "default": [],
        "items": {"type": "object", "additionalProperties": False, "required": ["name"],
                  "oneOf": [{"required": ["policy"]}, {"required": ["benchmarl"]}],
                  "properties": {"name": {"type": "string", "pattern": props["name"]["pattern"],
                                          "not": {"enum": list(ALL_METHODS)}},
                                 "policy": {"type": "string", "pattern": ":"},
                                 "train": {"type": "string", "pattern": ":"},
                                 "benchmarl": {"type": "string", "enum": list(BENCHMARL_ALGORITHMS)},
                                 "options": {"type": "object"}}},
    }
    learner_schema = {k: v for k, v in props["learner"].items() if k != "description"}
    props["ablations"] = {
        "type": "array", "description": props["ablations"]["description"], "default": [],
        "items": {"type": "object", "additionalProperties": False, "required": ["name", "method"],
                  # a variant must change something: learner keys or env keys
                  "anyOf": [{"required": [part], "properties": {part: {"minProperties": 1}}}
                            for part in ("learner", "env")],
                  "properties": {"name": {"type": "string", "pattern": props["name"]["pattern"],
                                          "not": {"enum": list(ALL_METHODS)}},
                                 "method": {"type": "string", "enum": list(LEARNERS)},
                                 "learner": learner_schema,
                                 "env": {k: v for k, v in props["scenario"].items() if k != "description"}}},
    }
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["description"] = "Config of the multi-AUV search benchmark pipeline (generated; do not edit)."
    return schema


def schema_text() -> str:
    header = "# Generated by `python -m runner.pipeline_config --write-schema` from the Python configs.\n"
    return header + yaml.safe_dump(json_schema(), sort_keys=False, width=100)


def merge_configs(*layers: Mapping[str, Any]) -> dict[str, Any]:
    """Snakemake's ``--configfile`` merge: nested mappings key by key, anything else replaced."""
    out: dict[str, Any] = {}
    for layer in layers:
        for key, value in layer.items():
            out[key] = (merge_configs(out[key], value) if isinstance(value, Mapping) and isinstance(out.get(key), Mapping)
                        else value)
    return out


def load(path: str | Path, overrides: Mapping[str, Any] | None = None) -> PipelineConfig:
    values = yaml.safe_load(Path(path).read_text()) or {}
    values = copy.deepcopy({**values, **(overrides or {})})
    return PipelineConfig.from_mapping(values)


def main() -> None:
    parser = argparse.ArgumentParser(description="Validate a pipeline config or write config/schema.yaml.")
    parser.add_argument("--write-schema", action="store_true")
    parser.add_argument("--check", nargs="*", default=[], help="config files to validate")
    args = parser.parse_args()
    if args.write_schema:
        SCHEMA_PATH.write_text(schema_text())
        print(f"wrote {SCHEMA_PATH}")
    for path in args.check:
        cfg = load(path)
        print(f"{path}: valid ({len(cfg.jobs())} evaluation jobs)")


if __name__ == "__main__":
    main()
