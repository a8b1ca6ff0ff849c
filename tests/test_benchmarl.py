"""auv_search_v2 as a BenchMARL task: one of BenchMARL's algorithms trains on it."""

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


def _regularised_experiment(tmp_path, task, policy_reg):
    import dataclasses

    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment
    from benchmarl.models.mlp import MlpConfig

    from studies.benchmarl.regularised_maddpg import RegularisedMaddpgConfig

    torch.set_num_threads(1)
    algorithm = RegularisedMaddpgConfig(**dataclasses.asdict(MaddpgConfig.get_from_yaml()), policy_reg=policy_reg)
    return Experiment(task=task, algorithm_config=algorithm, model_config=MlpConfig.get_from_yaml(),
                      critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=_experiment_config(tmp_path))


def test_the_regularised_maddpg_adds_exactly_its_term_to_benchmarls_actor_loss(tmp_path):
    import torch
    from torchrl.objectives import DDPGLoss

    from studies.benchmarl.regularised_maddpg import RegularisedDDPGLoss
    from runner.benchmarl_task import AUVSearchTask

    task = AUVSearchTask.AUV_SEARCH.get_task({"n_agents": 2, "max_cycles": 20})
    experiment = _regularised_experiment(tmp_path, task, policy_reg=0.5)
    experiment.run()
    loss = experiment.losses["auv"]
    assert isinstance(loss, RegularisedDDPGLoss) and experiment.n_iters_performed == 2
    batch = experiment.replay_buffers["auv"].sample().to_tensordict()
    batch = experiment.algorithm.process_batch("auv", batch)
    plain = DDPGLoss.loss_actor(loss, batch)[0]  # TorchRL's own actor loss on the same modules
    with loss.actor_network_params.to_module(loss.actor_network):
        param = loss.actor_network(batch.select(*loss.actor_in_keys, strict=False).detach())["auv", "param"]
    torch.testing.assert_close(loss.loss_actor(batch)[0], plain + 0.5 * param.pow(2).mean())
    loss.policy_reg = 0.0
    torch.testing.assert_close(loss.loss_actor(batch)[0], plain)


def test_the_stateless_task_gives_maddpg_a_critic_on_the_observations(tmp_path):
    from runner.benchmarl_task import AUVSearchTask

    cfg = {"n_agents": 2, "max_cycles": 20}
    sizes = {}
    for name in ("AUV_SEARCH", "AUV_SEARCH_NO_STATE"):
        (tmp_path / name).mkdir()
        experiment = _regularised_experiment(tmp_path / name, getattr(AUVSearchTask, name).get_task(cfg), 0.0)
        params = experiment.losses["auv"].value_network_params
        sizes[name] = (experiment.algorithm.state_spec is None, sum(p.numel() for p in params.values(True, True)))
    # a 256-unit first layer on (obs + action) x 2 AUVs against one on the (4, 10, 10) state + 2 actions
    obs = 8 * 7 * 7
    assert sizes["AUV_SEARCH_NO_STATE"][0] and not sizes["AUV_SEARCH"][0]
    assert sizes["AUV_SEARCH_NO_STATE"][1] - sizes["AUV_SEARCH"][1] == 256 * (2 * (obs + 1) - (400 + 2))


def test_own_q_ascends_each_agents_own_critic_with_the_others_replayed_actions(tmp_path):
    """openai/maddpg's actor objective, checked against a loop over agents."""
    import dataclasses

    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment
    from benchmarl.models.mlp import MlpConfig

    from studies.benchmarl.regularised_maddpg import RegularisedMaddpgConfig
    from runner.benchmarl_task import AUVSearchTask

    torch.set_num_threads(1)
    exp = _experiment_config(tmp_path)
    exp.share_policy_params = False
    algorithm = RegularisedMaddpgConfig(**{**dataclasses.asdict(MaddpgConfig.get_from_yaml()),
                                           "share_param_critic": False}, policy_reg=0.0, own_q=True)
    task = AUVSearchTask.AUV_SEARCH_NO_STATE.get_task({"n_agents": 3, "max_cycles": 20})
    experiment = Experiment(task=task, algorithm_config=algorithm, model_config=MlpConfig.get_from_yaml(),
                            critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=exp)
    experiment.run()
    loss = experiment.losses["auv"]
    batch = experiment.algorithm.process_batch("auv", experiment.replay_buffers["auv"].sample().to_tensordict())
    with loss.actor_network_params.to_module(loss.actor_network):
        current = loss.actor_network(batch.select(*loss.actor_in_keys, strict=False).detach())["auv", "action"]
    replayed = batch["auv", "action"]
    assert not torch.allclose(current, replayed)
    own = []
    for i in range(3):
        joint = replayed.clone()
        joint[:, i] = current[:, i]
        td = batch.select(("auv", "observation")).clone()
        td["auv", "action"] = joint
        with loss.value_network_params.to_module(loss.value_network):
            own.append(loss.value_network(td)["auv", "state_action_value"][:, i, 0])
    expected = -torch.stack(own, dim=1).mean()
    torch.testing.assert_close(loss.loss_actor(batch)[0], expected)
    loss.own_q = False  # BenchMARL's objective: every action current, the mean of every Q
    assert not torch.allclose(loss.loss_actor(batch)[0], expected)


def test_a_negative_policy_reg_is_refused():
    import dataclasses

    from benchmarl.algorithms import MaddpgConfig

    from studies.benchmarl.regularised_maddpg import RegularisedMaddpgConfig

    with pytest.raises(ValueError, match="policy_reg"):
        RegularisedMaddpgConfig(**dataclasses.asdict(MaddpgConfig.get_from_yaml()), policy_reg=-1.0)


def test_benchmarls_three_entry_points_load_the_task(tmp_path):
    """get_from_yaml (the YAML shipped as BenchMARL's own tasks ship theirs), Benchmark, and
    Hydra's `python -m benchmarl.run task=auv_search/auv_search`, each for one tiny iteration."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.benchmark import Benchmark
    from benchmarl.models.mlp import MlpConfig

    from benchmark.config import EnvConfig
    from runner.benchmarl_task import AUVSearchTask

    torch.set_num_threads(1)
    task = AUVSearchTask.AUV_SEARCH.get_from_yaml()
    assert task.config == {k: getattr(EnvConfig(), k) for k in task.config}  # every key at its default
    task.config.update(n_agents=2, max_cycles=20)
    exp = _experiment_config(tmp_path)
    exp.max_n_iters = 1
    benchmark = Benchmark(algorithm_configs=[MaddpgConfig.get_from_yaml()], tasks=[task], seeds={0},
                          model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                          experiment_config=exp)
    benchmark.run_sequential()
    root = Path(__file__).resolve().parents[1]
    args = ["algorithm=mappo", "task=auv_search/auv_search", "task.n_agents=2", "task.max_cycles=20",
            "experiment.max_n_iters=1", "experiment.loggers=[]", "experiment.on_policy_collected_frames_per_batch=40",
            "experiment.on_policy_n_envs_per_worker=1", "experiment.on_policy_minibatch_size=20",
            "experiment.on_policy_n_minibatch_iters=1", "experiment.evaluation=false",
            "experiment.checkpoint_at_end=false", "experiment.create_json=false", f"experiment.save_folder={tmp_path}",
            "experiment.train_device=cpu", "experiment.sampling_device=cpu", "experiment.buffer_device=cpu",
            f"hydra.run.dir={tmp_path / 'hydra'}"]
    done = subprocess.run([sys.executable, "-m", "benchmarl.run", *args], cwd=root, capture_output=True, text=True,
                          env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "mean return" in done.stderr + done.stdout


def test_benchmarls_evaluation_logs_the_search_metrics(tmp_path):
    import torch
    from benchmarl.algorithms import MaddpgConfig
    from benchmarl.experiment import Experiment
    from benchmarl.models.mlp import MlpConfig

    from runner.benchmarl_task import AUVSearchTask, search_metrics_callback

    torch.set_num_threads(1)
    exp = _experiment_config(tmp_path)
    exp.max_n_iters = 1
    exp.evaluation, exp.evaluation_interval, exp.evaluation_episodes = True, 40, 2
    exp.loggers = ["csv"]
    callback = search_metrics_callback()
    experiment = Experiment(task=AUVSearchTask.AUV_SEARCH.get_task({"n_agents": 2, "max_cycles": 20}),
                            algorithm_config=MaddpgConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
                            critic_model_config=MlpConfig.get_from_yaml(), seed=0, config=exp, callbacks=[callback])
    experiment.run()
    assert {"eval/auv/exploration_rate", "eval/auv/uncertainty", "eval/auv/targets_detected"} <= set(callback.last)
    assert 0.0 < callback.last["eval/auv/exploration_rate"] <= 1.0


def test_the_task_yamls_list_every_env_key_at_its_default():
    """They say they hold every EnvConfig key at its default; a key added to the env must appear."""
    import dataclasses
    from pathlib import Path

    import yaml

    from benchmark.config import EnvConfig

    defaults = {f.name: getattr(EnvConfig(), f.name) for f in dataclasses.fields(EnvConfig)}
    for path in (Path(__file__).resolve().parents[1] / "runner/benchmarl_conf/task/auv_search").glob("*.yaml"):
        keys = {k: v for k, v in yaml.safe_load(path.read_text()).items() if k != "defaults"}
        assert keys == defaults, path.name
