"""The paper's reported numbers (its Tables 3-5, Figure 5's convergence, its literal model where
ours differs) and how the tables set ours beside them."""

from __future__ import annotations

from benchmark.metrics import PAPER_METRICS

TABLE_METRICS = PAPER_METRICS + ("targets_detected", "detection_recall", "false_positive_cells")

# PER-CMADDPG in the paper's Tables 3-5 (mean of five evaluation scenarios).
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

# The paper's literal model where ours differs (the paper's text): key ->
# (the paper's value, what it means). The report lists every key whose value in the run
# differs, beside the paper's rows, so that no difference hides behind "the budget".
PAPER_LITERAL = {
    "env.sensor_model": ("exponential", "the true sonar of Eq. 6, P_D(d) = exp(-d / R_s)"),
    "env.obs_pose": (False, "an observation of the four maps only"),
    "env.start_margin": (0.0, "AUVs start on the area's edge"),
    "env.w_collision": (5.0, "the paper's penalty weight w4"),
    "env.w_boundary": (5.0, "the paper's penalty weight w5"),
    "learner.noise_std": (0.1, "the paper's exploration noise, 0.1 of the turn limit"),
    "learner.noise_final": (1.0, "constant exploration noise"),
    "learner.critic_reads_obs": (False, "the CNN critic on the global state alone"),
    "learner.policy_reg": (0.0, "no policy regulariser"),
    "learner.grad_clip": (0.0, "no gradient clipping"),
    "learner.update_every": (1, "an update at every step (Algorithm 1)"),
}

