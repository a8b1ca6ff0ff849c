"""Learner settings: Table 2 of the paper as defaults, each a validated key.

The four named methods are corners of one learner with two switches (the encoder of §4.5 and
the replay of Eqs. 41-43):

=============  =======  ===========
method         encoder  replay
=============  =======  ===========
maddpg         mlp      uniform
cmaddpg        cnn      uniform
per_cmaddpg    cnn      prioritized
per_maddpg     mlp      prioritized   (ours: completes the 2 x 2 ablation)
=============  =======  ===========
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import fieldspec
from fieldspec import spec

METHODS: dict[str, dict[str, str]] = {
    "maddpg": {"encoder": "mlp", "replay": "uniform"},
    "cmaddpg": {"encoder": "cnn", "replay": "uniform"},
    "per_cmaddpg": {"encoder": "cnn", "replay": "prioritized"},
    "per_maddpg": {"encoder": "mlp", "replay": "prioritized"},
}


@dataclass(frozen=True)
class LearnerConfig(fieldspec.Config):
    """Hyperparameters of the MADDPG family (paper Table 2 unless marked ours)."""

    encoder: str = spec("cnn", "network encoder: the paper's CNN or an MLP on flattened inputs", enum=("mlp", "cnn"))
    replay: str = spec("prioritized", "experience replay: uniform or proportional prioritized",
                       enum=("uniform", "prioritized"))
    episodes: int = spec(1000, "training episodes N1", minimum=1)
    warmup_episodes: int = spec(100, "initial episodes with uniformly random actions", minimum=0)
    buffer_capacity: int = spec(500_000, "replay capacity (transitions)", minimum=1)
    batch_size: int = spec(256, "minibatch size per agent", minimum=1)
    gamma: float = spec(0.99, "discount factor", minimum=0, maximum=1)
    tau: float = spec(0.01, "soft target update rate (every update)", exclusive_minimum=0, maximum=1)
    actor_lr: float = spec(1e-3, "actor learning rate (Adam)", exclusive_minimum=0)
    critic_lr: float = spec(1e-3, "critic learning rate (Adam)", exclusive_minimum=0)
    hidden: int = spec(64, "units of each hidden fully connected layer", minimum=1)
    noise_std: float = spec(0.5, "Gaussian exploration noise as a fraction of the largest action (the paper's 0.1 "
                                 "cannot move a saturated actor; docs/model.md)", source="ours", minimum=0)
    noise_final: float = spec(1.0, "exploration noise at the end of training as a fraction of noise_std, reached "
                                   "linearly (1: constant)", source="ours", minimum=0, maximum=1)
    lr_final: float = spec(1.0, "both learning rates at the end of training as a fraction of their start, reached "
                                "linearly (1: constant)", source="ours", exclusive_minimum=0, maximum=1)
    policy_average: float = spec(0.0, "per-update rate of the moving average of the actor's weights that is "
                                      "deployed (learning unchanged; 0: the actor itself)", source="ours",
                                 minimum=0, maximum=1)
    target_noise: float = spec(0.0, "TD3's target policy smoothing noise, as a fraction of the largest action "
                                    "(0: off)", source="ours", minimum=0)
    target_noise_clip: float = spec(0.5, "bound on the target smoothing noise, as a fraction of the largest action",
                                    source="ours", minimum=0)
    critic_loss: str = spec("mse", "the critic's loss on the TD error: squared (the paper's) or Huber",
                            source="ours", enum=("mse", "huber"))
    update_every: int = spec(1, "env steps between updates (Algorithm 1 updates at every step)",
                             source="ours", minimum=1)
    grad_clip: float = spec(0.5, "max gradient norm per agent's network, as openai/maddpg's (0: off)",
                            source="ours", minimum=0)
    policy_reg: float = spec(1e-2, "weight of mean(pre-tanh action^2) in the actor's loss (openai/maddpg's p_reg)",
                             source="ours", minimum=0)
    critic_reads_obs: bool = spec(True, "the CNN critic also reads every agent's observation beside the global "
                                        "state, so it can tell whose action is whose", source="ours")
    eval_interval: int = spec(10, "training episodes between noise-free evaluations on the validation seeds "
                                  "(0: none)", source="ours", minimum=0)
    eval_episodes: int = spec(2, "episodes of each periodic evaluation", source="ours", minimum=1)
    per_alpha: float = spec(0.6, "prioritization exponent alpha", source="ours", minimum=0)
    per_beta0: float = spec(0.4, "initial importance-sampling exponent beta (annealed to 1)", source="ours",
                            minimum=0, maximum=1)
    per_eps: float = spec(1e-6, "priority offset eps", source="ours", exclusive_minimum=0)
    threads: int = spec(2, "torch intra-op threads (results are bit-identical only at a fixed count)", minimum=1)

    def check(self) -> None:
        if self.buffer_capacity < self.batch_size:
            raise ValueError(
                f"LearnerConfig.buffer_capacity: must hold at least one minibatch (batch_size {self.batch_size}), "
                f"got {self.buffer_capacity}; such a run would never make an update"
            )
        if self.warmup_episodes > self.episodes:
            raise ValueError(
                f"LearnerConfig.warmup_episodes: must not exceed episodes ({self.episodes}), got {self.warmup_episodes}"
            )

    @classmethod
    def for_method(cls, method: str, **overrides: Any) -> "LearnerConfig":
        """The config of a named method, with any other key overridden."""
        if method not in METHODS:
            raise ValueError(f"method: unknown method {method!r}; known: {sorted(METHODS)}")
        clash = set(overrides) & {"encoder", "replay"}
        if clash:
            raise ValueError(f"method {method!r} fixes {sorted(clash)}; drop them from the overrides")
        return cls.from_mapping({**METHODS[method], **overrides})

    def replace(self, **changes: Any) -> "LearnerConfig":
        return dataclasses.replace(self, **changes)
