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

POLICY_FILE = "benchmarl_policy.pt"  # the trained policy module (torch.save of BenchMARL's policy)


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
            module = torch.load(Path(folder) / POLICY_FILE, weights_only=False)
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
    torch.save(experiment.policy, job.out_dir / POLICY_FILE)
