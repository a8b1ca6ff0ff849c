"""Replay memory for all agents' transitions, uniform or proportionally prioritized.

Each slot holds one frame: the joint observation (and global state, when the critic
reads it) of one step, plus the joint action, rewards and termination taken from it.
The next observation of slot ``k`` is the frame in slot ``k+1``, so no observation is
stored twice. An episode's final observation takes a slot of its own that no transition
starts from (``valid`` is False there).

Image frames are stored channels-last with the agents interleaved, ``(H, W, A, C)`` per
frame (the state as ``(H, W, C)``): that is the memory order of the batched grouped
convolutions' input, so a minibatch needs no copy between the gather and the first
convolution. The arrays the buffer hands out keep the logical ``(A, C, H, W)`` order as
strided views, so nothing outside needs to know the layout.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from algorithms.sumtree import SumTrees


class Batch(NamedTuple):
    """One minibatch per agent: every array has leading axes ``(G, B)``."""

    slots: np.ndarray
    obs: np.ndarray  # (G, B, A, *obs_shape)
    state: np.ndarray | None  # (G, B, *state_shape)
    actions: np.ndarray  # (G, B, A, act_dim)
    rewards: np.ndarray  # (G, B, A)
    terminated: np.ndarray  # (G, B)
    next_obs: np.ndarray
    next_state: np.ndarray | None
    weights: np.ndarray  # (G, B) importance weights (ones for uniform replay)

    @classmethod
    def concat(cls, batches: "list[Batch]") -> "Batch":
        """Several learners' (seeds') minibatches as one, along the group axis; image frames
        keep the buffer's channels-last memory order (the concatenation runs on it)."""
        def join(arrays):
            if arrays[0] is None:
                return None
            a = arrays[0]
            if a.ndim >= 5:  # (G, B, *lead, C, H, W) views of (G, B, H, W, *lead, C) memory
                order = _to_logical(a.ndim - 5, 2)
                back = np.argsort(order)
                return np.concatenate([x.transpose(back) for x in arrays]).transpose(order)
            return np.concatenate(arrays)

        return cls(*(join([getattr(b, f) for b in batches]) for f in cls._fields))


class ReplayBuffer:
    """A ring of frames; ``groups`` minibatches (one per agent) are drawn per sample."""

    def __init__(
        self,
        capacity: int,
        n_agents: int,
        obs_shape: tuple[int, ...],
        act_dim: int,
        state_shape: tuple[int, ...] | None,
        groups: int,
        prioritized: bool = False,
        alpha: float = 0.6,
        eps: float = 1e-6,
        pose_channels: int = 0,
        state_binary_channels: int = 0,
    ):
        """With ``pose_channels`` = k > 0 the observations' last k channels are constant
        planes: each frame stores its maps and the k values, not k planes of H x W copies, and
        the minibatches hand the planes back, rebuilt from the k values (bit for bit what was
        stored: each plane is constant).

        With ``state_binary_channels`` = m > 0 the state's last m channels hold only 0 and 1
        (the env's true AUV positions): they are stored as bytes, a quarter of their float32
        size, and handed back as float32 (exactly: 0 and 1 convert both ways without loss);
        a frame whose channels hold anything else is refused."""
        # one extra slot per episode holds its final observation; +2 keeps the ring safe
        self.capacity = capacity + 2
        self.groups = groups
        self.alpha = alpha
        self.eps = eps
        cap = self.capacity
        self.pose_channels = k = pose_channels
        maps = (obs_shape[0] - k, *obs_shape[1:]) if k else tuple(obs_shape)
        self._obs, self.obs = _frames(cap, (n_agents, *maps))  # raw storage, logical view
        self.pose = np.zeros((cap, n_agents, k), dtype=np.float32) if k else None
        self.state_binary_channels = m = state_binary_channels if state_shape is not None else 0
        if m and (len(state_shape) != 3 or not 0 < m <= state_shape[0]):
            raise ValueError(f"state_binary_channels: {m} trailing channels of an image state (C, H, W), "
                             f"got state shape {tuple(state_shape)}")
        floats = (state_shape[0] - m, *state_shape[1:]) if state_shape is not None else None
        self._state, self.state = _frames(cap, floats) if state_shape is not None else (None, None)
        self._bits, self.bits = _frames(cap, (m, *state_shape[1:]), np.uint8) if m else (None, None)
        self.actions = np.zeros((cap, n_agents, act_dim), dtype=np.float32)
        self.rewards = np.zeros((cap, n_agents), dtype=np.float32)
        self.terminated = np.zeros(cap, dtype=bool)
        self.valid = np.zeros(cap, dtype=bool)
        self.cursor = 0  # the slot the next frame goes to
        self.filled = 0
        self.n_valid = 0
        self.trees = SumTrees(groups, cap) if prioritized else None
        self.max_priority = np.ones(groups)

    def __len__(self) -> int:
        """Number of transitions that can be sampled."""
        return self.n_valid

    def nbytes(self) -> int:
        arrays = [self._obs, self.actions, self.rewards, self.terminated, self.valid]
        if self.pose is not None:
            arrays.append(self.pose)
        if self._state is not None:
            arrays.append(self._state)
        if self._bits is not None:
            arrays.append(self._bits)
        total = sum(a.nbytes for a in arrays)
        return total + (self.trees.nodes.nbytes if self.trees is not None else 0)

    def _write_frame(self, obs: np.ndarray, state: np.ndarray | None) -> int:
        k = self.cursor
        if self.pose is not None:
            c = self.pose_channels
            self.obs[k] = obs[:, :-c]
            self.pose[k] = obs[:, -c:, 0, 0]
        else:
            self.obs[k] = obs
        if self.bits is not None:
            m = self.state_binary_channels
            bits = state[-m:]
            if not ((bits == 0) | (bits == 1)).all():
                raise ValueError(f"the state's last {m} channel(s) must hold only 0 and 1 (state_binary_channels)")
            self.state[k], self.bits[k] = state[:-m], bits
        elif self.state is not None:
            self.state[k] = state
        self.n_valid -= int(self.valid[k])
        self.valid[k] = False
        self.cursor = (k + 1) % self.capacity
        self.filled = min(self.filled + 1, self.capacity)
        return k

    def start_episode(self, obs: np.ndarray, state: np.ndarray | None = None) -> None:
        """Store the first observation of an episode."""
        self._last = self._write_frame(obs, state)
        if self.trees is not None:
            self.trees.update(np.array([self._last]), np.zeros(1))

    def add(
        self,
        actions: np.ndarray,
        rewards: np.ndarray,
        terminated: bool,
        next_obs: np.ndarray,
        next_state: np.ndarray | None = None,
    ) -> None:
        """Complete the transition from the last stored frame and store the next frame."""
        k = self._last
        nxt = self._write_frame(next_obs, next_state)
        self.actions[k] = actions
        self.rewards[k] = rewards
        self.terminated[k] = terminated
        self.valid[k] = True
        self.n_valid += 1
        if self.trees is not None:
            # the new transition enters at the max priority so far; its next frame starts none
            new = np.stack([self.max_priority**self.alpha, np.zeros(self.groups)], axis=1)
            self.trees.update(np.array([k, nxt]), new)
        self._last = nxt

    def sample(self, rng: np.random.Generator, batch: int, beta: float = 1.0) -> Batch:
        """``groups`` minibatches (one per agent, Algorithm 1) of ``batch`` transitions."""
        if len(self) == 0:
            raise RuntimeError("the replay buffer holds no transition yet")
        groups = self.groups
        if self.trees is not None:
            slots = self.trees.sample(rng, batch)[:groups]
            probs = self.trees.leaves()[np.arange(groups)[:, None], slots] / self.trees.totals[:groups, None]
            weights = (len(self) * probs) ** (-beta)
            weights = weights / weights.max(axis=1, keepdims=True)
        else:
            slots = rng.integers(0, self.filled, size=(groups, batch))
            while True:  # redraw the few slots that hold an episode's final frame
                bad = ~self.valid[slots]
                if not bad.any():
                    break
                slots[bad] = rng.integers(0, self.filled, size=int(bad.sum()))
            weights = np.ones((groups, batch))
        nxt = (slots + 1) % self.capacity
        return Batch(
            slots=slots,
            obs=self.frames(slots),
            state=self.states(slots) if self._state is not None else None,
            actions=self.actions[slots],
            rewards=self.rewards[slots],
            terminated=self.terminated[slots],
            next_obs=self.frames(nxt),
            next_state=self.states(nxt) if self._state is not None else None,
            weights=weights.astype(np.float32),
        )

    def frames(self, slots: np.ndarray) -> np.ndarray:
        """The joint observations at ``slots``, ``(*slots.shape, A, C, H, W)``, as the networks
        read them: maps and the pose planes rebuilt (in the buffer's channels-last memory order)."""
        if not self.pose_channels:
            return _gather(self._obs, slots)
        idx = slots.reshape(-1)
        maps = torch.from_numpy(self._obs).index_select(0, torch.from_numpy(idx)).numpy()  # (N, H, W, A, C - k)
        n, h, w, a, c = maps.shape
        out = np.empty((n, h, w, a, c + self.pose_channels), dtype=np.float32)
        if c * 4 == 16 and self.pose_channels * 4 == 16:
            # four maps and four pose numbers per AUV and cell: copied as one 16-byte item each
            # (a bitwise copy), several times faster than numpy's strided float copies
            wide = out.view(np.complex128)
            wide[..., 0] = maps.view(np.complex128)[..., 0]
            wide[..., 1] = self.pose.view(np.complex128)[idx][:, None, None, :, 0]
        else:
            out[..., :c] = maps
            out[..., c:] = self.pose[idx][:, None, None]
        out = out.reshape(*slots.shape, *out.shape[1:])
        return out.transpose(_to_logical(1, slots.ndim))

    def states(self, slots: np.ndarray) -> np.ndarray:
        """The global states at ``slots``, ``(*slots.shape, C, H, W)`` float32, the byte-stored
        channels joined back on (in the buffer's channels-last memory order)."""
        if self._bits is None:
            return _gather(self._state, slots)
        idx = torch.from_numpy(slots.reshape(-1))
        floats = torch.from_numpy(self._state).index_select(0, idx)  # (N, H, W, C - m)
        bits = torch.from_numpy(self._bits).index_select(0, idx)  # (N, H, W, m), uint8
        c = floats.shape[-1]
        out = torch.empty((*floats.shape[:-1], c + bits.shape[-1]), dtype=torch.float32)  # torch copies: ~2x numpy
        out[..., :c] = floats
        out[..., c:] = bits
        out = out.numpy().reshape(*slots.shape, *out.shape[1:])
        return out.transpose(_to_logical(0, slots.ndim))

    def update_priorities(self, slots: np.ndarray, td_errors: np.ndarray) -> None:
        """``p = |delta| + eps`` per agent's tree; ``slots`` and ``td_errors`` are ``(G, B)``."""
        if self.trees is None:
            return
        p = np.abs(td_errors) + self.eps
        self.max_priority = np.maximum(self.max_priority, p.max(axis=1))
        self.trees.update(slots, p**self.alpha)

    # -- checkpointing -----------------------------------------------------------------

    def state_dict(self) -> dict:
        """The filled part of the buffer and its counters (priorities included)."""
        n = self.filled
        out = {
            "capacity": self.capacity,
            "cursor": self.cursor,
            "filled": n,
            "n_valid": self.n_valid,
            "last": getattr(self, "_last", 0),
            "obs": self.obs[:n].copy(),
            "actions": self.actions[:n].copy(),
            "rewards": self.rewards[:n].copy(),
            "terminated": self.terminated[:n].copy(),
            "valid": self.valid[:n].copy(),
            "max_priority": self.max_priority.copy(),
        }
        if self.state is not None:  # the whole state as float32, as before the bytes were split off
            out["state"] = self.states(np.arange(n)) if self.bits is not None else self.state[:n].copy()
        if self.pose is not None:
            out["pose"] = self.pose[:n].copy()
        if self.trees is not None:
            out["priorities"] = self.trees.leaves()[:, :n].copy()
        return out

    def load_state_dict(self, d: dict) -> None:
        if d["capacity"] != self.capacity:
            raise ValueError(f"replay capacity mismatch: checkpoint {d['capacity'] - 2}, config {self.capacity - 2}")
        n = d["filled"]
        self.cursor, self.filled, self._last, self.n_valid = d["cursor"], n, d["last"], d["n_valid"]
        self.actions[:n], self.rewards[:n] = d["actions"], d["rewards"]
        self.terminated[:n], self.valid[:n] = d["terminated"], d["valid"]
        self.max_priority = np.asarray(d["max_priority"], dtype=np.float64).copy()
        if self.bits is not None:
            m = self.state_binary_channels
            self.state[:n], self.bits[:n] = d["state"][:, :-m], d["state"][:, -m:]
        elif self.state is not None:
            self.state[:n] = d["state"]
        self.obs[:n] = d["obs"]
        if self.pose is not None:
            self.pose[:n] = d["pose"]
        if self.trees is not None:
            self.trees.nodes[:] = 0.0
            self.trees.update(np.arange(n), d["priorities"])


def replay_nbytes(capacity: int, n_agents: int, obs_shape: tuple[int, ...], act_dim: int,
                  state_shape: tuple[int, ...] | None, groups: int, prioritized: bool, pose_channels: int = 0,
                  state_binary_channels: int = 0) -> int:
    """What :meth:`ReplayBuffer.nbytes` reports for a buffer of these arguments, without
    allocating one (the job-resource estimates use it; a test keeps the two equal)."""
    cap = capacity + 2
    maps = (obs_shape[0] - pose_channels, *obs_shape[1:]) if pose_channels else tuple(obs_shape)
    per_frame = 4 * (n_agents * int(np.prod(maps)) + n_agents * pose_channels + n_agents * act_dim + n_agents) + 2
    if state_shape is not None:
        m = state_binary_channels
        per_frame += (4 * (state_shape[0] - m) + m) * int(np.prod(state_shape[1:]))
    trees = groups * 2 * (1 << max(0, (cap - 1).bit_length())) * 8 if prioritized else 0
    return cap * per_frame + trees


# -- frame layout ------------------------------------------------------------------------

def _frames(capacity: int, shape: tuple[int, ...], dtype: type = np.float32) -> tuple[np.ndarray, np.ndarray]:
    """Storage for ``capacity`` frames of logical ``shape`` and its logical view.

    Frames whose last three axes are an image ``(C, H, W)`` are stored as ``(H, W, *lead, C)``
    (channels-last, leading axes such as agents interleaved); others as they are.
    """
    if len(shape) < 3:
        raw = np.zeros((capacity, *shape), dtype=dtype)
        return raw, raw
    *lead, c, h, w = shape
    raw = np.zeros((capacity, h, w, *lead, c), dtype=dtype)
    return raw, raw.transpose(_to_logical(len(lead), 1))


def _to_logical(n_lead: int, n_batch: int) -> tuple[int, ...]:
    """Axis order taking ``(*batch, H, W, *lead, C)`` to ``(*batch, *lead, C, H, W)``."""
    b = list(range(n_batch))
    h, w = n_batch, n_batch + 1
    lead = list(range(n_batch + 2, n_batch + 2 + n_lead))
    c = n_batch + 2 + n_lead
    return (*b, *lead, c, h, w)


def _gather(raw: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Frames at ``slots``, in logical order (a strided view of one contiguous gather).

    torch's ``index_select`` on the shared memory is faster than numpy's fancy indexing for
    these row gathers (``perf/kernels.py``); the result is handed back as a numpy array, no copy.
    """
    rows = torch.from_numpy(raw).index_select(0, torch.from_numpy(slots.reshape(-1)))
    out = rows.numpy().reshape(*slots.shape, *raw.shape[1:])
    if out.ndim - slots.ndim < 3:
        return out
    return out.transpose(_to_logical(out.ndim - slots.ndim - 3, slots.ndim))
