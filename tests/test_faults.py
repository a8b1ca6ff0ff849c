"""Faults a clumsy or hostile user meets: nothing silently wrong, nothing lost, and every
refusal one line that names the flag or file."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys

import pytest
import yaml

from runner.cli import evaluate_main, train_main
from runner.files import OutputLock, remove_stale_temporaries, save_checkpoint
from test_cli import _fails  # one-line failure check, shared

TINY_ENV = ["--env", "n_agents=2", "max_cycles=10"]
TINY_LEARNER = ["--learner", "episodes=2", "warmup_episodes=1", "batch_size=4", "buffer_capacity=50", "threads=1",
                "eval_interval=0"]


def _argparse_fails(main, argv, capsys, *needles):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for needle in needles:
        assert needle in err, err


def test_repeated_env_and_learner_flags_merge_and_a_key_given_twice_is_refused(tmp_path):
    evaluate_main(["--method", "greedy", "--env", "n_agents=3", "--env", "max_cycles=20", "--episodes", "1",
                   "--out", str(tmp_path / "e")])
    prov = json.loads((tmp_path / "e/provenance.json").read_text())
    assert prov["config"]["env"]["n_agents"] == 3 and prov["config"]["env"]["max_cycles"] == 20
    train_main(["--method", "maddpg", "--out", str(tmp_path / "t"), *TINY_ENV, "--learner", "episodes=2",
                "warmup_episodes=1", "--learner", "batch_size=4", "buffer_capacity=50", "threads=1"])
    prov = json.loads((tmp_path / "t/provenance.json").read_text())
    assert prov["config"]["learner"]["episodes"] == 2 and prov["config"]["learner"]["batch_size"] == 4
    _fails(evaluate_main, ["--method", "greedy", "--env", "n_agents=3", "--env", "n_agents=4", "--out",
                           str(tmp_path / "x")], "n_agents", "twice")
    evaluate_main(["--method", "greedy", "--env", "n_agents=3", "max_cycles=5", "--env", "n_agents=3",
                   "--episodes", "1", "--out", str(tmp_path / "same")])  # the same value twice is one value


def test_an_output_folder_belongs_to_one_run(tmp_path):
    out = tmp_path / "run"
    train_main(["--method", "maddpg", "--seed", "0", "--out", str(out), *TINY_ENV, *TINY_LEARNER])
    _fails(train_main, ["--method", "maddpg", "--seed", "1", "--out", str(out), *TINY_ENV, *TINY_LEARNER],
           "--out", "another run", "seed 0")
    assert not (out / ".lock").exists()  # released on exit
    train_main(["--method", "maddpg", "--seed", "0", "--out", str(out), *TINY_ENV, *TINY_LEARNER])  # same run


def test_a_live_lock_is_refused_and_a_stale_one_taken_over(tmp_path):
    import socket

    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(json.dumps({"host": socket.gethostname(), "pid": holder.pid, "run": {"seed": 1}}))
        _fails(train_main, ["--method", "maddpg", "--out", str(out), *TINY_ENV, *TINY_LEARNER],
               "in use by another run", f"pid {holder.pid}")
    finally:
        holder.kill()
        holder.wait()
    train_main(["--method", "maddpg", "--out", str(out), *TINY_ENV, *TINY_LEARNER])  # its process is gone: stale
    assert (out / "policy.pt").exists() and not (out / ".lock").exists()


def test_two_runs_started_together_on_one_folder_leave_one_owner(tmp_path):
    """The case of the report: two seeds, one --out, started at once; one of them is refused."""
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "runner.cli", "train", "--method", "maddpg", "--out", str(out), *TINY_ENV,
            *TINY_LEARNER]
    runs = [subprocess.Popen([*argv, "--seed", str(s)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for s in (0, 1)]
    results = [(r.wait(), r.stderr.read()) for r in runs]
    codes = sorted(code for code, _ in results)
    assert codes[0] == 0 and codes[1] != 0, results
    refused = next(err for code, err in results if code != 0)
    assert "another run" in refused or "in use" in refused, refused
    winner = next(s for s, (code, _) in zip((0, 1), results) if code == 0)
    assert json.loads((out / "run.json").read_text())["seed"] == winner
    assert json.loads((out / "provenance.json").read_text())["seed"] == winner


def test_stale_checkpoint_temporaries_are_removed_on_start(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    orphan = out / ".checkpoint.pt.abc123.tmp"
    orphan.write_bytes(b"half")
    other = out / ".policy.pt.zzz.tmp"  # another file's temporary is not ours to remove
    other.write_bytes(b"x")
    train_main(["--method", "maddpg", "--out", str(out), *TINY_ENV, *TINY_LEARNER])
    assert not orphan.exists() and other.exists()
    assert remove_stale_temporaries(tmp_path / "nothing" / "checkpoint.pt") == []


def test_files_of_the_wrong_kind_are_named_in_one_line(tmp_path):
    run = tmp_path / "run"
    train_main(["--method", "maddpg", "--out", str(run), *TINY_ENV, *TINY_LEARNER])
    _fails(evaluate_main, ["--method", "maddpg", "--policy", str(run / "checkpoint.pt"), *TINY_ENV,
                           "--out", str(tmp_path / "e")], "--policy", "training checkpoint")
    _fails(train_main, ["--method", "maddpg", "--checkpoint", str(run / "policy.pt"), "--out", str(tmp_path / "t"),
                        *TINY_ENV, *TINY_LEARNER], "policy file", "not a training checkpoint")


def test_bad_scenario_files_are_named(tmp_path):
    garbage = tmp_path / "garbage.yaml"
    garbage.write_text("n_agents: [1, 2\nfoo: : :\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    listed = tmp_path / "list.yaml"
    listed.write_text(yaml.safe_dump([1, 2]))
    for path, needle in [(garbage, "not valid YAML"), (binary, "not a text file"), (tmp_path, "is a folder"),
                         (listed, "mapping")]:
        _fails(evaluate_main, ["--method", "greedy", "--scenario", str(path), "--out", str(tmp_path / "e")],
               "--scenario", str(path), needle)


def test_what_cannot_fit_is_refused_before_it_is_allocated(tmp_path):
    _fails(evaluate_main, ["--method", "greedy", "--env", "n_agents=100000", "--out", str(tmp_path / "e")],
           "n_agents", "GiB")
    _fails(evaluate_main, ["--method", "greedy", "--episodes", "1000000000000", "--out", str(tmp_path / "e")],
           "--episodes")


def test_seeds_out_of_range_name_the_flag(tmp_path, capsys):
    _argparse_fails(train_main, ["--method", "maddpg", "--seed", "-1", "--out", str(tmp_path)], capsys,
                    "--seed", "must lie in")
    _argparse_fails(evaluate_main, ["--method", "greedy", "--seed", str(2**70), "--out", str(tmp_path)], capsys,
                    "--seed")
    _argparse_fails(train_main, ["--method", "maddpg", "--seeds", "1", "x", "--out", str(tmp_path)], capsys,
                    "--seeds", "whole number")


def test_an_unusable_checkpoint_dir_is_refused_before_training(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _fails(train_main, ["--method", "maddpg", "--out", str(tmp_path / "run"), "--checkpoint-dir",
                        str(blocker / "ck"), *TINY_ENV, *TINY_LEARNER], "--checkpoint-dir", "not writable")
    assert not (tmp_path / "run" / "policy.pt").exists()


def test_evaluation_interrupted_says_it_starts_again(monkeypatch, tmp_path):
    import runner.evaluate

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner.evaluate, "evaluate_policy", interrupted)
    message = _fails(evaluate_main, ["--method", "greedy", "--out", str(tmp_path / "e")], "interrupted", "again")
    assert "resumes" not in message


def test_a_full_disk_names_the_file(monkeypatch, tmp_path):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    message = _fails(evaluate_main, ["--method", "greedy", "--episodes", "1", *TINY_ENV, "--out",
                                     str(tmp_path / "e")], "No space left")
    assert str(tmp_path / "e") + "/" in message  # the file it was writing
    assert not list((tmp_path / "e").glob(".*.tmp")) and not (tmp_path / "e/.lock").exists()


def test_a_refused_pickle_gives_no_advice_to_unpickle(tmp_path):
    import hashlib
    import io

    import torch

    from runner.files import CHECKPOINT_FORMAT, MAGIC

    class Payload:
        def __reduce__(self):
            return (print, ("pwned",))

    buf = io.BytesIO()
    torch.save({"format": CHECKPOINT_FORMAT, "x": Payload()}, buf)
    body = buf.getvalue()
    path = tmp_path / "policy.pt"
    path.write_bytes(MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    message = _fails(evaluate_main, ["--method", "maddpg", "--policy", str(path), "--out", str(tmp_path / "e")],
                     "refused", "never writes")
    assert "weights_only" not in message


def test_the_lock_object_releases_only_its_own_lock(tmp_path):
    lock = OutputLock(tmp_path, {"seed": 0}).acquire()
    assert (tmp_path / ".lock").exists()
    lock.release()
    assert not (tmp_path / ".lock").exists()
    save_checkpoint(tmp_path / "x.pt", {"a": 1})  # the folder stays usable


def test_provenance_records_numpys_simd_dispatch_which_the_envs_numbers_depend_on():
    """numpy picks its kernels by instruction set as torch does (the env digest changes with
    NPY_DISABLE_CPU_FEATURES): the record says which ran, and the variable that capped them."""
    import os
    import subprocess
    import sys

    from runner.provenance import numpy_simd

    found = numpy_simd()
    assert all(isinstance(f, str) for f in found)
    code = "import json; from runner.provenance import numerics; print(json.dumps(numerics()))"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(found)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    capped = json.loads(out)
    assert capped["numpy_simd"] == [] and capped["env"].get("NPY_DISABLE_CPU_FEATURES", "") == " ".join(found)
