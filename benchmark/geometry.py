"""Planar geometry on ``(n, 2)`` point arrays, viewed as complex numbers.

A point ``(x, y)`` viewed as ``x + iy`` makes a pairwise difference one subtraction and a
distance one ``abs``; the env step does this several times, so it matters.
"""

from __future__ import annotations

import numpy as np

_FLOAT64 = np.dtype(np.float64)


def as_complex(points: np.ndarray) -> np.ndarray:
    """``(n,)`` complex view of ``(n, 2)`` float64 points (no copy when C-contiguous)."""
    if points.dtype != _FLOAT64 or not points.flags.c_contiguous:
        points = np.ascontiguousarray(points, dtype=np.float64)
    return points.view(np.complex128).reshape(-1)


def offsets(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(n, m)`` complex vectors from each point of ``b`` to each point of ``a``."""
    return as_complex(a)[:, None] - as_complex(b)[None, :]


def distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(n, m)`` Euclidean distances."""
    return np.abs(offsets(a, b))


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles folded into ``[-pi, pi)``."""
    return (angle + np.pi) % (2 * np.pi) - np.pi
