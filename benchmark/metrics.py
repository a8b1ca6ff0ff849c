"""The paper's objectives (Eqs. 22-24) and the ground-truth figures a fair benchmark needs.

Objectives are computed on the fleet map (the paper scores "the" maps without saying whose): ``E_fleet = max_j E_j`` and
``Q_fleet = mean_j Q_j``. :class:`EpisodeMetrics` keeps every figure as a time series in
arrays allocated once per episode.
"""

from __future__ import annotations

import math

import numpy as np

from benchmark.belief import uncertainty

PAPER_METRICS = ("exploration_rate", "uncertainty", "detected_cells")
GROUND_TRUTH_METRICS = (
    "targets_detected",
    "detection_recall",
    "false_positive_cells",
    "first_detection_step",
    "mean_detection_step",
    "true_coverage",
    "collisions",
    "boundary_hits",
)
METRIC_NAMES = PAPER_METRICS + GROUND_TRUTH_METRICS
_UNDEFINED_UNTIL_DETECTED = ("first_detection_step", "mean_detection_step")
# Per-AUV figures of a whole episode (EpisodeMetrics.per_auv), beside the fleet's metrics.
PER_AUV_FIGURES = ("auv_coverage_min", "auv_coverage_mean", "auv_path_min", "auv_path_mean", "turn_limit_share",
                   "turn_limit_share_max")
# A turn within 10% of the limit counts as at the limit (as the learners' saturation does).
AT_LIMIT = 0.9


def fleet_maps(e: np.ndarray, q: np.ndarray, how: str = "mean") -> tuple[np.ndarray, np.ndarray]:
    """The fleet's search map (max over AUVs) and log-odds map: the mean over AUVs, or
    (``most_informed``) per cell the log-odds of the AUV with the largest ``|Q|``."""
    if how == "most_informed":
        q_fleet = np.take_along_axis(q, np.abs(q).argmax(axis=0)[None], axis=0)[0]
    else:
        q_fleet = np.add.reduce(q, axis=0) * (1.0 / len(q))
    return np.maximum.reduce(e, axis=0), q_fleet


def exploration_rate(e_fleet: np.ndarray, t: int) -> float:
    """Eq. 22: ``f1 = sum E / (t M N)``; 0 before the first step."""
    return float(np.add.reduce(e_fleet) / (t * e_fleet.size)) if t > 0 else 0.0


def total_uncertainty(q_fleet: np.ndarray) -> float:
    """Eq. 23: ``f2 = sum U`` over the cells of the fleet map."""
    return float(np.add.reduce(uncertainty(q_fleet)))


def detected_cells(q_fleet: np.ndarray, q_threshold: float) -> int:
    """Eq. 24: cells whose fleet TPM reaches ``xi`` (``Q <= ln(1/xi - 1)``)."""
    return int((q_fleet <= q_threshold).sum())


class EpisodeMetrics:
    """Running episode figures, one row of ``METRIC_NAMES`` per step in a table allocated once.

    This runs every env step, so it keeps counters rather than recomputing from history.
    """

    def __init__(self, n_agents: int, n_targets: int, n_cells: int, max_cycles: int, q_threshold: float,
                 fleet_map: str = "mean"):
        self.q_threshold = q_threshold
        self.fleet_map = fleet_map
        self.table = np.full((max_cycles + 1, len(METRIC_NAMES)), np.nan)
        self._n_targets = n_targets
        self._detected = np.zeros(n_targets, dtype=bool)
        self._n_detected = 0
        self._covered_by = np.zeros((n_agents, n_cells), dtype=bool)  # each AUV's own footprints so far
        self._path = np.zeros(n_agents)
        self._at_limit = np.zeros(n_agents)
        self._moves = 0
        self._first_step = math.nan
        self._detection_step_sum = 0
        self._collisions = 0
        self._boundary_hits = 0
        self.t = 0
        self.fleet: tuple[np.ndarray, np.ndarray] | None = None  # (E_fleet, Q_fleet) after step t
        self.any_hit: np.ndarray | None = None  # (C,) bool after step t: the cell at xi in some AUV's map

    def record(
        self,
        t: int,
        e: np.ndarray,
        q: np.ndarray,
        target_cells: np.ndarray,
        footprint: np.ndarray | None,
        close_pairs: int,
        boundary_hits: int,
        hit: np.ndarray | None = None,
    ) -> None:
        """Fold in the state after step ``t`` (``footprint`` is None at reset); ``hit`` is
        ``q <= q_threshold`` where the caller has it already."""
        self.t = t
        self.fleet = e_fleet, q_fleet = fleet_maps(e, q, self.fleet_map)
        # a target counts once its current cell reaches xi in any AUV's map
        if hit is None:
            hit = q <= self.q_threshold
        self.any_hit = any_hit = np.logical_or.reduce(hit, axis=0)  # cells at xi in any AUV's map
        seen_now = any_hit[target_cells]
        new = seen_now > self._detected  # seen now and not before
        n_new = int(np.count_nonzero(new))
        if n_new:
            self._detected |= new
            self._n_detected += n_new
            self._detection_step_sum += n_new * t
            if math.isnan(self._first_step):
                self._first_step = t
        if footprint is not None:
            self._covered_by |= footprint
        self._collisions += close_pairs
        self._boundary_hits += boundary_hits

        fleet_hit = q_fleet <= self.q_threshold
        n_hit = int(np.count_nonzero(fleet_hit))
        fleet_hit[target_cells] = False  # what is left are cells at xi that hold no target
        n_false = int(np.count_nonzero(fleet_hit))
        n_detected = self._n_detected
        self.table[t] = (
            exploration_rate(e_fleet, t),
            total_uncertainty(q_fleet),
            n_hit,
            n_detected,
            n_detected / self._n_targets,
            n_false,
            self._first_step,
            self._detection_step_sum / n_detected if n_detected else math.nan,
            np.count_nonzero(np.logical_or.reduce(self._covered_by, axis=0)) / self._covered_by.shape[1],
            self._collisions,
            self._boundary_hits,
        )

    def record_motion(self, step_length: np.ndarray, at_limit: np.ndarray) -> None:
        """Fold in one step's distance moved by each AUV (m) and whether its turn sat within
        10% of the turn limit."""
        self._path += step_length
        self._at_limit += at_limit
        self._moves += 1

    def per_auv(self) -> dict[str, float]:
        """The fleet's worst and mean AUV so far: own coverage (share of cells ever in that
        AUV's own footprint), path length (m), and the share of its turns at the limit. A
        fleet whose f1 looks fine can hide AUVs circling on the spot: their own coverage
        stays near one footprint and their turns at the limit."""
        coverage = self._covered_by.mean(axis=1)
        limit = self._at_limit / max(self._moves, 1)
        return {"auv_coverage_min": float(coverage.min()), "auv_coverage_mean": float(coverage.mean()),
                "auv_path_min": float(self._path.min()), "auv_path_mean": float(self._path.mean()),
                "turn_limit_share": float(limit.mean()), "turn_limit_share_max": float(limit.max())}

    def current(self) -> dict[str, float | None]:
        """Every figure after the latest step; ``None`` where undefined (no detection yet).

        ``None`` rather than NaN keeps infos comparable with ``==`` (PettingZoo's seed test).
        """
        figures = dict(zip(METRIC_NAMES, self.table[self.t].tolist()))
        for name in _UNDEFINED_UNTIL_DETECTED:  # the only figures that can be NaN in a recorded row
            if figures[name] != figures[name]:
                figures[name] = None
        return figures

    def history(self) -> dict[str, np.ndarray]:
        """Every figure for steps ``0..t`` (copies; NaN where undefined)."""
        return {name: self.table[: self.t + 1, i].copy() for i, name in enumerate(METRIC_NAMES)}
