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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

import fieldspec
from algorithms.config import LearnerConfig
from algorithms.speed import SpeedConfig
from baselines.ppo import PPOConfig
from benchmark.config import EnvConfig
from fieldspec import spec
from runner import methods as registry
from runner.config_checks import NAME_RE, SENSITIVITY_KEYS, SWEEP_KEYS, check, learner_configs
from runner.methods import ALL_METHODS, BENCHMARL_ALGORITHMS, LEARNED, LEARNERS, Method
from runner.scenario_grid import ScenarioGrid

__all__ = ["LEARNERS", "SENSITIVITY_KEYS", "SWEEP_KEYS", "PipelineConfig", "learner_configs", "load",
           "merge_configs", "json_schema", "schema_text"]  # what other modules import from here

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "config" / "schema.yaml"


# Keys that change what the paper's method is (its networks' inputs, its loss, its sampling)
# rather than a setting the paper leaves open; an ablation setting one is labelled so.
METHOD_KEYS = frozenset({"critic_reads_obs", "target_noise", "critic_loss"})
# Env keys that change what the agents observe, rather than the scenario.
OBSERVATION_KEYS = frozenset({"obs_pose", "obs_size"})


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


@dataclass(frozen=True)
class PipelineConfig(ScenarioGrid, fieldspec.Config):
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
                                    "learner of S seeds: it cuts the job count, and buys little time per core (perf/seeds.py "
                                    "measures it), so it is off by default")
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
        check(self)  # runner/config_checks.py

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

    def learner_keys(self, label: str | None = None) -> dict:
        """The ``learner`` keys of a method's runs (an ablation variant's over them), the same on
        every scenario: every point of a sweep, its centre included, trains at one budget."""
        return {**self.learner, **self.variants().get(label, {}).get("learner", {})}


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
