"""Training of parameter-sharing PPO through the same ``train`` command, resumable.

Writes ``policy.zip``, ``curve.csv`` (one row per training episode) and
``provenance.json``; the checkpoint (``checkpoint_path``, SB3's zip: weights and
optimiser) and its curve are saved every ``checkpoint_every`` episodes. A resumed run
continues from the saved weights and refuses a checkpoint of another run (its identity,
method, seed and resolved configs, lies beside it). It is not bit-identical to an
uninterrupted run: the checkpoint is taken when an episode ends, before SB3 trains on that
rollout, and SB3 saves neither its rollout buffer nor the env's random stream.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch

import fieldspec
from baselines.ppo import PPOConfig, build_ppo, make_vec_env
from benchmark.config import EnvConfig
from runner.files import atomic_write_bytes, write_json, write_table
from runner.provenance import provenance


def _atomic_save(model, path: Path) -> None:
    """SB3's zip, through the project's one atomic writer (temp file, fsync, rename)."""
    buf = io.BytesIO()
    model.save(buf)
    atomic_write_bytes(path, buf.getvalue())


def train_ppo(env_cfg: EnvConfig, cfg: PPOConfig, seed: int, out_dir: str | Path,
              checkpoint_path: str | Path | None = None) -> pd.DataFrame:
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(cfg.threads)
    out_dir = Path(out_dir)
    checkpoint_path = Path(checkpoint_path) if checkpoint_path else out_dir / "checkpoint.zip"
    curve_path = checkpoint_path.with_name(checkpoint_path.stem + ".curve.csv")
    set_random_seed(seed)
    vec = make_vec_env(env_cfg, seed)
    n_agents = env_cfg.n_agents
    total = cfg.episodes * env_cfg.max_cycles * n_agents  # SB3 counts AUV-steps
    # how often it checkpoints is no part of what a run computes
    ppo = {k: v for k, v in fieldspec.to_dict(cfg).items() if k != "checkpoint_every"}
    identity = {"method": "ps_ppo", "seed": seed, "env": fieldspec.to_dict(env_cfg), "ppo": ppo}
    identity_path = checkpoint_path.with_name(checkpoint_path.stem + ".identity.json")
    if checkpoint_path.exists():
        stored = json.loads(identity_path.read_text()) if identity_path.exists() else None
        if stored != json.loads(json.dumps(identity)):
            raise ValueError(f"checkpoint {checkpoint_path} belongs to a different run (or carries no identity); "
                             "remove it to start afresh, or use --checkpoint-dir")
        model = PPO.load(checkpoint_path, env=vec, device="cpu")
        curve = pd.read_csv(curve_path).to_dict("records") if curve_path.exists() else []
        print(f"resuming ps_ppo seed {seed} at {model.num_timesteps} of {total} timesteps", flush=True)
    else:
        model = build_ppo(vec, cfg)
        curve = []

    class Recorder(BaseCallback):
        """Per-episode returns into the curve; checkpoints every ``checkpoint_every`` episodes."""

        def __init__(self) -> None:
            super().__init__()
            self.returns = np.zeros(n_agents)

        def _on_step(self) -> bool:
            self.returns += self.locals["rewards"]
            if self.locals["dones"].any():
                episode = len(curve)
                curve.append({"method": "ps_ppo", "seed": seed, "episode": episode,
                              "team_return": float(self.returns.sum()),
                              **{f"return_auv_{i}": float(r) for i, r in enumerate(self.returns)}})
                self.returns[:] = 0.0
                if (episode + 1) % cfg.checkpoint_every == 0:
                    write_json(identity_path, identity)
                    _atomic_save(self.model, checkpoint_path)
                    write_table(curve_path, pd.DataFrame(curve))
                    print(f"[ps_ppo seed {seed}] episode {episode + 1}/{cfg.episodes}  "
                          f"return {curve[-1]['team_return']:.1f}", flush=True)
            return True

    remaining = total - model.num_timesteps
    # the curve and the progress lines above are the record; SB3's default logger would only
    # leave an empty SB3-<date> folder in the temp dir on every call of learn()
    model.set_logger(Logger(folder=None, output_formats=[]))
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=Recorder(), reset_num_timesteps=False)
    vec.close()
    df = pd.DataFrame(curve[: cfg.episodes])
    _atomic_save(model, out_dir / "policy.zip")
    write_table(out_dir / "curve.csv", df)
    config = {"method": "ps_ppo", "env": fieldspec.to_dict(env_cfg), "ppo": fieldspec.to_dict(cfg)}
    write_json(out_dir / "provenance.json", provenance(config, seed, cfg.threads))
    return df
