"""The paper's networks, once as ordinary per-agent modules and once batched over agents.

The per-agent modules (:class:`PaperCNN`, :func:`mlp`) are the definition: the reference
learner and the SB3 features extractor use them as they are. The batched modules stack
``G`` agents' parameters so that all agents run as one grouped convolution and one
batched matrix product per layer; :meth:`load_agents` copies per-agent weights in, which
is how the tests show both compute the same function.
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
from torch import nn
from torch.nn import functional as F

# MODEL.md section 6: conv 16@3x3 s1 p1, ReLU, max-pool 2x2 s2, conv 32@3x3 s1 p1, ReLU,
# max-pool 3x3 s1 p1, flatten. ReLU is monotone, so ReLU-then-pool equals pool-then-ReLU;
# the code pools first, which applies ReLU to a quarter of the elements after the first pool.
CONV_CHANNELS = (16, 32)


class PaperCNN(nn.Module):
    """The paper's convolutional encoder for one agent: ``(N, C, H, W) -> (N, features)``."""

    def __init__(self, in_channels: int):
        super().__init__()
        c1, c2 = CONV_CHANNELS
        self.conv1 = nn.Conv2d(in_channels, c1, 3, stride=1, padding=1)
        self.conv2 = nn.Conv2d(c1, c2, 3, stride=1, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.relu(F.max_pool2d(self.conv1(x), 2, stride=2))
        x = F.relu(F.max_pool2d(self.conv2(x), 3, stride=1, padding=1))
        return x.flatten(1)


def cnn_features(height: int, width: int) -> int:
    """Width of :class:`PaperCNN`'s flattened output for an ``H x W`` input."""
    return CONV_CHANNELS[1] * (height // 2) * (width // 2)


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class BatchedLinear(nn.Module):
    """``G`` independent linear layers: ``(G, N, in) -> (G, N, out)`` in one ``baddbmm``."""

    def __init__(self, groups: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(groups, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(groups, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)  # nn.Linear's default initialisation
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)

    @torch.no_grad()
    def load_agents(self, layers: Sequence[nn.Linear]) -> None:
        self.weight.copy_(torch.stack([layer.weight.t() for layer in layers]))
        self.bias.copy_(torch.stack([layer.bias[None, :] for layer in layers]))


class BatchedMLP(nn.Module):
    """``G`` MLPs of the same shape with ReLU between layers."""

    def __init__(self, groups: int, sizes: Sequence[int]):
        super().__init__()
        self.layers = nn.ModuleList(BatchedLinear(groups, a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    def forward(self, x: torch.Tensor, start: int = 0) -> torch.Tensor:
        """The MLP on ``x``; with ``start=k``, ``x`` is layer ``k-1``'s output before its ReLU."""
        if start > 0:
            x = F.relu(x)
        for i in range(start, len(self.layers)):
            x = self.layers[i](x)
            if i < len(self.layers) - 1:
                x = F.relu(x)
        return x

    def load_agents(self, mlps: Sequence[nn.Sequential]) -> None:
        linears = [[m for m in seq if isinstance(m, nn.Linear)] for seq in mlps]
        for i, layer in enumerate(self.layers):
            layer.load_agents([lin[i] for lin in linears])


class BatchedPaperCNN(nn.Module):
    """``G`` copies of :class:`PaperCNN` as grouped convolutions: ``(G, N, C, H, W) -> (G, N, F)``.

    The groups ride in the channel axis, ``(N, G*C, H, W)``, kept channels-last, which is
    the layout oneDNN's CPU convolutions are fastest in.
    """

    def __init__(self, groups: int, in_channels: int, channels_last: bool = True):
        super().__init__()
        c1, c2 = CONV_CHANNELS
        self.groups = groups
        self.conv1 = nn.Conv2d(groups * in_channels, groups * c1, 3, padding=1, groups=groups)
        self.conv2 = nn.Conv2d(groups * c1, groups * c2, 3, padding=1, groups=groups)
        self.channels_last = channels_last
        if channels_last:
            self.to(memory_format=torch.channels_last)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        g, n, c, h, w = x.shape
        if self.channels_last:  # one copy straight into (N, H, W, G*C) memory
            x = x.permute(1, 3, 4, 0, 2).reshape(n, h, w, g * c).permute(0, 3, 1, 2)
        else:
            x = x.transpose(0, 1).reshape(n, g * c, h, w)
        x = F.relu(F.max_pool2d(self.conv1(x), 2, stride=2), inplace=True)
        x = F.relu(F.max_pool2d(self.conv2(x), 3, stride=1, padding=1), inplace=True)
        # (N, G*C2, h, w) -> (G, N, C2*h*w), flattened in PaperCNN's (C, h, w) order
        x = x.reshape(n, g, -1).transpose(0, 1)
        return x

    @torch.no_grad()
    def load_agents(self, cnns: Sequence[PaperCNN]) -> None:
        for name in ("conv1", "conv2"):
            mine = getattr(self, name)
            mine.weight.copy_(torch.cat([getattr(c, name).weight for c in cnns]))
            mine.bias.copy_(torch.cat([getattr(c, name).bias for c in cnns]))
