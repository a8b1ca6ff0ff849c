"""MADDPG with two switches, ``encoder`` (mlp | cnn) and ``replay`` (uniform | prioritized).

Algorithm 1 of the paper: at every step, every agent ``i`` draws its own minibatch,
regresses its centralised critic on ``y = r_i + gamma * Q'_i(s', mu'_1(o'_1), ..)``,
ascends ``Q_i(s, a_1, .., mu_i(o_i), .., a_N)`` with its actor, and soft-updates its
targets. All ``N`` agents run as one batched computation (:mod:`algorithms.networks`);
with prioritized replay each agent's critic loss is weighted by its IS weights and its
TD errors set its tree's priorities (Eqs. 41-43).

The learner sees only arrays and shapes (:class:`AgentSpec`), never the environment.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import torch

from algorithms.allocator import keep_freed_memory
from algorithms.config import LearnerConfig
from algorithms.networks import BatchedActor, BatchedCritic
from algorithms.replay import Batch, ReplayBuffer

# An action within 10% of the bound counts as saturated (a capped pre-activation of 1.5
# still gives tanh 0.9: a near-full turn).
SATURATION = 0.9


@dataclass(frozen=True)
class AgentSpec:
    """What the learner must know of a multi-agent task: its agents' spaces."""

    n_agents: int
    obs_shape: tuple[int, ...]
    act_dim: int
    act_high: float
    state_shape: tuple[int, ...] | None = None  # needed by the CNN critic


def resolve_device(name: str) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("LearnerConfig.device: 'cuda' was asked for but no CUDA device is available")
    return torch.device(name)


class MADDPG:
    def __init__(self, cfg: LearnerConfig, spec: AgentSpec, seed: int):
        if cfg.encoder == "cnn" and (spec.state_shape is None or len(spec.state_shape) != 3 or len(spec.obs_shape) != 3):
            raise ValueError("encoder 'cnn' needs image observations (C, H, W) and an image global state")
        torch.set_num_threads(cfg.threads)
        if cfg.keep_freed_memory:
            keep_freed_memory()
        self.cfg, self.spec = cfg, spec
        self.device = resolve_device(cfg.device)
        self.rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        g = spec.n_agents
        self.actor = BatchedActor(g, cfg.encoder, spec.obs_shape, spec.act_dim, cfg.hidden, spec.act_high,
                                  cfg.channels_last).to(self.device)
        # the critic's pass in the actor's loss and the target networks need no gradient through
        # the CNN: they may run compiled; the actor, which also acts one step at a time, stays eager
        self.critic = BatchedCritic(g, cfg.encoder, g, spec.obs_shape, spec.state_shape, spec.act_dim, cfg.hidden,
                                    cfg.channels_last, cfg.compile_pooling, cfg.critic_reads_obs).to(self.device)
        self.target_actor = copy.deepcopy(self.actor).requires_grad_(False)
        if self.target_actor.cnn is not None:
            self.target_actor.cnn.compiled = cfg.compile_pooling
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        # Adam is element-wise, so one optimiser over stacked parameters equals one per agent;
        # the fused kernel does the whole step in one pass over the parameters.
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.buffer = ReplayBuffer(
            cfg.buffer_capacity, g, spec.obs_shape, spec.act_dim,
            spec.state_shape if cfg.encoder == "cnn" else None, groups=g,
            prioritized=cfg.replay == "prioritized", alpha=cfg.per_alpha, eps=cfg.per_eps,
        )
        self._eye = torch.eye(g, device=self.device)
        self.updates = 0

    # -- acting ----------------------------------------------------------------------------

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        """Joint action ``(A, act_dim)`` for the joint observation ``(A, *obs_shape)``."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device)[:, None]
        a = self.actor(x)[:, 0].cpu().numpy().astype(np.float64)
        if explore and self.cfg.noise_std > 0:
            high = self.spec.act_high
            a = np.clip(a + self.rng.normal(0.0, self.cfg.noise_std * high, a.shape), -high, high)
        return a

    def random_actions(self) -> np.ndarray:
        """Uniform actions for the warm-up episodes, from the learner's own RNG."""
        high = self.spec.act_high
        return self.rng.uniform(-high, high, (self.spec.n_agents, self.spec.act_dim))

    # -- learning --------------------------------------------------------------------------

    def ready(self) -> bool:
        return len(self.buffer) >= self.cfg.batch_size

    def update(self, progress: float) -> dict[str, float]:
        """One update of every agent on its own minibatch; ``progress`` in [0, 1] anneals beta."""
        cfg = self.cfg
        beta = cfg.per_beta0 + (1.0 - cfg.per_beta0) * min(max(progress, 0.0), 1.0)
        batch = self.buffer.sample(self.rng, cfg.batch_size, beta=beta, shared=cfg.shared_minibatch)
        losses, td = self.update_on_batch(batch)
        self.buffer.update_priorities(batch.slots, td)
        return losses

    def _tensor(self, x: np.ndarray | None) -> torch.Tensor | None:
        """The array as a tensor without a copy where its strides allow (the replay hands
        out strided views of channels-last frames; a copy here would undo that layout)."""
        if x is None:
            return None
        if not x.flags.writeable or min(x.strides, default=1) <= 0:
            x = np.ascontiguousarray(x)  # broadcast (shared-minibatch) arrays
        return torch.as_tensor(x, device=self.device)

    def update_on_batch(self, batch: Batch) -> tuple[dict[str, float], np.ndarray]:
        """Critic, actor and target updates on given minibatches; returns losses and TD errors."""
        cfg, g = self.cfg, self.spec.n_agents
        obs, next_obs = self._tensor(batch.obs), self._tensor(batch.next_obs)  # (G, B, A, *obs)
        actions, rewards = self._tensor(batch.actions), self._tensor(batch.rewards)
        not_done = 1.0 - self._tensor(batch.terminated).float()
        weights = self._tensor(batch.weights)
        own = torch.arange(g, device=self.device)
        critic_in = self._tensor(batch.state) if cfg.encoder == "cnn" else obs
        next_critic_in = self._tensor(batch.next_state) if cfg.encoder == "cnn" else next_obs

        with torch.no_grad():
            next_joint = self._target_actions(next_obs)
            q_next = self.target_critic(next_critic_in, next_joint, next_obs)
            y = rewards[own, :, own] + cfg.gamma * not_done * q_next

        q = self.critic(critic_in, actions, obs)
        td = y - q
        critic_loss = (weights * td.pow(2)).mean(dim=1).sum()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self._clip(self.critic)
        self.critic_opt.step()

        own_obs = torch.diagonal(obs, dim1=0, dim2=2).movedim(-1, 0)  # (G, B, *obs), a view
        pre = self.actor.pre_activation(own_obs)  # (G, B, act)
        mine = torch.tanh(pre) * self.actor.high
        mask = self._eye[:, None, :, None]  # agent g's own slot in minibatch g
        joint = actions * (1 - mask) + mine[:, :, None, :] * mask
        self.critic.requires_grad_(False)
        q_pi = self.critic(critic_in, joint, obs)
        # openai/maddpg's policy loss: -Q plus a small penalty on the pre-tanh output
        actor_loss = -q_pi.mean(dim=1).sum() + cfg.policy_reg * pre.pow(2).mean(dim=(1, 2)).sum()
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.critic.requires_grad_(True)
        self._clip(self.actor)
        self.actor_opt.step()

        self._soft_update()
        self.updates += 1
        with torch.no_grad():
            saturated = (mine.abs() >= SATURATION * self.actor.high).float().mean()
        losses = {"critic_loss": critic_loss.item() / g, "actor_loss": actor_loss.item() / g,
                  "q_abs": q.detach().abs().mean().item(), "preact_abs": pre.detach().abs().mean().item(),
                  "saturation": saturated.item()}
        return losses, td.detach().cpu().numpy()

    def _target_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        """``mu'_j(o'_j)`` for every agent ``j`` of every minibatch: ``(G, B, A, act)``.

        Target actor ``j`` runs on agent ``j``'s next observations of all ``G`` minibatches at
        once, ``G * B`` samples, in chunks of ``forward_chunk`` samples over all actors: one
        pass over all of them allocates hundreds of MB of activations that fault in afresh
        (``scripts/bench_learner.py --agents 9 --learner forward_chunk=100000000`` times the
        whole step without chunks). With the replay's channels-last frames,
        ``(G, B, H, W, A, C)`` in memory, every chunk is a view: no copy.
        """
        g, b = next_obs.shape[:2]
        if self.cfg.shared_minibatch:  # one minibatch, repeated: run it once
            acts = self.target_actor(next_obs[0].transpose(0, 1))  # (A, B, act)
            return acts.transpose(0, 1)[None].expand(g, -1, -1, -1)
        per_actor = next_obs.movedim(2, 0).reshape(g, g * b, *next_obs.shape[3:])  # (A, G*B, *obs)
        rows = max(1, self.cfg.forward_chunk // g)
        acts = torch.cat([self.target_actor(c) for c in per_actor.split(rows, dim=1)], dim=1)
        return acts.reshape(g, g, b, -1).permute(1, 2, 0, 3)

    def _clip(self, module: torch.nn.Module) -> None:
        """Per-agent gradient-norm clipping (each agent's slice of the stacked parameters)."""
        if self.cfg.grad_clip <= 0:
            return
        g = self.spec.n_agents
        # (G, ...) views of each gradient: agent-major along the first axis in every layout
        # (a reshape of a channels-last convolution weight would copy, and scale the copy)
        per_agent = [p.grad.unflatten(0, (g, -1)) for p in module.parameters() if p.grad is not None]
        norms = torch.sqrt(sum(pa.pow(2).flatten(1).sum(dim=1) for pa in per_agent))
        scale = torch.clamp(self.cfg.grad_clip / (norms + 1e-6), max=1.0)
        for pa in per_agent:
            pa.mul_(scale.view(g, *([1] * (pa.dim() - 1))))

    @torch.no_grad()
    def _soft_update(self) -> None:
        tau = self.cfg.tau
        for target, source in ((self.target_actor, self.actor), (self.target_critic, self.critic)):
            torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)

    # -- checkpointing ---------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "target_actor": self.target_actor.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "buffer": self.buffer.state_dict(),
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "updates": self.updates,
        }

    def load_state_dict(self, d: dict) -> None:
        self.actor.load_state_dict(d["actor"])
        self.critic.load_state_dict(d["critic"])
        self.target_actor.load_state_dict(d["target_actor"])
        self.target_critic.load_state_dict(d["target_critic"])
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])
        self.buffer.load_state_dict(d["buffer"])
        self.rng.bit_generator.state = d["rng"]
        torch.set_rng_state(d["torch_rng"])
        self.updates = d["updates"]

    def policy_state_dict(self) -> dict:
        """Just what acting needs (for evaluation checkpoints)."""
        return {"actor": self.actor.state_dict()}
