"""Training runs: determinism, bit-identical resume, checkpoint refusal, improvement."""

from __future__ import annotations

import pandas as pd
import pytest
import torch

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig
from runner.files import CheckpointError, load_checkpoint, save_checkpoint
from runner.train import train_learner

ENV = EnvConfig(n_agents=3, max_cycles=30)


def _cfg(method="per_cmaddpg", **kw):
    base = dict(episodes=4, warmup_episodes=1, batch_size=16, buffer_capacity=400, threads=1)
    return LearnerConfig.for_method(method, **{**base, **kw})


def _weights(path):
    return load_checkpoint(path)["policy"]["actor"]


def test_same_seed_same_curve_and_weights(tmp_path):
    a = train_learner("per_cmaddpg", ENV, _cfg(), 3, tmp_path / "a")
    b = train_learner("per_cmaddpg", ENV, _cfg(), 3, tmp_path / "b")
    pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"))
    wa, wb = _weights(tmp_path / "a/policy.pt"), _weights(tmp_path / "b/policy.pt")
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    c = train_learner("per_cmaddpg", ENV, _cfg(), 4, tmp_path / "c")
    assert not a.team_return.equals(c.team_return)


@pytest.mark.parametrize("method", ["per_cmaddpg", "maddpg"])
def test_interrupted_and_resumed_run_is_bit_identical(tmp_path, method):
    full = train_learner(method, ENV, _cfg(method), 5, tmp_path / "full", checkpoint_every=1)
    # "interrupt" after two episodes, then start the same command again
    train_learner(method, ENV, _cfg(method), 5, tmp_path / "cut", checkpoint_every=1, stop_after=2)
    assert not (tmp_path / "cut/policy.pt").exists()
    resumed = train_learner(method, ENV, _cfg(method), 5, tmp_path / "cut", checkpoint_every=1)
    pd.testing.assert_frame_equal(full.drop(columns="wall_s"), resumed.drop(columns="wall_s"))
    wf, wr = _weights(tmp_path / "full/policy.pt"), _weights(tmp_path / "cut/policy.pt")
    assert all(torch.equal(wf[k], wr[k]) for k in wf)


def test_checkpoint_of_another_run_is_refused(tmp_path):
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    with pytest.raises(ValueError, match="different run"):
        train_learner("maddpg", ENV, _cfg("maddpg"), 1, tmp_path)


def test_truncated_corrupt_and_non_finite_checkpoints_are_refused(tmp_path):
    good = tmp_path / "good.pt"
    save_checkpoint(good, {"x": torch.ones(3)})
    data = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    save_checkpoint(tmp_path / "nan.pt", {"x": torch.tensor([1.0, float("nan")])})
    torch.save({"x": 1}, tmp_path / "foreign.pt")
    torch.save({"format": "auv-search-checkpoint/1", "x": 1}, tmp_path / "older.pt")  # other weight layout
    assert torch.equal(load_checkpoint(good)["x"], torch.ones(3))
    for name, msg in [("trunc.pt", "unreadable"), ("junk.pt", "unreadable"), ("nan.pt", "non-finite"),
                      ("foreign.pt", "not a"), ("older.pt", "found 'auv-search-checkpoint/1'")]:
        with pytest.raises(CheckpointError, match=msg):
            load_checkpoint(tmp_path / name)


def test_training_resumes_from_a_checkpoint_it_refuses_to_half_load(tmp_path):
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    ckpt = tmp_path / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:-100])
    with pytest.raises(CheckpointError):
        train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path)


def test_keyed_checkpoints_resume_the_same_run_and_start_a_changed_one_afresh(tmp_path, capsys):
    """Editing the budget used to dead-end the pipeline ('belongs to a different run')."""
    from runner.cli import train_main

    common = ["--method", "maddpg", "--seed", "0", "--checkpoint-dir", str(tmp_path / "ckpt"),
              "--env", "n_agents=2", "max_cycles=20", "--checkpoint-every", "1", "--learner", "warmup_episodes=1",
              "batch_size=8", "buffer_capacity=200", "threads=1"]
    train_main([*common, "episodes=2", "--out", str(tmp_path / "a")])
    assert len(list((tmp_path / "ckpt").glob("checkpoint-*.pt"))) == 1
    train_main([*common, "episodes=3", "--out", str(tmp_path / "b")])  # a changed budget: afresh
    assert "resuming" not in capsys.readouterr().out
    assert len(list((tmp_path / "ckpt").glob("checkpoint-*.pt"))) == 2
    train_main([*common, "episodes=3", "--out", str(tmp_path / "c")])  # the same run again: resumes
    assert "resuming maddpg seed 0 from episode 3" in capsys.readouterr().out


def test_corrupted_bytes_in_a_checkpoint_are_refused(tmp_path):
    """32 garbage bytes written into a checkpoint used to load (the replay silently changed)."""
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    ckpt = tmp_path / "checkpoint.pt"
    data = bytearray(ckpt.read_bytes())
    data[len(data) // 2: len(data) // 2 + 32] = b"\x5a" * 32
    ckpt.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="content hash"):
        load_checkpoint(ckpt)


def test_loading_never_runs_code_from_the_file(tmp_path):
    import hashlib
    import io

    from runner.files import CHECKPOINT_FORMAT, MAGIC

    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    buf = io.BytesIO()
    torch.save({"format": CHECKPOINT_FORMAT, "x": Payload()}, buf)
    body = buf.getvalue()
    hashed = tmp_path / "hashed.pt"  # a well-formed header: only the safe unpickler stands in the way
    hashed.write_bytes(MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    bare = tmp_path / "bare.pt"  # a plain torch.save, as older code wrote
    bare.write_bytes(body)
    with pytest.raises(CheckpointError, match="refused"):
        load_checkpoint(hashed)
    with pytest.raises(CheckpointError):
        load_checkpoint(bare)
    assert not marker.exists()
