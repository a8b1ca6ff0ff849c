"""Training-free baselines: a lawnmower sweep, a spread-and-loiter formation, greedy
uncertainty seeking, random turns.

Each follows the policy protocol of :mod:`baselines` and is vectorised over AUVs (and candidate
turns, for greedy); none loops over cells. All read the task only through its public
accessors.
"""

from __future__ import annotations

import numpy as np

from benchmark.geometry import wrap_angle


def _steer(pos: np.ndarray, heading: np.ndarray, goal: np.ndarray, max_turn: float) -> np.ndarray:
    """Turn rate towards ``goal``, within the limit."""
    desired = np.arctan2(goal[:, 1] - pos[:, 1], goal[:, 0] - pos[:, 0])
    return np.clip(wrap_angle(desired - heading), -max_turn, max_turn)


def lawnmower_routes(n_agents: int, width: float, height: float, sonar_radius: float,
                     margin: float) -> list[np.ndarray]:
    """Boustrophedon waypoints per AUV over equal vertical strips of the area.

    Lanes are ``2 R_s`` apart (a footprint reaches ``R_s`` either side), centred in the
    strip; each route runs up the first lane, across, down the next, and so on.
    """
    strip = width / n_agents
    spacing = 2.0 * sonar_radius
    routes = []
    for i in range(n_agents):
        x0 = i * strip
        n_lanes = max(1, int(np.ceil(strip / spacing)))
        lanes = x0 + (np.arange(n_lanes) + 0.5) * (strip / n_lanes)
        lo, hi = margin, height - margin
        points = []
        for k, x in enumerate(lanes):
            ends = (lo, hi) if k % 2 == 0 else (hi, lo)
            points += [(x, ends[0]), (x, ends[1])]
        routes.append(np.array(points))
    return routes


class RoutePolicy:
    """Each AUV follows its own closed loop of waypoints, turning towards the current one.

    The loops depend only on the scenario; the controller only steers towards the next
    waypoint, so speed and turn limit are obeyed by design. Subclasses give the loops.
    """

    name = "route"

    def loops(self, cfg) -> list[np.ndarray]:
        raise NotImplementedError

    def reset(self, env, seed: int | None = None) -> None:
        cfg = self.cfg = env.cfg
        self.env = env
        loops = self.loops(cfg)
        # pad to a common length so all AUVs index one array
        self.lengths = np.array([len(r) for r in loops])
        longest = self.lengths.max()
        self.routes = np.stack([np.concatenate([r, np.repeat(r[-1:], longest - len(r), axis=0)]) for r in loops])
        self.index = np.zeros(cfg.n_agents, dtype=np.int64)
        self.reach = max(cfg.auv_speed * cfg.dt * 2.0, 1e-6)

    def turns(self) -> np.ndarray:
        """``(A,)`` turn rates towards each AUV's current waypoint (advancing it on arrival)."""
        pos, heading = self.env.auv_poses()
        rows = np.arange(len(pos))
        goal = self.routes[rows, self.index]
        arrived = np.hypot(*(goal - pos).T) <= self.reach
        self.index = np.where(arrived, (self.index + 1) % self.lengths, self.index)
        goal = self.routes[rows, self.index]
        return _steer(pos, heading, goal, self.cfg.max_turn)

    def act(self, obs: dict) -> dict:
        dpsi = self.turns()
        return {a: dpsi[i : i + 1] for i, a in enumerate(self.env.agents)}


class LawnmowerPolicy(RoutePolicy):
    """Each AUV sweeps its own strip and then sweeps it again in reverse, forever."""

    name = "lawnmower"

    def loops(self, cfg) -> list[np.ndarray]:
        margin = min(cfg.cell_height / 2, cfg.area_height / 4)
        routes = lawnmower_routes(cfg.n_agents, cfg.area_width, cfg.area_height, cfg.sonar_radius, margin)
        return [np.concatenate([r, r[::-1][1:-1]]) if len(r) > 2 else r for r in routes]


def formation_regions(n_agents: int, width: float, height: float) -> np.ndarray:
    """Centres ``(N, 2)`` and sizes ``(N, 2)`` of a partition of the area into one rectangle
    per AUV: ``rows`` bands of near-square cells, the last band taking the remainder."""
    rows = max(1, int(round(np.sqrt(n_agents * height / width))))
    per_row = [n_agents // rows + (1 if r < n_agents % rows else 0) for r in range(rows)]
    centres, sizes = [], []
    band = height / rows
    for r, k in enumerate(per_row):
        w = width / k
        for c in range(k):
            centres.append(((c + 0.5) * w, (r + 0.5) * band))
            sizes.append((w, band))
    return np.array(centres), np.array(sizes)


class FormationPolicy(RoutePolicy):
    """Spread the fleet over the area, one rectangle of a partition per AUV, and loiter there.

    Each AUV goes to its rectangle (assigned to minimise the total distance from the start
    positions) and orbits its centre on a small square loop, a quarter of the rectangle's
    shorter side across, so its sonar footprint stays over its own part of the area. No
    search at all: a benchmark needs it to show what f1 and f2 reward in a static fleet
    (loops of neighbouring AUVs stay at least half a rectangle apart, beyond ``d_safe`` in
    the paper's scenarios).
    """

    name = "formation"

    def loops(self, cfg) -> list[np.ndarray]:
        from scipy.optimize import linear_sum_assignment

        centres, sizes = formation_regions(cfg.n_agents, cfg.area_width, cfg.area_height)
        pos, _ = self.env.auv_poses()
        cost = np.linalg.norm(pos[:, None, :] - centres[None, :, :], axis=-1)
        _, region = linear_sum_assignment(cost)
        half = 0.125 * sizes.min(axis=1)[region]  # loop side: a quarter of the shorter side
        square = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
        # AUVs bound for a band wait until every AUV bound for a band further from the start
        # has passed it, so no transit crosses a loop within d_safe
        self.goal_y = centres[region, 1]
        self.clear_y = self.goal_y + half + cfg.safe_distance
        self.released = np.zeros(cfg.n_agents, dtype=bool)
        return [centres[k] + h * square for k, h in zip(region, half)]

    def turns(self) -> np.ndarray:
        pos, _ = self.env.auv_poses()
        further = self.goal_y[None, :] > self.goal_y[:, None]  # [k, j]: j is bound beyond k
        blocked = (further & (pos[None, :, 1] < self.clear_y[:, None])).any(axis=1)
        self.released |= ~blocked
        return np.where(self.released, super().turns(), self.cfg.max_turn)  # waiting AUVs circle on the spot


class GreedyPolicy:
    """Each AUV takes the turn whose look-ahead footprint covers the most uncertainty in
    its own map, penalised for leaving the area or closing within ``d_safe`` of a known
    neighbour. Decentralised: one AUV's maps and its neighbours' reported positions."""

    name = "greedy"

    def __init__(self, n_candidates: int = 7, lookahead: float | None = None, penalty: float = 1e3):
        self.n_candidates = n_candidates
        self.lookahead = lookahead
        self.penalty = penalty

    def reset(self, env, seed: int | None = None) -> None:
        cfg = self.cfg = env.cfg
        self.env = env
        self.turns = np.linspace(-cfg.max_turn, cfg.max_turn, self.n_candidates)
        # look one cell ahead: the footprint changes cell by cell
        self.ahead = self.lookahead if self.lookahead is not None else max(cfg.cell_width, cfg.cell_height)
        self.footprints = env.grid.footprints.astype(np.float64)  # (C, C)

    def act(self, obs: dict) -> dict:
        cfg, env = self.cfg, self.env
        pos, heading = env.auv_poses()
        new_heading = heading[:, None] + self.turns[None, :]  # (A, K)
        cand_vec = np.stack([np.cos(new_heading), np.sin(new_heading)], axis=-1)  # (A, K, 2)
        ahead = pos[:, None, :] + self.ahead * cand_vec
        bounds = np.array([cfg.area_width, cfg.area_height])
        outside = ((ahead < 0) | (ahead > bounds)).any(axis=-1)
        cells = env.grid.cell_of(np.clip(ahead, 0, bounds))  # (A, K)
        u = env.agent_maps()["uncertainty"].reshape(cfg.n_agents, -1)  # each AUV's own map
        # uncertainty under the footprint of each candidate cell, from the AUV's own map
        gain = np.einsum("akc,ac->ak", self.footprints[cells], u)
        # neighbours are assumed to hold their heading: compare where each candidate and each
        # known neighbour will be, one step and one look-ahead ahead
        known = env.neighbour_matrix()
        step = cfg.auv_speed * cfg.dt
        heading_vec = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        crowding = np.zeros_like(outside)
        for dist in (step, self.ahead):
            mine = pos[:, None, :] + dist * cand_vec  # (A, K, 2)
            theirs = pos + dist * heading_vec  # (A, 2)
            gap = np.linalg.norm(mine[:, :, None, :] - theirs[None, None, :, :], axis=-1)  # (A, K, A)
            crowding |= ((gap < cfg.safe_distance) & known[:, None, :]).any(axis=-1)
        score = gain - self.penalty * (outside | crowding) - 1e-6 * np.abs(self.turns)[None, :]
        dpsi = self.turns[np.argmax(score, axis=1)]
        return {a: dpsi[i : i + 1] for i, a in enumerate(env.agents)}


class RandomPolicy:
    """Uniform turn rates within the limit: the floor every method must beat."""

    name = "random"

    def reset(self, env, seed: int | None = None) -> None:
        self.env = env
        self.rng = np.random.default_rng(seed)
        self.limit = env.cfg.max_turn

    def act(self, obs: dict) -> dict:
        dpsi = self.rng.uniform(-self.limit, self.limit, len(self.env.agents))
        return {a: dpsi[i : i + 1] for i, a in enumerate(self.env.agents)}


HEURISTICS = {"lawnmower": LawnmowerPolicy, "formation": FormationPolicy, "greedy": GreedyPolicy,
              "random": RandomPolicy}
