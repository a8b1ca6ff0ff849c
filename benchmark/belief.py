"""The four per-AUV maps and their update and fusion rules (Eqs. 8-21).

Each function takes every AUV's map at once (leading axis ``A``) and the neighbour
adjacency, so the env step is a handful of array operations with no loop over cells.
Log-odds follow Eq. 9, ``Q = ln(1/TPM - 1)``: ``Q = 0`` is TPM 0.5, negative ``Q`` means
a target is likely.
"""

from __future__ import annotations

import functools
import math

import numpy as np


@functools.cache
def _eye(n: int) -> np.ndarray:
    eye = np.eye(n, dtype=bool)
    eye.flags.writeable = False
    return eye


def measurement_deltas(p_detect: float, p_false: float) -> tuple[float, float]:
    """Eq. 11's log-odds increments for ``D = 1`` and ``D = 0``."""
    return math.log(p_false / p_detect), math.log((1.0 - p_false) / (1.0 - p_detect))


def local_update(
    q_prev: np.ndarray,
    footprint: np.ndarray,
    prev_footprint: np.ndarray,
    returns: np.ndarray,
    eta: float,
    delta_hit: float,
    delta_miss: float,
) -> np.ndarray:
    """Eqs. 10-11: ``H = eta * Q_{t-1} + Delta``.

    ``eta`` is 1 for cells sensed on both this and the previous step and ``eta`` elsewhere,
    so beliefs about cells out of view decay towards TPM 0.5 as targets move.
    """
    decay = np.where(footprint & prev_footprint, 1.0, eta)
    delta = np.where(returns, delta_hit, delta_miss) * footprint
    return decay * q_prev + delta


@functools.cache
def _off_diagonal(n: int) -> np.ndarray:
    mask = ~np.eye(n, dtype=bool)
    mask.flags.writeable = False
    return mask


def neighbours(distances: np.ndarray, radius: float) -> np.ndarray:
    """``(A, A)`` bool from the pairwise distances: ``|a_j - a_k| <= radius`` and ``k != j``
    (communication neighbours at ``R_c``; pairs closer than the safety distance)."""
    return (distances <= radius) & _off_diagonal(len(distances))


class CommGraph:
    """The communication graph and what Eqs. 12-21 derive from it, built once per graph.

    AUVs move a few metres a step, so the graph changes a few times an episode, not every
    step; the env builds one of these only when the adjacency changes (``key``).
    """

    def __init__(self, adjacency: np.ndarray, weight: float):
        self.adjacency = adjacency.view()  # a read-only view: the caller's array keeps its flags
        self.key = adjacency.tobytes()
        self.reach = with_self(adjacency)  # Eqs. 18 and 20: neighbours and self
        self.weights = adjacency * weight  # Eq. 13's w on each link
        self.own_weight = (1.0 - np.add.reduce(self.weights, axis=1))[:, None]
        self.two_hop = np.nonzero(self.reach @ self.reach)  # boolean matmul: (rows, AUVs) within two hops
        for table in (self.adjacency, self.reach, self.weights, self.own_weight, *self.two_hop):  # reused: read-only
            table.flags.writeable = False


def fuse(h: np.ndarray, graph: CommGraph, q_clip: float) -> np.ndarray:
    """:func:`fuse_log_odds` with the graph's weights built already."""
    q = graph.weights @ h
    q += graph.own_weight * h
    np.minimum(q, q_clip, out=q)
    return np.maximum(q, -q_clip, out=q)


def fuse_log_odds(h: np.ndarray, adjacency: np.ndarray, weight: float, q_clip: float) -> np.ndarray:
    """Eqs. 12-13: ``Q_j = (1 - sum_k w) H_j + sum_k w H_k`` over neighbours, ``w = 1/N_A``.

    The result is clipped to ``[-q_clip, q_clip]``.
    """
    return fuse(h, CommGraph(adjacency, weight), q_clip)


def uncertainty(q: np.ndarray) -> np.ndarray:
    """Eqs. 14-15: ``U = exp(-|Q|)``, 1 at TPM 0.5 and 0 at TPM 0 or 1."""
    return np.exp(-np.abs(q))


def target_probability(q: np.ndarray) -> np.ndarray:
    """Eq. 9 inverted: ``TPM = 1 / (1 + e^Q)``."""
    return 1.0 / (1.0 + np.exp(q))


def with_self(adjacency: np.ndarray) -> np.ndarray:
    """``(A, A)`` bool: each AUV's neighbours and itself (Eqs. 18 and 20 both read it)."""
    return adjacency | _eye(len(adjacency))


def update_search_map(
    e: np.ndarray, footprint: np.ndarray, t: int, adjacency: np.ndarray, reach: np.ndarray | None = None
) -> np.ndarray:
    """Eqs. 16-18: ``E_j = t`` on the footprint, then the element-wise max with neighbours.

    ``reach`` is :func:`with_self` of ``adjacency`` where the caller has it already.
    """
    local = np.where(footprint, float(t), e)
    if reach is None:
        reach = with_self(adjacency)
    return np.maximum.reduce(np.where(reach[:, :, None], local[None, :, :], 0.0), axis=1)


def position_map(cells: np.ndarray, adjacency: np.ndarray, n_cells: int, reach: np.ndarray | None = None) -> np.ndarray:
    """Eqs. 19-21: own and neighbours' cells (Eq. 20), then OR with neighbours' maps (Eq. 21).

    The two rounds make this the cells of every AUV within two communication hops: row
    ``j`` marks the cell of every AUV that ``reach @ reach`` links to ``j``.
    """
    if reach is None:
        reach = with_self(adjacency)
    return position_map_of_links(cells, np.nonzero(reach @ reach), n_cells)


def position_map_of_links(cells: np.ndarray, two_hop: tuple[np.ndarray, np.ndarray], n_cells: int) -> np.ndarray:
    """:func:`position_map` from the graph's two-hop links (``CommGraph.two_hop``)."""
    rows, auvs = two_hop
    p = np.zeros((len(cells), n_cells), dtype=bool)
    p[rows, cells[auvs]] = True
    return p
