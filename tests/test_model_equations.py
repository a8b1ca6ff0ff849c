"""Hand-computed checks of each equation of the model (the paper's Eqs. 3-43)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark import auv_search_v2, belief, sensing
from benchmark.config import EnvConfig
from benchmark.grid import build_grid, crop_indices, detection_area
from benchmark.metrics import EpisodeMetrics, METRIC_NAMES

PD, PF = 0.7, 0.3


def test_log_odds_round_trip():
    tpm = np.array([0.1, 0.5, 0.9])
    q = np.log(1 / tpm - 1)
    assert np.allclose(belief.target_probability(q), tpm)
    assert q[1] == 0.0 and q[2] < 0 < q[0]


def test_local_update_detection_miss_and_decay():
    hit, miss = belief.measurement_deltas(PD, PF)
    assert hit == pytest.approx(math.log(0.3 / 0.7)) and miss == pytest.approx(math.log(0.7 / 0.3))
    q_prev = np.array([[1.0, 1.0, 1.0, 1.0]])
    footprint = np.array([[True, True, True, False]])
    prev_fp = np.array([[True, False, True, True]])
    returns = np.array([[True, True, False, False]])
    h = belief.local_update(q_prev, footprint, prev_fp, returns, 0.9, hit, miss)
    # cell 0: sensed twice in a row, D=1 -> eta=1;  cell 1: newly sensed, D=1 -> decay 0.9
    # cell 2: sensed twice, D=0;  cell 3: out of view -> decay only
    expected = [1.0 + hit, 0.9 + hit, 1.0 + miss, 0.9]
    assert np.allclose(h[0], expected)


def test_a_detection_raises_the_target_probability():
    hit, miss = belief.measurement_deltas(PD, PF)
    q = belief.local_update(np.zeros((1, 1)), np.ones((1, 1), bool), np.ones((1, 1), bool),
                            np.ones((1, 1), bool), 1.0, hit, miss)
    assert belief.target_probability(q)[0, 0] == pytest.approx(0.7)


def test_fusion_weights_are_one_over_fleet_size_and_stop_at_comm_radius():
    pos = np.array([[0.0, 0.0], [400.0, 0.0], [900.0, 0.0]])  # 0-1 and 1-2 within 500 m, 0-2 not
    adj = belief.neighbours(np.linalg.norm(pos[:, None] - pos[None], axis=-1), 500.0)
    assert adj.tolist() == [[False, True, False], [True, False, True], [False, True, False]]
    h = np.array([[3.0], [6.0], [9.0]])
    w = 1 / 3
    q = belief.fuse_log_odds(h, adj, w, 20.0)
    assert q[0, 0] == pytest.approx((1 - w) * 3 + w * 6)
    assert q[1, 0] == pytest.approx((1 - 2 * w) * 6 + w * 3 + w * 9)
    assert q[2, 0] == pytest.approx((1 - w) * 9 + w * 6)
    assert np.abs(belief.fuse_log_odds(np.array([[50.0], [-50.0], [0.0]]), adj * False, w, 20.0)).max() == 20.0


def test_uncertainty_is_exp_minus_abs_q():
    q = np.array([-2.0, 0.0, 3.0])
    assert np.allclose(belief.uncertainty(q), [math.exp(-2), 1.0, math.exp(-3)])


def test_search_map_takes_t_on_footprint_then_neighbour_max():
    e = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])
    footprint = np.array([[True, False, False], [False, False, False], [False, False, False]])
    adj = np.array([[False, True, False], [True, False, False], [False, False, False]])
    out = belief.update_search_map(e, footprint, 5, adj)
    assert out.tolist() == [[5.0, 2.0, 0.0], [5.0, 2.0, 0.0], [0.0, 0.0, 3.0]]


def test_position_map_reaches_two_hops():
    cells = np.array([0, 1, 2, 3])
    # chain 0-1-2-3: AUV 0 learns of 1 directly and of 2 through 1's map, never of 3
    adj = np.zeros((4, 4), bool)
    for j in range(3):
        adj[j, j + 1] = adj[j + 1, j] = True
    p = belief.position_map(cells, adj, 5)
    assert p[0].tolist() == [True, True, True, False, False]
    assert p[1].tolist() == [True, True, True, True, False]


def test_position_map_matches_the_matrix_form_on_random_graphs():
    """Eqs. 19-21 as the products of their text, ``((R @ R) @ occupancy) > 0`` with R the
    adjacency plus self, beside the boolean form the env runs (and the same with ``reach``
    handed in, as the step does)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 10))
        adj = rng.random((n, n)) < rng.random()
        adj = (adj | adj.T) & ~np.eye(n, dtype=bool)
        cells = rng.integers(0, 20, n)
        reach = (adj | np.eye(n, dtype=bool)).astype(float)
        occupancy = np.zeros((n, 20))
        occupancy[np.arange(n), cells] = 1.0
        expected = ((reach @ reach) @ occupancy) > 0
        assert (belief.position_map(cells, adj, 20) == expected).all()
        assert (belief.position_map(cells, adj, 20, belief.with_self(adj)) == expected).all()


def test_detection_probability_returns_a_fresh_array_each_call():
    dist = np.array([[100.0, 300.0]])
    first = sensing.detection_probability(dist, np.array([1, 3]), 4, 200.0, PD, PF, "constant")
    first[:] = -1.0  # a caller may write into it; the next step's must not change
    again = sensing.detection_probability(dist, np.array([1, 3]), 4, 200.0, PD, PF, "constant")
    assert again[0].tolist() == pytest.approx([PF, PD, PF, PD])


@pytest.mark.parametrize("radius, count", [(100.0, 5), (200.0, 13), (300.0, 29)])
def test_detection_area_cell_count(radius, count):
    grid = build_grid(EnvConfig(sonar_radius=radius))
    centre = 5 * 10 + 5
    assert grid.footprints[centre].sum() == count
    assert detection_area(grid.centres, radius)[0].sum() < count  # clipped at the corner


def test_detection_probability_exponential_and_false_alarm():
    dist = np.array([[100.0, 300.0]])  # one AUV, two targets
    p = sensing.detection_probability(dist, np.array([2, 2]), 4, 200.0, PD, PF, "exponential")
    assert p[0].tolist() == pytest.approx([PF, PF, math.exp(-0.5), PF])  # nearest target counts
    p = sensing.detection_probability(dist, np.array([1, 3]), 4, 200.0, PD, PF, "constant")
    assert p[0].tolist() == pytest.approx([PF, PD, PF, PD])


def test_sonar_returns_only_inside_the_footprint():
    rng = np.random.default_rng(0)
    footprint = np.array([[True, False] * 50])
    d = sensing.sonar_returns(rng, np.ones((1, 100)), footprint)
    assert d[0, ::2].all() and not d[0, 1::2].any()


def test_crop_is_centred_and_padded():
    idx = crop_indices(4, 3, 3)
    assert idx[0].reshape(3, 3).tolist() == [[12, 12, 12], [12, 0, 1], [12, 4, 5]]


def test_observation_padding_values_outside_the_area():
    env = auv_search_v2.parallel_env(n_agents=1, obs_size=7)
    obs, _ = env.reset(seed=0)
    o = obs["auv_0"][:4]  # the maps; AUV in cell (0, 0): the 3 rows below and columns left lie outside
    assert (o[:, :3, :] == np.array([0, 0, 1, 0], dtype=np.float32)[:, None, None]).all()
    assert (o[1, 3:, 3:] == 1.0).all()  # unknown area inside: U = 1
    assert o[3, 3, 3] == 1.0  # own position


def test_pose_planes_hold_heading_and_position_and_can_be_switched_off():
    env = auv_search_v2.parallel_env(n_agents=2, start_margin=50.0)
    obs, _ = env.reset(seed=0)
    o = obs["auv_1"]
    assert o.shape == env.observation_space("auv_1").shape == (8, 7, 7)
    assert np.allclose(o[4:, 0, 0], [0.0, 1.0, 0.75, 0.05], atol=1e-6)  # heading north, (750, 50) m
    assert (o[4:] == o[4:, :1, :1]).all()  # constant over the crop
    assert env.observation_space("auv_1").contains(o)
    paper = auv_search_v2.parallel_env(n_agents=2, obs_pose=False)
    assert paper.reset(seed=0)[0]["auv_1"].shape == (4, 7, 7)


def _frozen_env(monkeypatch, **kwargs):
    """An env whose sonar says D=1 on every footprint cell, so a step is deterministic."""
    monkeypatch.setattr(sensing, "sonar_returns", lambda rng, p, fp: fp.copy())
    kwargs.setdefault("target_speed", 0.0)
    env = auv_search_v2.parallel_env(**kwargs)
    env.reset(seed=0)
    return env


def test_kinematics_follow_eq7():
    env = auv_search_v2.parallel_env(n_agents=2, auv_speed=3.0, dt=2.0)
    env.reset(seed=0)
    pos0, psi0 = env.auv_poses()
    env.step({"auv_0": np.array([0.1]), "auv_1": np.array([-0.2])})
    pos, psi = env.auv_poses()
    assert np.allclose(psi, psi0 + [0.1, -0.2])
    assert np.allclose(pos, pos0 + 6.0 * np.stack([np.cos(psi), np.sin(psi)], axis=1))


def test_reward_terms_by_hand(monkeypatch):
    env = _frozen_env(monkeypatch, n_agents=3, xi=0.6)
    pos = np.array([[50.0, 500.0], [120.0, 500.0], [900.0, 998.5]])
    env._pos, env._heading = pos.copy(), np.array([np.pi, 0.0, np.pi / 2])
    before = env.agent_maps()
    _, rewards, *_ = env.step({a: np.zeros(1) for a in env.agents})
    after = env.agent_maps()
    terms = env.last_reward_terms
    # r1: uncertainty reduction of the AUV's own map
    assert np.allclose(terms[:, 0], (before["uncertainty"] - after["uncertainty"]).sum(axis=(1, 2)))
    # r2: change of the AUV's own exploration rate, beta = sum E / (t M N)
    assert np.allclose(terms[:, 1], after["search"].sum(axis=(1, 2)) / 100 - 0.0)
    # r3: cells crossing xi with nobody there before; all maps started at 0.5 < xi
    crossed = (after["tpm"] >= 0.6).sum(axis=(1, 2))
    assert crossed.min() > 0 and np.array_equal(terms[:, 2], crossed)
    # r4: AUVs 0 and 1 are 70 m apart (< 100 m); r5: AUV 2 hits the top edge
    assert terms[:, 3].tolist() == [-1.0, -1.0, 0.0]
    assert terms[:, 4].tolist() == [0.0, 0.0, -1.0]
    cfg = env.cfg
    w = np.array([cfg.w_uncertainty, cfg.w_exploration, cfg.w_detection, cfg.w_collision, cfg.w_boundary])
    assert env.metrics()["boundary_hits"] == 1 and env.metrics()["collisions"] == 1
    # the reward paid is w1 r1 + ... + w5 r5
    assert np.allclose([rewards[a] for a in env.possible_agents], (terms * w).sum(axis=1))


def test_first_detection_reward_not_paid_twice(monkeypatch):
    env = _frozen_env(monkeypatch, n_agents=2, xi=0.6, comm_radius=1.0)
    env._pos = np.array([[150.0, 150.0], [850.0, 850.0]])
    env.step({a: np.zeros(1) for a in env.agents})
    # AUV 1 now moves where AUV 0 already holds TPM >= xi: no reward for those cells
    q = env._q.copy()
    q[0, :] = math.log(1 / 0.95 - 1)
    env._q = q
    env._pos = np.array([[150.0, 150.0], [150.0, 160.0]])
    env._footprint = np.zeros_like(env._footprint)  # no cell sensed on the step before
    env.step({a: np.zeros(1) for a in env.agents})
    assert env.last_reward_terms[1, 2] == 0.0


def test_objective_metrics_on_a_constructed_state():
    m = EpisodeMetrics(n_agents=2, n_targets=2, n_cells=4, max_cycles=10, q_threshold=math.log(1 / 0.9 - 1))
    e = np.array([[4.0, 0.0, 2.0, 0.0], [1.0, 3.0, 0.0, 0.0]])
    q_hit = math.log(1 / 0.95 - 1)
    q = np.array([[q_hit, 0.0, q_hit, 0.0], [q_hit, 0.0, q_hit, 0.0]])
    fp = np.array([[True, True, False, False], [False, False, False, False]])
    m.record(4, e, q, target_cells=np.array([0, 3]), footprint=fp, close_pairs=2, boundary_hits=1)
    got = m.current()
    assert got["exploration_rate"] == pytest.approx((4 + 3 + 2 + 0) / (4 * 4))
    assert got["uncertainty"] == pytest.approx(2 * 0.05 / 0.95 + 2 * 1.0)
    assert got["detected_cells"] == 2
    assert got["targets_detected"] == 1 and got["detection_recall"] == 0.5
    assert got["false_positive_cells"] == 1  # cell 2 is at xi with no target
    assert got["first_detection_step"] == 4 and got["mean_detection_step"] == 4
    assert got["true_coverage"] == 0.5 and got["collisions"] == 2 and got["boundary_hits"] == 1
    assert set(got) == set(METRIC_NAMES)
    m.record_motion(np.array([2.0, 0.5]), np.array([False, True]))
    m.record_motion(np.array([2.0, 0.5]), np.array([False, False]))
    assert m.per_auv() == {"auv_coverage_min": 0.0, "auv_coverage_mean": 0.25, "auv_path_min": 1.0,
                           "auv_path_mean": 2.5, "turn_limit_share": 0.25, "turn_limit_share_max": 0.5}


def test_undefined_detection_times_are_none_before_any_detection():
    m = EpisodeMetrics(n_agents=1, n_targets=1, n_cells=2, max_cycles=3, q_threshold=-2.0)
    m.record(0, np.zeros((1, 2)), np.zeros((1, 2)), np.array([0]), None, 0, 0)
    assert m.current()["first_detection_step"] is None
    assert math.isnan(m.history()["first_detection_step"][0])


def test_state_channels():
    env = auv_search_v2.parallel_env(n_agents=2)
    env.reset(seed=0)
    env.step({a: np.zeros(1) for a in env.agents})
    s = env.state()
    maps = env.agent_maps()
    q_fleet = maps["log_odds"].mean(axis=0)
    assert np.allclose(s[0], 1 / (1 + np.exp(q_fleet)), atol=1e-6)
    assert np.allclose(s[1], np.exp(-np.abs(q_fleet)), atol=1e-6)
    assert np.allclose(s[2], maps["search"].max(axis=0) / 1.0)
    assert s[3].sum() == len(set(build_grid(env.cfg).cell_of(env.auv_poses()[0]).tolist()))


def test_fleet_map_mean_or_most_informed():
    from benchmark.metrics import fleet_maps

    e = np.array([[1.0, 5.0], [3.0, 2.0]])
    q = np.array([[-4.0, 0.5], [1.0, -0.2]])
    e_fleet, q_mean = fleet_maps(e, q)
    assert np.array_equal(e_fleet, [3.0, 5.0]) and np.allclose(q_mean, [-1.5, 0.15])
    _, q_best = fleet_maps(e, q, "most_informed")
    assert np.array_equal(q_best, [-4.0, 0.5])


def test_fusion_weight_key_overrides_one_over_fleet_size():
    assert EnvConfig(n_agents=4).neighbour_weight == 0.25
    assert EnvConfig(n_agents=4, fusion_weight=0.1).neighbour_weight == 0.1
    with pytest.raises(ValueError, match="fusion_weight"):
        EnvConfig(n_agents=4, fusion_weight=0.5)


def test_evasive_targets_wander_when_unthreatened_and_turn_away_when_threatened():
    from benchmark.targets import evasive_policy

    cfg = EnvConfig(n_targets=2)
    policy = evasive_policy(cfg)
    heading = np.array([0.0, 1.0])
    far_apart = np.array([[100.0, 100.0], [900.0, 900.0]])
    auv_far = np.array([[500.0, 100.0]])
    wander = heading + cfg.target_wander * np.random.default_rng(0).standard_normal(2)
    assert policy(np.random.default_rng(0), far_apart, heading, auv_far).tolist() == wander.tolist()
    # an AUV just west of target 0 (inside R_s): target 0 turns towards east (heading 0 already
    # points away, so it keeps it); target 1, far, wanders
    auv_near = np.array([[100.0 - cfg.sonar_radius / 2, 100.0]])
    new = policy(np.random.default_rng(0), far_apart, np.array([np.pi / 2, 1.0]), auv_near)
    assert new[0] == pytest.approx(np.pi / 2 - cfg.target_turn_rate)  # turned towards 0, by the limit
    assert new[1] == wander[1]


def test_targets_keep_their_heading_inside_the_area_and_reflect_off_the_edges():
    from benchmark.targets import move_targets

    bounds = np.array([1000.0, 1000.0])
    rng = np.random.default_rng(3)
    pos = rng.uniform(10.0, 990.0, (500, 2))  # a 2 m step cannot reach an edge from here
    heading = rng.uniform(-np.pi, np.pi, 500)
    new, new_heading = move_targets(pos, heading, 2.0, 1.0, bounds)
    np.testing.assert_array_equal(new_heading, np.arctan2(np.sin(heading), np.cos(heading)))
    np.testing.assert_allclose(np.hypot(*(new - pos).T), 2.0)
    # v1's fault, kept selectable: the fold's rounding mirrored many headings inside the area
    _, v1_heading = move_targets(pos, heading, 2.0, 1.0, bounds, reflection="rounding")
    assert np.mean(np.abs(v1_heading - new_heading) > 1e-9) > 0.2

    # 1 m east from x = 999.5 folds back to 999.5, heading west; 1 m south from y = 0.5 likewise
    new, new_heading = move_targets(np.array([[999.5, 500.0], [500.0, 0.5]]), np.array([0.0, -np.pi / 2]),
                                    1.0, 1.0, bounds)
    np.testing.assert_allclose(new, [[999.5, 500.0], [500.0, 0.5]])
    np.testing.assert_allclose(new_heading, [np.pi, np.pi / 2])


def test_the_step_recomputes_what_the_cells_and_the_graph_decide_when_they_change():
    """The env reuses footprints, gather indices and the graph's matrices while the AUVs' cells
    and the communication graph stay; moved by hand, the next step must see the new ones."""
    env = auv_search_v2.parallel_env(n_agents=3, max_cycles=20)
    env.reset(seed=0)
    for _ in range(2):
        env.step({a: np.zeros(1, dtype=np.float32) for a in env.agents})
    adj = np.ones((3, 3), dtype=bool)
    belief.fuse_log_odds(np.zeros((3, 4)), adj, 0.3, 20.0)
    assert adj.flags.writeable  # the caller's array is left as it was
    env._pos = np.array([[50.0, 50.0], [950.0, 950.0], [960.0, 950.0]])  # AUV 0 far from the others
    obs, *_ = env.step({a: np.zeros(1, dtype=np.float32) for a in env.agents})
    cells = env.grid.cell_of(env._pos)
    np.testing.assert_array_equal(env.footprints().reshape(3, -1), env.grid.footprints[cells])
    assert env.neighbour_matrix().tolist() == [[False, False, False], [False, False, True], [False, True, False]]
    fresh = auv_search_v2.parallel_env(n_agents=3, max_cycles=20)
    fresh.reset(seed=0)
    fresh._pos, fresh._heading = env._pos.copy(), env._heading.copy()
    fresh._cells = cells  # the same cells, looked up from scratch by a fresh env's observation
    fresh._set_cells(cells)
    fresh._p = belief.position_map(cells, env.neighbour_matrix(), env.grid.n_cells)
    fresh._q, fresh._u, fresh._e, fresh.t = env._q, env._u, env._e, env.t
    for a, o in zip(env.agents, fresh._observe()):
        np.testing.assert_array_equal(obs[a], o)


def test_the_drift_and_step_profile_scripts_measure_what_they_say():
    from perf.profile_env import instrument
    from tools.target_drift import drift

    edges, rounding = drift("edges", 200, 50), drift("rounding", 200, 50)
    assert edges[0] == 0.0 and rounding[0] > 0.2  # v1's fault flips headings inside the area
    labels, acc = [], np.zeros(200)
    timed = auv_search_v2.parallel_env(n_agents=3, max_cycles=30)
    instrument(timed, acc, labels)
    plain = auv_search_v2.parallel_env(n_agents=3, max_cycles=30)
    for env in (timed, plain):
        env.reset(seed=1)
    for _ in range(30):
        a = {n: np.full(1, 0.3, dtype=np.float32) for n in plain.agents}
        o1, r1, *_ = timed.step(a)
        o2, r2, *_ = plain.step(a)
        assert r1 == r2 and all(np.array_equal(o1[n], o2[n]) for n in o1)  # the same step, only timed
    assert acc[: len(labels)].sum() > 0 and len(labels) > 20
