"""The paper's networks, once as ordinary per-agent modules and once batched over agents.

The per-agent modules (:class:`PaperCNN`, :func:`mlp`) are the definition: the reference
learner and the SB3 features extractor use them as they are. The batched modules stack
``G`` agents' parameters so that all agents run as one grouped convolution and one
batched matrix product per layer; :meth:`load_agents` copies per-agent weights in, which
is how the tests show both compute the same function.
"""

from __future__ import annotations

import math
import warnings
from typing import Callable, Sequence

import torch
from torch import nn
from torch.nn import functional as F

# The paper's §4.5: conv 16@3x3 s1 p1, ReLU, max-pool 2x2 s2, conv 32@3x3 s1 p1, ReLU,
# max-pool 3x3 s1 p1, flatten. ReLU is monotone, so ReLU-then-pool equals pool-then-ReLU;
# the code pools first, which applies ReLU to a quarter of the elements after the first pool.
CONV_CHANNELS = (16, 32)
# conv_apart runs the groups one after another only for at least this many samples a group:
# acting (one sample a group) pays more in per-call overhead than the ungrouped kernel saves
APART_MIN_SAMPLES = 32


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


def cnn_feature_shape(height: int, width: int) -> tuple[int, int, int]:
    """``(C, h, w)`` of the paper CNN's last feature map for an ``H x W`` input."""
    return CONV_CHANNELS[1], height // 2, width // 2


def cnn_features(height: int, width: int) -> int:
    """Width of :class:`PaperCNN`'s flattened output for an ``H x W`` input."""
    return math.prod(cnn_feature_shape(height, width))


def rows_to_batched_order(rows: torch.Tensor, feature_shape: tuple[int, int, int]) -> torch.Tensor:
    """Rows (axis -2) of a weight on :class:`PaperCNN`'s ``(C, h, w)``-flattened features,
    reordered for :class:`BatchedPaperCNN`'s ``(h, w, C)`` order."""
    c, h, w = feature_shape
    return rows.unflatten(-2, (c, h, w)).movedim(-4, -2).flatten(-4, -2)


def rows_to_paper_order(rows: torch.Tensor, feature_shape: tuple[int, int, int]) -> torch.Tensor:
    """The inverse of :func:`rows_to_batched_order`."""
    c, h, w = feature_shape
    return rows.unflatten(-2, (h, w, c)).movedim(-2, -4).flatten(-4, -2)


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


def _wide_contiguous(x: torch.Tensor) -> torch.Tensor:
    """``x.contiguous()``, moving each run along the last (unit-stride) axis as one wide element.

    Interleaving agents' frames into ``(N, H, W, G*C)`` moves runs of ``C`` channels, 16
    bytes for the paper's 4 maps; with each run reinterpreted as one 16-byte element the copy
    is several times faster (``perf/kernels.py``). A copy moves bits, so the values
    are exactly those of ``x``. Tensors that need a gradient take the ordinary copy.
    """
    if x.is_contiguous() or x.requires_grad or x.stride(-1) != 1:
        return x.contiguous()
    run = x.shape[-1] * x.element_size()
    for wide in (torch.complex128, torch.float64):
        ratio = wide.itemsize // x.element_size()
        if run % wide.itemsize == 0 and x.storage_offset() % ratio == 0 and all(
            s % ratio == 0 for s in x.stride()[:-1]
        ):
            return x.view(wide).contiguous().view(x.dtype)
    return x.contiguous()


def _pool_relu(x: torch.Tensor) -> torch.Tensor:
    return F.relu(F.max_pool2d(x, 2, stride=2), inplace=True)


def _pool_relu_flatten(x: torch.Tensor, groups: int) -> torch.Tensor:
    """The last pool and ReLU, flattened ``(N, G*C2, h, w) -> (N, G, h*w*C2)``."""
    x = F.relu(F.max_pool2d(x, 3, stride=1, padding=1), inplace=True)
    n, gc, h, w = x.shape
    return x.permute(0, 2, 3, 1).reshape(n, h * w, groups, gc // groups).transpose(1, 2).reshape(n, groups, -1)


class _CompiledOnUse:
    """``fn`` through ``torch.compile`` from its first call; ``fn`` itself, after one warning,
    where compiling fails (no C++ compiler, say).

    Only for functions of exact operations (maxima, ReLU, copies): compiled or not, they give
    the same numbers, so a run's results never depend on whether compiling worked.
    """

    def __init__(self, fn: Callable[..., torch.Tensor]):
        self.fn, self.compiled, self.failed = fn, None, False
        self.checked: set = set()  # input signatures whose compiled kernel matched eager

    def __call__(self, *args) -> torch.Tensor:
        if not self.failed:
            try:
                if self.compiled is None:
                    self.compiled = torch.compile(self.fn, dynamic=False)
                # one grad mode (the passes need none), and room for every shape one process
                # meets (each fleet size, chunk and pass compiles its own kernel)
                with torch.no_grad(), torch._dynamo.config.patch(recompile_limit=64):
                    out = self.compiled(*args)
                key = tuple((tuple(a.shape), tuple(a.stride()), a.dtype) for a in args if isinstance(a, torch.Tensor))
                if key in self.checked:
                    return out
                # each new kernel is checked once against eager: the numbers must be the same
                # (inductor picks its vector ISA itself, and under ATEN_CPU_CAPABILITY=avx2 on an
                # AVX-512 machine its kernels returned NaN)
                eager = self.fn(*(a.clone() if isinstance(a, torch.Tensor) else a for a in args))
                if torch.allclose(out, eager, rtol=0.0, atol=0.0, equal_nan=True):  # bit for bit, NaN where NaN
                    self.checked.add(key)
                    return out
                self.failed = True
                warnings.warn(f"torch.compile gave other numbers than eager for {self.fn.__name__}; running it "
                              "eagerly from now on", RuntimeWarning, stacklevel=2)
                return eager
            except Exception as error:  # noqa: BLE001 - any compiler failure: run eagerly
                self.failed = True
                warnings.warn(f"torch.compile failed for {self.fn.__name__}, running it eagerly: {error}",
                              RuntimeWarning, stacklevel=2)
        return self.fn(*args)


_compiled_pool_relu = _CompiledOnUse(_pool_relu)
_compiled_pool_relu_flatten = _CompiledOnUse(_pool_relu_flatten)


class BatchedPaperCNN(nn.Module):
    """``G`` copies of :class:`PaperCNN` as grouped convolutions: ``(G, N, C, H, W) -> (G, N, F)``.

    The groups ride in the channel axis, ``(N, G*C, H, W)``, kept channels-last, which is
    the layout oneDNN's CPU convolutions are fastest in. The features are flattened in
    ``(h, w, C)`` order, not :class:`PaperCNN`'s ``(C, h, w)``: from channels-last memory
    that moves runs of ``C`` channels instead of transposing every element. The layer that
    reads them holds its rows in the same order (:func:`rows_to_batched_order`), so the
    function is the paper's.

    With ``compiled`` set, passes that need no gradient run pooling, ReLU and the flatten
    compiled (:class:`_CompiledOnUse`): eager ``max_pool2d`` on CPU always also computes
    the argmax indices only its backward reads (``perf/kernels.py`` times both).
    Passes that need a gradient stay eager.

    With ``apart`` set, each group's convolutions run as their own ungrouped calls on that
    group's slice of the stacked weights (``LearnerConfig.conv_apart``): the same parameters
    and function. oneDNN's grouped kernel for a few channels per group is slow on CPU; the
    ungrouped one computes the same sums faster (``python -m perf.variants``).
    Passes of fewer than :data:`APART_MIN_SAMPLES` samples a group (acting) stay grouped.
    """

    def __init__(self, groups: int, in_channels: int, channels_last: bool = True, compiled: bool = False,
                 apart: bool = False):
        super().__init__()
        c1, c2 = CONV_CHANNELS
        self.groups = groups
        self.conv1 = nn.Conv2d(groups * in_channels, groups * c1, 3, padding=1, groups=groups)
        self.conv2 = nn.Conv2d(groups * c1, groups * c2, 3, padding=1, groups=groups)
        self.channels_last, self.compiled, self.apart = channels_last, compiled, apart
        if channels_last:
            self.to(memory_format=torch.channels_last)

    def _no_gradient(self, x: torch.Tensor) -> bool:
        """Whether pooling may run compiled on this first convolution's output."""
        return self.compiled and not x.requires_grad and x.device.type == "cpu"

    def _conv1(self, x: torch.Tensor, k: int | None) -> torch.Tensor:
        """The first convolution of group ``k`` (all groups when ``None``) on ``x``."""
        c1 = CONV_CHANNELS[0]
        weight, bias, groups = self.conv1.weight, self.conv1.bias, self.groups
        if k is not None:
            weight, bias, groups = weight[k * c1:(k + 1) * c1], bias[k * c1:(k + 1) * c1], 1
        return F.conv2d(x, weight, bias, padding=1, groups=groups)

    def _forward_apart(self, x: torch.Tensor) -> torch.Tensor:
        """The groups one after another: ``(G, N, C, H, W) -> (G, N, F)``."""
        c2, w2, b2 = CONV_CHANNELS[1], self.conv2.weight, self.conv2.bias
        features = []
        for k in range(x.shape[0]):
            xk = x[k]
            if self.channels_last:  # (N, H, W, C) memory; a group's frames are a strided view of the stack's
                xk = _wide_contiguous(xk.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)
            y = self._conv1(xk, k)
            compiled = self._no_gradient(y)
            y = (_compiled_pool_relu if compiled else _pool_relu)(y)
            y = F.conv2d(y, w2[k * c2:(k + 1) * c2], b2[k * c2:(k + 1) * c2], padding=1)
            features.append((_compiled_pool_relu_flatten if compiled else _pool_relu_flatten)(y, 1)[:, 0])
        return torch.stack(features)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The features of ``x`` ``(G, N, C, H, W)``."""
        g, n, c, h, w = x.shape
        if self.apart and n >= APART_MIN_SAMPLES:
            return self._forward_apart(x)
        if self.channels_last:  # at most one copy, straight into (N, H, W, G*C) memory
            x = _wide_contiguous(x.permute(1, 3, 4, 0, 2)).view(n, h, w, g * c).permute(0, 3, 1, 2)
        else:
            x = x.transpose(0, 1).reshape(n, g * c, h, w)
        x = self._conv1(x, None)
        if self._no_gradient(x):
            x = _compiled_pool_relu_flatten(self.conv2(_compiled_pool_relu(x)), g)
        else:
            x = _pool_relu_flatten(self.conv2(_pool_relu(x)), g)
        return x.transpose(0, 1)  # (G, N, h*w*C2)

    @torch.no_grad()
    def load_agents(self, cnns: Sequence[PaperCNN]) -> None:
        for name in ("conv1", "conv2"):
            mine = getattr(self, name)
            mine.weight.copy_(torch.cat([getattr(c, name).weight for c in cnns]))
            mine.bias.copy_(torch.cat([getattr(c, name).bias for c in cnns]))
