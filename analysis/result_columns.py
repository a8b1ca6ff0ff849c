"""The columns every per-job result file must have (the aggregate refuses a file without them)."""

from __future__ import annotations

from benchmark.metrics import METRIC_NAMES, PER_AUV_FIGURES

LABELS = ("method", "scenario", "seed", "episode")
EPISODE_COLUMNS = LABELS + ("eval_seed", "team_return", "steps") + METRIC_NAMES + PER_AUV_FIGURES + ("wall_s",)
SERIES_COLUMNS = ("method", "scenario", "seed", "episode", "step") + METRIC_NAMES
CURVE_REQUIRED = ("method", "seed", "episode", "team_return")
