"""A learned method of one's own, and BenchMARL's, trained on the learners' protocol: the
budget in environment steps is the learners', every training episode is recorded, the
validation points land in the curve, and the saved policy is scored as every method is."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from benchmark.config import EnvConfig
from runner.cli import evaluate_main, train_main
from runner.pipeline_config import PipelineConfig
from runner.plugin_training import BudgetSpent, TrainingJob, train_plugin

HERE = Path(__file__).resolve().parent
LEARNER = f"{HERE / 'plugin_learner.py'}"
TINY = ["--env", "n_agents=2", "max_cycles=10"]


def test_a_learned_plugin_trains_on_the_learners_budget_and_is_evaluated_from_its_folder(tmp_path):
    out = tmp_path / "train"
    train_main(["--method", f"{LEARNER}:ConstantTurnPolicy", "--train", f"{LEARNER}:train", "--method-name", "hill",
                *TINY, "--seed", "3", "--learner", "episodes=6", "eval_interval=2", "eval_episodes=1",
                "--out", str(out)])
    curve = pd.read_csv(out / "curve.csv")
    assert list(curve.episode) == list(range(6)) and list(curve.env_steps) == [10 * k for k in range(1, 7)]
    assert set(curve.method) == {"hill"} and set(curve.seed) == {3}
    validated = curve[curve.eval_exploration_rate.notna()]
    assert list(validated.episode) == [1, 3, 5]  # every 2 episodes' steps, and the saved policy at the end
    evaluate_main(["--method", f"{LEARNER}:ConstantTurnPolicy", "--policy", str(out / "plugin.json"), *TINY,
                   "--episodes", "2", "--method-name", "hill", "--out", str(tmp_path / "eval")])
    rows = pd.read_csv(tmp_path / "eval" / "episodes.csv")
    assert list(rows.eval_seed) == [1_000_000, 1_000_001] and set(rows.method) == {"hill"}


def test_a_plugin_that_steps_beyond_its_budget_is_stopped(tmp_path):
    def greedy_trainer(job):
        env = job.make_env()
        while True:  # never stops by itself
            env.reset(seed=0)
            while env.agents:
                env.step({a: env.action_space(a).sample() * 0 for a in env.agents})

    job = TrainingJob(EnvConfig(n_agents=2, max_cycles=10), 0, 25, tmp_path, tmp_path / "ckpt")
    with pytest.raises(BudgetSpent, match="25 environment steps"):
        greedy_trainer(job)
    assert job.steps_used == 25 and job.curve().episode.tolist() == [0, 1]


def test_a_learned_plugins_wrong_entry_point_is_one_line(tmp_path):
    from tests.test_cli import _fails

    _fails(train_main, ["--method", f"{LEARNER}:ConstantTurnPolicy", "--train", f"{LEARNER}:nope", *TINY,
                        "--out", str(tmp_path / "t")], "has no 'nope'")
    _fails(train_main, ["--method", "maddpg", "--train", f"{LEARNER}:train", *TINY, "--out", str(tmp_path / "t")],
           "--method must then be its policy class")


@pytest.mark.parametrize("plugin, needle", [
    ({"name": "x", "benchmarl": "qmix"}, "plugins[0].benchmarl"),
    ({"name": "x", "policy": "a:B", "benchmarl": "mappo"}, "plugins[0]: expected"),
    ({"name": "x", "policy": "a:B", "options": {"k": 1}}, "only a learned plug-in"),
    ({"name": "x", "policy": "a:B", "train": "nocolon"}, "plugins[0].train"),
    ({"name": "maddpg", "policy": "a:B"}, "plugins[0].name"),
])
def test_bad_plugin_entries_are_refused_naming_the_field(plugin, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        PipelineConfig.from_mapping({"plugins": [plugin]})


def test_learned_plugins_train_on_the_default_scenario_at_every_training_seed():
    cfg = PipelineConfig.from_mapping({"methods": ["random"], "train_seeds": [0, 1], "plugins": [
        {"name": "mine", "train": "a:train", "policy": "a:P", "options": {"k": 1}},
        {"name": "mappo", "benchmarl": "mappo"}, {"name": "spiral", "policy": "b:S"}]})
    assert set(cfg.learned_plugins()) == {"mine", "mappo"} and cfg.plugin_policies() == {"spiral": "b:S"}
    assert cfg.learned_plugins()["mappo"]["options"] == {"algorithm": "mappo"}
    assert {"mine", "mappo"} <= set(cfg.trained())
    jobs = pd.DataFrame(cfg.jobs())
    assert set(jobs[jobs.method == "mine"].scenario) == {"default"} and set(jobs[jobs.method == "mine"].seed) == {0, 1}


def test_benchmarls_mappo_trains_through_the_counted_env_and_is_scored_by_our_evaluator(tmp_path):
    pytest.importorskip("benchmarl")
    curve = train_plugin("mappo", "runner.benchmarl_method:train", "runner.benchmarl_method:BenchMARLPolicy",
                         EnvConfig(n_agents=2, max_cycles=10), 0, 40, tmp_path / "t", tmp_path / "c", 20, 1,
                         options={"algorithm": "mappo"})
    assert curve.env_steps.max() == 40 and len(curve) == 4 and curve.eval_exploration_rate.notna().iloc[-1]
    evaluate_main(["--method", "runner.benchmarl_method:BenchMARLPolicy", "--policy", str(tmp_path / "t"), *TINY,
                   "--episodes", "1", "--out", str(tmp_path / "e")])
    assert len(pd.read_csv(tmp_path / "e" / "episodes.csv")) == 1
    # the policy rebuilt from its saved configs and state dict acts as the trained module did: its score on
    # the last validation episode is the one the curve recorded with the module in memory
    evaluate_main(["--method", "runner.benchmarl_method:BenchMARLPolicy", "--policy", str(tmp_path / "t"), *TINY,
                   "--episodes", "1", "--on", "validation", "--out", str(tmp_path / "v")])
    assert pd.read_csv(tmp_path / "v" / "episodes.csv").exploration_rate.iloc[0] == curve.eval_exploration_rate.iloc[-1]


def test_every_benchmarl_name_the_config_accepts_is_an_algorithm_it_can_build():
    pytest.importorskip("benchmarl")
    from runner.benchmarl_method import _algorithm_config
    from runner.methods import BENCHMARL_ALGORITHMS

    assert all(_algorithm_config(name).on_policy() in (True, False) for name in BENCHMARL_ALGORITHMS)


def test_a_recorder_of_another_run_in_a_shared_checkpoint_folder_is_refused(tmp_path):
    """A seed-1 run once 'resumed at step 40' of seed 0's curve from a shared --checkpoint-dir."""
    env = EnvConfig(n_agents=2, max_cycles=10)
    job = TrainingJob(env, 0, 100, tmp_path / "a", tmp_path / "ckpt")
    env_ = job.make_env()
    env_.reset(seed=0)
    for _ in range(4):
        env_.step({a: env_.action_space(a).sample() * 0 for a in env_.agents})
    job.checkpoint()
    assert TrainingJob(env, 0, 100, tmp_path / "a", tmp_path / "ckpt").steps_used == 4  # the same run resumes
    with pytest.raises(ValueError, match=r"holds the recorder of another run \(plugin seed 0\)"):
        TrainingJob(env, 1, 100, tmp_path / "b", tmp_path / "ckpt")


def test_a_missing_policy_class_is_refused_before_the_budget_is_spent(tmp_path):
    from tests.test_cli import _fails

    _fails(train_main, ["--method", f"{LEARNER}:NoSuchPolicy", "--train", f"{LEARNER}:train", *TINY,
                        "--learner", "episodes=2", "--out", str(tmp_path / "t")], "'NoSuchPolicy'")
    assert not (tmp_path / "t" / "turns.json").exists()  # training never ran


def test_a_plugins_own_folder_is_importable(tmp_path):
    (tmp_path / "helper.py").write_text("TURN = 0.25\n")
    (tmp_path / "mine.py").write_text(
        "import numpy as np\nfrom helper import TURN\n\nclass Policy:\n    def reset(self, env, seed=None):\n"
        "        self.env = env\n    def act(self, obs):\n"
        "        return {a: np.array([TURN], dtype=np.float32) for a in self.env.agents}\n")
    evaluate_main(["--method", f"{tmp_path / 'mine.py'}:Policy", *TINY, "--episodes", "1",
                   "--out", str(tmp_path / "e")])
    assert len(pd.read_csv(tmp_path / "e" / "episodes.csv")) == 1


@pytest.mark.parametrize("plugin, needle", [
    ({"name": "mine", "policy": "nosuchmodule:Policy"}, "cannot import 'nosuchmodule'"),
    ({"name": "mine", "policy": f"{LEARNER}:Nope"}, "has no 'Nope'"),
    ({"name": "mine", "train": f"{LEARNER}:nope", "policy": f"{LEARNER}:ConstantTurnPolicy"}, "has no 'nope'"),
    ({"name": "mappo", "benchmarl": "mappo", "options": {"experiment": {"lr": "fast"}}}, "takes a float"),
    ({"name": "mappo", "benchmarl": "mappo", "options": {"experiment": {"no_such_key": 1}}}, "unknown key"),
])
def test_plugins_are_resolved_when_the_config_is_read(plugin, needle):
    if "benchmarl" in plugin:
        pytest.importorskip("benchmarl")
    cfg = PipelineConfig.from_mapping({"methods": ["lawnmower"], "plugins": [plugin]})
    with pytest.raises(ValueError, match=needle):
        cfg.resolve_plugins()


def _own_env_trainer(steps: int, swallow: bool):
    """A train function that builds the task itself, as the package's public constructor does, and
    steps it ``steps`` times (swallowing the refusal if ``swallow``)."""
    from benchmark import auv_search_v2

    def train(job):
        env = auv_search_v2.parallel_env(n_agents=2, max_cycles=10)
        env.reset(seed=0)
        for _ in range(steps):
            if not env.agents:
                env.reset(seed=0)
            try:
                env.step({a: env.action_space(a).sample() * 0 for a in env.agents})
            except BudgetSpent:
                if not swallow:
                    raise
        (job.out_dir / "turns.json").write_text('{"turn": [0.0, 0.0]}')

    return train


def test_an_env_the_plugin_builds_itself_counts_against_its_budget(tmp_path, monkeypatch):
    import json
    import sys
    import types

    module = types.ModuleType("own_env_plugin")
    module.within, module.beyond = _own_env_trainer(15, swallow=False), _own_env_trainer(40, swallow=True)
    monkeypatch.setitem(sys.modules, "own_env_plugin", module)
    env = EnvConfig(n_agents=2, max_cycles=10)
    train_plugin("own", "own_env_plugin:within", f"{LEARNER}:ConstantTurnPolicy", env, 0, 20, tmp_path / "a",
                 tmp_path / "ca", 0, 1)
    prov = json.loads((tmp_path / "a" / "provenance.json").read_text())["config"]
    assert prov["steps_used"] == 15 and prov["steps_outside_job_envs"] == 15
    with pytest.raises(BudgetSpent) as info:  # 1,600 steps against 500 once exited 0 "used 0 of its 500"
        train_plugin("own", "own_env_plugin:beyond", f"{LEARNER}:ConstantTurnPolicy", env, 0, 20, tmp_path / "b",
                     tmp_path / "cb", 0, 1)
    message = str(info.value)
    assert "\n" not in message and "budget of 20" in message and "used 20" in message and "20 more refused" in message
    assert not (tmp_path / "b" / "curve.csv").exists() and not (tmp_path / "b" / "plugin.json").exists()
    from benchmark.env import AUVSearchEnv
    from runner import plugin_training

    assert AUVSearchEnv.step is plugin_training.AUVSearchEnv.step and "counted" not in AUVSearchEnv.step.__qualname__


def test_a_learned_plugin_named_in_sweep_learners_trains_on_every_sweep_point():
    plugins = [{"name": "mine", "train": "a:train", "policy": "a:P"}]
    base = {"methods": ["maddpg", "random"], "train_seeds": [0, 1], "sweep_seeds": [0], "plugins": plugins,
            "sweeps": {"n_agents": [3, 6], "auv_speed": [2.0, 3.0]}, "sensitivity": {}}
    jobs = pd.DataFrame(PipelineConfig.from_mapping({**base, "sweep_learners": ["maddpg", "mine"]}).jobs())
    mine = jobs[jobs.method == "mine"]
    assert set(mine.scenario) == {"default", "n_agents-3", "auv_speed-3"}
    assert set(mine[mine.scenario == "default"].seed) == {0, 1} and set(mine[mine.scenario != "default"].seed) == {0}
    assert set(mine.scenario) == set(jobs[jobs.method == "maddpg"].scenario)  # on the sweeps as our learner is
    only = pd.DataFrame(PipelineConfig.from_mapping({**base, "sweep_learners": ["maddpg", "mine"],
                                                     "only_default_scenario": True,
                                                     "grid": {"n_agents": [3, 6], "auv_speed": [1.0, 2.0]}}).jobs())
    assert set(only.scenario) == {"default"}  # one key, whatever the sweeps and grid say
    with pytest.raises(ValueError, match=r"PipelineConfig.sweep_learners: \['yours'\] not a learned method"):
        PipelineConfig.from_mapping({**base, "sweep_learners": ["yours"]})


def test_one_registry_names_every_method_and_the_rules_name_only_kinds():
    """Every method reaches the pipeline, the CLI, the config check, the cost section and the tables
    through runner/methods.py: the Snakefile's rules name kinds of method, never a method."""
    import re

    from runner import methods

    root = Path(__file__).resolve().parents[1]
    rules = "\n".join(p.read_text() for p in [root / "Snakefile", *sorted((root / "rules").glob("*.smk"))])
    for name in methods.ALL_METHODS:
        assert not re.search(rf"\b{name}\b", rules), f"{name} is named in the pipeline's rules"
    for module in ("runner/cli.py", "runner/pipeline_config.py", "analysis/cost.py", "analysis/tables.py",
                   "analysis/report.py", "runner/workflow.py", "runner/progress.py"):
        text = (root / module).read_text()
        assert not re.search(r"[\"']ps_ppo[\"']", text), f"{module} special-cases ps_ppo"
    reg = methods.registry(plugins=({"name": "mine", "train": "a:train", "policy": "a:P"},
                                    {"name": "spiral", "policy": "b:S"}, {"name": "mappo", "benchmarl": "mappo"}),
                           variants={"no_pose": "per_cmaddpg"})
    assert {n: m.kind for n, m in reg.items() if n in ("ps_ppo", "maddpg", "random", "mine", "spiral", "mappo",
                                                        "no_pose")} == {
        "ps_ppo": "sb3", "maddpg": "learner", "random": "heuristic", "mine": "plugin", "spiral": "policy",
        "mappo": "plugin", "no_pose": "learner"}
    assert reg["ps_ppo"].policy_file == "policy.zip" and reg["mine"].policy_file == "plugin.json"
    assert reg["no_pose"].trained_method == "per_cmaddpg" and not reg["spiral"].trains
