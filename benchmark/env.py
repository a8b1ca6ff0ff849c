"""The multi-AUV cooperative search task as a PettingZoo ``ParallelEnv`` (``auv_search_v2``).

==================  ===========================================================================
Import              ``from benchmark import auv_search_v2``; ``auv_search_v2.parallel_env(**keys)``
Agents              ``auv_0`` ... ``auv_{N-1}``, ``N = n_agents`` (6); all act every step
Action space        ``Box(-pi/6, pi/6, (1,), float32)``: the heading change of one step (section 4.4)
Observation space   ``Box(-inf, inf, (8, L_o, L_o), float32)``: the AUV's own TPM, uncertainty,
                    ``E/t`` and position maps cropped around it (section 4.3, ``L_o = obs_size`` 7),
                    then its pose as four constant planes ``cos psi, sin psi, x/L_x, y/L_y``;
                    ``(4, L_o, L_o)`` with ``obs_pose=False`` (the paper's)
State               ``state()``: ``(4, grid_y, grid_x)`` = ``(4, 10, 10)``: the fleet's TPM,
                    uncertainty, ``E/t`` and the true AUV positions (section 4.2)
Reward              per AUV, ``w1 r1 + ... + w5 r5`` (Eqs. 32-37); the terms in ``last_reward_terms``
Episode             ``max_cycles`` (500) steps of ``dt`` (1 s); truncation only
Metrics             ``metrics()``: f1 (Eq. 22), f2 (Eq. 23), f3 (Eq. 24) and ground truth
                    (targets found, recall, false positives, first detection, true coverage,
                    collisions, boundary hits); ``metric_history()``: after every step
Arguments           every field of :class:`benchmark.config.EnvConfig` (the paper's values by
                    default): ``n_agents``, ``n_targets``, ``auv_speed``, ``sonar_radius``,
                    ``comm_radius``, ``obs_size``, ``eta``, ``xi``, ``p_detect``, ``p_false``, the reward
                    weights, ``sensor_model``, ``target_policy``, ``target_reflection``, ...
==================  ===========================================================================

One step is a fixed sequence of array operations over all AUVs and cells at once:
kinematics (Eq. 7), target motion, sonar returns (Eqs. 3-6), the log-odds update and
fusion (Eqs. 10-13), uncertainty, search and position maps (Eqs. 14-21), rewards
(Eqs. 32-37), metrics (Eqs. 22-24) and observations (section 4.3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from benchmark import belief, sensing
from benchmark.config import EnvConfig
from benchmark.geometry import as_complex, distances, wrap_angle
from benchmark.grid import build_grid
from benchmark.metrics import AT_LIMIT, EpisodeMetrics
from benchmark.targets import make_target_policy, move_targets

MAP_CHANNELS = ("tpm", "uncertainty", "search", "position")
# Observation padding outside the area, per channel (section 4.3): no target, no
# uncertainty, "just searched", no AUV.
OBS_PADDING = (0.0, 0.0, 1.0, 0.0)
# Optional pose planes after the maps (EnvConfig.obs_pose), each constant over the crop.
POSE_CHANNELS = ("cos_heading", "sin_heading", "x", "y")
# The global state's channels (state()); the last, the true AUV positions, holds only 0 and 1.
STATE_CHANNELS = ("tpm", "uncertainty", "search", "position")
STATE_BINARY_CHANNELS = 1
REWARD_TERMS = ("uncertainty", "exploration", "detection", "collision", "boundary")
# Actions exactly at the bound arrive rounded through float32; accept that much.
_ACTION_TOLERANCE = 1e-6


def _check_fits_in_memory(cfg: EnvConfig) -> None:
    """Refuse, before allocating, a scenario whose arrays cannot fit in this machine's memory."""
    need = cfg.memory_estimate()
    try:
        import psutil

        available = psutil.virtual_memory().available
    except ImportError:  # psutil is pinned, but the env must not need it
        return
    if need > available:
        raise ValueError(f"EnvConfig.n_agents: {cfg.n_agents} AUVs on {cfg.n_cells} cells need about "
                         f"{need / 2**30:.1f} GiB (pairwise AUV arrays and per-AUV maps), more than the "
                         f"{available / 2**30:.1f} GiB available")


class AUVSearchEnv(ParallelEnv):
    """Cooperative search for moving targets by a fleet of AUVs (PER-CMADDPG paper model).

    Agents are ``auv_0 .. auv_{N_A-1}``. Each observes a ``4 x L_o x L_o`` crop of its own
    maps (TPM, U, E/t, P) and turns by ``dpsi in [-max_turn, max_turn]`` per step.
    ``state()`` is the ``4 x grid_y x grid_x`` global state for centralised critics.
    Figures of section 4 are in ``infos[agent]["metrics"]``, :meth:`metrics` and
    :meth:`metric_history`; each AUV's maps in :meth:`agent_maps`.
    """

    metadata = {"name": "auv_search_v2", "render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **kwargs: Any):
        if config is not None and kwargs:
            raise ValueError(f"pass either config or keyword parameters, not both (got {sorted(kwargs)})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.cfg = config if config is not None else EnvConfig.from_mapping(kwargs)
        self.render_mode = render_mode
        cfg = self.cfg
        _check_fits_in_memory(cfg)
        self.grid = build_grid(cfg)
        self.max_cycles = cfg.max_cycles
        self.possible_agents = [f"auv_{i}" for i in range(cfg.n_agents)]
        self.agents: list[str] = []
        n_a, n_c, lo = cfg.n_agents, cfg.n_cells, cfg.obs_size
        n_ch = len(MAP_CHANNELS) + (len(POSE_CHANNELS) if cfg.obs_pose else 0)
        low = np.zeros((n_ch, lo, lo), dtype=np.float32)
        low[len(MAP_CHANNELS):len(MAP_CHANNELS) + 2] = -1.0  # cos, sin of the heading
        self._obs_space = spaces.Box(low, np.ones_like(low), dtype=np.float32)
        self._act_space = spaces.Box(-cfg.max_turn, cfg.max_turn, shape=(1,), dtype=np.float32)
        self.state_space = spaces.Box(0.0, 1.0, shape=(4, cfg.grid_y, cfg.grid_x), dtype=np.float32)
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}

        self._delta_hit, self._delta_miss = belief.measurement_deltas(cfg.p_detect, cfg.p_false)
        # the constant sonar's P_D for every AUV and target, which needs no distances (read-only)
        self._constant_p_detect = (None if cfg.sensor_model == "exponential" else
                                   sensing.target_probability(np.zeros((n_a, cfg.n_targets)), cfg.sonar_radius,
                                                              cfg.p_detect, cfg.sensor_model))
        self._weights = np.array(
            [cfg.w_uncertainty, cfg.w_exploration, cfg.w_detection, cfg.w_collision, cfg.w_boundary]
        )
        self._target_policy = make_target_policy(cfg)
        self._bounds = np.array([cfg.area_width, cfg.area_height])
        self._step_len = cfg.auv_speed * cfg.dt
        self._full_step = np.full(n_a, self._step_len)  # each AUV's path in a step that hits no edge
        self._full_step.flags.writeable = False
        self._turn_tolerance = cfg.max_turn * (1 + _ACTION_TOLERANCE)
        self._at_limit = AT_LIMIT * cfg.max_turn
        self._live: frozenset[str] = frozenset()
        self._pose_scale = np.array([cfg.area_width, cfg.area_height])
        # One float32 table per AUV, so an observation is one gather from it: the four maps,
        # each with a padding slot, then one slot per pose channel.
        n_pose = len(POSE_CHANNELS) if cfg.obs_pose else 0
        width = 4 * (n_c + 1) + n_pose
        # Its views (the maps, the pose slots) are taken where they are written and never kept: a
        # copy of the env (pickle, deepcopy: SuperSuit's vector envs, gymnasium's and Ray's workers)
        # copies a kept view into an array of its own, and the copy's observations went blank.
        self._obs_table = np.zeros((n_a, width), dtype=np.float32)
        self._table_maps()[:, :, n_c] = OBS_PADDING
        # each AUV's gather indices into its table row, by the AUV's cell: (C, n_ch, L_o, L_o) for
        # the first AUV (a pose plane reads its one slot at every cell), every later AUV's one row on
        crop = (np.arange(4) * (n_c + 1))[None, :, None] + self.grid.crop_index[:, None, :]
        pose = np.broadcast_to(4 * (n_c + 1) + np.arange(n_pose)[None, :, None], (n_c, n_pose, lo * lo))
        self._crop_rows = np.concatenate([crop, pose], axis=1).reshape(n_c, n_ch, lo, lo)
        self._agent_offsets = (np.arange(n_a) * width).reshape(n_a, 1, 1, 1)
        self._rng: np.random.Generator | None = None
        self.last_reward_terms = np.zeros((n_a, len(REWARD_TERMS)))
        self._renderer = None

    # -- PettingZoo API ------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        cfg, rng = self.cfg, self._rng
        n_a, n_t, n_c = cfg.n_agents, cfg.n_targets, cfg.n_cells
        self.agents = list(self.possible_agents)
        self._live = frozenset(self.agents)
        self.t = 0
        if cfg.start_layout == "bottom_edge":
            xs = (np.arange(n_a) + 0.5) * cfg.area_width / n_a
            self._pos = np.stack([xs, np.full(n_a, cfg.start_margin)], axis=1)
            self._heading = np.full(n_a, np.pi / 2)
        else:
            self._pos = rng.random((n_a, 2)) * self._bounds
            self._heading = rng.uniform(-np.pi, np.pi, n_a)
        self._target_pos = rng.random((n_t, 2)) * self._bounds
        self._target_heading = rng.uniform(-np.pi, np.pi, n_t)
        self._q = np.zeros((n_a, n_c))
        self._u = np.ones((n_a, n_c))
        self._e = np.zeros((n_a, n_c))
        self._footprint = np.zeros((n_a, n_c), dtype=bool)
        self._beta = np.zeros(n_a)
        self._set_cells(self.grid.cell_of(self._pos))
        self._graph = belief.CommGraph(belief.neighbours(distances(self._pos, self._pos), cfg.comm_radius),
                                       cfg.neighbour_weight)
        self._set_position_map()
        self._metrics = EpisodeMetrics(n_a, n_t, n_c, self.max_cycles, cfg.q_threshold, cfg.fleet_map)
        self._hit = self._q <= cfg.q_threshold  # Eq. 34's cells at xi, carried to the next step
        self._metrics.record(0, self._e, self._q, self.grid.cell_of(self._target_pos), None, 0, 0, self._hit)
        self.last_reward_terms[:] = 0.0
        obs = self._observe()
        return {a: obs[i] for i, a in enumerate(self.agents)}, self._infos()

    def step(self, actions: dict[str, Any]):
        """One step of the paper's model, in its order: each part a method named by its equations."""
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        dpsi = self._parse_actions(actions)
        self.t += 1
        out_of_bounds = self._move_auvs(dpsi)  # Eq. 7
        self._move_targets()
        footprint, target_cells, returns, moved_cell = self._sense()  # Eqs. 3-6
        u_prev, dist = self._update_beliefs(footprint, returns, moved_cell)  # Eqs. 10-21
        reward, too_close = self._rewards(u_prev, dist, out_of_bounds)  # Eqs. 32-37
        self._metrics.record(  # Eqs. 22-24 and the ground truth
            self.t, self._e, self._q, target_cells, footprint,
            int(np.count_nonzero(too_close)) // 2, int(np.count_nonzero(out_of_bounds)), self._hit,
        )
        return self._step_outputs(reward)

    def _move_auvs(self, dpsi: np.ndarray) -> np.ndarray:
        """Eq. 7: turn, then move at constant speed; the area is a hard boundary (r5). Returns
        which AUVs the boundary stopped."""
        self._heading = wrap_angle(self._heading + dpsi)
        moved = self._pos + self._step_len * np.exp(1j * self._heading).view(np.float64).reshape(-1, 2)
        prev, self._pos = self._pos, np.minimum(np.maximum(moved, 0.0), self._bounds)
        out_of_bounds = np.logical_or.reduce(self._pos != moved, axis=1)
        self._metrics.record_motion(
            np.hypot(*(self._pos - prev).T) if np.logical_or.reduce(out_of_bounds) else self._full_step,
            np.abs(dpsi) >= self._at_limit,
        )
        return out_of_bounds

    def _move_targets(self) -> None:
        """The targets' motion (section 4.1): their policy's heading, reflected at the edges."""
        cfg = self.cfg
        new_heading = self._target_policy(self._rng, self._target_pos, self._target_heading, self._pos)
        self._target_pos, self._target_heading = move_targets(
            self._target_pos, new_heading, cfg.target_speed, cfg.dt, self._bounds, cfg.target_reflection
        )

    def _sense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Eqs. 3-6: each AUV's detection area and its sonar returns there. An AUV crosses a
        100 m cell every 50 steps or so: what its cell decides is looked up again only when one
        moved. Returns the footprints, the targets' cells, the returns and whether an AUV changed cell."""
        cfg, grid = self.cfg, self.grid
        cells = grid.cell_of(self._pos)
        moved_cell = cells.tobytes() != self._cells_key
        if moved_cell:
            self._set_cells(cells)
        target_cells = grid.cell_of(self._target_pos)
        footprint = self._cell_footprint
        p_target = self._constant_p_detect
        if p_target is None:  # Eq. 6's exponential sonar: P_D falls with each AUV's distance to each target
            p_target = sensing.target_probability(
                np.abs(as_complex(self._pos)[:, None] - as_complex(self._target_pos)[None, :]),
                cfg.sonar_radius, cfg.p_detect, cfg.sensor_model)
        p_one = sensing.cell_probability(p_target, target_cells, grid.n_cells, cfg.p_false)
        return footprint, target_cells, sensing.sonar_returns(self._rng, p_one, footprint), moved_cell

    def _update_beliefs(self, footprint: np.ndarray, returns: np.ndarray,
                        moved_cell: bool) -> tuple[np.ndarray, np.ndarray]:
        """Eqs. 10-21: the log-odds update (10-12), neighbour fusion (13), uncertainty (14), the
        search map (15-17) and the position map (18-21). Returns the uncertainty before the
        step and the AUVs' distances, which the rewards read."""
        cfg = self.cfg
        h = belief.local_update(
            self._q, footprint, self._footprint, returns, cfg.eta, self._delta_hit, self._delta_miss
        )
        auv = as_complex(self._pos)
        dist = np.abs(auv[:, None] - auv[None, :])
        adjacency = belief.neighbours(dist, cfg.comm_radius)
        graph = self._graph
        new_graph = adjacency.tobytes() != graph.key
        if new_graph:  # the graph, like the cells, changes a few times an episode
            self._graph = graph = belief.CommGraph(adjacency, cfg.neighbour_weight)
        self._q = belief.fuse(h, graph, cfg.q_clip)
        u_prev, self._u = self._u, belief.uncertainty(self._q)
        self._e = belief.update_search_map(self._e, footprint, self.t, graph.adjacency, graph.reach)
        if new_graph or moved_cell:
            self._set_position_map()
        self._footprint = footprint
        return u_prev, dist

    def _rewards(self, u_prev: np.ndarray, dist: np.ndarray, out_of_bounds: np.ndarray) -> tuple[list, np.ndarray]:
        """Eqs. 32-37, one column per term of ``last_reward_terms``: uncertainty reduced (r1),
        search-map growth (r2), cells newly at xi (r3), too close to another AUV (r4), stopped
        by the boundary (r5); the weighted sum per AUV. Returns it and who was too close."""
        cfg, t = self.cfg, self.t
        terms = self.last_reward_terms
        np.add.reduce(u_prev - self._u, axis=1, out=terms[:, 0])
        beta = np.add.reduce(self._e, axis=1) * (1.0 / (t * self.grid.n_cells))
        np.subtract(beta, self._beta, out=terms[:, 1])
        self._beta = beta
        was_hit, self._hit = self._hit, self._q <= cfg.q_threshold
        # cells at xi now, in no AUV's map before: hit and not (own or any map's earlier hit)
        np.add.reduce(self._hit > (was_hit | self._metrics.any_hit), axis=1, out=terms[:, 2])  # any_hit: was_hit's
        too_close = belief.neighbours(dist, cfg.safe_distance)
        np.subtract(0.0, np.logical_or.reduce(too_close, axis=1), out=terms[:, 3])  # -1 where too close, else 0
        np.subtract(0.0, out_of_bounds, out=terms[:, 4])
        return (terms @ self._weights).tolist(), too_close

    def _step_outputs(self, reward: list):
        """The PettingZoo step's five dicts (section 4.3's observations); the episode truncates at max_cycles."""
        obs = self._observe()
        done = self.t >= self.max_cycles
        agents = self.agents
        observations = dict(zip(agents, obs))
        rewards = dict(zip(agents, reward))
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, done)
        infos = self._infos()
        if done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _infos(self) -> dict[str, dict]:
        """Each live agent's info, one dict per agent (a wrapper that writes into one, as SuperSuit writes
        each agent's terminal observation, must not write into every agent's): the metrics so far."""
        metrics = self._metrics.current()
        return {a: {"metrics": metrics} for a in self.agents}

    def state(self) -> np.ndarray:
        """Section 4.2: fleet TPM, fleet U, fleet E/t and the true AUV position map."""
        e_fleet, q_fleet = self._metrics.fleet  # the step's metrics already fused them
        truth = np.zeros(self.grid.n_cells)
        truth[self._cells] = 1.0
        scale = 1.0 / self.t if self.t > 0 else 0.0
        s = np.stack([belief.target_probability(q_fleet), belief.uncertainty(q_fleet), e_fleet * scale, truth])
        return s.reshape(self.state_space.shape).astype(np.float32)

    def render(self):
        if self.render_mode is None:
            return None
        from benchmark.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self)
        frame = self._renderer.draw()
        if self.render_mode == "human":
            self._renderer.show(frame)
            return None
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- analysis accessors ----------------------------------------------------------

    def metrics(self) -> dict[str, float | None]:
        """Every section-4 figure after the latest step (``None`` where undefined yet)."""
        return self._metrics.current()

    def metric_history(self) -> dict[str, np.ndarray]:
        """Every section-4 figure for steps ``0..t`` (NaN where undefined)."""
        return self._metrics.history()

    def agent_maps(self, agent: str | None = None) -> dict[str, np.ndarray]:
        """Each AUV's four maps, ``(A, grid_y, grid_x)`` (or one AUV's, ``(grid_y, grid_x)``).

        Keys: ``tpm``, ``uncertainty``, ``search`` (last detection time E, in steps),
        ``position``; plus ``log_odds`` (Q).
        """
        shape = (self.cfg.n_agents, self.cfg.grid_y, self.cfg.grid_x)
        maps = {
            "tpm": belief.target_probability(self._q).reshape(shape),
            "uncertainty": self._u.reshape(shape).copy(),
            "search": self._e.reshape(shape).copy(),
            "position": self._p.reshape(shape).astype(np.float64),
            "log_odds": self._q.reshape(shape).copy(),
        }
        if agent is None:
            return maps
        i = self.possible_agents.index(agent)
        return {k: v[i] for k, v in maps.items()}

    def auv_figures(self) -> dict[str, float]:
        """The episode so far per AUV: worst and mean own coverage and path, turns at the limit."""
        return self._metrics.per_auv()

    def auv_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """True AUV positions ``(A, 2)`` (m) and headings ``(A,)`` (rad), copies."""
        return self._pos.copy(), self._heading.copy()

    def target_positions(self) -> np.ndarray:
        """True target positions ``(T, 2)`` (m); ground truth, not known to the fleet."""
        return self._target_pos.copy()

    def neighbour_matrix(self) -> np.ndarray:
        """``(A, A)`` bool adjacency of the communication graph (no self-loops)."""
        return self._graph.adjacency.copy()

    def footprints(self) -> np.ndarray:
        """``(A, grid_y, grid_x)`` bool detection areas of the latest step."""
        return self._footprint.reshape(self.cfg.n_agents, self.cfg.grid_y, self.cfg.grid_x).copy()

    # -- internals -----------------------------------------------------------------------

    def _parse_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """Turn the action dict into ``(A,)`` turn rates, refusing bad input before any change."""
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
        if actions.keys() != self._live:
            missing = [a for a in self.agents if a not in actions]
            if missing:
                raise ValueError(f"missing action for agent {missing[0]}")
            raise ValueError(f"actions for unknown or finished agent(s) {sorted(set(actions) - set(self.agents))}")
        try:  # fast path: the common case of one (1,)-array per agent
            dpsi = np.concatenate([actions[a] for a in self.agents], dtype=np.float64)
            if dpsi.shape != (len(self.agents),):
                raise ValueError
        except (TypeError, ValueError):
            dpsi = self._parse_actions_one_by_one(actions)
        largest = np.maximum.reduce(np.abs(dpsi))
        if largest <= self.cfg.max_turn:  # the common case: nothing to clip (NaN compares False)
            return dpsi
        # one comparison refuses NaN and infinities too (they never compare <= a bound)
        if not largest <= self._turn_tolerance:
            bad = ~np.isfinite(dpsi) | (np.abs(dpsi) > self._turn_tolerance)
            i = int(np.argmax(bad))
            raise ValueError(
                f"action of agent {self.agents[i]} must be a finite turn rate in "
                f"[-{self.cfg.max_turn:.6f}, {self.cfg.max_turn:.6f}] rad, got {dpsi[i]!r}"
            )
        return np.minimum(np.maximum(dpsi, -self.cfg.max_turn), self.cfg.max_turn)

    def _parse_actions_one_by_one(self, actions: dict[str, Any]) -> np.ndarray:
        """The slow path, which names the agent whose action is malformed."""
        dpsi = np.empty(len(self.agents))
        for i, agent in enumerate(self.agents):
            try:
                value = np.asarray(actions[agent], dtype=np.float64)
            except (TypeError, ValueError) as err:
                raise ValueError(f"action of agent {agent} is not numeric: {actions[agent]!r}") from err
            if value.size != 1:
                raise ValueError(f"action of agent {agent} must hold one turn rate, got shape {value.shape}")
            dpsi[i] = value.reshape(())
        return dpsi

    def _observe(self) -> np.ndarray:
        """Section 4.3: each AUV's four maps cropped around its cell, then its pose planes,
        ``(A, n_ch, L_o, L_o)``: one gather into a fresh array (observations handed out must
        not alias the next step's). Each value is computed in float64 and rounded once."""
        n_c = self.grid.n_cells
        maps = self._table_maps()
        np.divide(1.0, 1.0 + np.exp(self._q), out=maps[:, 0, :n_c])  # belief.target_probability, rounded once
        maps[:, 1, :n_c] = self._u
        np.multiply(self._e, 1.0 / self.t if self.t > 0 else 0.0, out=maps[:, 2, :n_c])
        maps[:, 3, :n_c] = self._p
        if self.cfg.obs_pose:
            pose = self._obs_table[:, 4 * (n_c + 1):]  # (A, n_pose): the pose slots, in float32
            np.cos(self._heading, out=pose[:, 0])
            np.sin(self._heading, out=pose[:, 1])
            np.divide(self._pos, self._pose_scale, out=pose[:, 2:])
        return self._obs_table.ravel().take(self._obs_index)

    def _table_maps(self) -> np.ndarray:
        """The observation table's four maps with their padding slots, ``(A, 4, C + 1)``: a view."""
        n_slots = self.grid.n_cells + 1
        return self._obs_table[:, : 4 * n_slots].reshape(len(self._obs_table), 4, n_slots)

    def _set_position_map(self) -> None:
        """Eqs. 19-21 from the current cells and graph; reused, read-only, while both stay."""
        self._p = belief.position_map_of_links(self._cells, self._graph.two_hop, self.grid.n_cells)
        self._p.flags.writeable = False

    def _set_cells(self, cells: np.ndarray) -> None:
        """The AUVs' cells and what they decide: the footprints, the observations' gather indices."""
        self._cells = cells
        self._cells_key = cells.tobytes()
        self._cell_footprint = self.grid.footprints[cells]
        self._obs_index = self._crop_rows[cells] + self._agent_offsets
        for table in (self._cell_footprint, self._obs_index):  # reused across steps: read-only
            table.flags.writeable = False
