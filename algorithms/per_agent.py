"""MADDPG written the way most public code is: a Python loop over per-agent modules.

It is the yardstick for the batched learner: the tests load the same weights into both
and check they compute the same outputs, gradients and updates; the benchmark script
times both. Public code's habits, kept on purpose: images arrive contiguous
``(N, C, H, W)`` (PyTorch's default, as its own buffers hand them out) and the CNN runs its
layers in the order the paper lists them (§4.5), conv, ReLU, pool. ``tuned=True`` gives the loop
the batched learner's memory layout and layer order (the replay's channels-last strides,
pooling before ReLU), so the benchmark can show what batching and the batched learner's
remaining choices buy.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch.nn import functional as F

from algorithms.config import LearnerConfig
from algorithms.layers import PaperCNN
from algorithms.maddpg import AgentSpec
from algorithms.networks import Actor, Critic
from algorithms.replay import Batch


class ListedOrderCNN(PaperCNN):
    """:class:`PaperCNN` with ReLU before each pool, as the paper lists the layers (§4.5) (the same
    function: ReLU is monotone, so it commutes with max-pooling)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.max_pool2d(F.relu(self.conv1(x)), 2, stride=2)
        x = F.max_pool2d(F.relu(self.conv2(x)), 3, stride=1, padding=1)
        return x.flatten(1)


def _listed_order(module: Actor | Critic) -> Actor | Critic:
    if isinstance(module.encoder, PaperCNN):
        cnn = ListedOrderCNN(module.encoder.conv1.in_channels)
        cnn.load_state_dict(module.encoder.state_dict())
        module.encoder = cnn
    return module


class PerAgentMADDPG:
    def __init__(self, cfg: LearnerConfig, spec: AgentSpec, seed: int, tuned: bool = False):
        torch.manual_seed(seed)
        self.cfg, self.spec = cfg, spec
        self.contiguous = not tuned
        n = spec.n_agents
        style = (lambda m: m) if tuned else _listed_order
        self.actors = [style(Actor(cfg.encoder, spec.obs_shape, spec.act_dim, cfg.hidden, spec.act_high))
                       for _ in range(n)]
        self.critics = [
            style(Critic(cfg.encoder, n, spec.obs_shape, spec.state_shape, spec.act_dim, cfg.hidden,
                         cfg.critic_reads_obs)) for _ in range(n)
        ]
        self.target_actors = [self._copy(a) for a in self.actors]
        self.target_critics = [self._copy(c) for c in self.critics]
        self.actor_opts = [torch.optim.Adam(a.parameters(), lr=cfg.actor_lr) for a in self.actors]
        self.critic_opts = [torch.optim.Adam(c.parameters(), lr=cfg.critic_lr) for c in self.critics]

    @staticmethod
    def _copy(module: torch.nn.Module) -> torch.nn.Module:
        return copy.deepcopy(module).requires_grad_(False)

    def _clip(self, module: torch.nn.Module) -> None:
        if self.cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(module.parameters(), self.cfg.grad_clip)

    def update_on_batch(self, batch: Batch) -> list[torch.Tensor]:
        """One update of every agent, agent after agent; returns each agent's TD errors."""
        cfg, n = self.cfg, self.spec.n_agents
        tensor = (lambda x: torch.as_tensor(np.ascontiguousarray(x))) if self.contiguous else torch.as_tensor
        tds = []
        for i in range(n):
            obs = tensor(batch.obs[i])  # (B, A, *obs)
            next_obs = tensor(batch.next_obs[i])
            actions = tensor(batch.actions[i])  # (B, A, act)
            reward = tensor(batch.rewards[i][:, i])
            not_done = 1.0 - tensor(batch.terminated[i]).float()
            weights = tensor(batch.weights[i])
            if cfg.encoder == "cnn":
                critic_in, next_critic_in = tensor(batch.state[i]), tensor(batch.next_state[i])
            else:
                critic_in, next_critic_in = obs, next_obs
            with torch.no_grad():
                next_joint = torch.stack([self.target_actors[j](next_obs[:, j]) for j in range(n)], dim=1)
                y = reward + cfg.gamma * not_done * self.target_critics[i](next_critic_in, next_joint, next_obs)
            td = y - self.critics[i](critic_in, actions, obs)
            loss = (weights * td.pow(2)).mean()
            self.critic_opts[i].zero_grad()
            loss.backward()
            self._clip(self.critics[i])
            self.critic_opts[i].step()

            joint = [actions[:, j] for j in range(n)]
            pre = self.actors[i].pre_activation(obs[:, i])
            joint[i] = torch.tanh(pre) * self.actors[i].high
            actor_loss = -self.critics[i](critic_in, torch.stack(joint, dim=1), obs).mean()
            actor_loss = actor_loss + cfg.policy_reg * pre.pow(2).mean()
            self.actor_opts[i].zero_grad()
            actor_loss.backward()
            self._clip(self.actors[i])
            self.actor_opts[i].step()
            tds.append(td.detach())
        with torch.no_grad():
            for targets, sources in ((self.target_actors, self.actors), (self.target_critics, self.critics)):
                for t, s in zip(targets, sources):
                    for tp, sp in zip(t.parameters(), s.parameters()):
                        tp.lerp_(sp, cfg.tau)
        return tds
