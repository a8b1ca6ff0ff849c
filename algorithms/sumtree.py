"""``G`` sum trees over one set of slots, updated and sampled with numpy, no loop per sample.

Prioritized replay keeps one tree per agent over the shared transitions (Eqs. 41-43
with Algorithm 1's per-agent minibatches). A tree is an implicit binary heap in an array: node ``i`` has children ``2i``
and ``2i+1``; leaves start at ``size``. Updates rewrite every touched path one level at a
time; sampling descends all ``G x B`` paths at once.
"""

from __future__ import annotations

import numpy as np


class SumTrees:
    def __init__(self, groups: int, capacity: int):
        self.groups = groups
        self.capacity = capacity
        self.size = 1 << max(0, (capacity - 1).bit_length())  # leaves, a power of two
        self.depth = self.size.bit_length() - 1
        self.nodes = np.zeros((groups, 2 * self.size))
        self._rows = np.arange(groups)[:, None]

    @property
    def totals(self) -> np.ndarray:
        """Sum of priorities per tree, ``(G,)``."""
        return self.nodes[:, 1]

    def leaves(self) -> np.ndarray:
        """Priorities of the ``capacity`` slots, ``(G, capacity)`` (a view)."""
        return self.nodes[:, self.size : self.size + self.capacity]

    def update(self, slots: np.ndarray, priorities: np.ndarray) -> None:
        """Set ``priorities[g, k]`` at ``slots[g, k]`` in tree ``g``; both ``(G, K)``.

        A slot repeated within one tree keeps its last value, as sequential writes would.
        """
        slots = np.asarray(slots, dtype=np.int64)
        priorities = np.asarray(priorities, dtype=np.float64)
        if slots.ndim == 1:  # the same slots in every tree
            slots = np.broadcast_to(slots, (self.groups, len(slots)))
            priorities = np.broadcast_to(priorities, slots.shape)
        nodes = slots + self.size
        self.nodes[self._rows, nodes] = priorities
        for _ in range(self.depth):
            nodes = nodes >> 1
            self.nodes[self._rows, nodes] = self.nodes[self._rows, 2 * nodes] + self.nodes[self._rows, 2 * nodes + 1]

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Slots where the cumulative priority first exceeds ``mass``, ``(G, B) -> (G, B)``."""
        mass = np.array(mass, dtype=np.float64)
        idx = np.ones(mass.shape, dtype=np.int64)
        for _ in range(self.depth):
            left = self.nodes[self._rows, 2 * idx]
            # never descend into an empty subtree, even when rounding leaves mass >= left
            right = (mass >= left) & (self.nodes[self._rows, 2 * idx + 1] > 0)
            mass = np.where(right, mass - left, mass)
            idx = 2 * idx + right
        return idx - self.size

    def sample(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """Stratified proportional sampling: one draw in each of ``batch`` equal segments."""
        totals = self.totals[:, None]
        u = (np.arange(batch)[None, :] + rng.random((self.groups, batch))) * (totals / batch)
        return self.find(u)
