"""A machine's CPU kind, named by the bits its float kernels compute.

Two machines give a run the same numbers bit for bit only where numpy (the env's arithmetic:
transcendental functions, reductions, and OpenBLAS's matrix products in the neighbour fusion of
Eq. (8)) and torch (the learners' matrix products, convolutions and optimiser) run the same
kernels. A CPU model name is too coarse for that: one "AMD EPYC" runs OpenBLAS's Haswell kernels
where another runs its SkylakeX kernels, and the env's digest differs between them. So the kind is
a fingerprint computed from the kernels themselves: the probes below run the operations the env
and the learners use, on fixed inputs, and hash their results. A readable label (CPU model,
torch's dispatch level, numpy's highest SIMD target, OpenBLAS's core) stands beside it; only the
fingerprint decides whether two machines are of one kind.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import os
from functools import lru_cache

import numpy as np
import torch

# the env's grid at the default scenario (40 x 40 cells) and the fleet sizes of the paper's Table 3
_CELLS = 1600
_FLEETS = (1, 3, 6, 9)


def _numpy_probes(h: "hashlib._Hash") -> None:
    """The env's numpy operations on fixed inputs: every kernel whose bits reach an observation."""
    rng = np.random.default_rng(20261225)
    x = rng.standard_normal(4099)  # an odd length: SIMD bodies and their scalar tails both run
    y = x[::-1].copy()
    for out in (np.exp(x), np.exp(-np.abs(x)), 1.0 / (1.0 + np.exp(x)), np.sin(x), np.cos(x),
                np.arctan2(x, y), np.hypot(x, y), np.exp(1j * x), np.log1p(np.abs(x)),
                np.exp(x.astype(np.float32)), x.sum(), x.mean(), x.astype(np.float32).sum(),
                (x > 0).mean(), ((x[:, None] - y[None, :64]) ** 2).sum(-1)):
        h.update(np.ascontiguousarray(out).tobytes())
    for n in _FLEETS:  # the fusion's weights @ log-odds (gemm) and the reward's terms @ weights (gemv)
        weights, logodds = rng.random((n, n)), rng.standard_normal((n, _CELLS))
        h.update((weights @ logodds).tobytes())
        h.update((rng.standard_normal((n, 6)) @ rng.standard_normal(6)).tobytes())


def _torch_probes(h: "hashlib._Hash") -> None:
    """A few updates of a small CNN and MLP actor-critic pair: convolutions, pooling, matrix
    products, tanh, their gradients and Adam, as the learners run them (one thread)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    # the layers' constructors draw their default init from torch's global generator: forked, so that
    # fingerprinting (first done inside a run, by its provenance) leaves the run's random stream as it was
    rng = torch.random.fork_rng(devices=[])
    rng.__enter__()
    try:
        gen = torch.Generator().manual_seed(20261225)
        cnn = torch.nn.Sequential(torch.nn.Conv2d(4, 8, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2),
                                  torch.nn.Conv2d(8, 8, 3, padding=1), torch.nn.ReLU(), torch.nn.Flatten(),
                                  torch.nn.Linear(8 * 10 * 10, 64), torch.nn.ReLU(), torch.nn.Linear(64, 1))
        mlp = torch.nn.Sequential(torch.nn.Linear(96, 128), torch.nn.ReLU(), torch.nn.Linear(128, 2), torch.nn.Tanh())
        for net in (cnn, mlp):
            for p in net.parameters():
                p.data = torch.randn(p.shape, generator=gen) * 0.1
        opt = torch.optim.Adam([*cnn.parameters(), *mlp.parameters()], lr=1e-3)
        for _ in range(2):
            images = torch.randn(32, 4, 20, 20, generator=gen)
            flat = torch.randn(128, 96, generator=gen)
            loss = (cnn(images) ** 2).mean() + torch.exp(mlp(flat)).sum() / 128
            opt.zero_grad()
            loss.backward()
            opt.step()
        for p in [*cnn.parameters(), *mlp.parameters()]:
            h.update(p.detach().contiguous().numpy().tobytes())
    finally:
        rng.__exit__(None, None, None)
        torch.set_num_threads(threads)


@lru_cache(maxsize=1)
def fingerprint() -> str:
    """Twelve hex digits of the probes' results: equal on two machines only where the kernels the
    env and the learners run compute the same bits there."""
    h = hashlib.sha256()
    _numpy_probes(h)
    _torch_probes(h)
    return h.hexdigest()[:12]


def openblas_core() -> str:
    """The OpenBLAS core numpy's matrix products run (``OPENBLAS_CORETYPE`` or its own detection)."""
    libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "*openblas*"))
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            get = getattr(lib, name, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                return get().decode()
    return "unknown"


def label() -> str:
    """What a reader recognises: CPU model, torch's level, numpy's highest SIMD target, OpenBLAS's core."""
    from runner.provenance import cpu_model, numpy_simd

    simd = numpy_simd()
    return (f"{cpu_model()} (torch {torch.backends.cpu.get_cpu_capability()}, "
            f"numpy {simd[-1] if simd else 'baseline'}, OpenBLAS {openblas_core()})")


def cpu_kind() -> str:
    """The kind as results and reports name it: the label, then the fingerprint that decides."""
    return f"{label()} #{fingerprint()}"


def fingerprint_of(kind: str) -> str:
    """The fingerprint of a kind as :func:`cpu_kind` spells it ('' for an older, label-only kind)."""
    head, sep, tail = kind.rpartition(" #")
    return tail if sep and head else ""


def recorded(record: dict) -> str:
    """A run's CPU kind as reports name it, from its provenance's numerics record (``cpu_kind``:
    label and fingerprint); a run recorded before kinds were fingerprints has the older label,
    CPU model and torch's level; '' where not recorded."""
    if record.get("cpu_kind"):
        return record["cpu_kind"]
    return f"{record['cpu_model']} ({record['torch_cpu_capability']})" if record.get("cpu_model") else ""
