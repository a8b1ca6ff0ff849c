"""Heuristic baselines and parameter-sharing PPO."""

from __future__ import annotations

import io
import json
import math
import zipfile

import numpy as np
import pandas as pd
import pytest
import torch

from baselines import FormationPolicy, GreedyPolicy, LawnmowerPolicy, RandomPolicy
from baselines.heuristics import lawnmower_routes
from baselines.ppo import PPOConfig, PPOPolicy
from benchmark import auv_search_v2
from benchmark.config import EnvConfig
from runner.evaluate import evaluate_policy, evaluation_seeds
from runner.train_ppo import train_ppo


def _run(policy, seed=0, **env_kwargs):
    env = auv_search_v2.parallel_env(**env_kwargs)
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed=seed)
    turns, inside = [], True
    while env.agents:
        actions = policy.act(obs)
        turns.append(max(abs(float(a[0])) for a in actions.values()))
        obs, *_ = env.step(actions)
        pos, _ = env.auv_poses()
        inside &= bool(((pos >= 0) & (pos <= [env.cfg.area_width, env.cfg.area_height])).all())
    return env, max(turns), inside


@pytest.mark.parametrize("n_agents", range(1, 13))
@pytest.mark.parametrize("sonar_radius", [100.0, 200.0, 300.0])
def test_lawnmower_route_stays_inside_and_within_the_turn_limit(n_agents, sonar_radius):
    routes = lawnmower_routes(n_agents, 1000.0, 1000.0, sonar_radius, margin=50.0)
    assert len(routes) == n_agents
    for r in routes:
        assert ((r >= 0) & (r <= 1000.0)).all()
    env, max_turn, inside = _run(LawnmowerPolicy(), n_agents=n_agents, sonar_radius=sonar_radius, max_cycles=150)
    assert max_turn <= math.pi / 6 + 1e-9
    assert inside and env.metrics()["boundary_hits"] == 0


def test_lawnmower_covers_the_default_scenario():
    env, _, _ = _run(LawnmowerPolicy())
    assert env.metrics()["true_coverage"] >= 0.95


def test_greedy_beats_random_on_the_paper_metrics():
    cfg = EnvConfig()
    seeds = evaluation_seeds(10)
    greedy = evaluate_policy(GreedyPolicy(), cfg, seeds, {})[0]
    rand = evaluate_policy(RandomPolicy(), cfg, seeds, {})[0]
    assert greedy.exploration_rate.mean() > rand.exploration_rate.mean()
    assert greedy.targets_detected.mean() > rand.targets_detected.mean()
    # f2 no longer separates them: unobserved cells decay back to U = 1 within ~100 steps,
    # so every moving fleet ends near 60 (random beat greedy on it only while it started
    # on, and kept bumping into, the boundary); what f2 rewards is shown below


def test_a_static_formation_wins_f2_and_f1_over_every_moving_heuristic():
    """The finding the report must show: f1 and f2 reward holding footprints over a spread,
    not search."""
    cfg = EnvConfig()
    seeds = evaluation_seeds(3)
    formation = evaluate_policy(FormationPolicy(), cfg, seeds, {})[0]
    assert formation.collisions.sum() == 0 and formation.boundary_hits.sum() == 0
    for policy in (LawnmowerPolicy(), GreedyPolicy(), RandomPolicy()):
        other = evaluate_policy(policy, cfg, seeds, {})[0]
        assert formation.uncertainty.mean() < other.uncertainty.mean() - 15
        assert formation.exploration_rate.mean() > other.exploration_rate.mean() + 0.1


@pytest.mark.parametrize("policy", [LawnmowerPolicy, FormationPolicy, GreedyPolicy, RandomPolicy])
def test_heuristics_are_deterministic_given_the_seed(policy):
    cfg = EnvConfig(max_cycles=80)
    a = evaluate_policy(policy(), cfg, [5, 6], {})[0].drop(columns="wall_s")
    b = evaluate_policy(policy(), cfg, [5, 6], {})[0].drop(columns="wall_s")
    assert a.equals(b)


TINY = EnvConfig(n_agents=3, max_cycles=40)
TINY_PPO = PPOConfig(episodes=3, n_steps=40, batch_size=40, n_epochs=1, threads=1, checkpoint_every=1)


def test_ppo_same_seed_gives_identical_weights(tmp_path):
    train_ppo(TINY, TINY_PPO, 7, tmp_path / "a")
    train_ppo(TINY, TINY_PPO, 7, tmp_path / "b")
    a = PPOPolicy(tmp_path / "a/policy.zip").model.policy.state_dict()
    b = PPOPolicy(tmp_path / "b/policy.zip").model.policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_ppo_smoke_train_resume_and_evaluate(tmp_path):
    ckpt = tmp_path / "ckpt/checkpoint.pt"
    curve = train_ppo(TINY, TINY_PPO, 0, tmp_path / "run", checkpoint_path=ckpt)
    assert len(curve) == 3 and ckpt.exists()
    assert np.isfinite(curve.loc[2, ["approx_kl", "explained_variance", "entropy_loss"]].astype(float)).all()
    again = train_ppo(TINY, TINY_PPO, 0, tmp_path / "run", checkpoint_path=ckpt)  # the same run: resumes
    assert again.episode.tolist() == [0, 1, 2]
    # another run's checkpoint is refused, as the MADDPG family refuses one (it was resumed silently)
    longer = PPOConfig(**{**TINY_PPO.__dict__, "episodes": 5})
    for seed, cfg in ((5, TINY_PPO), (0, longer)):
        with pytest.raises(ValueError, match="different run"):
            train_ppo(TINY, cfg, seed, tmp_path / "other", checkpoint_path=ckpt)
    rows, series = evaluate_policy(PPOPolicy(tmp_path / "run/policy.zip"), TINY, evaluation_seeds(2), {"m": 1})
    assert len(rows) == 2 and len(series) == 2 * 41
    assert np.isfinite(rows.team_return).all()


def test_ppo_resume_after_a_kill_is_bit_identical(tmp_path):
    """A run stopped mid-episode (as kill -9 would) and resumed from its last checkpoint
    ends with the weights and curve of the uninterrupted run (it used to resume from an
    episode boundary before SB3's update, without the env's or SB3's random streams)."""
    cfg = PPOConfig(**{**TINY_PPO.__dict__, "episodes": 4, "n_epochs": 2, "batch_size": 20})
    whole = train_ppo(TINY, cfg, 3, tmp_path / "whole", checkpoint_path=tmp_path / "whole.pt")
    ckpt = tmp_path / "cut.pt"
    train_ppo(TINY, cfg, 3, tmp_path / "cut", checkpoint_path=ckpt, stop_after=2)
    assert not (tmp_path / "cut/policy.zip").exists()  # a stopped run writes no policy
    resumed = train_ppo(TINY, cfg, 3, tmp_path / "cut", checkpoint_path=ckpt)
    pd.testing.assert_frame_equal(whole, resumed)
    a = PPOPolicy(tmp_path / "whole/policy.zip").model.policy.state_dict()
    b = PPOPolicy(tmp_path / "cut/policy.zip").model.policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_ppo_policy_files_that_are_corrupt_foreign_or_would_run_code_are_refused(tmp_path):
    import io
    import zipfile

    from baselines.ppo import PolicyFileError

    train_ppo(TINY, TINY_PPO, 0, tmp_path / "run")
    good = (tmp_path / "run/policy.zip").read_bytes()

    def rewrite(name: str, replace: dict[str, bytes], drop: tuple[str, ...] = ()) -> None:
        buf = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(good)) as src, zipfile.ZipFile(buf, "w") as dst:
            for item in src.namelist():
                if item not in drop:
                    dst.writestr(item, replace.get(item, src.read(item)))
        (tmp_path / name).write_bytes(buf.getvalue())

    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    evil = io.BytesIO()
    torch.save({"x": Payload()}, evil)
    from baselines.ppo import _content_hash

    with zipfile.ZipFile(io.BytesIO(good)) as z:
        meta = json.loads(z.read("auv_search.json"))
    config = {k: v for k, v in meta.items() if k != "content_sha256"}
    # hash matches: only weights_only stands
    evil_meta = {**config, "content_sha256": _content_hash(evil.getvalue(), config)}
    rewrite("evil.zip", {"policy.pth": evil.getvalue(), "auv_search.json": json.dumps(evil_meta).encode()})
    # the configs changed alone (another fleet size): the hash covers them too
    other = {**meta, "env": {**meta["env"], "n_agents": meta["env"]["n_agents"] + 1}}
    rewrite("edited_meta.zip", {"auv_search.json": json.dumps(other).encode()})
    # configs and hash rewritten together, so the hash matches but the weights do not fit
    fitted = {**config, "env": {**config["env"], "obs_size": 5}}
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        weights = z.read("policy.pth")
    rewrite("misfit.zip", {"auv_search.json": json.dumps({**fitted, "content_sha256": _content_hash(
        weights, fitted)}).encode()})
    # SB3's PPO.load would unpickle a data member like this one: ours never reads it
    import base64
    import cloudpickle

    with zipfile.ZipFile(io.BytesIO(good)) as z:
        data = json.loads(z.read("data"))
    data["policy_class"] = {":serialized:": base64.b64encode(cloudpickle.dumps(Payload())).decode()}
    rewrite("evil_data.zip", {"data": json.dumps(data).encode()})
    rewrite("foreign.zip", {}, drop=("auv_search.json",))
    flipped = bytearray(good)
    flipped[len(flipped) // 3: len(flipped) // 3 + 32] = b"\x5a" * 32
    (tmp_path / "garbage.zip").write_bytes(bytes(flipped))
    for name, msg in [("evil.zip", "never writes"), ("foreign.zip", "not written by this suite"),
                      ("garbage.zip", "corrupt"), ("missing.zip", "no such file"),
                      ("edited_meta.zip", "do not match their hash"), ("misfit.zip", "do not fit")]:
        with pytest.raises(PolicyFileError, match=msg) as info:
            PPOPolicy(tmp_path / name)
        assert "weights_only" not in str(info.value) and "\n" not in str(info.value)
    PPOPolicy(tmp_path / "evil_data.zip")  # loads: the pickled data member is never read
    assert not marker.exists()
    with pytest.raises(ValueError, match="trained on observations"):
        PPOPolicy(tmp_path / "run/policy.zip").reset(auv_search_v2.parallel_env(n_agents=3, obs_size=5))


def test_ppo_acts_on_the_unit_interval_scaled_to_the_turn_limit():
    """SB3 clips an unbounded Gaussian to the box: on [-pi/6, pi/6] its mean drifted out of
    the box and the policy turned at the limit for ever; the policy's box is [-1, 1]."""
    from baselines.ppo import UnitTurnActions
    from benchmark.env import AUVSearchEnv

    env = UnitTurnActions(AUVSearchEnv(n_agents=2, max_cycles=5))
    env.reset(seed=0)
    assert env.action_space("auv_0").low[0] == -1.0 and env.action_space("auv_0").high[0] == 1.0
    _, heading0 = env.unwrapped.auv_poses()
    env.step({"auv_0": np.array([1.0]), "auv_1": np.array([-3.0])})  # beyond the box: clipped
    _, heading1 = env.unwrapped.auv_poses()
    assert np.allclose(heading1 - heading0, [np.pi / 6, -np.pi / 6])


def test_ppo_evaluates_on_the_validation_seeds_without_changing_its_training(tmp_path):
    """PS-PPO's periodic evaluation (eval_* columns, as the learners', so Figure 5 draws it)
    leaves the trained weights bit for bit as they are without it."""
    import dataclasses

    plain = train_ppo(TINY, TINY_PPO, 0, tmp_path / "a")
    evaluated = train_ppo(TINY, dataclasses.replace(TINY_PPO, eval_interval=1, eval_episodes=1), 0, tmp_path / "b")
    assert evaluated.eval_exploration_rate.notna().all() and "eval_exploration_rate" not in plain
    wa = torch.load(io.BytesIO(zipfile.ZipFile(tmp_path / "a/policy.zip").read("policy.pth")), weights_only=True)
    wb = torch.load(io.BytesIO(zipfile.ZipFile(tmp_path / "b/policy.zip").read("policy.pth")), weights_only=True)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_ps_ppo_bootstraps_at_the_time_limit_from_each_agents_own_last_observation():
    """SuperSuit's SB3 wrapper folded the time limit into `done` with no `TimeLimit.truncated`, so SB3
    read step max_cycles as terminal; and the env's one info dict shared by every agent gave every
    agent the last agent's terminal observation."""
    from baselines.ppo import make_vec_env

    vec = make_vec_env(TINY, 3)
    vec.reset()
    for _ in range(TINY.max_cycles - 1):
        _, _, dones, infos = vec.step(np.zeros((vec.num_envs, 1), dtype=np.float32))
        assert not dones.any() and not any(i.get("TimeLimit.truncated") for i in infos)
    _, _, dones, infos = vec.step(np.zeros((vec.num_envs, 1), dtype=np.float32))
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    terminal = [i["terminal_observation"] for i in infos]
    assert not all(np.array_equal(terminal[0], t) for t in terminal[1:])  # each agent's own (poses differ)
    vec.close()


def test_ps_ppos_periodic_evaluation_scores_the_policy_its_saved_after_the_update(tmp_path):
    """The evaluation ran before the rollout's update: the curve's last point was not the saved policy."""
    from runner.train import periodic_evaluation

    cfg = PPOConfig(**{**TINY_PPO.__dict__, "eval_interval": 1, "eval_episodes": 1})
    curve = train_ppo(TINY, cfg, 5, tmp_path / "run")
    saved = periodic_evaluation(PPOPolicy(tmp_path / "run/policy.zip"), TINY, 1)
    assert curve.eval_exploration_rate.iloc[-1] == saved["eval_exploration_rate"]
    assert curve.eval_team_return.iloc[-1] == saved["eval_team_return"]
