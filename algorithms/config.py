"""Learner settings: Table 2 of the paper as defaults, each a validated key.

The four named methods are corners of one learner with two switches (MODEL.md section 6):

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
    noise_std: float = spec(0.5, "Gaussian exploration noise, as a fraction of the largest action (MODEL.md's "
                                 "0.1 cannot move an actor off the turn limit; see docs/model.md)",
                            source="ours", minimum=0)
    noise_final: float = spec(1.0, "exploration noise at the end of training as a fraction of noise_std, reached "
                                   "linearly over the learning steps (1 keeps it constant)", source="ours",
                              minimum=0, maximum=1)
    lr_final: float = spec(1.0, "actor and critic learning rates at the end of training as a fraction of actor_lr "
                                "and critic_lr, reached linearly over the learning steps (1 keeps them constant)",
                           source="ours", exclusive_minimum=0, maximum=1)
    policy_average: float = spec(0.0, "rate per update of an exponential moving average of the actor's weights "
                                      "(Polyak averaging of the policy); above 0 the periodic evaluations and the "
                                      "saved policies use the average, while acting in training and every update "
                                      "use the actor itself: learning is unchanged, the deployed policy is "
                                      "smoothed over about 1/rate updates (0: the actor is the policy)",
                                 source="ours", minimum=0, maximum=1)
    target_noise: float = spec(0.0, "target policy smoothing (TD3, Fujimoto et al. 2018): Gaussian noise on the "
                                    "target actors' actions in the critic's target, as a fraction of the largest "
                                    "action; 0 disables", source="ours", minimum=0)
    target_noise_clip: float = spec(0.5, "bound on the target policy smoothing noise, as a fraction of the largest "
                                         "action", source="ours", minimum=0)
    critic_loss: str = spec("mse", "the critic's regression loss on the TD error: squared (the paper's) or Huber "
                                   "(quadratic within 1, linear beyond)", source="ours", enum=("mse", "huber"))
    update_every: int = spec(1, "env steps between updates (Algorithm 1 updates at every step)",
                             source="ours", minimum=1)
    shared_minibatch: bool = spec(False, "one minibatch for all agents instead of one per agent (faster; "
                                         "not the paper's Algorithm 1)", source="ours")
    grad_clip: float = spec(0.5, "max gradient norm per agent's network (actor and critic), as openai/maddpg's "
                                 "grad_norm_clipping; 0 disables", source="ours", minimum=0)
    policy_reg: float = spec(1e-2, "weight of mean(pre-tanh action^2) in the actor's loss (openai/maddpg's "
                                   "p_reg, there 1e-3, which here leaves most actions at the turn limit): keeps "
                                   "tanh out of saturation, where the actor's gradient vanishes",
                             source="ours", minimum=0)
    final_layer_init: float = spec(0.0, "the actor's and critic's last layers start uniform in [-x, x] (DDPG, "
                                        "Lillicrap et al. 2016, sec. 7: 3e-3), so every actor starts near a zero "
                                        "turn; 0 keeps torch's default (3e-3 did not help PER-CMADDPG's seed 0: "
                                        "docs/model.md)", source="ours", minimum=0)
    critic_reads_obs: bool = spec(True, "the CNN critic also reads all agents' observations, flattened, beside "
                                        "the global state (section 4.6); without them it cannot tell whose "
                                        "action is whose (the MLP critic always reads them)", source="ours")
    critic_obs: str = spec("all", "what the CNN critic reads of the agents' observations with critic_reads_obs: "
                                  "all of them, flattened; only each agent's pose (the observation's constant "
                                  "pose planes as numbers: enough to tell whose action is whose, 25x fewer inputs); "
                                  "or all of them, each agent's embedded to critic_obs_width numbers by weights of "
                                  "its own (a low-rank first layer: fewer FLOPs, another function)",
                           source="ours", enum=("all", "pose", "embedded"))
    critic_obs_width: int = spec(16, "numbers each agent's observation is embedded to with critic_obs: embedded",
                                 source="ours", minimum=1)
    pose_input: str = spec("planes", "how the networks read the pose planes of an observation (AgentSpec."
                                     "pose_channels): as planes through the encoder; as numbers joining the "
                                     "head after it (another function); or folded: the planes' function and "
                                     "parameters, computed from the numbers (a constant plane's convolution is a "
                                     "bias map, its flattened cells share one gradient), rounded differently. "
                                     "With vector or folded the replay stores the pose once per frame",
                           source="ours", enum=("planes", "vector", "folded"))
    eval_interval: int = spec(10, "training episodes between noise-free evaluations on fixed seeds; 0 disables",
                              source="ours", minimum=0)
    eval_episodes: int = spec(2, "episodes of each periodic evaluation (fixed seeds, no exploration noise)",
                              source="ours", minimum=1)
    per_alpha: float = spec(0.6, "prioritization exponent alpha", source="ours", minimum=0)
    per_beta0: float = spec(0.4, "initial importance-sampling exponent beta (annealed to 1)", source="ours",
                            minimum=0, maximum=1)
    per_eps: float = spec(1e-6, "priority offset eps", source="ours", exclusive_minimum=0)
    threads: int = spec(2, "torch intra-op threads (results are bit-identical only at a fixed count)", minimum=1)
    device: str = spec("cpu", "torch device: cpu, or cuda when asked and available", enum=("cpu", "cuda"))
    channels_last: bool = spec(True, "channels-last layout for the batched convolutions", source="ours")
    conv_apart: bool = spec(True, "each agent's convolutions as their own ungrouped calls instead of one grouped "
                                  "call over the agents (the same parameters and function; oneDNN's grouped CPU "
                                  "kernel is slow at a few channels per group: python -m scripts.bench_variants)",
                            source="ours")
    compile_pooling: bool = spec(True, "torch.compile the pooling, ReLU and flatten of the update's passes that "
                                       "need no gradient (exact operations: the numbers equal eager ones; eager, "
                                       "with a warning, where compiling fails)", source="ours")
    keep_freed_memory: bool = spec(True, "glibc keeps freed large blocks for reuse instead of returning them "
                                         "to the OS (process-wide; speed only)", source="ours")
    forward_chunk: int = spec(6144, "samples, summed over agents, in one chunk of the target-actor pass (bounds "
                                    "the fresh memory one pass faults in; the result does not depend on it)",
                              source="ours", minimum=1)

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


    def pose_numbers(self, pose_channels: int) -> int:
        """How many of an observation's trailing constant pose planes (AgentSpec.pose_channels)
        the networks read as numbers, and the replay stores once per frame: all with
        ``pose_input: vector`` or ``folded``, none with ``planes``."""
        return pose_channels if self.pose_input in ("vector", "folded") else 0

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
