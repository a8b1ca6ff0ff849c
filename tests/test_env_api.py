"""PettingZoo conformance, spaces, seeding and bad input of auv_search_v2."""

from __future__ import annotations

import copy
import math

import cloudpickle
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from benchmark import EnvConfig, auv_search_v2
from benchmark.metrics import METRIC_NAMES


@pytest.mark.parametrize("n_agents", [3, 6, 9])
def test_parallel_api(n_agents):
    parallel_api_test(auv_search_v2.parallel_env(n_agents=n_agents), num_cycles=600)


@pytest.mark.parametrize("n_agents", [3, 6, 9])
def test_parallel_seed(n_agents):
    parallel_seed_test(lambda: auv_search_v2.parallel_env(n_agents=n_agents, max_cycles=120), num_cycles=120)


@pytest.mark.parametrize("kwargs", [{}, {"n_agents": 3, "obs_size": 5}, {"n_agents": 9, "sonar_radius": 300.0}])
def test_observations_and_state_in_their_spaces(kwargs):
    env = auv_search_v2.parallel_env(max_cycles=200, **kwargs)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(400):
        for agent, o in obs.items():
            space = env.observation_space(agent)
            assert o.dtype == space.dtype and o.shape == space.shape
            assert space.contains(o)
        state = env.state()
        assert state.dtype == env.state_space.dtype and env.state_space.contains(state)
        if not env.agents:
            obs, _ = env.reset()
            continue
        actions = {a: rng.uniform(-math.pi / 6, math.pi / 6, 1).astype(np.float32) for a in env.agents}
        obs, rewards, *_ = env.step(actions)
        assert all(isinstance(r, float) and math.isfinite(r) for r in rewards.values())


def test_identical_seeds_give_identical_episodes():
    def run(seed):
        env = auv_search_v2.parallel_env(max_cycles=100)
        env.reset(seed=seed)
        rng = np.random.default_rng(1)
        trace = []
        while env.agents:
            _, r, *_ = env.step({a: rng.uniform(-0.5, 0.5, 1) for a in env.agents})
            trace.append((env.state().copy(), tuple(r.values())))
        return trace, env.metric_history()

    (a, ha), (b, hb), (c, _) = run(7), run(7), run(8)
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(a, b))
    assert all(np.array_equal(ha[k], hb[k], equal_nan=True) for k in ha)
    assert not all(np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_episode_truncates_at_max_cycles_and_refuses_more_steps():
    env = auv_search_v2.parallel_env(max_cycles=5)
    env.reset(seed=0)
    for i in range(5):
        _, _, term, trunc, _ = env.step({a: np.zeros(1) for a in env.agents})
        assert not any(term.values())
        assert all(trunc.values()) == (i == 4)
    assert env.agents == []
    with pytest.raises(RuntimeError):
        env.step({})


def test_metrics_are_in_infos_and_history():
    env = auv_search_v2.parallel_env(max_cycles=10)
    _, infos = env.reset(seed=0)
    assert set(infos["auv_0"]["metrics"]) == set(METRIC_NAMES)
    for _ in range(10):
        _, _, _, _, infos = env.step({a: np.zeros(1) for a in env.agents})
    assert infos["auv_3"]["metrics"] == env.metrics()
    history = env.metric_history()
    assert all(len(v) == 11 for v in history.values())
    assert history["exploration_rate"][-1] == pytest.approx(env.metrics()["exploration_rate"])


def test_agent_maps_accessor_shapes():
    env = auv_search_v2.parallel_env(n_agents=3)
    env.reset(seed=0)
    env.step({a: np.zeros(1) for a in env.agents})
    maps = env.agent_maps()
    assert set(maps) == {"tpm", "uncertainty", "search", "position", "log_odds"}
    assert all(m.shape == (3, 10, 10) for m in maps.values())
    one = env.agent_maps("auv_1")
    assert np.array_equal(one["search"], maps["search"][1])


def test_rgb_array_render_and_gif(tmp_path):
    from benchmark.render import save_gif

    env = auv_search_v2.parallel_env(render_mode="rgb_array", max_cycles=6)
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0
    path = save_gif(env, lambda obs: {a: np.zeros(1) for a in obs}, tmp_path / "ep.gif", every=2)
    assert path.exists() and path.stat().st_size > 0

    class Plugin:  # the suite's policy protocol, as the README's plug-in example has it
        def reset(self, env, seed=None):
            self.names, self.was_reset = env.possible_agents, True

        def act(self, obs):
            return {a: np.full(1, 0.1, dtype=np.float32) for a in obs}

    plugin = Plugin()
    assert save_gif(env, plugin, tmp_path / "plugin.gif", every=2).stat().st_size > 0 and plugin.was_reset
    with pytest.raises(TypeError, match="act"):
        save_gif(env, object(), tmp_path / "bad.gif")
    env.close()


# -- bad input -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"n_agents": 0}, "n_agents"),
        ({"n_targets": -1}, "n_targets"),
        ({"sonar_radius": 0.0}, "sonar_radius"),
        ({"comm_radius": -5.0}, "comm_radius"),
        ({"p_detect": 1.0}, "p_detect"),
        ({"p_false": 0.0}, "p_false"),
        ({"p_detect": 0.3, "p_false": 0.4}, "p_detect"),
        ({"p_detect": 0.5, "p_false": 0.5}, "p_detect"),
        ({"sensor_model": "sonar9000"}, "sensor_model"),
        ({"target_policy": "teleport"}, "target_policy"),
        ({"auv_speed": float("nan")}, "auv_speed"),
        ({"obs_size": 6}, "obs_size"),
        ({"eta": 0.0}, "eta"),
        ({"xi": 1.0}, "xi"),
        ({"n_agents": 2.5}, "n_agents"),
        ({"n_agnets": 6}, "n_agnets"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_invalid_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        auv_search_v2.parallel_env(**kwargs)


def test_config_rejects_unknown_keys_from_mappings():
    with pytest.raises(ValueError, match="speeed"):
        EnvConfig.from_mapping({"speeed": 3})


@pytest.mark.parametrize(
    "bad",
    [np.array([np.nan]), np.array([np.inf]), np.array([0.6]), np.array([-1.0]), None, "left", np.zeros(2)],
)
def test_bad_actions_name_the_agent_and_change_nothing(bad):
    env = auv_search_v2.parallel_env(n_agents=3)
    env.reset(seed=0)
    env.step({a: np.zeros(1) for a in env.agents})
    before = (env.state().copy(), env.auv_poses()[0], env.target_positions(), env.t)
    actions = {a: np.zeros(1) for a in env.agents}
    actions["auv_2"] = bad
    with pytest.raises(ValueError, match="auv_2"):
        env.step(actions)
    after = (env.state(), env.auv_poses()[0], env.target_positions(), env.t)
    assert all(np.array_equal(x, y) for x, y in zip(before[:3], after[:3])) and before[3] == after[3]


def test_missing_and_unknown_agent_actions():
    env = auv_search_v2.parallel_env(n_agents=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="auv_1"):
        env.step({"auv_0": np.zeros(1), "auv_2": np.zeros(1)})
    with pytest.raises(ValueError, match="auv_7"):
        env.step({**{a: np.zeros(1) for a in env.agents}, "auv_7": np.zeros(1)})


def test_actions_at_the_float32_bound_are_accepted():
    env = auv_search_v2.parallel_env(n_agents=3)
    env.reset(seed=0)
    high = env.action_space("auv_0").high  # float32(pi/6) rounds above pi/6
    env.step({a: high for a in env.agents})
    assert env.t == 1


def test_the_superseded_version_refuses_to_load_and_names_its_successor():
    import importlib
    import sys

    for old in ("auv_search_v0", "auv_search_v1"):
        sys.modules.pop(f"benchmark.{old}", None)
        with pytest.raises(ImportError, match="auv_search_v2"):
            importlib.import_module(f"benchmark.{old}")
    from benchmark import auv_search_v2

    paper = auv_search_v2.parallel_env(obs_pose=False, start_margin=0.0)
    assert paper.observation_space(paper.possible_agents[0]).shape == (4, 7, 7)  # the paper's observation


def _step_record(env, rng, steps):
    """Every observation, reward and the state over ``steps`` seeded random steps."""
    out = []
    for _ in range(steps):
        actions = {a: rng.uniform(-math.pi / 6, math.pi / 6, 1).astype(np.float32) for a in env.agents}
        obs, rewards, _, _, infos = env.step(actions)
        out.append(([obs[a].tobytes() for a in sorted(obs)], [rewards[a] for a in sorted(rewards)],
                    env.state().tobytes(), sorted(infos[env.possible_agents[0]]["metrics"].items())))
    return out


@pytest.mark.parametrize("copy_env", [lambda e: cloudpickle.loads(cloudpickle.dumps(e)), copy.deepcopy],
                         ids=["cloudpickle", "deepcopy"])
@pytest.mark.parametrize("obs_pose", [True, False])
def test_a_copied_env_steps_as_the_original(copy_env, obs_pose):
    # SuperSuit's vector constructors copy the env through cloudpickle (PS-PPO's path), as
    # gymnasium's async vector envs and Ray's workers send it: a copy, made before reset or mid-episode, must hand out
    # what the original hands out, bit for bit (a view into the observation table that a copy
    # turned into an array of its own once left every copied env's observation blank)
    fresh = auv_search_v2.parallel_env(max_cycles=60, obs_pose=obs_pose)
    original, copied = fresh, copy_env(fresh)
    obs_a, _ = original.reset(seed=5)
    obs_b, _ = copied.reset(seed=5)
    assert all(np.array_equal(obs_a[a], obs_b[a]) for a in obs_a)
    assert _step_record(original, np.random.default_rng(0), 20) == _step_record(copied, np.random.default_rng(0), 20)
    mid = copy_env(original)
    assert _step_record(original, np.random.default_rng(1), 30) == _step_record(mid, np.random.default_rng(1), 30)
    if obs_pose:  # the pose planes of a copy carry the AUVs' own positions (they differ along the start line)
        obs, _ = copy_env(auv_search_v2.parallel_env(obs_pose=True)).reset(seed=0)
        assert len({float(o[-2, 0, 0]) for o in obs.values()}) == len(obs)
