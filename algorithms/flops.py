"""How much arithmetic an update does, and how fast this machine can do arithmetic.

The speed targets compare a learner's achieved GFLOP/s with the machine's fp32 peak, taken
as a large ``sgemm`` at the same thread count: the best rate torch reaches here, so the
ratio says how much of the machine the small, grouped kernels of an update leave unused.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import torch
from torch.utils.flop_counter import FlopCounterMode


def _conv_backward_flops(grad_out_shape, x_shape, w_shape, _bias, _stride, _padding, _dilation, _transposed,
                         _output_padding, _groups, output_mask, out_shape=None) -> int:
    """A grouped convolution's backward: the gradient of its input and of its weight each
    cost one forward pass, ``2 N C_out (C_in / groups) k_h k_w H_out W_out``. (torch's own
    formula, 2.13, counts the weight gradient as if ungrouped: G-fold too many.)"""
    forward = 2 * grad_out_shape[0] * math.prod(w_shape) * math.prod(grad_out_shape[2:])
    return forward * (int(output_mask[0]) + int(output_mask[1]))


def count_flops(fn: Callable[[], object]) -> int:
    """Floating-point operations of one call of ``fn`` (matrix products and convolutions,
    as ``torch.utils.flop_counter`` counts them, grouped convolutions' backward corrected)."""
    with FlopCounterMode(display=False,
                         custom_mapping={torch.ops.aten.convolution_backward: _conv_backward_flops}) as counter:
        fn()
    return counter.get_total_flops()


def sgemm_peak_gflops(threads: int, size: int = 2048, repeats: int = 5) -> float:
    """This machine's fp32 rate on a large square ``sgemm`` at ``threads`` torch threads."""
    torch.set_num_threads(threads)
    a, b = torch.randn(size, size), torch.randn(size, size)
    for _ in range(2):
        a @ b
    started = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return repeats * 2 * size**3 / (time.perf_counter() - started) / 1e9
