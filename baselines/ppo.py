"""Parameter-sharing PPO: one Stable-Baselines3 policy for every AUV, through SuperSuit.

The AUVs become the sub-environments of one SB3 vector env
(``pettingzoo_env_to_vec_env_v1`` then ``concat_vec_envs_v1``), so PPO sees every AUV's
transition as a sample for the single shared policy. The policy's encoder is the
paper's CNN (:class:`algorithms.layers.PaperCNN`) as an SB3 features extractor.

Actions: SB3's Gaussian policy is unbounded and SB3 clips its samples to the box. On the
task's ``[-pi/6, pi/6]`` a unit initial std puts most samples beyond the bound, and the
clipped, one-sided returns drag the mean out of the box: the deterministic policy then
turns at the limit for ever (the collapse PS-PPO showed, f1 0.26). SB3's advice is a
``[-1, 1]`` action space; :class:`UnitTurnActions` gives the policy that, scaled to the
turn limit, and ``log_std_init`` starts the std below the bound.

Seeding: ``PPO(seed=...)`` calls ``env.seed``, which SuperSuit's ``ConcatVecEnv`` lacks;
so the process is seeded with ``set_random_seed``, and every episode is reset with its own
seed (:class:`SeededEpisodes`), so that a resumed run needs no saved env state.

Loading: SB3's ``PPO.load`` unpickles (cloudpickle) the objects in the zip's ``data``
member, which runs any code a file holds. :func:`load_ppo` never reads them: it builds
the model from the suite's own JSON member and loads only ``policy.pth``, with
``weights_only=True``, after checking its SHA-256.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from pettingzoo.utils.wrappers import BaseParallelWrapper
from torch import nn

import fieldspec
from algorithms.layers import PaperCNN
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from fieldspec import spec


def paper_cnn_extractor():
    """The SB3 features-extractor class (built on first use, so importing this module
    does not import SB3)."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class PaperCNNFeatures(BaseFeaturesExtractor):
        """The paper's CNN, then FC 64 and FC 64 with ReLU (the paper's §4.5)."""

        def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 64):
            super().__init__(observation_space, features_dim)
            self.cnn = PaperCNN(observation_space.shape[0])
            with torch.no_grad():  # size the flatten by one dry pass of a sampled observation
                flat = self.cnn(torch.as_tensor(observation_space.sample()[None]).float()).shape[1]
            self.fc = nn.Sequential(nn.Linear(flat, features_dim), nn.ReLU(), nn.Linear(features_dim, features_dim),
                                    nn.ReLU())

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return self.fc(self.cnn(observations))

    return PaperCNNFeatures


@dataclass(frozen=True)
class PPOConfig(fieldspec.Config):
    """Budget and hyperparameters of parameter-sharing PPO (all ours; SB3 defaults otherwise)."""

    episodes: int = spec(200, "training episodes (each AUV-step is one PPO sample)", source="ours", minimum=1)
    n_steps: int = spec(500, "env steps per rollout per AUV", source="ours", minimum=2)
    batch_size: int = spec(500, "PPO minibatch (AUV-steps)", source="ours", minimum=2)
    n_epochs: int = spec(5, "optimisation epochs per rollout", source="ours", minimum=1)
    learning_rate: float = spec(3e-4, "Adam learning rate", source="ours", exclusive_minimum=0)
    gamma: float = spec(0.99, "discount factor", source="ours", minimum=0, maximum=1)
    ent_coef: float = spec(0.0, "entropy bonus", source="ours", minimum=0)
    log_std_init: float = spec(-1.0, "initial log std of the Gaussian policy on the [-1, 1] turn (std 0.37)",
                               source="ours")
    hidden: int = spec(64, "units of the CNN's two FC layers", source="ours", minimum=1)
    threads: int = spec(2, "torch intra-op threads", minimum=1)
    checkpoint_every: int = spec(20, "episodes between checkpoints", source="ours", minimum=1)
    eval_interval: int = spec(0, "training episodes between noise-free evaluations on the validation seeds (as the "
                                 "MADDPG family's; 0 disables)", source="ours", minimum=0)
    eval_episodes: int = spec(5, "episodes of each periodic evaluation", source="ours", minimum=1)


class UnitTurnActions(BaseParallelWrapper):
    """Actions in ``[-1, 1]``, scaled to the task's turn limit."""

    def __init__(self, env: AUVSearchEnv):
        super().__init__(env)
        self.limit = env.cfg.max_turn
        shape = env.action_space(env.possible_agents[0]).shape
        self._box = gym.spaces.Box(-1.0, 1.0, shape=shape, dtype=np.float32)

    def action_space(self, agent):
        return self._box

    def step(self, actions):
        return self.env.step({a: np.clip(np.asarray(v, dtype=np.float64), -1.0, 1.0) * self.limit
                              for a, v in actions.items()})


class TimeLimitInfo(BaseParallelWrapper):
    """Each agent's info says whether its episode ended at the time limit (``TimeLimit.truncated``,
    the key SB3 reads): SuperSuit's SB3 wrapper folds truncation into ``done``, and without the key
    SB3's PPO reads the last step of every episode as terminal and never bootstraps its value there,
    where the MADDPG family does (the episode is cut at ``max_cycles``, not over)."""

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if any(truncs.values()) or any(terms.values()):
            # SuperSuit keeps these as each agent's ``terminal_observation`` and resets the env before
            # SB3 bootstraps from them: copies, whatever the env does with its buffers on reset
            obs = {a: np.array(o, copy=True) for a, o in obs.items()}
        infos = {a: {**infos.get(a, {}), "TimeLimit.truncated": bool(truncs.get(a)) and not bool(terms.get(a))}
                 for a in obs}
        return obs, rewards, terms, truncs, infos


class SeededEpisodes(BaseParallelWrapper):
    """Reset ``k`` (counted from ``first_episode``) seeds the env with episode ``k``'s own
    seed, whatever seed the caller passes: SB3 and SuperSuit reset without one, and a run
    resumed at episode ``k`` then meets the very episode the uninterrupted run met."""

    def __init__(self, env, seed: int, first_episode: int = 0):
        super().__init__(env)
        self.base_seed, self.episode = seed, first_episode

    def reset(self, seed=None, options=None):
        # the training loop's formula (runner.loop.episode_seed), which baselines cannot import
        episode_seed = int(np.random.SeedSequence([self.base_seed, self.episode]).generate_state(1)[0])
        self.episode += 1
        return self.env.reset(seed=episode_seed, options=options)


def make_vec_env(env_cfg: EnvConfig, seed: int, first_episode: int = 0):
    import supersuit as ss

    par = SeededEpisodes(TimeLimitInfo(UnitTurnActions(AUVSearchEnv(env_cfg))), seed, first_episode)
    vec = ss.pettingzoo_env_to_vec_env_v1(par)
    return ss.concat_vec_envs_v1(vec, 1, num_cpus=0, base_class="stable_baselines3")


def build_ppo(vec, cfg: PPOConfig):
    """SB3 PPO whose policy is the paper's CNN with linear actor and value heads."""
    from stable_baselines3 import PPO

    return PPO(
        "MlpPolicy", vec, n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
        learning_rate=cfg.learning_rate, gamma=cfg.gamma, ent_coef=cfg.ent_coef, device="cpu", verbose=0,
        policy_kwargs={"log_std_init": cfg.log_std_init, "features_extractor_class": paper_cnn_extractor(),
                       "features_extractor_kwargs": {"features_dim": cfg.hidden}, "net_arch": []},
    )


META = "auv_search.json"  # the suite's member of a policy zip: configs and the hash of configs and weights


def _content_hash(weights: bytes, config: dict) -> str:
    """SHA-256 over the weights and the configs they are loaded with, so neither can change alone."""
    return hashlib.sha256(weights + json.dumps(config, sort_keys=True).encode()).hexdigest()


class PolicyFileError(RuntimeError):
    """A PPO policy file that is missing, corrupt, not the suite's, or would run code."""


def policy_zip(model, config: dict) -> bytes:
    """SB3's zip of ``model`` (SB3 can load it), plus the suite's JSON member."""
    buf = io.BytesIO()
    model.save(buf)
    with zipfile.ZipFile(buf) as z:
        weights = z.read("policy.pth")
    with zipfile.ZipFile(buf, "a") as z:
        z.writestr(META, json.dumps({**config, "content_sha256": _content_hash(weights, config)}, sort_keys=True))
    return buf.getvalue()


def load_ppo(path: str | Path):
    """The PPO model of a policy zip, built from its configs; nothing in it is unpickled."""
    from benchmark.config import EnvConfig as _EnvConfig

    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"{path}: no such file (train first, or check the path)")
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if META not in names or "policy.pth" not in names:
                raise PolicyFileError(f"policy {path} was not written by this suite (no {META}); train again "
                                      "(SB3's own PPO.load would unpickle its data and run any code it holds)")
            meta, weights = json.loads(z.read(META)), z.read("policy.pth")
    except (zipfile.BadZipFile, OSError, ValueError) as err:  # zip CRC errors are BadZipFile
        raise PolicyFileError(f"policy {path} is unreadable (truncated or corrupt: {err}); train again") from err
    if not isinstance(meta, dict) or "content_sha256" not in meta:
        raise PolicyFileError(f"policy {path} has no content hash over its configs and weights (an older "
                              "version of the suite wrote it, or another program); train again")
    digest = meta.pop("content_sha256")
    if _content_hash(weights, meta) != digest:
        raise PolicyFileError(f"policy {path} is corrupt: its configs ({META}) or weights do not match their "
                              "hash; train again")
    try:
        state = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - pickle.UnpicklingError for anything but tensors
        raise PolicyFileError(f"policy {path} is refused: its weights hold code or objects this suite never "
                              "writes") from None
    try:
        env_cfg = _EnvConfig.from_mapping(meta["env"])
        model = build_ppo(make_vec_env(env_cfg, 0), PPOConfig.from_mapping(meta["ppo"]))
        model.policy.load_state_dict(state)
    except (KeyError, ValueError, RuntimeError) as err:
        raise PolicyFileError(f"policy {path}: its weights do not fit the network its configs describe "
                              f"({type(err).__name__}); train again") from None
    return model, env_cfg


class PPOPolicy:
    """A trained shared PPO policy, acting deterministically for every AUV at once."""

    name = "ps_ppo"

    def __init__(self, path: str | Path, threads: int = 1):
        torch.set_num_threads(threads)
        self.model, self.trained_env = load_ppo(path)

    @classmethod
    def from_model(cls, model, trained_env) -> "PPOPolicy":
        """The policy of a model in training (the periodic evaluation's), not of a file."""
        policy = cls.__new__(cls)
        policy.model, policy.trained_env = model, trained_env
        return policy

    def reset(self, env, seed: int | None = None) -> None:
        trained = (self.trained_env.n_agents, self.trained_env.obs_size, self.trained_env.obs_pose)
        shape = tuple(self.model.observation_space.shape)
        if tuple(env.observation_space(env.possible_agents[0]).shape) != shape:
            raise ValueError(f"this ps_ppo policy was trained on observations {shape} (n_agents, obs_size, "
                             f"obs_pose = {trained}); the scenario's differ: evaluate it on a scenario with "
                             "the same obs_size and obs_pose")
        self.env = env
        self.high = env.cfg.max_turn

    def act(self, obs: dict) -> dict:
        batch = np.stack([obs[a] for a in self.env.agents])
        actions, _ = self.model.predict(batch, deterministic=True)
        unit = np.clip(np.asarray(actions, dtype=np.float64).reshape(len(batch), -1), -1.0, 1.0)
        actions = unit * self.high  # the policy acts on [-1, 1] (UnitTurnActions)
        return {a: actions[i] for i, a in enumerate(self.env.agents)}

