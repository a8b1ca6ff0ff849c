"""The pipeline config's cross-field checks (runner.pipeline_config.PipelineConfig.check): each
refuses bad input at once, in one message naming the field."""

from __future__ import annotations

import re
from typing import Any, Mapping

from algorithms.config import LearnerConfig
from algorithms.speed import SpeedConfig, split_learner_keys
from baselines.ppo import PPOConfig
from benchmark.config import EnvConfig
from runner.methods import ALL_METHODS, BENCHMARL_ALGORITHMS, LEARNED, LEARNERS

SWEEP_KEYS = ("n_agents", "auv_speed", "sonar_radius")
SENSITIVITY_KEYS = ("eta", "xi", "obs_size", "start_margin", "w_uncertainty", "w_exploration", "w_detection",
                    "w_collision", "w_boundary")
NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
ABLATION_KEYS = ("name", "method", "learner", "env")
PLUGIN_KEYS = ("name", "policy", "train", "options", "benchmarl")


def learner_configs(mapping: Mapping[str, Any], method: str | None = None) -> tuple[LearnerConfig, SpeedConfig]:
    """A ``learner:`` block as its learner and speed configs (a named method's, or the block's alone)."""
    learner, speed = split_learner_keys(mapping)
    cfg = LearnerConfig.for_method(method, **learner) if method else LearnerConfig.from_mapping(learner)
    return cfg, SpeedConfig.from_mapping(speed)


def is_path_component(name: Any) -> bool:
    """A name usable as one folder of results/ and reports/ (no separator, not . or ..)."""
    return isinstance(name, str) and bool(NAME_RE.fullmatch(name)) and name not in (".", "..")


def _unique(where: str, values: list) -> None:
    seen, repeated = set(), []
    for v in values:
        if v in seen and v not in repeated:
            repeated.append(v)
        seen.add(v)
    if repeated:
        raise ValueError(f"{where}: each entry must appear once; repeated: {repeated}")


def check(cfg) -> None:
    """Every rule of a PipelineConfig beyond its fields' own: cross-field checks, each naming its field."""
    _check_run(cfg)
    _check_lists(cfg)
    EnvConfig.from_mapping(cfg.scenario)
    check_grid(cfg)
    check_ablations(cfg)
    check_plugins(cfg)
    _check_sweep_learners(cfg)
    _check_sweeps(cfg)
    _check_schedule(cfg)
    _check_sensitivity(cfg)


def _check_run(cfg) -> None:
    """The run's name, its evaluation seeds and a study overlay's base."""
    if not is_path_component(cfg.name):
        raise ValueError(f"PipelineConfig.name: must be one path component of letters, digits, '.', '_' or "
                         f"'-' (it names results/<name>/ and reports/<name>/), got {cfg.name!r}")
    if cfg.evaluate_best and cfg.evaluate_on == "validation":
        raise ValueError("PipelineConfig.evaluate_best: the best policy is chosen on the validation seeds, so it "
                         "must be scored on the test seeds; set evaluate_on: test, or evaluate_best: false")
    if cfg.overlay_of and cfg.overlay_of != cfg.study:
        raise ValueError(f"PipelineConfig.overlay_of: this config is an overlay on the base config of "
                         f"studies/{cfg.overlay_of}/ (study: {cfg.overlay_of}); give that base first: "
                         f"--configfile studies/{cfg.overlay_of}/<base>.yaml THIS.yaml")


def _check_lists(cfg) -> None:
    """Lists whose entries must appear once, and the sweep seeds within the training seeds."""
    for field in ("methods", "train_seeds", "sweep_seeds", "sweep_learners"):
        _unique(f"PipelineConfig.{field}", list(getattr(cfg, field)))
    outside = [s for s in cfg.sweep_seeds if s not in cfg.train_seeds]
    if outside:
        raise ValueError(f"PipelineConfig.sweep_seeds: {outside} not among train_seeds {list(cfg.train_seeds)}; a "
                         "sweep's centre (the default scenario) must hold every seed its other points have")
    if cfg.batch_seeds and cfg.sweep_seeds and set(cfg.sweep_seeds) != set(cfg.train_seeds):
        raise ValueError("PipelineConfig.sweep_seeds: batch_seeds trains every train_seed in one job per scenario; "
                         "set sweep_seeds to [] (or to train_seeds), or batch_seeds: false")
    for key, values in cfg.sweeps.items():
        if isinstance(values, list):
            _unique(f"PipelineConfig.sweeps.{key}", values)
    if cfg.sensitivity:
        _unique("PipelineConfig.sensitivity.methods", list(cfg.sensitivity.get("methods", [])))
        for i, entry in enumerate(cfg.sensitivity.get("sweeps", [])):
            if isinstance(entry, dict) and isinstance(entry.get("values"), list):
                _unique(f"PipelineConfig.sensitivity.sweeps[{i}].values", entry["values"])


def _check_sweep_learners(cfg) -> None:
    """sweep_learners names learned methods: built-in ones or this config's plug-ins."""
    trained = [n for n, m in cfg.method_registry().items() if m.trains and m.base is None]
    unknown = [m for m in cfg.sweep_learners if m not in (*LEARNED, *trained)]
    if unknown:
        raise ValueError(f"PipelineConfig.sweep_learners: {unknown} not a learned method; built-in: {list(LEARNED)}"
                         + (f", this config's learned plug-ins: {[n for n in trained if n not in LEARNED]}"
                            if set(trained) - set(LEARNED) else ""))


def _check_sweeps(cfg) -> None:
    """Each sweep is an axis of the paper's Tables 3-5 with values that make valid scenarios."""
    for key, values in cfg.sweeps.items():
        if key not in SWEEP_KEYS:
            raise ValueError(f"PipelineConfig.sweeps.{key}: not a sweep axis; use one of {list(SWEEP_KEYS)}")
        if not isinstance(values, list) or not values:
            raise ValueError(f"PipelineConfig.sweeps.{key}: needs a non-empty list of values")
        for v in values:
            EnvConfig.from_mapping({**cfg.scenario, key: v})  # each value must make a valid scenario


def _check_schedule(cfg) -> None:
    """Snapshots before the end of training, test episodes inside the seed range, PPO's keys."""
    learner_cfg, _ = learner_configs(cfg.learner)
    late = [k for k in cfg.snapshot_episodes if k >= learner_cfg.episodes]
    if late:
        raise ValueError(f"PipelineConfig.snapshot_episodes: {late} not before the end of training (learner "
                         f"episodes {learner_cfg.episodes}); the last episode's policy is policy.pt")
    _unique("PipelineConfig.snapshot_episodes", list(cfg.snapshot_episodes))
    if cfg.first_test_episode + cfg.eval_episodes > 1_000_000:
        raise ValueError(f"PipelineConfig.first_test_episode: episodes {cfg.first_test_episode}.."
                         f"{cfg.first_test_episode + cfg.eval_episodes - 1} leave the seed range of 1,000,000")
    PPOConfig.from_mapping(cfg.ppo)


def _check_sensitivity(cfg) -> None:
    """The sensitivity sweeps: keys the paper leaves open, values that make valid scenarios."""
    if cfg.sensitivity:
        unknown = set(cfg.sensitivity) - {"methods", "sweeps"}
        if unknown:
            raise ValueError(f"PipelineConfig.sensitivity: unknown key(s) {sorted(unknown)}")
        for m in cfg.sensitivity.get("methods", []):
            if m not in cfg.methods:
                raise ValueError(f"PipelineConfig.sensitivity.methods: {m!r} is not among methods")
        for i, entry in enumerate(cfg.sensitivity.get("sweeps", [])):
            where = f"PipelineConfig.sensitivity.sweeps[{i}]"
            if not isinstance(entry, dict) or set(entry) != {"key", "values"}:
                raise ValueError(f"{where}: expected {{key: ..., values: [...]}}, got {entry!r}")
            if entry["key"] not in SENSITIVITY_KEYS:
                raise ValueError(f"{where}.key: not one of {list(SENSITIVITY_KEYS)}, got {entry['key']!r}")
            if not isinstance(entry["values"], list) or not entry["values"]:
                raise ValueError(f"{where}.values: needs a non-empty list")
            for v in entry["values"]:
                EnvConfig.from_mapping({**cfg.scenario, entry["key"]: v})


def check_ablations(cfg) -> None:
    names = [a.get("name") if isinstance(a, dict) else None for a in cfg.ablations]
    _unique("PipelineConfig.ablations[].name", [n for n in names if n is not None])
    for i, variant in enumerate(cfg.ablations):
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
        if method not in cfg.methods:
            raise ValueError(f"{where}.method: {method!r} is not among methods, so there is no base to compare with")
        for part in ("learner", "env"):
            if not isinstance(variant.get(part, {}), dict):
                raise ValueError(f"{where}.{part}: expected a mapping of keys")
        clash = set(variant.get("learner", {})) & {"encoder", "replay"}
        if clash:
            raise ValueError(f"{where}.learner: {sorted(clash)} are fixed by the method; choose another method")
        try:
            learner_configs({**cfg.learner, **variant.get("learner", {})}, method)
            EnvConfig.from_mapping({**cfg.scenario, **variant.get("env", {})})
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None
        if not variant.get("learner") and not variant.get("env"):
            raise ValueError(f"{where}: changes nothing (no learner or env keys)")


def check_grid(cfg) -> None:
    for key, values in cfg.grid.items():
        where = f"PipelineConfig.grid.{key}"
        if key not in EnvConfig.__dataclass_fields__:
            raise ValueError(f"{where}: not an EnvConfig key")
        if not isinstance(values, list) or len(values) < 2:
            raise ValueError(f"{where}: needs a list of at least two values")
        _unique(where, values)
    if cfg.grid and len(cfg.grid) < 2:
        raise ValueError("PipelineConfig.grid: a factorial grid crosses at least two keys (one key is a sweep)")
    for cell in cfg.grid_cells():
        EnvConfig.from_mapping({**cfg.scenario, **cell})  # every cell must be a valid scenario


def check_plugins(cfg) -> None:
    taken = set(ALL_METHODS) | {a.get("name") for a in cfg.ablations if isinstance(a, dict)}
    names = [p.get("name") if isinstance(p, dict) else None for p in cfg.plugins]
    _unique("PipelineConfig.plugins[].name", [n for n in names if n is not None])
    for i, plugin in enumerate(cfg.plugins):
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
