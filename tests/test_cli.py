"""The commands fail in one line that names the file or field and what to do, never a
traceback, and before any compute is spent."""

from __future__ import annotations

import os

import pytest

from runner.cli import evaluate_main, train_main

TINY = ["--env", "n_agents=2", "max_cycles=10"]


def _fails(main, argv, *needles):
    with pytest.raises(SystemExit) as info:
        main(argv)
    message = str(info.value.code)
    assert "\n" not in message and "Traceback" not in message, message
    for needle in needles:
        assert needle in message, message
    return message


def test_missing_files_and_bad_numbers_are_one_line(tmp_path):
    _fails(evaluate_main, ["--method", "maddpg", "--policy", str(tmp_path / "nope.pt"), "--out", str(tmp_path / "e")],
           "nope.pt", "no such file")
    _fails(evaluate_main, ["--method", "greedy", "--scenario", str(tmp_path / "missing.yaml"),
                           "--out", str(tmp_path / "e")], "missing.yaml", "no such file")
    _fails(evaluate_main, ["--method", "greedy", "--threads", "0", "--out", str(tmp_path / "e")], "--threads")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes everywhere")
def test_unwritable_out_is_refused_before_training(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    _fails(train_main, ["--method", "maddpg", "--out", str(locked / "run"), *TINY], "--out", "not writable")


def test_out_that_is_a_file_is_refused_before_training(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _fails(train_main, ["--method", "maddpg", "--out", str(blocker / "run"), *TINY, "--learner", "episodes=1",
                        "warmup_episodes=0", "batch_size=4", "buffer_capacity=50"], "--out", "not writable")


def test_a_policy_on_another_fleet_size_is_a_clear_error(tmp_path):
    train_main(["--method", "maddpg", "--out", str(tmp_path / "run"), *TINY, "--learner", "episodes=2",
                "warmup_episodes=1", "batch_size=4", "buffer_capacity=50", "threads=1"])
    _fails(evaluate_main, ["--method", "maddpg", "--policy", str(tmp_path / "run/policy.pt"), "--env", "n_agents=3",
                           "max_cycles=10", "--episodes", "1", "--out", str(tmp_path / "e")],
           "trained for 2 AUVs", "3 AUVs")


def test_interrupt_is_one_line(monkeypatch, tmp_path):
    import runner.train

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner.train, "train_learner", interrupted)
    _fails(train_main, ["--method", "maddpg", "--out", str(tmp_path / "run"), *TINY], "interrupted",
           "no checkpoint was written yet: the same command starts the run afresh")


def test_a_swallowed_ctrl_c_still_stops_training_at_the_next_step(monkeypatch, tmp_path):
    """A KeyboardInterrupt raised inside a callback that Python ignores left the run training on."""
    from runner import interrupt

    real = interrupt.install

    def install_then_swallow():
        real()
        interrupt.requested = True  # the handler ran; its KeyboardInterrupt was dropped somewhere

    monkeypatch.setattr(interrupt, "install", install_then_swallow)
    _fails(train_main, ["--method", "maddpg", "--out", str(tmp_path / "run"), *TINY, "--learner", "episodes=2",
                        "warmup_episodes=1", "batch_size=4", "buffer_capacity=50"], "interrupted")
    assert not (tmp_path / "run" / "policy.pt").exists()


def test_one_ctrl_c_stops_a_training_run_within_seconds_and_says_what_it_kept(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "runner.cli", "train", "--method", "maddpg", "--env", "n_agents=2", "max_cycles=50",
           "--learner", "episodes=400", "warmup_episodes=1", "batch_size=8", "buffer_capacity=500",
           "--checkpoint-every", "1", "--out", str(tmp_path / "run")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ckpt = tmp_path / "run" / "checkpoint.pt"
    deadline = time.time() + 120
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    sent = time.time()
    _, err = proc.communicate(timeout=60)
    assert time.time() - sent < 10 and proc.returncode != 0
    last = err.strip().splitlines()[-1]
    assert "interrupted; the checkpoint after episode" in last and "the same command resumes from it" in last, err
    assert "Traceback" not in err


def test_help_lists_every_config_key_with_its_default(capsys):
    from algorithms.config import LearnerConfig
    from benchmark.config import EnvConfig

    with pytest.raises(SystemExit):
        train_main(["--help"])
    text = capsys.readouterr().out
    for name in list(EnvConfig.__dataclass_fields__) + list(LearnerConfig.__dataclass_fields__):
        assert f"  {name} = " in text, name
    assert "policy_reg = 0.01" in text and "only a label" in text


def test_several_seeds_train_in_one_learner_each_into_its_own_folder(tmp_path):
    out = str(tmp_path / "run/seed~{seed}")
    train_main(["--method", "maddpg", "--seeds", "4", "7", "--out", out, "--checkpoint-dir", str(tmp_path / "ck"),
                *TINY, "--learner", "episodes=2", "warmup_episodes=1", "batch_size=4", "threads=1"])
    for seed in (4, 7):
        assert (tmp_path / f"run/seed~{seed}/policy.pt").exists()
        assert (tmp_path / f"run/seed~{seed}/curve.csv").exists()
    _fails(train_main, ["--method", "maddpg", "--seeds", "1", "2", "--out", str(tmp_path / "x"), *TINY],
           "--out", "{seed}")
    _fails(train_main, ["--method", "ps_ppo", "--seeds", "1", "2", "--out", out, *TINY], "--seeds", "ps_ppo")
    _fails(train_main, ["--method", "maddpg", "--seeds", "1", "1", "--out", out, *TINY], "--seeds", "distinct")


def test_results_load_into_one_tidy_frame(tmp_path):
    from analysis.load import load_results

    train_main(["--method", "maddpg", "--out", str(tmp_path / "run"), *TINY, "--learner", "episodes=2",
                "warmup_episodes=1", "batch_size=4", "buffer_capacity=50", "threads=1"])
    evaluate_main(["--method", "maddpg", "--policy", str(tmp_path / "run/policy.pt"), *TINY, "--episodes", "2",
                   "--out", str(tmp_path / "e")])
    episodes = load_results(tmp_path / "e")
    assert len(episodes) == 2 and {"method", "seed", "episode", "exploration_rate"} <= set(episodes.columns)
    assert len(load_results(tmp_path / "run", kind="curves")) == 2
    with pytest.raises(FileNotFoundError, match="holds no"):
        load_results(tmp_path)


def test_a_plugin_policy_from_outside_the_package_is_evaluated_on_the_test_seeds(tmp_path):
    from pathlib import Path

    plugin = Path(__file__).with_name("plugin_policy.py")
    evaluate_main(["--method", f"{plugin}:SpiralPolicy", "--method-name", "spiral", *TINY, "--episodes", "2",
                   "--out", str(tmp_path / "e")])
    import pandas as pd

    rows = pd.read_csv(tmp_path / "e/episodes.csv")
    assert list(rows.method.unique()) == ["spiral"] and list(rows.eval_seed) == [1_000_000, 1_000_001]
    _fails(evaluate_main, ["--method", f"{plugin}:Nope", "--out", str(tmp_path / "x")], "has no 'Nope'")
    _fails(evaluate_main, ["--method", "no_such_module:X", "--out", str(tmp_path / "x")], "cannot import")
    _fails(train_main, ["--method", f"{plugin}:SpiralPolicy", "--out", str(tmp_path / "t")], "needs no training")


def test_evaluation_on_the_validation_seeds_is_asked_for_by_name(tmp_path):
    import pandas as pd

    evaluate_main(["--method", "greedy", *TINY, "--episodes", "2", "--on", "validation", "--out", str(tmp_path / "v")])
    evaluate_main(["--method", "greedy", *TINY, "--episodes", "2", "--out", str(tmp_path / "t")])
    assert list(pd.read_csv(tmp_path / "v/episodes.csv").eval_seed) == [2_000_000, 2_000_001]
    assert list(pd.read_csv(tmp_path / "t/episodes.csv").eval_seed) == [1_000_000, 1_000_001]


def test_a_studys_fresh_test_episodes_start_past_the_earlier_ones(tmp_path):
    import pandas as pd

    evaluate_main(["--method", "greedy", *TINY, "--episodes", "2", "--first-episode", "100",
                   "--out", str(tmp_path / "t")])
    assert list(pd.read_csv(tmp_path / "t/episodes.csv").eval_seed) == [1_000_100, 1_000_101]
    _fails(evaluate_main, ["--method", "greedy", *TINY, "--episodes", "2", "--first-episode", "999999",
                           "--out", str(tmp_path / "x")], "--first-episode", "[0, 999998]")


def test_a_snapshot_outside_training_is_refused_before_training(tmp_path):
    _fails(train_main, ["--method", "maddpg", *TINY, "--learner", "episodes=3", "warmup_episodes=1",
                        "--snapshot-at", "3", "--out", str(tmp_path / "s")], "--snapshot-at", "[3]")


def test_auv_bench_lists_its_commands_and_refuses_an_unknown_one(capsys):
    from runner.cli import COMMANDS, main

    main(["--help"])
    listed = capsys.readouterr().out
    assert all(name in listed for name in COMMANDS) and "auv-bench COMMAND" in listed
    with pytest.raises(SystemExit, match="unknown command 'bogus'"):
        main(["bogus"])
    with pytest.raises(SystemExit) as done:  # a tool's own --help, through the dispatcher
        main(["trends", "--help"])
    assert done.value.code == 0 and "where the endpoints' 95%" not in capsys.readouterr().err
