"""auv_search_v0 as a BenchMARL task: one of BenchMARL's algorithms trains on it."""

from __future__ import annotations

import pytest

pytest.importorskip("benchmarl")


def _experiment_config(tmp_path):
    from benchmarl.experiment import ExperimentConfig

    exp = ExperimentConfig.get_from_yaml()
    exp.sampling_device = exp.train_device = exp.buffer_device = "cpu"
    exp.max_n_iters = 2
    exp.off_policy_collected_frames_per_batch = 40
    exp.off_policy_n_envs_per_worker = 1
    exp.off_policy_n_optimizer_steps = 2
    exp.off_policy_train_batch_size = 16
    exp.off_policy_init_random_frames = 0
    exp.evaluation = False
    exp.loggers = []
    exp.create_json = False
    exp.checkpoint_interval = 0
    exp.render = False
    exp.save_folder = str(tmp_path)
    return exp


def test_benchmarl_maddpg_trains_on_the_task(tmp_path):
    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment
    from benchmarl.models.mlp import MlpConfig

    from runner.benchmarl_task import AUVSearchTask

    torch.set_num_threads(1)
    task = AUVSearchTask.AUV_SEARCH.get_task({"n_agents": 2, "max_cycles": 20})
    experiment = Experiment(task=task, algorithm_config=MaddpgConfig.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                            seed=0, config=_experiment_config(tmp_path))
    experiment.run()
    assert experiment.n_iters_performed == 2 and experiment.total_frames == 80
    group = experiment.group_map
    assert list(group) == ["auv"] and group["auv"] == ["auv_0", "auv_1"]


def test_the_task_refuses_a_bad_env_key():
    from runner.benchmarl_task import AUVSearchTask

    task = AUVSearchTask.AUV_SEARCH.get_task({"n_agentz": 2})
    with pytest.raises(ValueError, match="n_agentz"):
        task.get_env_fun(1, True, 0, "cpu")
