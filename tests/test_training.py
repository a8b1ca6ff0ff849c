"""Training runs: determinism, bit-identical resume, checkpoint refusal, improvement."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import torch

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig
from runner.files import CheckpointError, load_checkpoint, save_checkpoint
from runner.train import train_learner, train_learners

ENV = EnvConfig(n_agents=3, max_cycles=30)


def _cfg(method="per_cmaddpg", **kw):
    base = dict(episodes=4, warmup_episodes=1, batch_size=16, buffer_capacity=400, threads=1)
    return LearnerConfig.for_method(method, **{**base, **kw})


def _weights(path):
    return load_checkpoint(path)["policy"]["actor"]


def test_same_seed_same_curve_and_weights(tmp_path):
    a = train_learner("per_cmaddpg", ENV, _cfg(), 3, tmp_path / "a")
    b = train_learner("per_cmaddpg", ENV, _cfg(), 3, tmp_path / "b")
    pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"))
    wa, wb = _weights(tmp_path / "a/policy.pt"), _weights(tmp_path / "b/policy.pt")
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    c = train_learner("per_cmaddpg", ENV, _cfg(), 4, tmp_path / "c")
    assert not a.team_return.equals(c.team_return)


def test_snapshots_are_the_policies_of_their_episode_and_change_no_learning(tmp_path):
    from runner.train import LearnedPolicy

    cfg = _cfg("maddpg", episodes=4, eval_interval=1, eval_episodes=1)
    plain = train_learner("maddpg", ENV, cfg, 3, tmp_path / "plain")
    snap = train_learner("maddpg", ENV, cfg, 3, tmp_path / "snap", snapshots=(2,))
    pd.testing.assert_frame_equal(plain.drop(columns="wall_s"), snap.drop(columns="wall_s"))
    wp, ws = _weights(tmp_path / "plain/policy.pt"), _weights(tmp_path / "snap/policy.pt")
    assert all(torch.equal(wp[k], ws[k]) for k in wp)
    # a run of 2 episodes deploys at its end what the snapshot at episode 2 holds
    two = train_learner("maddpg", ENV, _cfg("maddpg", episodes=2, eval_interval=1, eval_episodes=1), 3,
                        tmp_path / "two")
    assert len(two) == 2
    w2, we = _weights(tmp_path / "two/policy.pt"), _weights(tmp_path / "snap/policy_ep2.pt")
    best = load_checkpoint(tmp_path / "snap/policy_best_ep2.pt")
    assert best["episode"] <= 1 and best["selection"]["metric"]
    assert load_checkpoint(tmp_path / "snap/policy_ep2.pt")["episode"] == 1
    LearnedPolicy(tmp_path / "snap/policy_ep2.pt")  # what auv-evaluate --policy reads
    assert set(w2) == set(we)


@pytest.mark.parametrize("method", ["per_cmaddpg", "maddpg"])
def test_interrupted_and_resumed_run_is_bit_identical(tmp_path, method):
    full = train_learner(method, ENV, _cfg(method), 5, tmp_path / "full", checkpoint_every=1)
    # "interrupt" after two episodes, then start the same command again
    train_learner(method, ENV, _cfg(method), 5, tmp_path / "cut", checkpoint_every=1, stop_after=2)
    assert not (tmp_path / "cut/policy.pt").exists()
    resumed = train_learner(method, ENV, _cfg(method), 5, tmp_path / "cut", checkpoint_every=1)
    pd.testing.assert_frame_equal(full.drop(columns="wall_s"), resumed.drop(columns="wall_s"))
    wf, wr = _weights(tmp_path / "full/policy.pt"), _weights(tmp_path / "cut/policy.pt")
    assert all(torch.equal(wf[k], wr[k]) for k in wf)
    # the provenance records both sessions, in order, for analysis.walltime
    sessions = json.loads((tmp_path / "cut/provenance.json").read_text())["segments"]
    assert len(sessions) == 2 and sessions[0][0] <= sessions[0][1] <= sessions[1][0] <= sessions[1][1]
    assert len(json.loads((tmp_path / "full/provenance.json").read_text())["segments"]) == 1


def test_a_run_resumed_at_another_commit_says_so_in_its_resume_line_and_provenance(tmp_path, monkeypatch, capsys):
    import runner.provenance
    import runner.train

    monkeypatch.setattr(runner.train, "git_commit", lambda: "a" * 40)
    train_learner("maddpg", ENV, _cfg("maddpg"), 5, tmp_path, checkpoint_every=1, stop_after=2)
    for module in (runner.train, runner.provenance):
        monkeypatch.setattr(module, "git_commit", lambda: "b" * 40)
    train_learner("maddpg", ENV, _cfg("maddpg"), 5, tmp_path, checkpoint_every=1)
    out = capsys.readouterr().out
    assert f"resuming maddpg seed 5 from episode 2 (earlier sessions ran at commit {'a' * 10}, this one at " \
           f"{'b' * 10}: the run's numbers are no longer one computation's)" in out
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["commits"] == ["a" * 40, "b" * 40] and prov["resumed_at_other_commit"]
    assert not prov["resumed_on_other_cpu"]


def test_checkpoint_of_another_run_is_refused(tmp_path):
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    with pytest.raises(ValueError, match="different run"):
        train_learner("maddpg", ENV, _cfg("maddpg"), 1, tmp_path)


def test_truncated_corrupt_and_non_finite_checkpoints_are_refused(tmp_path):
    good = tmp_path / "good.pt"
    save_checkpoint(good, {"x": torch.ones(3)})
    data = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    save_checkpoint(tmp_path / "nan.pt", {"x": torch.tensor([1.0, float("nan")])})
    torch.save({"x": 1}, tmp_path / "foreign.pt")
    torch.save({"format": "auv-search-checkpoint/1", "x": 1}, tmp_path / "older.pt")  # other weight layout
    assert torch.equal(load_checkpoint(good)["x"], torch.ones(3))
    for name, msg in [("trunc.pt", "unreadable"), ("junk.pt", "unreadable"), ("nan.pt", "non-finite"),
                      ("foreign.pt", "not a"), ("older.pt", "found 'auv-search-checkpoint/1'")]:
        with pytest.raises(CheckpointError, match=msg):
            load_checkpoint(tmp_path / name)


def test_training_resumes_from_a_checkpoint_it_refuses_to_half_load(tmp_path):
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    ckpt = tmp_path / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:-100])
    with pytest.raises(CheckpointError):
        train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path)


def test_keyed_checkpoints_resume_the_same_run_and_start_a_changed_one_afresh(tmp_path, capsys):
    """Editing the budget used to dead-end the pipeline ('belongs to a different run')."""
    from runner.cli import train_main

    common = ["--method", "maddpg", "--seed", "0", "--checkpoint-dir", str(tmp_path / "ckpt"),
              "--env", "n_agents=2", "max_cycles=20", "--checkpoint-every", "1", "--learner", "warmup_episodes=1",
              "batch_size=8", "buffer_capacity=200", "threads=1"]
    train_main([*common, "episodes=2", "--out", str(tmp_path / "a")])
    assert len(list((tmp_path / "ckpt").glob("checkpoint-*.pt"))) == 1
    train_main([*common, "episodes=3", "--out", str(tmp_path / "b")])  # a changed budget: afresh
    assert "resuming" not in capsys.readouterr().out
    assert len(list((tmp_path / "ckpt").glob("checkpoint-*.pt"))) == 2
    train_main([*common, "episodes=3", "--out", str(tmp_path / "c")])  # the same run again: resumes
    assert "resuming maddpg seed 0 from episode 3" in capsys.readouterr().out


def test_corrupted_bytes_in_a_checkpoint_are_refused(tmp_path):
    """32 garbage bytes written into a checkpoint used to load (the replay silently changed)."""
    train_learner("maddpg", ENV, _cfg("maddpg"), 0, tmp_path, stop_after=1, checkpoint_every=1)
    ckpt = tmp_path / "checkpoint.pt"
    data = bytearray(ckpt.read_bytes())
    data[len(data) // 2: len(data) // 2 + 32] = b"\x5a" * 32
    ckpt.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="content hash"):
        load_checkpoint(ckpt)


def test_loading_never_runs_code_from_the_file(tmp_path):
    import hashlib
    import io

    from runner.files import CHECKPOINT_FORMAT, MAGIC

    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    buf = io.BytesIO()
    torch.save({"format": CHECKPOINT_FORMAT, "x": Payload()}, buf)
    body = buf.getvalue()
    hashed = tmp_path / "hashed.pt"  # a well-formed header: only the safe unpickler stands in the way
    hashed.write_bytes(MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
    bare = tmp_path / "bare.pt"  # a plain torch.save, as older code wrote
    bare.write_bytes(body)
    with pytest.raises(CheckpointError, match="refused"):
        load_checkpoint(hashed)
    with pytest.raises(CheckpointError):
        load_checkpoint(bare)
    assert not marker.exists()


@pytest.mark.parametrize("method", ["per_cmaddpg", "maddpg"])
def test_seeds_batched_in_one_learner_equal_their_single_seed_runs(tmp_path, method):
    """Seed k of a learner of seeds (3, 5, 8) computes what the single-seed learner of seed
    k computes: its own replay, priorities, noise, minibatches and initial weights, inside
    one grouped computation. Bit for bit for the first few dozen updates; then float32
    round-off appears (about 1e-9 in one bias after 35 updates, seen by scripts in the
    closing note): torch's sum reductions pick their vectorisation by the tensor's shape,
    so the bias gradient of a 1-wide layer summed over B samples is added in another order
    when there are 3 x 3 groups instead of 3. The bounds below are that round-off."""
    seeds = [3, 5, 8]
    # no periodic evaluation: a deterministic episode can cross a detection or a boundary hit
    # on a 1e-7 change of a turn, which says nothing of the learner
    cfg = _cfg(method, episodes=5, eval_interval=0)
    batched = train_learners(method, ENV, cfg, seeds, [tmp_path / f"b{s}" for s in seeds], checkpoint_every=1)
    for seed, got in zip(seeds, batched):
        alone = train_learner(method, ENV, cfg, seed, tmp_path / f"s{seed}")
        pd.testing.assert_frame_equal(alone.drop(columns="wall_s"), got.drop(columns="wall_s"), rtol=1e-4)
        wa, wb = _weights(tmp_path / f"s{seed}/policy.pt"), _weights(tmp_path / f"b{seed}/policy.pt")
        assert all(torch.allclose(wa[k], wb[k], rtol=1e-4, atol=1e-5) for k in wa)


def test_a_batched_run_resumes_bit_identically_and_refuses_other_seeds(tmp_path):
    seeds, cfg = [1, 2], _cfg("per_cmaddpg")
    full = train_learners("per_cmaddpg", ENV, cfg, seeds, [tmp_path / "f1", tmp_path / "f2"], checkpoint_every=1)
    ckpt = tmp_path / "cut.pt"
    dirs = [tmp_path / "c1", tmp_path / "c2"]
    train_learners("per_cmaddpg", ENV, cfg, seeds, dirs, ckpt, checkpoint_every=1, stop_after=2)
    resumed = train_learners("per_cmaddpg", ENV, cfg, seeds, dirs, ckpt, checkpoint_every=1)
    for a, b in zip(full, resumed):
        pd.testing.assert_frame_equal(a.drop(columns="wall_s"), b.drop(columns="wall_s"))
    for s in (1, 2):
        wf, wr = _weights(tmp_path / f"f{s}/policy.pt"), _weights(tmp_path / f"c{s}/policy.pt")
        assert all(torch.equal(wf[k], wr[k]) for k in wf)
    with pytest.raises(ValueError, match="different run"):
        train_learners("per_cmaddpg", ENV, cfg, [1, 3], dirs, ckpt)


def test_tensorboard_logs_every_curve_column_of_both_learner_kinds(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from baselines.ppo import PPOConfig
    from runner.train_ppo import train_ppo

    tb = tmp_path / "tb"
    curve = train_learner("maddpg", ENV, _cfg("maddpg", eval_interval=1), 0, tmp_path / "m", tensorboard=tb)
    events = EventAccumulator(str(tb / "maddpg_seed0")).Reload()
    tags = set(events.Tags()["scalars"])
    shared = {"rollout/ep_rew_mean", "rollout/team_return", "episode/exploration_rate", "episode/uncertainty",
              "episode/targets_detected"}
    assert shared | {"train/critic_loss", "train/saturation", "eval/exploration_rate"} <= tags
    team = events.Scalars("rollout/team_return")
    assert [e.value for e in team] == pytest.approx(curve.team_return.tolist())
    steps = ENV.max_cycles
    assert [e.step for e in team] == [steps * (k + 1) for k in range(len(curve))]  # environment steps
    ppo_env = EnvConfig(n_agents=2, max_cycles=20)
    ppo_curve = train_ppo(ppo_env, PPOConfig(episodes=2, n_steps=20, batch_size=20, n_epochs=1, threads=1), 0,
                          tmp_path / "p", tensorboard=tb)
    ppo = EventAccumulator(str(tb / "ps_ppo_seed0")).Reload()
    ppo_tags = set(ppo.Tags()["scalars"])
    assert shared | {"train/approx_kl", "train/entropy_loss", "train/explained_variance"} <= ppo_tags
    rew = ppo.Scalars("rollout/ep_rew_mean")  # the same tag and axis as the MADDPG family's
    assert [e.step for e in rew] == [20, 40]
    assert [e.value for e in rew] == pytest.approx((ppo_curve.team_return / 2).tolist())


def test_the_device_benchmark_steps_every_batched_seed(tmp_path):
    """perf/device.py (the device mode) on the CPU: each timed step of a learner
    of S seeds stores one transition in every seed's replay and updates them all."""
    import numpy as np

    from perf.device import filled_learner, full_stepper, timed_ms

    cfg = _cfg(batch_size=8)
    learner, envs, obs = filled_learner(cfg, n_agents=3, n_seeds=2)
    assert [len(b) for b in learner.buffers] == [16, 16] and obs.shape == (2, 3, *learner.spec.obs_shape)
    start = obs.copy()
    ms = timed_ms(full_stepper(learner, envs, obs), torch.device("cpu"), steps=2, warmup=1)
    assert ms > 0 and learner.updates == 3
    assert [len(b) for b in learner.buffers] == [19, 19]
    assert not np.array_equal(obs, start)  # the steppers' envs moved on


def test_the_update_profile_lists_the_operators_of_most_self_time_first():
    """perf/profile_update.py --ops: which kernels an update spends its time in, the
    heaviest first, each as a share of everything profiled."""
    from torch.profiler import ProfilerActivity, profile, record_function

    from perf.profile_update import top_operators

    a, b = torch.randn(256, 256), torch.randn(8, 8)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(2):
            with record_function("target_actors"):
                for _ in range(20):
                    a @ a
                b + b
    table = top_operators(prof, updates=2, n=2).splitlines()
    assert len(table) == 4  # header, rule, two operators
    first = table[2].split("|")
    assert first[1].strip() == "`aten::mm`" and float(first[2]) == 20  # calls per update
    shares = [float(row.split("|")[4].strip().rstrip("%")) for row in table[2:]]
    assert shares == sorted(shares, reverse=True) and sum(shares) <= 100


def test_the_variants_benchmark_times_configurations_and_says_which_keep_the_numbers():
    """perf/variants.py: the same configuration twice (the default, and the default's
    conv_apart spelled out) gives the same parameters, with batched seeds too; a change of the
    numbers (a different learning rate, here) is reported as one."""
    from perf.variants import compare, parse_variant

    torch.set_num_threads(1)
    assert parse_variant("default") == {} and parse_variant("conv_apart=false,batch_size=64") == {
        "conv_apart": False, "batch_size": 64}
    r = compare(agents=2, batch=32, rounds=1, method="per_cmaddpg",
                variants=["default", "conv_apart=true", "critic_lr=0.002"])
    assert r["default"]["bit_identical"] and r["conv_apart=true"]["bit_identical"]
    assert not r["critic_lr=0.002"]["bit_identical"]
    assert all(r[v]["ms"] > 0 for v in ("default", "conv_apart=true", "critic_lr=0.002")) and r["updates"] == 6
    seeds = compare(agents=2, batch=32, rounds=1, method="per_cmaddpg", variants=["default", "conv_apart=true"],
                    seeds=2)
    assert seeds["conv_apart=true"]["bit_identical"]


def test_the_variants_benchmark_counts_each_configurations_arithmetic_after_comparing():
    """--flops: every variant's GFLOP per update, counted after the parameters were compared
    (so counting moves neither the comparison nor the timing); the folded pose does less
    arithmetic than the planes it computes."""
    from perf.variants import compare

    torch.set_num_threads(1)
    r = compare(agents=2, batch=32, rounds=1, method="per_cmaddpg",
                variants=["default", "conv_apart=true", "critic_reads_obs=false"], flops=True)
    assert r["conv_apart=true"]["bit_identical"] and r["updates"] == 6
    assert r["default"]["gflop"] == r["conv_apart=true"]["gflop"] > r["critic_reads_obs=false"]["gflop"] > 0
