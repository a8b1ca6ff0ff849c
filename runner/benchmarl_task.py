"""``auv_search_v2`` as a BenchMARL task, so BenchMARL's algorithms (MAPPO, IPPO, MADDPG,
MASAC, ...) train on it through TorchRL: an independent implementation beside ours.

Optional: ``pip install -e '.[benchmarl]'`` (BenchMARL, TorchRL, TensorDict; the CPU torch
stays). Usage::

    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from runner.benchmarl_task import AUVSearchTask

    task = AUVSearchTask.AUV_SEARCH.get_task({"n_agents": 6})   # any EnvConfig keys
    Experiment(task=task, algorithm_config=MaddpgConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

The env is ours unchanged but for one wrapper: BenchMARL's MLPs read flat vectors, so
each AUV's ``(C, L_o, L_o)`` observation and the ``(4, H, W)`` global state (which
BenchMARL's centralised critics read, as ours do) are flattened. All AUVs form one group,
``auv``. The task's config is a mapping of EnvConfig keys, validated as everywhere else.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Callable

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv

try:  # the optional extra
    from benchmarl.environments.common import Task, TaskClass
    from benchmarl.experiment.callback import Callback
    from torchrl.envs import EnvBase, PettingZooWrapper
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError("runner.benchmarl_task needs BenchMARL: pip install -e '.[benchmarl]'") from err


CONF_DIR = Path(__file__).resolve().parent / "benchmarl_conf"  # the task's YAML, as BenchMARL's own tasks ship it


class FlatObservations(BaseParallelWrapper):
    """Observations and the global state as flat float32 vectors."""

    def __init__(self, env: AUVSearchEnv):
        super().__init__(env)
        shape = env.observation_space(env.possible_agents[0]).shape
        self._obs = spaces.Box(0.0, 1.0, shape=(int(np.prod(shape)),), dtype=np.float32)
        self.state_space = spaces.Box(0.0, 1.0, shape=(int(np.prod(env.state_space.shape)),), dtype=np.float32)
        low = env.observation_space(env.possible_agents[0]).low.min()
        if low < 0:  # pose planes hold cos/sin in [-1, 1]
            self._obs = spaces.Box(-1.0, 1.0, shape=self._obs.shape, dtype=np.float32)

    def observation_space(self, agent):
        return self._obs

    def _flat(self, obs: dict) -> dict:
        return {a: np.asarray(o, dtype=np.float32).reshape(-1) for a, o in obs.items()}

    @staticmethod
    def _numeric(infos: dict) -> dict:
        """TorchRL wants flat numeric infos: the fleet's metrics, None (undefined yet) as NaN."""
        return {a: {k: np.float32(np.nan if v is None else v) for k, v in info.get("metrics", {}).items()}
                for a, info in infos.items()}

    def reset(self, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._flat(obs), self._numeric(infos)

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._flat(obs), rewards, terms, truncs, self._numeric(infos)

    def state(self) -> np.ndarray:
        return self.env.state().reshape(-1).astype(np.float32)


class AUVSearchClass(TaskClass):
    """The BenchMARL task class of ``auv_search_v2``; ``config`` holds EnvConfig keys."""

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device) -> Callable[[], EnvBase]:
        cfg = EnvConfig.from_mapping(copy.deepcopy(dict(self.config)))
        return lambda: PettingZooWrapper(env=FlatObservations(AUVSearchEnv(cfg)), categorical_actions=True,
                                         device=device, seed=seed, return_state=True, use_mask=False)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return EnvConfig.from_mapping(dict(self.config)).max_cycles

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def state_spec(self, env: EnvBase):
        from torchrl.data import Composite

        if self.name == "AUV_SEARCH_NO_STATE":
            return None
        return Composite({"state": env.observation_spec["state"].clone()}) if "state" in env.observation_spec \
            else None

    def action_mask_spec(self, env: EnvBase):
        return None

    def observation_spec(self, env: EnvBase):
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for key in list(spec[group].keys()):
                if key != "observation":
                    del spec[group][key]
        if "state" in spec.keys():
            del spec["state"]
        return spec

    def info_spec(self, env: EnvBase):
        return None

    def action_spec(self, env: EnvBase):
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "auv_search"


class AUVSearchTask(Task):
    """BenchMARL's enum of this environment's tasks, each configured by EnvConfig keys.

    ``AUV_SEARCH``: centralised critics read the global state (BenchMARL's choice when a
    task has one). ``AUV_SEARCH_NO_STATE``: the same env without a state, so they read every
    agent's observation, as the MADDPG paper's critic and ours (``encoder=mlp``) do.
    """

    AUV_SEARCH = None
    AUV_SEARCH_NO_STATE = None

    @staticmethod
    def associated_class():
        return AUVSearchClass

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with the config of its YAML (``runner/benchmarl_conf/task/auv_search/<task>.yaml``,
        shipped as BenchMARL's own tasks ship theirs), or of ``path``."""
        from benchmarl.environments.common import _read_yaml_config

        path = path or str(CONF_DIR / "task" / "auv_search" / f"{self.name.lower()}.yaml")
        config = _read_yaml_config(path)
        return self.get_task(config=AuvSearchTaskConfig(**config).__dict__)


# BenchMARL's TaskConfig of this task: the EnvConfig fields, typed and defaulted as there
# (BenchMARL type-checks a task's YAML against it and Hydra's ConfigStore holds it).
AuvSearchTaskConfig = dataclasses.make_dataclass(
    "AuvSearchTaskConfig",
    [(f.name, f.type, dataclasses.field(default=f.default)) for f in dataclasses.fields(EnvConfig)],
)


SEARCH_METRICS = ("exploration_rate", "uncertainty", "targets_detected", "detected_cells", "detection_recall")


def episode_metrics(rollout, group: str = "auv") -> dict[str, float]:
    """The fleet's metrics at the end of an evaluation rollout (its first done, or its last
    step): what the env's info carries, the same for every AUV of the group."""
    done = rollout.get(("next", "done")).reshape(rollout.batch_size[0], -1).any(-1).nonzero()
    last = int(done[0, 0]) if done.numel() else rollout.batch_size[0] - 1
    info = rollout.get(("next", group, "info"))
    return {k: float(info.get(k)[last].float().mean()) for k in SEARCH_METRICS if k in info.keys()}


class SearchMetrics(Callback):
    """A BenchMARL callback that logs f1, f2, targets found, f3 and recall of every evaluation
    (``eval/auv/<metric>``, the mean over its rollouts) beside BenchMARL's reward: pass
    ``callbacks=[SearchMetrics()]`` to ``Experiment``."""

    last: dict[str, float] = {}

    def on_evaluation_end(self, rollouts) -> None:
        per_rollout = [episode_metrics(r) for r in rollouts]
        if not per_rollout:
            return
        self.last = {f"eval/auv/{k}": float(np.mean([m[k] for m in per_rollout])) for k in per_rollout[0]}
        self.experiment.logger.log(self.last, step=self.experiment.n_iters_performed)


def search_metrics_callback() -> SearchMetrics:
    """:class:`SearchMetrics`, for ``Experiment(callbacks=[...])``."""
    return SearchMetrics()


def register() -> None:
    """Make BenchMARL (its task registry, type checks and Hydra's config store) know the
    tasks ``auv_search/auv_search`` and ``auv_search/auv_search_no_state``."""
    import benchmarl.environments as environments

    for task in AUVSearchTask:
        full = f"auv_search/{task.name.lower()}"
        environments.task_config_registry[full] = task
        environments._task_class_registry[full.replace("/", "_")] = AuvSearchTaskConfig
    try:
        from hydra.core.config_store import ConfigStore

        store = ConfigStore.instance()
        for task in AUVSearchTask:
            store.store(name=f"auv_search_{task.name.lower()}_config", group="task",
                        node=AuvSearchTaskConfig)
    except ImportError:  # pragma: no cover - hydra comes with BenchMARL
        pass


register()
