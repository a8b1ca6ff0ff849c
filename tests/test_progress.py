"""A run's progress is weighted by each job's expected time, and names the training jobs in
flight with the episode their logs report."""

from __future__ import annotations

from pathlib import Path

from runner.pipeline_config import PipelineConfig
from runner.progress import Job, pipeline_jobs, status_line


def test_progress_weights_jobs_by_their_expected_time_and_reads_training_logs(tmp_path):
    train, other = tmp_path / "train.csv", tmp_path / "eval.csv"
    log = tmp_path / "train.log"
    jobs = [Job("per_cmaddpg default seed 0", 30.0, train, log), Job("evaluate x", 10.0, other)]
    assert status_line(jobs).startswith("auv-search-bench progress: 0% of the expected 0.7 h of job time (0 of 2")
    other.write_text("done")
    assert "25% of the expected 0.7 h of job time (1 of 2" in status_line(jobs)
    log.write_text("[train per_cmaddpg seed 0] episode 10/40  return 1.0\n[train ...] episode 20/40  return 2.0\n")
    line = status_line(jobs)
    assert "62% of the expected 0.7 h of job time" in line and "training: per_cmaddpg default seed 0 20/40" in line
    train.write_text("done")
    assert "100% of the expected 0.7 h of job time (2 of 2" in status_line(jobs) and "training:" not in status_line(jobs)


def test_a_configs_jobs_carry_their_training_estimates_and_logs():
    cfg = PipelineConfig.from_mapping({"name": "p", "methods": ["per_cmaddpg", "random"], "train_seeds": [0, 1],
                                       "sweeps": {"n_agents": [6]}, "sweep_learners": [],
                                       "learner": {"episodes": 40, "warmup_episodes": 5}})
    jobs = pipeline_jobs(cfg, Path("root"))
    training = [j for j in jobs if j.log is not None]
    assert [j.label for j in training] == ["per_cmaddpg default seed 0", "per_cmaddpg default seed 1"]
    assert training[0].log == Path("root/logs/p/train/per_cmaddpg/default/seed0.log")
    assert training[0].done == Path("root/results/p/train/method~per_cmaddpg/scenario~default/seed~0/curve.csv")
    assert all(j.minutes > 1 for j in training) and len(jobs) == 2 * 2 + 1


def test_progress_runs_from_any_folder_and_refuses_a_missing_config_in_one_line(tmp_path, monkeypatch, capsys):
    import pytest

    from runner.progress import main

    monkeypatch.chdir(tmp_path)  # outside the checkout: config/ and results/ are the checkout's
    main(["--configfile", "config/tiny.yaml"])
    line = capsys.readouterr().out
    assert "jobs" in line or "%" in line
    with pytest.raises(SystemExit) as info:
        main(["--configfile", str(tmp_path / "nope.yaml")])
    assert "\n" not in str(info.value) and "nope.yaml" in str(info.value)
    (tmp_path / "bad.yaml").write_text("methods: [maddpg\n")
    with pytest.raises(SystemExit, match="not YAML"):
        main(["--configfile", str(tmp_path / "bad.yaml")])


def test_marl_eval_sets_refuse_a_missing_cut_or_foreign_export_in_one_line(tmp_path, monkeypatch):
    import sys

    import pytest

    from analysis.export import main

    for text, needle in ((None, "no such file"), ('{"auv_search": {"default"', "not whole JSON"),
                         ('{"other": 1}', "not a marl-eval export")):
        if text is not None:
            (tmp_path / "marl_eval.json").write_text(text)
        monkeypatch.setattr(sys, "argv", ["auv-bench marl-eval-sets", str(tmp_path)])
        with pytest.raises(SystemExit) as info:
            main()
        assert "\n" not in str(info.value) and needle in str(info.value), info.value


def test_the_curve_tool_reads_a_plugins_curve_without_a_warmup_column(tmp_path, monkeypatch, capsys):
    """`auv-bench curve` on a plug-in's or BenchMARL's curve once ended in AttributeError: 'warmup'."""
    import sys

    import pandas as pd

    from analysis.curve_summary import main

    pd.DataFrame({"method": "mine", "seed": 0, "episode": range(4), "env_steps": [10, 20, 30, 40],
                  "team_return": [1.0, 2.0, 3.0, 4.0], "eval_exploration_rate": [None, 0.5, None, 0.6]}).to_csv(
        tmp_path / "curve.csv", index=False)
    monkeypatch.setattr(sys, "argv", ["auv-bench curve", str(tmp_path), "--every", "2"])
    main()
    out = capsys.readouterr().out
    assert "periodic evaluations" in out and "0.6" in out


def test_one_estimate_serves_the_start_line_and_the_progress_lines_with_the_time_left(tmp_path):
    from runner.progress import Calibration, start_line

    jobs = [Job("per_cmaddpg default seed 0", 120.0, tmp_path / "a", tmp_path / "a.log"),
            Job("evaluate x", 60.0, tmp_path / "b")]
    start = start_line(jobs, 2, Calibration(kind="K"))
    assert "2 jobs to run (1 training), expected about 3.0 h of job time, about 1.5 h on 2 cores" in start
    assert "not calibrated: no finished run of this machine's kind (K)" in start
    assert "about 3.0 h of job time left, about 1.5 h on 2 cores" in status_line(jobs, 2)
    (tmp_path / "b").write_text("done")
    assert "about 2.0 h of job time left, about 60 min on 2 cores" in status_line(jobs, 2)


def test_the_estimate_is_calibrated_on_this_machine_kinds_finished_runs(tmp_path):
    import json

    from runner.progress import calibration, expected_minutes

    cfg = PipelineConfig.from_mapping({"name": "p", "methods": ["maddpg"], "train_seeds": [0],
                                       "learner": {"episodes": 4, "warmup_episodes": 1}})
    from benchmark.config import EnvConfig
    from runner.pipeline_config import learner_configs

    env = EnvConfig.from_mapping(cfg.scenario)
    learner = learner_configs(cfg.learner_keys("maddpg"), "maddpg")[0]
    import fieldspec

    run = tmp_path / "results" / "p" / "train" / "method~maddpg" / "scenario~default" / "seed~0"
    run.mkdir(parents=True)
    for kind in ("K", "other"):
        (run / "provenance.json").write_text(json.dumps({"numerics": {"cpu_kind": f"{kind} #abc"}, "config": {
            "method": "maddpg", "env": fieldspec.to_dict(env), "learner": fieldspec.to_dict(learner)}}))
        bench = tmp_path / "results" / "p" / "benchmarks" / "train" / "maddpg" / "default"
        bench.mkdir(parents=True, exist_ok=True)
        measured_s = 3 * 60 * expected_minutes(cfg, "maddpg", "default")
        (bench / "seed0.tsv").write_text(f"s\th:m:s\n{measured_s}\t0:00:00\n")
        found = calibration(tmp_path, "K")
        if kind == "K":
            assert found.runs == 1 and abs(found.factor - 3.0) < 1e-9 and "x3.00" in found.describe()
        else:  # a run of another kind of machine says nothing of this one's speed
            assert found.runs == 0 and found.factor == 1.0 and "not calibrated" in found.describe()
