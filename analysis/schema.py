"""The columns every per-job result file must have, and the paper's reported numbers."""

from __future__ import annotations

from benchmark.metrics import METRIC_NAMES, PAPER_METRICS, PER_AUV_FIGURES

LABELS = ("method", "scenario", "seed", "episode")
EPISODE_COLUMNS = LABELS + ("eval_seed", "team_return", "steps") + METRIC_NAMES + PER_AUV_FIGURES + ("wall_s",)
SERIES_COLUMNS = ("method", "scenario", "seed", "episode", "step") + METRIC_NAMES
CURVE_REQUIRED = ("method", "seed", "episode", "team_return")

# Metrics where smaller is better; all others are better when larger.
LOWER_IS_BETTER = frozenset({"uncertainty", "false_positive_cells", "first_detection_step",
                             "mean_detection_step", "collisions", "boundary_hits"})
TABLE_METRICS = PAPER_METRICS + ("targets_detected", "detection_recall", "false_positive_cells")

# MODEL.md section 7: PER-CMADDPG in the paper's Tables 3-5 (mean of five evaluation scenarios).
PAPER_TABLE = {
    ("n_agents", 3): (1.8, 0.8246, 55.0767),
    ("n_agents", 6): (6.0, 0.8932, 39.0417),
    ("n_agents", 9): (6.0, 0.9420, 33.2131),
    ("auv_speed", 1.0): (1.4, 0.5467, 54.5474),
    ("auv_speed", 2.0): (6.0, 0.8932, 39.0417),
    ("auv_speed", 3.0): (6.0, 0.9520, 39.3437),
    ("sonar_radius", 100.0): (2.8, 0.6754, 66.5433),
    ("sonar_radius", 200.0): (6.0, 0.8932, 39.0417),
    ("sonar_radius", 300.0): (5.8, 0.9205, 44.0516),
}
PAPER_CONVERGENCE = {"per_cmaddpg": 400, "cmaddpg": 690, "maddpg": 750}  # episodes, Figure 5
