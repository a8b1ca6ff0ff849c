"""Digests of what the suite computes, to prove that a change computes the same bits.

A refactor is safe when, on one CPU kind, the env's digest (:func:`benchmark.digest.env_digest`)
and each learner's digest below are the same before and after it. A learner's digest trains it
briefly through the same loop every run uses (:func:`runner.train.train_learner`: acting with
noise, the env, the replay, the updates, the schedules, the averaged policy, the periodic
evaluation) and hashes the deployed and best policies' weights and every number of the curve
but its wall time. The values recorded for each CPU kind live in ``tests/data/identity.json``,
keyed by the kind's fingerprint (:mod:`runner.cpu_kind`: two machines share one only where their
kernels compute the same bits) with its readable label beside (``auv-bench identity --record``
writes them; ``tests/test_identity.py`` compares).
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig

METHODS = ("maddpg", "cmaddpg", "per_cmaddpg", "per_maddpg")
# small and quick (a few seconds a method), yet every part of the loop runs: warm-up, updates
# every 5 steps, PER, the noise and learning-rate schedules, the policy average, evaluations
ENV = {"n_agents": 3, "n_targets": 3, "max_cycles": 40}
LEARNER = {"episodes": 4, "warmup_episodes": 1, "batch_size": 32, "update_every": 5, "buffer_capacity": 1000,
           "eval_interval": 2, "eval_episodes": 1, "noise_final": 0.2, "lr_final": 0.1, "policy_average": 0.01,
           "threads": 1}
TIMING = ("wall_s",)


def cpu_kind() -> str:
    """This machine's kind, label and fingerprint (:func:`runner.cpu_kind.cpu_kind`)."""
    from runner.cpu_kind import cpu_kind as kind

    return kind()


def record_key() -> str:
    """The key of this machine's entry in the record: its kind's fingerprint."""
    from runner.cpu_kind import fingerprint

    return fingerprint()


def recorded_entry(record: dict[str, Any]) -> dict[str, Any] | None:
    """This machine's entry of a record file's contents, or None where its kind has none."""
    return record["kinds"].get(record_key())


def _hash_state(h: "hashlib._Hash", state: dict[str, Any]) -> None:
    for name in sorted(state):
        value = state[name]
        if isinstance(value, dict):
            _hash_state(h, value)
        elif isinstance(value, torch.Tensor):
            h.update(name.encode())
            h.update(value.detach().cpu().contiguous().numpy().tobytes())


# the headline study's other arms (studies/headline/PROTOCOL.md): the paper's text, the rounding control
VARIANTS: dict[str, tuple[str, dict[str, Any], dict[str, Any]]] = {
    "per_cmaddpg_paper_text": ("per_cmaddpg",
                               {"sensor_model": "exponential", "obs_pose": False, "start_margin": 0.0,
                                "w_collision": 5.0, "w_boundary": 5.0},
                               {"noise_std": 0.1, "noise_final": 1.0, "critic_reads_obs": False, "policy_reg": 0.0,
                                "grad_clip": 0.0, "lr_final": 1.0, "policy_average": 0.0}),
    "per_cmaddpg_grouped": ("per_cmaddpg", {}, {"conv_apart": False}),
}


def learner_digest(method: str, env_overrides: dict[str, Any] | None = None, **overrides: Any) -> str:
    """The hash of a short training run of ``method`` (policies and curve, no wall times)."""
    from runner.files import load_checkpoint
    from runner.train import train_learner

    from algorithms.speed import SpeedConfig, split_learner_keys

    env = EnvConfig.from_mapping({**ENV, **(env_overrides or {})})
    learner, speed = split_learner_keys({**LEARNER, **overrides})
    cfg = LearnerConfig.for_method(method, **learner)
    with tempfile.TemporaryDirectory() as tmp:
        curve = train_learner(method, env, cfg, seed=3, out_dir=tmp, checkpoint_path=Path(tmp) / "ckpt.pt",
                              speed=SpeedConfig.from_mapping(speed))
        h = hashlib.sha256()
        for name in ("policy.pt", "policy_best.pt"):
            _hash_state(h, load_checkpoint(Path(tmp) / name)["policy"])
    numbers = curve.drop(columns=[c for c in TIMING if c in curve]).select_dtypes("number")
    h.update(",".join(numbers.columns).encode())
    h.update(np.ascontiguousarray(numbers.to_numpy(np.float64)).tobytes())
    return h.hexdigest()


def digests() -> dict[str, str]:
    """Every digest this module knows, by name."""
    from benchmark.digest import env_digest

    out = {"env": env_digest(), "env_v1": env_digest(common={"target_reflection": "rounding"})}
    out |= {f"learner_{m}": learner_digest(m) for m in METHODS}
    out |= {f"learner_{name}": learner_digest(m, env, **learner) for name, (m, env, learner) in VARIANTS.items()}
    return out


def table_digest(path: str | Path) -> str:
    """A result table's digest: its rows in their order, without timing columns."""
    df = pd.read_csv(path)
    df = df.drop(columns=[c for c in df.columns if c in TIMING or c.endswith("_s")])
    return hashlib.sha256(df.to_csv(index=False).encode()).hexdigest()


def add_to_record(path: Path, entries: dict[str, Any]) -> None:
    """Merge ``entries`` into this CPU kind's entry of the record file ``path`` (created if missing),
    keeping every other entry: the identity digests and the smoke run's tables are recorded apart."""
    import json

    from runner.cpu_kind import label
    from runner.numerics_setting import current

    record = json.loads(path.read_text()) if path.exists() else {"kinds": {}}
    entry = record["kinds"].setdefault(record_key(), {})
    entry.setdefault("labels", [])
    name = label() + (" under AUV_NUMERICS=portable" if current() == "portable" else "")
    if name not in entry["labels"]:
        entry["labels"].append(name)
    entry.update(entries)
    path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
