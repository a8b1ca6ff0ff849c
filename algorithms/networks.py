"""Actors and centralised critics of the MADDPG family, per agent and batched over agents.

Shapes: an observation is ``obs_shape`` (an image ``(C, H, W)`` for the CNN encoder, any
shape for the MLP, which flattens it); the global state is ``(C, H, W)``. Batched modules
take a leading group axis ``G`` (one group per agent) before the batch axis.
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
from torch import nn

from algorithms.layers import (
    BatchedLinear,
    BatchedMLP,
    BatchedPaperCNN,
    PaperCNN,
    cnn_feature_shape,
    cnn_features,
    mlp,
    rows_to_batched_order,
)


def _flat(shape: Sequence[int]) -> int:
    return int(math.prod(shape))


def _encoder(kind: str, image_shape, flat_shape, groups: int | None = None,
             channels_last: bool = True, compiled: bool = False, apart: bool = False) -> tuple[nn.Module | None, int]:
    """The encoder and its output width: the paper's CNN on ``image_shape`` (batched over
    ``groups`` agents when given), or a flatten of ``flat_shape`` (``None`` when batched, which
    flattens in ``forward``)."""
    if kind == "cnn":
        cnn = (PaperCNN(image_shape[0]) if groups is None
               else BatchedPaperCNN(groups, image_shape[0], channels_last, compiled, apart))
        return cnn, cnn_features(image_shape[1], image_shape[2])
    return (nn.Flatten() if groups is None else None), _flat(flat_shape)


@torch.no_grad()
def _features_in_batched_order(first: BatchedLinear, feature_shape: tuple[int, int, int]) -> None:
    """Reorder the rows of a head's first layer, loaded from per-agent modules, that read
    the CNN's features (the first ``C*h*w``; any joint-action rows follow unchanged)."""
    f = math.prod(feature_shape)
    first.weight[:, :f] = rows_to_batched_order(first.weight[:, :f].clone(), feature_shape)


class Actor(nn.Module):
    """One agent's deterministic policy: encoder, FC 64, FC 64, ``tanh`` scaled to the bound."""

    def __init__(self, encoder: str, obs_shape: tuple[int, ...], act_dim: int, hidden: int, high: float):
        super().__init__()
        self.high = high
        self.encoder, feat = _encoder(encoder, obs_shape, obs_shape)
        self.head = mlp([feat, hidden, hidden, act_dim])

    def pre_activation(self, obs: torch.Tensor) -> torch.Tensor:
        """The head's output before ``tanh`` (what the policy regulariser penalises)."""
        return self.head(self.encoder(obs))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.pre_activation(obs)) * self.high


class Critic(nn.Module):
    """One agent's centralised Q: CNN on the global state, or MLP on all observations;
    the joint action joins after the encoder. With ``reads_obs`` the CNN critic also reads
    all agents' observations, flattened, beside the state's features (section 4.6: the
    critic's state is composed of all agents' observations), so that it knows whose action
    is whose."""

    def __init__(self, encoder: str, n_agents: int, obs_shape, state_shape, act_dim: int, hidden: int,
                 reads_obs: bool = False):
        super().__init__()
        self.encoder, feat = _encoder(encoder, state_shape, (n_agents, *obs_shape))
        self.reads_obs = reads_obs and encoder == "cnn"
        extra = n_agents * _flat(obs_shape) if self.reads_obs else 0
        self.head = mlp([feat + extra + n_agents * act_dim, hidden, hidden, 1])

    def forward(self, critic_input: torch.Tensor, joint_action: torch.Tensor,
                obs: torch.Tensor | None = None) -> torch.Tensor:
        parts = [self.encoder(critic_input)]
        if self.reads_obs:
            parts.append(obs.flatten(1))
        return self.head(torch.cat([*parts, joint_action.flatten(1)], dim=1)).squeeze(-1)


class BatchedActor(nn.Module):
    """``G`` actors: ``(G, N, *obs_shape) -> (G, N, act_dim)``."""

    def __init__(self, groups: int, encoder: str, obs_shape, act_dim: int, hidden: int, high: float,
                 channels_last: bool = True, compiled: bool = False, conv_apart: bool = False):
        super().__init__()
        self.high = high
        self.cnn, feat = _encoder(encoder, tuple(obs_shape), tuple(obs_shape), groups, channels_last, compiled,
                                  conv_apart)
        self.feature_shape = cnn_feature_shape(*obs_shape[1:]) if self.cnn is not None else None
        self.head = BatchedMLP(groups, [feat, hidden, hidden, act_dim])

    def pre_activation(self, obs: torch.Tensor) -> torch.Tensor:
        """``(G, N, act_dim)`` before ``tanh``."""
        return self.head(self.cnn(obs) if self.cnn is not None else obs.flatten(2))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.pre_activation(obs)) * self.high

    def load_agents(self, actors: Sequence[Actor]) -> None:
        self.head.load_agents([a.head for a in actors])
        if self.cnn is not None:
            self.cnn.load_agents([a.encoder for a in actors])
            _features_in_batched_order(self.head.layers[0], self.feature_shape)


class _ExtraWithoutGradient(torch.autograd.Function):
    """``baddbmm(base, cat([x, extra]), w)``, whose backward computes no gradient for ``extra``.

    The CNN critic's first layer reads the encoder's features and every agent's observation
    (2,352 numbers at 6 AUVs, data that needs no gradient); autograd's ``baddbmm`` backward
    computes the input gradient of the whole join and drops three quarters of it. Here the
    forward is the same call and the backward the same products autograd forms (``grad @ w^T``
    for the input, ``x^T @ grad`` for the weights), the first restricted to the features' rows
    of ``w``: bit-identical gradients (tests/test_learner.py), one large product fewer.
    """

    @staticmethod
    def forward(ctx, base: torch.Tensor, x: torch.Tensor, extra: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        joined = torch.cat([x, extra], dim=-1)
        ctx.save_for_backward(joined, w)
        ctx.width = x.shape[-1]
        return torch.baddbmm(base, joined, w)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        joined, w = ctx.saved_tensors
        grad_x = grad.bmm(w[:, :ctx.width].transpose(1, 2)) if ctx.needs_input_grad[1] else None
        grad_w = joined.transpose(1, 2).bmm(grad) if ctx.needs_input_grad[3] else None
        return grad, grad_x, None, grad_w


class BatchedCritic(nn.Module):
    """``G`` critics: ``(G, N, *input), (G, N, A, act_dim) -> (G, N)``; with ``extra`` > 0
    also ``(G, N, extra)`` numbers beside the encoder's features (for the CNN critic with
    ``critic_reads_obs``: every agent's observation, flattened, as :class:`Critic`)."""

    def __init__(self, groups: int, encoder: str, n_agents: int, obs_shape, state_shape, act_dim: int,
                 hidden: int, channels_last: bool = True, compiled: bool = False, extra: int = 0,
                 conv_apart: bool = False):
        super().__init__()
        self.cnn, feat = _encoder(encoder, state_shape, (n_agents, *obs_shape), groups, channels_last, compiled,
                                  conv_apart)
        self.feature_shape = cnn_feature_shape(*state_shape[1:]) if self.cnn is not None else None
        self.extra = extra
        self.head = BatchedMLP(groups, [feat + extra + n_agents * act_dim, hidden, hidden, 1])

    def forward(self, critic_input: torch.Tensor, joint_action: torch.Tensor,
                extra: torch.Tensor | None = None) -> torch.Tensor:
        x = self.cnn(critic_input) if self.cnn is not None else critic_input.flatten(2)
        # The first layer on [x, a] as W_x x + W_a a: the same function as on the joined input,
        # without the join's copy, and the actor's loss backpropagates only into the actions'
        # columns, not into the frozen encoder's. (Splitting W_x further, so the extra inputs
        # get no input gradient, changed the summation order enough that a batched seed drifted
        # 0.2% from its single-seed run within 5 episodes: tests/test_training.py. The same
        # product, whose backward skips the extra inputs' gradient, is _ExtraWithoutGradient.)
        first = self.head.layers[0]
        width = first.weight.shape[1] - joint_action.shape[-2] * joint_action.shape[-1]
        w_x, w_a = first.weight.split([width, first.weight.shape[1] - width], dim=1)
        base = torch.baddbmm(first.bias, joint_action.flatten(2), w_a)
        if self.extra and x.requires_grad and not extra.requires_grad:  # the critic's own update
            h = _ExtraWithoutGradient.apply(base, x, extra, w_x)
        else:
            h = torch.baddbmm(base, torch.cat([x, extra], dim=-1) if self.extra else x, w_x)
        return self.head(h, start=1).squeeze(-1)

    def load_agents(self, critics: Sequence[Critic]) -> None:
        self.head.load_agents([c.head for c in critics])
        if self.cnn is not None:
            self.cnn.load_agents([c.encoder for c in critics])
            _features_in_batched_order(self.head.layers[0], self.feature_shape)
