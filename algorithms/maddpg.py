"""MADDPG with two switches, ``encoder`` (mlp | cnn) and ``replay`` (uniform | prioritized).

Algorithm 1 of the paper: at every step, every agent ``i`` draws its own minibatch,
regresses its centralised critic on ``y = r_i + gamma * Q'_i(s', mu'_1(o'_1), ..)``,
ascends ``Q_i(s, a_1, .., mu_i(o_i), .., a_N)`` with its actor, and soft-updates its
targets. All ``N`` agents run as one batched computation (:mod:`algorithms.networks`);
with prioritized replay each agent's critic loss is weighted by its IS weights and its
TD errors set its tree's priorities (Eqs. 41-43).

One learner object may also train ``S`` independent seeds at once (``seed`` a sequence):
each seed keeps its own replay (and priority trees), RNG stream, noise and initial
weights (drawn as the single-seed learner draws them), and the ``S x N`` actors and
critics run as one grouped computation, the batched-agents design extended to seeds (as
JaxMARL vmaps seeds). Seed ``k`` of a batched learner computes what the single-seed
learner of seed ``k`` computes (``tests/test_learner.py`` checks it after many updates).

The learner sees only arrays and shapes (:class:`AgentSpec`), never the environment.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np
import torch

from torch.profiler import record_function

from algorithms.allocator import keep_freed_memory
from algorithms.config import LearnerConfig
from algorithms.networks import BatchedActor, BatchedCritic
from algorithms.speed import SpeedConfig
from algorithms.replay import Batch, ReplayBuffer

# An action within 10% of the bound counts as saturated (a capped pre-activation of 1.5
# still gives tanh 0.9: a near-full turn).
SATURATION = 0.9
# The diagnostics of one update, per seed (MADDPG.update_seeds).
UPDATE_STATS = ("critic_loss", "actor_loss", "q_abs", "preact_abs", "saturation")


@dataclass(frozen=True)
class AgentSpec:
    """What the learner must know of a multi-agent task: its agents' spaces."""

    n_agents: int
    obs_shape: tuple[int, ...]
    act_dim: int
    act_high: float
    state_shape: tuple[int, ...] | None = None  # needed by the CNN critic
    # trailing channels of an image observation that are constant planes (the env's pose):
    # the replay stores them once per frame and rebuilds the planes in each minibatch
    pose_channels: int = 0
    # trailing channels of the state that hold only 0 and 1 (the env's true AUV positions):
    # the replay stores them as bytes
    state_binary_channels: int = 0


class _StatsTable:
    """Every seed's diagnostics of one update, ``(S, len(UPDATE_STATS))``, on the learner's
    device until first read: on CUDA a read waits for the device, so the update never reads
    them itself and the training loop reads them once per episode."""

    def __init__(self, values: torch.Tensor):
        self.values, self.rows = values, None

    def row(self, k: int) -> list[float]:
        if self.rows is None:
            self.rows = self.values.tolist()
        return self.rows[k]


class UpdateStats(Mapping):
    """One seed's diagnostics of one update (:data:`UPDATE_STATS`), a read-only mapping of
    floats read from the device when first looked up."""

    __slots__ = ("_table", "_k")

    def __init__(self, table: _StatsTable, k: int):
        self._table, self._k = table, k

    def __getitem__(self, name: str) -> float:
        try:
            return self._table.row(self._k)[UPDATE_STATS.index(name)]
        except ValueError:
            raise KeyError(name) from None

    def __iter__(self) -> Iterator[str]:
        return iter(UPDATE_STATS)

    def __len__(self) -> int:
        return len(UPDATE_STATS)

    def __repr__(self) -> str:
        return repr(dict(self))


def resolve_device(name: str) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("SpeedConfig.device (--learner device=...): 'cuda' was asked for but no CUDA device is available")
    return torch.device(name)


def _stacked(modules: Sequence[torch.nn.Module], into: torch.nn.Module) -> torch.nn.Module:
    """``into`` (built for ``S x N`` groups) holding the ``S`` modules' parameters one after
    another: every parameter of the batched modules is group-major along its first axis."""
    with torch.no_grad():
        for name, p in into.named_parameters():
            p.copy_(torch.cat([m.get_parameter(name) for m in modules]))
    return into


def _seed_slice(state: dict[str, torch.Tensor], k: int, n_seeds: int) -> dict[str, torch.Tensor]:
    """Seed ``k``'s share of a batched module's state dict (group-major first axes)."""
    out = {}
    for name, t in state.items():
        rows = t.shape[0] // n_seeds
        out[name] = t[k * rows:(k + 1) * rows].clone()
    return out


class MADDPG:
    def __init__(self, cfg: LearnerConfig, spec: AgentSpec, seed: int | Sequence[int], speed: SpeedConfig | None = None):
        if cfg.encoder == "cnn" and (spec.state_shape is None or len(spec.state_shape) != 3 or len(spec.obs_shape) != 3):
            raise ValueError("encoder 'cnn' needs image observations (C, H, W) and an image global state")
        self.seeds = [int(seed)] if np.isscalar(seed) else [int(s) for s in seed]
        if not self.seeds:
            raise ValueError("MADDPG: at least one seed")
        torch.set_num_threads(cfg.threads)
        self.speed = speed = speed or SpeedConfig()
        if speed.keep_freed_memory:
            keep_freed_memory()
        self.cfg, self.spec = cfg, spec
        self._reads_obs = self.critic_extra_width() > 0  # fixed: not recomputed at every update
        self.device = resolve_device(speed.device)
        self.n_seeds, n = len(self.seeds), spec.n_agents
        self.groups = g = self.n_seeds * n  # group (s, i): seed s's agent i
        self.rngs = [np.random.default_rng(s) for s in self.seeds]
        self.rng = self.rngs[0]
        actors, critics = [], []
        for s in self.seeds:  # each seed's networks drawn exactly as a single-seed learner draws them
            torch.manual_seed(s)
            actors.append(self._actor(n))
            critics.append(self._critic(n))
        self.actor = actors[0] if self.n_seeds == 1 else _stacked(actors, self._actor(g))
        self.critic = critics[0] if self.n_seeds == 1 else _stacked(critics, self._critic(g))
        # the critic's pass in the actor's loss and the target networks need no gradient through
        # the CNN: they may run compiled; the actor, which also acts one step at a time, stays eager
        self.target_actor = copy.deepcopy(self.actor).requires_grad_(False)
        if self.target_actor.cnn is not None:
            self.target_actor.cnn.compiled = speed.compile_pooling
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        # the deployed policy: the actor itself, or its moving average (cfg.policy_average)
        self.policy_actor = (copy.deepcopy(self.actor).requires_grad_(False) if cfg.policy_average > 0
                             else self.actor)
        # Adam is element-wise, so one optimiser over stacked parameters equals one per agent
        # (and per seed); the fused kernel does the whole step in one pass over the parameters.
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.buffers = [ReplayBuffer(
            cfg.buffer_capacity, n, spec.obs_shape, spec.act_dim,
            spec.state_shape if cfg.encoder == "cnn" else None, groups=n,
            prioritized=cfg.replay == "prioritized", alpha=cfg.per_alpha, eps=cfg.per_eps,
            # the pose stored once per frame, the minibatches rebuild its planes bit for bit: half
            # of a 6-AUV frame's bytes were its constant planes
            pose_channels=spec.pose_channels,
            state_binary_channels=spec.state_binary_channels,
        ) for _ in self.seeds]
        self.buffer = self.buffers[0]
        own = torch.arange(g, device=self.device) % n
        self._own = own  # the agent slot each group's actor and reward belong to
        self._mask = (torch.arange(n, device=self.device)[None, :] == own[:, None]).float()[:, None, :, None]
        self.updates = 0
        self.progress = 0.0  # share of the learning steps done (the schedules' clock), set by update_seeds

    def _actor(self, groups: int) -> BatchedActor:
        cfg, spec, speed = self.cfg, self.spec, self.speed
        return BatchedActor(groups, cfg.encoder, spec.obs_shape, spec.act_dim, cfg.hidden, spec.act_high,
                            speed.channels_last, conv_apart=speed.conv_apart).to(self.device)

    def critic_extra_width(self) -> int:
        """Numbers the critic reads beside its encoder's features (:meth:`_critic_extra`): with
        ``critic_reads_obs``, the CNN critic reads every agent's observation, flattened."""
        cfg, spec = self.cfg, self.spec
        if cfg.encoder == "mlp" or not cfg.critic_reads_obs:
            return 0
        return spec.n_agents * int(np.prod(spec.obs_shape))

    def _critic(self, groups: int) -> BatchedCritic:
        cfg, spec, speed = self.cfg, self.spec, self.speed
        return BatchedCritic(groups, cfg.encoder, spec.n_agents, tuple(spec.obs_shape), spec.state_shape, spec.act_dim,
                             cfg.hidden, speed.channels_last, speed.compile_pooling, self.critic_extra_width(),
                             speed.conv_apart).to(self.device)

    def _critic_extra(self, obs: torch.Tensor) -> torch.Tensor | None:
        """What the critic reads beside its encoder's features, ``(G, B, extra)``, from the
        joint observations ``(G, B, A, *obs)``."""
        return obs.flatten(2) if self._reads_obs else None

    def seed_actor(self, k: int = 0) -> BatchedActor:
        """Seed ``k``'s deployed actors (the policy: the actor, or its moving average) as a module
        of their own (the learner's own when it has one seed)."""
        if self.n_seeds == 1:
            return self.policy_actor
        actor = self._actor(self.spec.n_agents)
        actor.load_state_dict(_seed_slice(self.policy_actor.state_dict(), k, self.n_seeds))
        return actor

    # -- acting ----------------------------------------------------------------------------

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        """Joint action ``(A, act_dim)`` for the joint observation ``(A, *obs_shape)``; with
        several seeds, ``(S, A, act_dim)`` for ``(S, A, *obs_shape)``."""
        single = obs.ndim == 1 + len(self.spec.obs_shape)
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device).reshape(self.groups, 1, *self.spec.obs_shape)
        actor = self.actor if explore else self.policy_actor  # noise-free acting is the deployed policy's
        a = actor(x)[:, 0].cpu().numpy().astype(np.float64).reshape(self.n_seeds, self.spec.n_agents, -1)
        std = self.noise_std()
        if explore and std > 0:
            high = self.spec.act_high
            for k, rng in enumerate(self.rngs):
                a[k] = np.clip(a[k] + rng.normal(0.0, std * high, a[k].shape), -high, high)
        return a[0] if single else a

    def random_actions(self) -> np.ndarray:
        """Uniform actions for the warm-up episodes, from each seed's own RNG: ``(A, act)``,
        or ``(S, A, act)`` with several seeds."""
        high = self.spec.act_high
        a = [rng.uniform(-high, high, (self.spec.n_agents, self.spec.act_dim)) for rng in self.rngs]
        return a[0] if self.n_seeds == 1 else np.stack(a)

    # -- schedules -------------------------------------------------------------------------

    def _schedule(self, final: float) -> float:
        """A factor falling linearly from 1 to ``final`` as ``progress`` goes from 0 to 1."""
        return 1.0 - (1.0 - final) * min(max(self.progress, 0.0), 1.0)

    def noise_std(self) -> float:
        """The exploration noise in force, as a fraction of the largest action."""
        return self.cfg.noise_std * self._schedule(self.cfg.noise_final)

    def _set_learning_rates(self) -> None:
        factor = self._schedule(self.cfg.lr_final)
        for opt, base in ((self.actor_opt, self.cfg.actor_lr), (self.critic_opt, self.cfg.critic_lr)):
            for group in opt.param_groups:
                group["lr"] = base * factor

    # -- learning --------------------------------------------------------------------------

    def ready(self) -> bool:
        return all(len(b) >= self.cfg.batch_size for b in self.buffers)

    def update(self, progress: float) -> UpdateStats:
        """:meth:`update_seeds` of a learner of one seed: its diagnostics."""
        if self.n_seeds != 1:
            raise ValueError("update is for a learner of one seed; a learner of several seeds uses update_seeds")
        return self.update_seeds(progress)[0]

    def update_seeds(self, progress: float) -> list[UpdateStats]:
        """One update of every agent of every seed on its own minibatch; ``progress`` in
        [0, 1] anneals beta. One mapping of diagnostics (as :meth:`update_on_batch`'s) per seed.

        Nothing here waits for the device but prioritized replay's TD errors, which its
        priority trees (in host memory) need before the next minibatch is drawn."""
        cfg = self.cfg
        self.progress = float(progress)
        if cfg.lr_final < 1.0:
            self._set_learning_rates()
        beta = cfg.per_beta0 + (1.0 - cfg.per_beta0) * min(max(progress, 0.0), 1.0)
        with record_function("replay_gather"):
            batches = [buf.sample(rng, cfg.batch_size, beta=beta)
                       for buf, rng in zip(self.buffers, self.rngs)]
            batch = batches[0] if self.n_seeds == 1 else Batch.concat(batches)
        losses, td = self._update(batch)
        n = self.spec.n_agents
        if any(buf.trees is not None for buf in self.buffers):
            with record_function("priorities"):
                td = td.cpu().numpy()
                for k, (buf, b) in enumerate(zip(self.buffers, batches)):
                    buf.update_priorities(b.slots, td[k * n:(k + 1) * n])
        return losses

    def _tensor(self, x: np.ndarray | None) -> torch.Tensor | None:
        """The array as a tensor without a copy where its strides allow (the replay hands
        out strided views of channels-last frames; a copy here would undo that layout)."""
        if x is None:
            return None
        if not x.flags.writeable or min(x.strides, default=1) <= 0:
            x = np.ascontiguousarray(x)  # read-only or broadcast views
        return self._to_device(torch.from_numpy(x))

    def _to_device(self, t: torch.Tensor) -> torch.Tensor:
        """A host tensor on the learner's device; to CUDA through pinned memory, so that the
        copy does not wait for the device (pinning keeps the strides: no relayout)."""
        if self.device.type == "cpu":
            return t
        return t.pin_memory().to(self.device, non_blocking=True)

    def update_on_batch(self, batch: Batch) -> tuple[UpdateStats, np.ndarray]:
        """Critic, actor and target updates on given minibatches (one learner seed); returns
        the diagnostics (losses, mean |Q|, mean |pre-tanh|, share of saturated actions) and
        the TD errors."""
        if self.n_seeds != 1:
            raise ValueError("update_on_batch takes one seed's minibatches; a learner of several seeds uses update_seeds")
        losses, td = self._update(batch)
        return losses[0], td.cpu().numpy()

    def _update(self, batch: Batch) -> tuple[list[UpdateStats], torch.Tensor]:
        cfg, g, n, s = self.cfg, self.groups, self.spec.n_agents, self.n_seeds
        obs, next_obs = self._tensor(batch.obs), self._tensor(batch.next_obs)  # (G, B, A, *obs)
        actions, rewards = self._tensor(batch.actions), self._tensor(batch.rewards)
        not_done = 1.0 - self._tensor(batch.terminated).float()
        weights = self._tensor(batch.weights)
        groups = torch.arange(g, device=self.device)
        critic_in = self._tensor(batch.state) if cfg.encoder == "cnn" else obs
        next_critic_in = self._tensor(batch.next_state) if cfg.encoder == "cnn" else next_obs
        extra, next_extra = self._critic_extra(obs), self._critic_extra(next_obs)

        with torch.no_grad():
            with record_function("target_actors"):
                next_joint = self._target_actions(next_obs)
                if cfg.target_noise > 0:
                    next_joint = self._smoothed(next_joint)
            with record_function("target_critic"):
                q_next = self.target_critic(next_critic_in, next_joint, next_extra)
            y = rewards[groups, :, self._own] + cfg.gamma * not_done * q_next

        with record_function("critic_forward"):
            q = self.critic(critic_in, actions, extra)
        td = y - q
        if cfg.critic_loss == "huber":
            fit = torch.nn.functional.huber_loss(q, y, reduction="none", delta=1.0)
        else:
            fit = td.pow(2)
        critic_per_group = (weights * fit).mean(dim=1)
        critic_loss = critic_per_group.sum()
        self.critic_opt.zero_grad(set_to_none=True)
        with record_function("critic_backward"):
            critic_loss.backward()
        with record_function("critic_optimiser"):
            self._clip(self.critic)
            self.critic_opt.step()

        own_obs = self._own_slot(obs)
        with record_function("actor_forward"):
            pre = self.actor.pre_activation(own_obs)  # (G, B, act)
        mine = torch.tanh(pre) * self.actor.high
        mask = self._mask  # agent g's own slot in minibatch g
        joint = actions * (1 - mask) + mine[:, :, None, :] * mask
        self.critic.requires_grad_(False)
        with record_function("actor_loss_critic"):
            q_pi = self.critic(critic_in, joint, extra)
        # openai/maddpg's policy loss: -Q plus a small penalty on the pre-tanh output
        actor_per_group = -q_pi.mean(dim=1) + cfg.policy_reg * pre.pow(2).mean(dim=(1, 2))
        actor_loss = actor_per_group.sum()
        self.actor_opt.zero_grad(set_to_none=True)
        with record_function("actor_backward"):
            actor_loss.backward()
        self.critic.requires_grad_(True)
        with record_function("actor_optimiser"):
            self._clip(self.actor)
            self.actor_opt.step()

        with record_function("soft_update"):
            self._soft_update()
        self.updates += 1
        with torch.no_grad():
            per_seed = {
                "critic_loss": critic_per_group.detach().view(s, n).sum(1) / n,
                "actor_loss": actor_per_group.detach().view(s, n).sum(1) / n,
                "q_abs": q.detach().abs().reshape(s, -1).mean(1),
                "preact_abs": pre.detach().abs().reshape(s, -1).mean(1),
                "saturation": (mine.abs() >= SATURATION * self.actor.high).float().reshape(s, -1).mean(1),
            }
            table = _StatsTable(torch.stack([per_seed[k] for k in UPDATE_STATS], dim=1))
        return [UpdateStats(table, k) for k in range(s)], td.detach()

    def _own_slot(self, x: torch.Tensor) -> torch.Tensor:
        """Group ``g``'s own agent's slot of its minibatch: ``(G, B, A, ...) -> (G, B, ...)``, a view."""
        s, n = self.n_seeds, self.spec.n_agents
        if s == 1:
            return torch.diagonal(x, dim1=0, dim2=2).movedim(-1, 0)
        # group (k, i) reads agent i's slot of its own minibatches
        return torch.diagonal(x.unflatten(0, (s, n)), dim1=1, dim2=3).movedim(-1, 1).flatten(0, 1)

    def _target_actions(self, next_obs: torch.Tensor) -> torch.Tensor:
        """``mu'_j(o'_j)`` for every agent ``j`` of every minibatch: ``(G, B, A, act)``.

        Target actor ``j`` runs on agent ``j``'s next observations of all ``G`` minibatches at
        once, ``G * B`` samples, in chunks of ``forward_chunk`` samples over all actors: one
        pass over all of them allocates hundreds of MB of activations that fault in afresh
        (``perf/learner.py --agents 9 --learner forward_chunk=100000000`` times the
        whole step without chunks). With the replay's channels-last frames,
        ``(G, B, H, W, A, C)`` in memory, every chunk is a view: no copy.
        """
        g, b = next_obs.shape[:2]
        s, n = self.n_seeds, self.spec.n_agents
        def per_actor(x: torch.Tensor) -> torch.Tensor:
            # actor (k, j) reads agent j's next observations in all n minibatches of seed k
            return x.unflatten(0, (s, n)).movedim(3, 1).reshape(g, n * b, *x.shape[3:])

        rows = max(1, self.speed.forward_chunk // n)  # per actor, as many as one seed alone would take
        chunks = per_actor(next_obs).split(rows, dim=1)
        acts = torch.cat([self.target_actor(c) for c in chunks], dim=1)
        return acts.reshape(s, n, n, b, -1).permute(0, 2, 3, 1, 4).reshape(g, b, n, -1)

    def _smoothed(self, joint: torch.Tensor) -> torch.Tensor:
        """TD3's target policy smoothing: clipped Gaussian noise on the target actions,
        drawn from each seed's own RNG (so a batched seed draws what it draws alone)."""
        cfg, high = self.cfg, self.spec.act_high
        per_seed = joint.shape[0] // self.n_seeds
        noise = np.concatenate([rng.normal(0.0, cfg.target_noise * high, (per_seed, *joint.shape[1:]))
                                for rng in self.rngs])
        bound = cfg.target_noise_clip * high
        noise = self._to_device(torch.from_numpy(np.clip(noise, -bound, bound)).to(joint.dtype))
        return (joint + noise).clamp(-high, high)

    @torch.no_grad()
    def critic_values(self, k: int, slots: np.ndarray) -> np.ndarray:
        """Seed ``k``'s critics on the transitions of its replay's ``slots`` (in order):
        ``(A, T)`` values of ``Q_i(s_t, a_t)``, what the overestimation diagnostic compares
        with the returns the same steps collected."""
        g, buf = self.groups, self.buffers[k]

        def rep(x):
            if x is None:
                return None
            t = torch.as_tensor(np.ascontiguousarray(x), dtype=torch.float32, device=self.device)
            return t[None].expand(g, *t.shape)

        obs = rep(buf.frames(slots))
        critic_in = rep(buf.states(slots)) if self.cfg.encoder == "cnn" else obs
        q = self.critic(critic_in, rep(buf.actions[slots]), self._critic_extra(obs))  # (G, T)
        n = self.spec.n_agents
        return q[k * n:(k + 1) * n].cpu().numpy()

    def _clip(self, module: torch.nn.Module) -> None:
        """Per-agent gradient-norm clipping (each agent's slice of the stacked parameters)."""
        if self.cfg.grad_clip <= 0:
            return
        g = self.groups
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
        if self.policy_actor is not self.actor:
            torch._foreach_lerp_(list(self.policy_actor.parameters()), list(self.actor.parameters()),
                                 self.cfg.policy_average)

    # -- checkpointing ---------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "seeds": list(self.seeds),
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "target_actor": self.target_actor.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            **({"policy_actor": self.policy_actor.state_dict()} if self.policy_actor is not self.actor else {}),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "buffers": [b.state_dict() for b in self.buffers],
            "rngs": [r.bit_generator.state for r in self.rngs],
            "torch_rng": torch.get_rng_state(),
            "updates": self.updates,
            "progress": self.progress,
        }

    def load_state_dict(self, d: dict) -> None:
        if list(d["seeds"]) != self.seeds:
            raise ValueError(f"checkpoint of seeds {list(d['seeds'])}, learner of seeds {self.seeds}")
        self.actor.load_state_dict(d["actor"])
        self.critic.load_state_dict(d["critic"])
        self.target_actor.load_state_dict(d["target_actor"])
        self.target_critic.load_state_dict(d["target_critic"])
        if self.policy_actor is not self.actor:
            self.policy_actor.load_state_dict(d["policy_actor"])
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])
        for buf, state in zip(self.buffers, d["buffers"], strict=True):
            buf.load_state_dict(state)
        for rng, state in zip(self.rngs, d["rngs"], strict=True):
            rng.bit_generator.state = state
        torch.set_rng_state(d["torch_rng"])
        self.updates = d["updates"]
        self.progress = d["progress"]
        if self.cfg.lr_final < 1.0:
            self._set_learning_rates()

    def policy_state_dict(self, k: int = 0) -> dict:
        """Just what acting needs (for evaluation checkpoints): seed ``k``'s actors, in the
        single-seed learner's shapes."""
        return {"actor": self.seed_actor(k).state_dict()}
