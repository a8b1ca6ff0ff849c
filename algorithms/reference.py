"""MADDPG written the way most public code is: a Python loop over per-agent modules.

It is the yardstick for the batched learner: the tests load the same weights into both
and check they compute the same outputs, gradients and updates; the benchmark script
times both. Same minibatch layout as :class:`algorithms.replay.Batch`, made contiguous
(``(N, C, H, W)`` images, PyTorch's default) as most public code's own buffers hand it out;
``contiguous=False`` keeps the replay's channels-last strides instead.
"""

from __future__ import annotations

import numpy as np
import torch

from algorithms.config import LearnerConfig
from algorithms.maddpg import AgentSpec
from algorithms.networks import Actor, Critic
from algorithms.replay import Batch


class ReferenceMADDPG:
    def __init__(self, cfg: LearnerConfig, spec: AgentSpec, seed: int, contiguous: bool = True):
        torch.manual_seed(seed)
        self.cfg, self.spec = cfg, spec
        self.contiguous = contiguous
        n = spec.n_agents
        self.actors = [Actor(cfg.encoder, spec.obs_shape, spec.act_dim, cfg.hidden, spec.act_high) for _ in range(n)]
        self.critics = [
            Critic(cfg.encoder, n, spec.obs_shape, spec.state_shape, spec.act_dim, cfg.hidden) for _ in range(n)
        ]
        self.target_actors = [self._copy(a) for a in self.actors]
        self.target_critics = [self._copy(c) for c in self.critics]
        self.actor_opts = [torch.optim.Adam(a.parameters(), lr=cfg.actor_lr) for a in self.actors]
        self.critic_opts = [torch.optim.Adam(c.parameters(), lr=cfg.critic_lr) for c in self.critics]

    @staticmethod
    def _copy(module: torch.nn.Module) -> torch.nn.Module:
        import copy

        return copy.deepcopy(module).requires_grad_(False)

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
                y = reward + cfg.gamma * not_done * self.target_critics[i](next_critic_in, next_joint)
            td = y - self.critics[i](critic_in, actions)
            loss = (weights * td.pow(2)).mean()
            self.critic_opts[i].zero_grad()
            loss.backward()
            self.critic_opts[i].step()

            joint = [actions[:, j] for j in range(n)]
            joint[i] = self.actors[i](obs[:, i])
            actor_loss = -self.critics[i](critic_in, torch.stack(joint, dim=1)).mean()
            self.actor_opts[i].zero_grad()
            actor_loss.backward()
            self.actor_opts[i].step()
            tds.append(td.detach())
        with torch.no_grad():
            for targets, sources in ((self.target_actors, self.actors), (self.target_critics, self.critics)):
                for t, s in zip(targets, sources):
                    for tp, sp in zip(t.parameters(), s.parameters()):
                        tp.lerp_(sp, cfg.tau)
        return tds
