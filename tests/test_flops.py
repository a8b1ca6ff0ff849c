"""The flop counts behind the speed targets' GFLOP/s (perf/learner.py --flops)."""

import torch
from torch import nn

from algorithms.flops import count_flops


def test_a_matrix_product_counts_two_flops_per_multiply_add():
    a, b = torch.randn(8, 16), torch.randn(16, 4)
    assert count_flops(lambda: a @ b) == 2 * 8 * 16 * 4


def test_a_grouped_convolutions_backward_counts_each_gradient_as_one_forward():
    groups, c_in, c_out, n, hw = 6, 4, 16, 5, 7
    conv = nn.Conv2d(groups * c_in, groups * c_out, 3, padding=1, groups=groups)
    x = torch.randn(n, groups * c_in, hw, hw, requires_grad=True)
    forward = 2 * n * (groups * c_out) * c_in * 9 * hw * hw  # each output reads c_in / group x 3 x 3 inputs
    y = conv(x)
    assert count_flops(lambda: conv(x)) == forward
    # the input's and the weight's gradients, one forward's worth each (torch counts the weight's G-fold)
    assert count_flops(lambda: y.sum().backward()) == 2 * forward
