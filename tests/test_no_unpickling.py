"""No loading path of the suite runs code from a file: a payload planted in each loader's file
(a trained policy, a checkpoint, a PS-PPO zip, a BenchMARL policy, a plug-in's policy folder) is
refused and never executed."""

from __future__ import annotations

import hashlib
import io
import json
import zipfile

import pytest
import torch

from runner.files import CHECKPOINT_FORMAT, MAGIC


def _payload(marker):
    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    return Payload()


def _hashed_checkpoint(path, obj) -> None:
    """A well-formed header over a body that holds an object: only the safe unpickler stands in the way."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    body = buf.getvalue()
    path.write_bytes(MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)


def _planted(tmp_path, marker):
    return {"format": CHECKPOINT_FORMAT, "kind": "benchmarl", "policy": {"w": _payload(marker)}}


def test_policy_and_checkpoint_loaders_refuse_a_payload(tmp_path):
    from runner.cli import evaluate_main, train_main

    marker = tmp_path / "pwned"
    _hashed_checkpoint(tmp_path / "policy.pt", _planted(tmp_path, marker))
    with pytest.raises(SystemExit):
        evaluate_main(["--method", "maddpg", "--policy", str(tmp_path / "policy.pt"), "--env", "n_agents=2",
                       "max_cycles=5", "--episodes", "1", "--out", str(tmp_path / "e")])
    _hashed_checkpoint(tmp_path / "checkpoint.pt", _planted(tmp_path, marker))
    with pytest.raises(SystemExit):
        train_main(["--method", "maddpg", "--env", "n_agents=2", "max_cycles=5", "--learner", "episodes=2",
                    "warmup_episodes=1", "batch_size=4", "buffer_capacity=50", "--checkpoint",
                    str(tmp_path / "checkpoint.pt"), "--out", str(tmp_path / "t")])
    assert not marker.exists()


def test_a_ps_ppo_zip_with_a_payload_is_refused(tmp_path):
    from baselines.ppo import META, PolicyFileError, _content_hash, load_ppo

    marker = tmp_path / "pwned"
    buf = io.BytesIO()
    torch.save({"w": _payload(marker)}, buf)
    weights, meta = buf.getvalue(), {"env": {}, "ppo": {}}
    with zipfile.ZipFile(tmp_path / "policy.zip", "w") as z:
        z.writestr("policy.pth", weights)
        z.writestr(META, json.dumps({**meta, "content_sha256": _content_hash(weights, meta)}, sort_keys=True))
    with pytest.raises(PolicyFileError, match="refused"):
        load_ppo(tmp_path / "policy.zip")
    assert not marker.exists()


def test_a_benchmarl_policy_with_a_payload_is_refused(tmp_path):
    pytest.importorskip("benchmarl")
    from runner.benchmarl_method import POLICY_FILE, BenchMARLPolicy
    from runner.files import CheckpointError

    marker = tmp_path / "pwned"
    _hashed_checkpoint(tmp_path / POLICY_FILE, _planted(tmp_path, marker))
    with pytest.raises(CheckpointError, match="refused"):
        BenchMARLPolicy(tmp_path)
    whole = tmp_path / "module"  # what the suite wrote before: torch.save of the module itself
    whole.mkdir()
    torch.save(_payload(marker), whole / POLICY_FILE)
    with pytest.raises(CheckpointError):
        BenchMARLPolicy(whole)
    assert not marker.exists()
