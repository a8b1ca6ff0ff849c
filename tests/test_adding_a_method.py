"""docs/adding-a-method.md runs as written: its learner trains by hand and is evaluated, spends
exactly its budget, resumes after a kill to the same curve, and its config puts it on the sweeps."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / "docs" / "adding-a-method.md").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", PAGE, flags=re.S)


@pytest.fixture()
def learner(tmp_path) -> Path:
    code = next(b for b in _blocks("python") if b.startswith("# linear_ars.py"))
    (tmp_path / "linear_ars.py").write_text(code)
    return tmp_path / "linear_ars.py"


def test_the_pages_commands_train_and_evaluate_its_learner(learner):
    folder = learner.parent
    bin_dir = Path(sys.executable).parent
    for command in _blocks("bash")[0].replace("\\\n", " ").strip().splitlines():
        words = shlex.split(command)
        done = subprocess.run([str(bin_dir / words[0]), *words[1:]], cwd=folder, capture_output=True, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert done.returncode == 0, done.stderr[-2000:]
    curve = pd.read_csv(folder / "runs" / "linear_ars" / "curve.csv")
    assert list(curve.episode) == list(range(8)) and curve.env_steps.iloc[-1] == 8 * 20
    assert curve.eval_team_return.notna().sum() >= 4  # every eval_interval episodes, and the saved policy
    assert len(pd.read_csv(folder / "runs" / "linear_ars_eval" / "episodes.csv")) == 5


def test_the_pages_learner_spends_its_budget_and_resumes_to_the_same_curve(learner, tmp_path, monkeypatch):
    from benchmark.config import EnvConfig
    from runner import plugin_training
    from runner.plugin_training import train_plugin

    env = EnvConfig(n_agents=2, max_cycles=20)
    spec = f"{learner}:"

    def run(name: str):
        return train_plugin("linear_ars", spec + "train", spec + "LinearPolicy", env, 1, 12 * 20, tmp_path / name,
                            tmp_path / f"ckpt_{name}", 4 * 20, 1)

    whole = run("whole")
    assert whole.env_steps.iloc[-1] == 12 * 20
    plain = plugin_training.RecordedEnv.step

    def killed(self, actions):  # a kill in the fourth iteration, after three checkpoints
        if self._recorder.steps == 7 * 20 + 5:
            raise KeyboardInterrupt
        return plain(self, actions)

    monkeypatch.setattr(plugin_training.RecordedEnv, "step", killed)
    with pytest.raises(KeyboardInterrupt):
        run("cut")
    monkeypatch.setattr(plugin_training.RecordedEnv, "step", plain)
    again = run("cut")
    cols = ["episode", "env_steps", "team_return", "eval_team_return", "eval_exploration_rate"]
    pd.testing.assert_frame_equal(again[cols], whole[cols])
    assert (tmp_path / "whole" / "weights.json").read_text() == (tmp_path / "cut" / "weights.json").read_text()


def test_the_pages_config_puts_its_learner_on_the_sweeps(learner, tmp_path):
    from runner.pipeline_config import PipelineConfig, merge_configs

    page = yaml.safe_load(_blocks("yaml")[0])
    for plugin in page["plugins"]:
        plugin["train"] = str(learner) + ":train"
        plugin["policy"] = str(learner) + ":LinearPolicy"
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cfg = PipelineConfig.from_mapping(merge_configs(base, page))
    cfg.resolve_plugins()
    jobs = pd.DataFrame(cfg.jobs())
    ours = jobs[jobs.method == "linear_ars"]
    assert set(ours.scenario) == set(jobs[jobs.method == "per_cmaddpg"].scenario) and len(set(ours.scenario)) > 1
    assert cfg.method_registry()["linear_ars"].kind == "plugin"
