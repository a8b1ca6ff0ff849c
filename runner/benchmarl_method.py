"""BenchMARL's algorithms as methods of the pipeline: ``plugins: [{name: mappo, benchmarl: mappo}]``.

Each is a learned plug-in (runner/plugin_training.py): trained by BenchMARL 1.5 on TorchRL
(``runner.benchmarl_task``: our env, observations and state flattened) for exactly the
learners' budget in environment steps, through the job's counted env, then scored by our
evaluator on the test seeds like every method. BenchMARL's own configuration of the
algorithm, its models (MLPs) and experiment is kept, except what the budget and this
machine fix: CPU devices, one env, ``max_n_frames`` = the budget, a collection of one
episode per iteration (off-policy) or of up to ten episodes (on-policy, the largest that
divides the budget), off-policy updates on the learners' schedule (one optimiser step of
their batch size every ``update_every`` steps), no BenchMARL evaluation, logging or checkpoints (our periodic
validation runs instead, on the learners' schedule). ``options`` overrides any
ExperimentConfig field (``{experiment: {lr: 1e-4}}``) or algorithm field
(``{algorithm: {...}}``). Needs the ``[benchmarl]`` extra.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import torch

from runner.methods import BENCHMARL_ALGORITHMS

try:  # the optional extra
    from benchmarl.experiment.callback import Callback
    from torchrl.envs import PettingZooWrapper

    from runner.benchmarl_task import AUVSearchClass, FlatObservations
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("runner.benchmarl_method needs BenchMARL: pip install -e '.[benchmarl]'") from err

# the trained policy as what rebuilds it: BenchMARL's configs and the policy's state dict, in the
# project's hashed checkpoint format (runner.files: tensors and plain data, loaded weights_only);
# loading builds the policy module anew from the configs and never unpickles an object
POLICY_FILE = "benchmarl_policy.pt"
SIZE, NONE = "__torch_size__", "__none__"  # a state dict's shape and empty entries (TorchRL keeps some)


def _algorithm_config(name: str):
    import benchmarl.algorithms as algorithms

    classes = {"mappo": algorithms.MappoConfig, "ippo": algorithms.IppoConfig, "masac": algorithms.MasacConfig,
               "isac": algorithms.IsacConfig, "maddpg": algorithms.MaddpgConfig, "iddpg": algorithms.IddpgConfig}
    if name not in classes:
        raise ValueError(f"benchmarl: one of {list(BENCHMARL_ALGORITHMS)}, got {name!r}")
    return classes[name].get_from_yaml()


def _set_fields(obj: Any, values: dict[str, Any], where: str) -> None:
    known = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"options.{where}: unknown key(s) {unknown} of BenchMARL's {type(obj).__name__}")
    for key, value in values.items():  # a value of another type than BenchMARL's default is refused here
        default = getattr(obj, key)
        numbers = (int, float)
        ok = (default is None or value is None
              or (isinstance(default, bool) and isinstance(value, bool))
              or (not isinstance(default, bool) and isinstance(default, numbers) and isinstance(value, numbers)
                  and not isinstance(value, bool) and (isinstance(default, float) or isinstance(value, int)))
              or (isinstance(default, str) and isinstance(value, str))
              or (isinstance(default, (list, tuple)) and isinstance(value, (list, tuple)))
              or not isinstance(default, (bool, int, float, str, list, tuple)))
        if not ok:
            raise ValueError(f"options.{where}.{key}: {value!r} is a {type(value).__name__}, where BenchMARL's "
                             f"{type(obj).__name__} takes a {type(default).__name__} (default {default!r})")
    for key, value in values.items():
        setattr(obj, key, value)


def _frames_per_batch(job, on_policy: bool) -> int:
    steps, episodes = job.env_config.max_cycles, job.env_steps // job.env_config.max_cycles
    if not on_policy:
        return steps
    per_batch = max(k for k in range(1, 11) if episodes % k == 0)
    return per_batch * steps


class CountedTask(AUVSearchClass):
    """The BenchMARL task whose envs are the job's counted ones (module-level, so BenchMARL can
    pickle the task as it does)."""

    def __init__(self, name: str, config: dict, job):
        super().__init__(name, config)
        self.job = job

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        job = self.job
        return lambda: PettingZooWrapper(env=FlatObservations(job.make_env()), categorical_actions=True,
                                         device=device, seed=seed, return_state=True, use_mask=False)


class Validation(Callback):
    """Our periodic validation on the learners' schedule, between BenchMARL's iterations."""

    def __init__(self, job):
        super().__init__()
        self.job, self.next_at = job, job.validate_every

    def on_batch_collected(self, batch) -> None:
        job = self.job
        if job.validate_every and job.steps_used >= self.next_at:
            job.validate(BenchMARLPolicy(module=self.experiment.policy))
            while self.next_at <= job.steps_used:
                self.next_at += job.validate_every


class BenchMARLPolicy:
    """A trained BenchMARL policy as an evaluation policy of ours (deterministic actions)."""

    group = "auv"

    def __init__(self, folder: str | Path | None = None, module: torch.nn.Module | None = None):
        if module is None:
            module = load_policy(Path(folder) / POLICY_FILE)
        self.policy = module

    def reset(self, env, seed=None) -> None:
        self.env = env

    @torch.no_grad()
    def act(self, obs: dict) -> dict:
        from tensordict import TensorDict
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        names = self.env.possible_agents
        x = torch.as_tensor(np.stack([obs[a].reshape(-1) for a in names]), dtype=torch.float32)
        td = TensorDict({self.group: TensorDict({"observation": x}, batch_size=[len(names)])}, batch_size=[])
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            out = self.policy(td)
        a = out[self.group, "action"].numpy().astype(np.float32)
        return {n: a[i] for i, n in enumerate(names)}


def _experiment(task, record: dict, save_folder: str):
    """BenchMARL's Experiment of a saved record's configs (what builds its policy module)."""
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    algorithm = _algorithm_config(record["algorithm"])
    _set_fields(algorithm, record["algorithm_config"], "algorithm_config")
    exp = ExperimentConfig.get_from_yaml()
    _set_fields(exp, {**record["experiment"], "save_folder": save_folder}, "experiment")
    models = [MlpConfig.get_from_yaml(), MlpConfig.get_from_yaml()]
    for model, fields in zip(models, (record["model_config"], record["critic_model_config"])):
        _set_fields(model, fields, "model_config")
    return Experiment(task=task, algorithm_config=algorithm, model_config=models[0], critic_model_config=models[1],
                      seed=record["seed"], config=exp)


def check_options(algorithm_name: str, options: dict[str, Any], where: str = "options") -> None:
    """A BenchMARL plug-in's options, checked as training would apply them (names and types), at once."""
    from benchmarl.experiment import ExperimentConfig

    options = dict(options)
    options.pop("algorithm", None)
    try:
        _set_fields(_algorithm_config(algorithm_name), options.pop("algorithm_config", {}), "algorithm_config")
        _set_fields(ExperimentConfig.get_from_yaml(), options.pop("experiment", {}), "experiment")
    except ValueError as err:
        raise ValueError(f"{where.removesuffix('.options')}.{err}") from None
    if options:
        raise ValueError(f"{where}: unknown key(s) {sorted(options)}; known: algorithm_config, experiment")


def _plain_fields(obj: Any) -> dict[str, Any]:
    """A BenchMARL config's fields that are plain data (a class, such as a model's layer type, is
    rebuilt from BenchMARL's own defaults, which training did not change)."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None or isinstance(value, (bool, int, float, str)) or (
                isinstance(value, (list, tuple)) and all(isinstance(v, (bool, int, float, str)) for v in value)):
            out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def save_policy(path: Path, experiment, algorithm_name: str, env_config: dict, seed: int) -> None:
    """The trained policy as its configs and state dict (runner.files.save_checkpoint)."""
    from runner.files import save_checkpoint

    save_checkpoint(path, {
        "kind": "benchmarl", "algorithm": algorithm_name, "env": env_config, "seed": seed,
        "algorithm_config": _plain_fields(experiment.algorithm_config),
        "experiment": {k: v for k, v in _plain_fields(experiment.config).items() if k != "save_folder"},
        "model_config": _plain_fields(experiment.model_config),
        "critic_model_config": _plain_fields(experiment.critic_model_config),
        "policy": {k: _plain_entry(k, v) for k, v in experiment.policy.state_dict().items()},
    })


def _plain_entry(key: str, value: Any) -> Any:
    """A state dict entry as the checkpoint format holds it: tensors as they are, TorchRL's shape
    and empty entries marked, anything else refused (it would need unpickling to load)."""
    if isinstance(value, torch.Tensor):
        return value.detach().cpu()
    if isinstance(value, torch.Size):
        return {SIZE: list(value)}
    if value is None:
        return {NONE: True}
    raise TypeError(f"BenchMARL policy state {key!r}: a {type(value).__name__}, which the policy file cannot hold")


def _live_entry(value: Any) -> Any:
    if isinstance(value, dict):
        return torch.Size(value[SIZE]) if SIZE in value else None
    return value


def load_policy(path: Path) -> torch.nn.Module:
    """The policy module a saved record rebuilds: BenchMARL builds it from the record's configs on
    the record's task, then takes the saved weights; a file of another kind is refused in one line."""
    import tempfile

    from runner.benchmarl_task import AUVSearchTask
    from runner.files import load_checkpoint

    record = load_checkpoint(path)  # the hash checked, weights_only: a planted object is refused
    if not isinstance(record, dict) or record.get("kind") != "benchmarl":
        raise ValueError(f"{path}: not a BenchMARL policy record (a trained BenchMARL method's {POLICY_FILE})")
    with tempfile.TemporaryDirectory() as tmp:
        experiment = _experiment(AUVSearchTask.AUV_SEARCH.get_task(record["env"]), record, tmp)
        experiment.policy.load_state_dict({k: _live_entry(v) for k, v in record["policy"].items()})
    return experiment.policy


def train(job) -> None:
    """Train BenchMARL's ``job.options['algorithm']`` for ``job.env_steps`` steps; save its policy."""
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    options = copy.deepcopy(job.options)
    algorithm = _algorithm_config(options.pop("algorithm"))
    _set_fields(algorithm, options.pop("algorithm_config", {}), "algorithm_config")
    exp = ExperimentConfig.get_from_yaml()
    on_policy = algorithm.on_policy()
    frames = _frames_per_batch(job, on_policy)
    exp.sampling_device = exp.train_device = exp.buffer_device = "cpu"
    exp.max_n_frames, exp.max_n_iters = job.env_steps, None
    if on_policy:
        exp.on_policy_collected_frames_per_batch, exp.on_policy_n_envs_per_worker = frames, 1
        exp.on_policy_minibatch_size = min(exp.on_policy_minibatch_size, frames)
    else:
        exp.off_policy_collected_frames_per_batch, exp.off_policy_n_envs_per_worker = frames, 1
        exp.off_policy_init_random_frames = min(exp.off_policy_init_random_frames, job.env_steps // 2)
        # the learners' update schedule and minibatch: one update of batch_size every update_every steps
        every = int(job.learner.get("update_every", 5))
        exp.off_policy_n_optimizer_steps = max(1, frames // every)
        exp.off_policy_train_batch_size = int(job.learner.get("batch_size", exp.off_policy_train_batch_size))
    exp.evaluation, exp.loggers, exp.create_json, exp.checkpoint_interval, exp.render = False, [], False, 0, False
    exp.save_folder = str(job.checkpoint_dir)
    _set_fields(exp, options.pop("experiment", {}), "experiment")
    if options:
        raise ValueError(f"options: unknown key(s) {sorted(options)}; known: algorithm_config, experiment")

    task = CountedTask("AUV_SEARCH", dataclasses.asdict(job.env_config), job)

    experiment = Experiment(task=task, algorithm_config=algorithm, model_config=MlpConfig.get_from_yaml(),
                            critic_model_config=MlpConfig.get_from_yaml(), seed=job.seed, config=exp,
                            callbacks=[Validation(job)])
    experiment.run()
    save_policy(job.out_dir / POLICY_FILE, experiment, job.options["algorithm"], dataclasses.asdict(job.env_config),
                job.seed)
