"""Invariants of the task for random scenarios and actions (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmark import auv_search_v2

scenarios = st.fixed_dictionaries(
    {
        "n_agents": st.integers(1, 9),
        "n_targets": st.integers(1, 8),
        "auv_speed": st.floats(0.5, 30.0),
        "target_speed": st.floats(0.0, 30.0),
        "sonar_radius": st.floats(50.0, 400.0),
        "comm_radius": st.floats(10.0, 1500.0),
        "eta": st.floats(0.5, 1.0),
        "xi": st.floats(0.55, 0.99),
        "target_policy": st.sampled_from(["evasive", "random"]),
        "sensor_model": st.sampled_from(["exponential", "constant"]),
        "start_layout": st.sampled_from(["bottom_edge", "random"]),
    }
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(params=scenarios, seed=st.integers(0, 2**31 - 1))
def test_invariants_hold_for_random_scenarios(params, seed):
    env = auv_search_v2.parallel_env(max_cycles=40, **params)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    limit = env.cfg.max_turn
    while env.agents:
        actions = {a: rng.uniform(-limit, limit, 1) for a in env.agents}
        _, rewards, *_ = env.step(actions)
        maps = env.agent_maps()
        assert ((maps["tpm"] >= 0) & (maps["tpm"] <= 1)).all()
        assert ((maps["uncertainty"] >= 0) & (maps["uncertainty"] <= 1)).all()
        assert (maps["search"] <= env.t).all() and (maps["search"] >= 0).all()
        pos, _ = env.auv_poses()
        assert ((pos >= 0) & (pos <= [env.cfg.area_width, env.cfg.area_height])).all()
        targets = env.target_positions()
        assert ((targets >= 0) & (targets <= [env.cfg.area_width, env.cfg.area_height])).all()
        assert all(math.isfinite(r) for r in rewards.values())
        m = env.metrics()
        assert 0.0 <= m["exploration_rate"] <= 1.0
        assert 0.0 <= m["uncertainty"] <= env.cfg.n_cells
        assert 0 <= m["targets_detected"] <= env.cfg.n_targets
