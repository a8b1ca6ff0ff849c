"""The MADDPG family: batched-vs-reference equivalence, sum trees, replay, config errors."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from algorithms.config import METHODS, LearnerConfig
from algorithms.layers import PaperCNN, rows_to_paper_order
from algorithms.maddpg import MADDPG, AgentSpec
from algorithms.per_agent import ListedOrderCNN, PerAgentMADDPG
from algorithms.speed import SpeedConfig, split_learner_keys
from algorithms.replay import Batch, ReplayBuffer, replay_nbytes
from algorithms.sumtree import SumTrees

OBS, STATE = (4, 7, 7), (4, 10, 10)


def _spec(n):
    return AgentSpec(n_agents=n, obs_shape=OBS, act_dim=1, act_high=np.pi / 6, state_shape=STATE)


def _filled_learner(method, n=3, steps=80, seed=0, **overrides):
    keys, speed = split_learner_keys(overrides)
    cfg = LearnerConfig.for_method(method, batch_size=16, buffer_capacity=500, threads=1, episodes=2,
                                   warmup_episodes=0, **keys)
    learner = MADDPG(cfg, _spec(n), seed, SpeedConfig.from_mapping(speed))
    rng = np.random.default_rng(seed)
    learner.buffer.start_episode(rng.random((n, *OBS), dtype=np.float32), rng.random(STATE, dtype=np.float32))
    for _ in range(steps):
        learner.buffer.add(rng.uniform(-0.5, 0.5, (n, 1)), rng.normal(size=n), False,
                           rng.random((n, *OBS), dtype=np.float32), rng.random(STATE, dtype=np.float32))
    return learner


@pytest.mark.parametrize("tuned", [False, True])
@pytest.mark.parametrize("encoder", ["mlp", "cnn"])
def test_batched_learner_matches_per_agent_reference(encoder, tuned):
    torch.set_num_threads(1)
    n = 3
    method = "maddpg" if encoder == "mlp" else "cmaddpg"
    learner = _filled_learner(method, n)
    ref = PerAgentMADDPG(learner.cfg, learner.spec, seed=1, tuned=tuned)
    for batched, modules in ((learner.actor, ref.actors), (learner.critic, ref.critics),
                             (learner.target_actor, ref.target_actors), (learner.target_critic, ref.target_critics)):
        batched.load_agents(modules)

    batch = learner.buffer.sample(np.random.default_rng(5), 16)
    # forward pass: same outputs
    obs = torch.as_tensor(batch.obs)
    own = obs[torch.arange(n), :, torch.arange(n)]
    out = learner.actor(own)
    for i in range(n):
        assert torch.allclose(out[i], ref.actors[i](own[i]), atol=1e-6)
    # gradients of one critic loss agree
    critic_in = torch.as_tensor(batch.state if encoder == "cnn" else batch.obs)
    q = learner.critic(critic_in, torch.as_tensor(batch.actions), learner._critic_extra(obs))
    q.sum().backward()
    for i in range(n):
        qi = ref.critics[i](critic_in[i], torch.as_tensor(batch.actions[i]), obs[i])
        assert torch.allclose(q[i], qi, atol=1e-5)
        qi.sum().backward()
    mine = _per_agent_params(learner.critic, n, grad=True)
    for i in range(n):  # every parameter's gradient, convolutions included
        theirs = _ref_flat(ref.critics[i], encoder, grad=True)
        assert torch.allclose(torch.cat([g[i] for g in mine]), theirs, atol=1e-4)
    learner.critic.zero_grad()
    for c in ref.critics:
        c.zero_grad()

    for step in range(3):
        batch = learner.buffer.sample(np.random.default_rng(10 + step), 16)
        _, td = learner.update_on_batch(batch)
        ref_td = ref.update_on_batch(batch)
        assert np.allclose(td, torch.stack(ref_td).numpy(), atol=1e-4)
    for i in range(n):
        mine = torch.cat([p[i].flatten() for p in _per_agent_params(learner.actor, n)])
        theirs = torch.cat([_ref_flat(ref.actors[i], encoder)])
        assert torch.allclose(mine, theirs, atol=1e-5)


def test_pooling_before_relu_is_the_listed_order_even_on_flat_maps():
    """Pool-then-ReLU equals ReLU-then-pool in value and gradient, also where windows tie
    (the constant regions real maps have: unexplored prior, zero padding)."""
    torch.manual_seed(0)
    ours, listed = PaperCNN(4), ListedOrderCNN(4)
    listed.load_state_dict(ours.state_dict())
    x = torch.zeros(8, 4, 10, 10)
    x[:, :, :5] = 0.5  # flat halves: many tied windows
    x[::2, :, 7:, 7:] = torch.rand(4, 4, 3, 3)
    a, b = ours(x), listed(x)
    assert torch.equal(a, b)
    w = torch.randn_like(a)
    (a * w).sum().backward()
    (b * w).sum().backward()
    for p, q in zip(ours.parameters(), listed.parameters()):
        assert torch.allclose(p.grad, q.grad, atol=1e-6)


def _per_agent_params(batched, n, grad=False):
    """Batched parameters (or their gradients) split into per-agent slices, in the reference's order."""
    get = (lambda p: p.grad) if grad else (lambda p: p)
    out = []
    if batched.cnn is not None:
        for conv in (batched.cnn.conv1, batched.cnn.conv2):
            out += [get(conv.weight).reshape(n, -1), get(conv.bias).reshape(n, -1)]
    for i, layer in enumerate(batched.head.layers):
        weight = get(layer.weight)
        if i == 0 and batched.cnn is not None:  # the CNN's features in PaperCNN's order
            f = int(np.prod(batched.feature_shape))
            weight = torch.cat([rows_to_paper_order(weight[:, :f], batched.feature_shape), weight[:, f:]], dim=1)
        out += [weight.transpose(1, 2).reshape(n, -1), get(layer.bias).reshape(n, -1)]
    return out


def _ref_flat(module, encoder, grad=False):
    get = (lambda p: p.grad) if grad else (lambda p: p)
    parts = []
    if encoder == "cnn":
        for conv in (module.encoder.conv1, module.encoder.conv2):
            parts += [get(conv.weight).flatten(), get(conv.bias).flatten()]
    for m in module.head:
        if isinstance(m, torch.nn.Linear):
            parts += [get(m.weight).flatten(), get(m.bias).flatten()]
    return torch.cat(parts)


@pytest.mark.parametrize("n", [3, 6, 9])
@pytest.mark.parametrize("method", sorted(METHODS))
def test_shapes_for_every_method_and_fleet_size(method, n):
    learner = _filled_learner(method, n, steps=20)
    a = learner.act(np.zeros((n, *OBS), dtype=np.float32))
    assert a.shape == (n, 1) and (np.abs(a) <= np.pi / 6 + 1e-7).all()
    losses = learner.update(progress=0.0)
    assert set(losses) == {"critic_loss", "actor_loss", "saturation", "preact_abs", "q_abs"}
    assert all(np.isfinite(list(losses.values()))) and 0.0 <= losses["saturation"] <= 1.0


def test_soft_update_moves_targets_by_tau():
    learner = _filled_learner("maddpg", 2, steps=5, tau=0.25)
    before = [p.clone() for p in learner.target_actor.parameters()]
    with torch.no_grad():
        for p in learner.actor.parameters():
            p.add_(1.0)
    learner._soft_update()
    for b, t, s in zip(before, learner.target_actor.parameters(), learner.actor.parameters()):
        assert torch.allclose(t, b + 0.25 * (s - b), atol=1e-6)


def test_sum_tree_sampling_frequencies_follow_priorities():
    trees = SumTrees(2, 10)
    p = np.array([[1, 2, 3, 4, 0, 0, 5, 1, 2, 2], [0, 0, 0, 0, 0, 0, 0, 0, 1, 3]], dtype=float)
    trees.update(np.arange(10), p)
    assert np.allclose(trees.totals, p.sum(axis=1))
    rng = np.random.default_rng(0)
    counts = np.zeros((2, 10))
    draws = 200
    for _ in range(draws):
        s = trees.sample(rng, 100)
        np.add.at(counts, (np.arange(2)[:, None], s), 1)
    freq = counts / (draws * 100)
    expected = p / p.sum(axis=1, keepdims=True)
    # binomial standard error of 20,000 draws is below 0.0036; allow 5 of them
    assert np.abs(freq - expected).max() < 0.018
    assert counts[:, 4:6].sum() == 0 and counts[1, :8].sum() == 0


def test_sum_tree_updates_and_non_power_of_two_capacity():
    trees = SumTrees(1, 5)
    trees.update(np.arange(5), np.ones((1, 5)))
    trees.update(np.array([2, 2]), np.array([[7.0, 3.0]]))  # the last write wins
    assert trees.totals[0] == 7.0 and trees.leaves()[0, 2] == 3.0
    assert trees.find(np.array([[2.5]]))[0, 0] == 2


def test_replay_wraps_around_and_next_obs_is_the_following_frame():
    buf = ReplayBuffer(5, 1, (1,), 1, None, groups=1)
    buf.start_episode(np.array([[0.0]]))
    for t in range(1, 12):
        buf.add(np.zeros((1, 1)), np.array([float(t)]), False, np.array([[float(t)]]))
        if t == 6:
            buf.start_episode(np.array([[100.0]]))
    batch = buf.sample(np.random.default_rng(0), 200)
    obs, nxt, rew = batch.obs[0, :, 0, 0], batch.next_obs[0, :, 0, 0], batch.rewards[0, :, 0]
    assert np.all(nxt == rew)  # the reward of step t came with observation t
    assert np.all((obs == nxt - 1) | (obs == 100.0))
    assert len(buf) <= buf.capacity and set(rew.tolist()) <= set(range(7, 12))


def test_prioritized_weights_and_priority_updates():
    learner = _filled_learner("per_maddpg", 2, steps=30)
    buf = learner.buffer
    batch = buf.sample(np.random.default_rng(0), 8, beta=0.5)
    assert np.allclose(batch.weights.max(axis=1), 1.0) and (batch.weights > 0).all()
    td = np.zeros((2, 8))
    td[0, 0] = 10.0
    buf.update_priorities(batch.slots, td)
    slot = batch.slots[0, 0]
    assert buf.trees.leaves()[0, slot] == pytest.approx((10.0 + buf.eps) ** buf.alpha)
    assert buf.max_priority[0] == pytest.approx(10.0 + buf.eps)
    # a new transition enters at the max priority
    buf.add(np.zeros((2, 1)), np.zeros(2), False, np.zeros((2, *OBS), np.float32), None)
    assert buf.trees.leaves()[0, buf._last - 1] == pytest.approx((10.0 + buf.eps) ** buf.alpha)


def test_replay_stores_each_observation_once():
    n, cap = 6, 1000
    buf = ReplayBuffer(cap, n, OBS, 1, STATE, groups=n, prioritized=True)
    frame = (n * np.prod(OBS) + np.prod(STATE) + n + n) * 4  # obs, state, action, reward (float32)
    per_slot = frame + 2 + 2 * n * 8 * 2  # flags, and two float64 tree nodes per leaf and tree
    # a second copy of the next observation would add n * prod(OBS) * 4 bytes per slot
    assert buf.nbytes() <= buf.capacity * per_slot * 1.01 + 2**16


def test_image_frames_round_trip_through_the_channels_last_store():
    """The buffer stores image frames as (H, W, A, C) but every array it hands out, and its
    checkpoint, is in the logical (A, C, H, W) order; the batch is one gather, not copies."""
    n, rng = 3, np.random.default_rng(0)
    buf = ReplayBuffer(50, n, OBS, 1, STATE, groups=n, prioritized=True)
    frames = [rng.random((n, *OBS), dtype=np.float32) for _ in range(21)]
    states = [rng.random(STATE, dtype=np.float32) for _ in range(21)]
    buf.start_episode(frames[0], states[0])
    for k in range(1, 21):
        buf.add(np.full((n, 1), k, np.float32), np.zeros(n), False, frames[k], states[k])
    batch = buf.sample(rng, 8)
    for g, b in np.ndindex(*batch.slots.shape):
        k = int(batch.actions[g, b, 0, 0])  # the transition k -> k+1 was stored with actions k+1
        assert np.array_equal(batch.obs[g, b], frames[k - 1]) and np.array_equal(batch.next_obs[g, b], frames[k])
        assert np.array_equal(batch.state[g, b], states[k - 1]) and np.array_equal(batch.next_state[g, b], states[k])
    # in memory the minibatch is (G, B, H, W, A, C): the grouped convolutions' input order
    assert batch.next_obs.transpose(0, 1, 4, 5, 2, 3).flags.c_contiguous
    fresh = ReplayBuffer(50, n, OBS, 1, STATE, groups=n, prioritized=True)
    fresh.load_state_dict(buf.state_dict())
    again = fresh.sample(np.random.default_rng(1), 8)
    ref = buf.sample(np.random.default_rng(1), 8)
    assert all(np.array_equal(x, y) for x, y in zip(again, ref))


def test_target_actor_chunking_does_not_change_the_update():
    tds = []
    for chunk in (1, 7, 6144):
        learner = _filled_learner("per_cmaddpg", n=3, forward_chunk=chunk)
        _, td = learner.update_on_batch(learner.buffer.sample(np.random.default_rng(3), 16))
        tds.append(td)
    assert np.allclose(tds[0], tds[2], atol=1e-6) and np.allclose(tds[1], tds[2], atol=1e-6)


@pytest.mark.parametrize("channels_last", [True, False])
def test_convolutions_apart_compute_the_grouped_function_and_gradients(channels_last, monkeypatch):
    """conv_apart runs each group's convolutions as their own calls on that group's slice of
    the same parameters: outputs and every gradient match the one grouped call (equal to
    rounding; on the AMD EPYC bit for bit, which python -m perf.variants reports).
    Passes of fewer than APART_MIN_SAMPLES samples a group (acting) take the grouped call."""
    from algorithms.layers import APART_MIN_SAMPLES, BatchedPaperCNN

    torch.manual_seed(0)
    grouped = BatchedPaperCNN(3, 5, channels_last=channels_last)
    apart = copy.deepcopy(grouped)
    apart.apart = True
    calls = []
    forward_apart = BatchedPaperCNN._forward_apart
    monkeypatch.setattr(BatchedPaperCNN, "_forward_apart",
                        lambda self, *args: calls.append(args[0].shape[1]) or forward_apart(self, *args))
    with torch.no_grad():
        apart(torch.randn(3, APART_MIN_SAMPLES - 1, 5, 7, 7))
    assert calls == []
    n = APART_MIN_SAMPLES + 8
    frames = torch.randn(n, 7, 7, 3, 5).permute(3, 0, 4, 1, 2)  # (G, N, C, H, W), as the replay hands out
    outs = []
    for cnn in (grouped, apart):
        out = cnn(frames)
        (out * torch.linspace(-1, 1, out.shape[-1])).sum().backward()
        outs.append((out.detach(), [p.grad.clone() for p in cnn.parameters()]))
    assert calls == [n]
    assert outs[0][0].shape == outs[1][0].shape == (3, n, 32 * 3 * 3)
    assert torch.allclose(outs[0][0], outs[1][0], rtol=1e-5, atol=1e-6)
    for g0, g1 in zip(outs[0][1], outs[1][1]):
        assert torch.allclose(g0, g1, rtol=1e-5, atol=1e-5)
    with torch.no_grad():  # the passes without a gradient, compiled pooling or not
        frames = torch.randn(3, 40, 5, 7, 7)
        assert torch.allclose(grouped(frames), apart(frames), rtol=1e-5, atol=1e-6)


def test_convolutions_apart_leave_the_update_unchanged():
    torch.set_num_threads(1)
    runs = []
    for apart in (False, True):
        learner = _filled_learner("per_cmaddpg", n=3, conv_apart=apart)
        tds = [learner.update_on_batch(learner.buffer.sample(np.random.default_rng(20 + k), 40))[1] for k in range(3)]
        runs.append(tds + [p.detach().numpy() for p in (*learner.actor.parameters(), *learner.critic.parameters())])
    for a, b in zip(*runs):
        assert np.allclose(a, b, rtol=1e-4, atol=1e-5)


def _three_updates(learner):
    tds = [learner.update_on_batch(learner.buffer.sample(np.random.default_rng(20 + k), 16))[1] for k in range(3)]
    return tds, [p.detach().clone() for p in learner.actor.parameters()]


def test_compiled_pooling_gives_exactly_the_eager_numbers(monkeypatch):
    """Compiling touches only exact operations (maxima, ReLU, copies), so a run's numbers
    are the same whether compiling works or not."""
    import warnings

    from algorithms import layers

    torch.set_num_threads(1)
    eager = _three_updates(_filled_learner("per_cmaddpg", n=3, compile_pooling=False))
    # fresh wrappers: they compile only if this test's updates take the compiled path
    fresh = [layers._CompiledOnUse(layers._pool_relu), layers._CompiledOnUse(layers._pool_relu_flatten)]
    monkeypatch.setattr(layers, "_compiled_pool_relu", fresh[0])
    monkeypatch.setattr(layers, "_compiled_pool_relu_flatten", fresh[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a compile failure would warn and run eagerly
        compiled = _three_updates(_filled_learner("per_cmaddpg", n=3, compile_pooling=True))
    assert all(f.compiled is not None and not f.failed for f in fresh)
    for a, b in zip(eager[0] + eager[1], compiled[0] + compiled[1]):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_compile_failure_falls_back_to_eager_with_a_warning(monkeypatch):
    from algorithms import layers

    def broken(fn, **kwargs):
        raise RuntimeError("no C++ compiler")

    monkeypatch.setattr(torch, "compile", broken)
    fallback = layers._CompiledOnUse(layers._pool_relu)
    x = torch.randn(2, 3, 6, 6)
    with pytest.warns(RuntimeWarning, match="no C\\+\\+ compiler"):
        out = fallback(x.clone())
    assert fallback.failed and torch.equal(out, layers._pool_relu(x.clone()))
    assert torch.equal(fallback(x.clone()), out)  # later calls run eagerly, without trying again


@pytest.mark.parametrize(
    "kwargs, field",
    [({"batch_size": 0}, "batch_size"), ({"gamma": 1.5}, "gamma"), ({"tau": 0.0}, "tau"),
     ({"actor_lr": -1e-3}, "actor_lr"), ({"threads": 0}, "threads"), ({"device": "tpu"}, "device"),
     ({"episodes": 5, "warmup_episodes": 6}, "warmup_episodes"), ({"bogus": 1}, "bogus"),
     ({"buffer_capacity": 8, "batch_size": 16}, "buffer_capacity"), ({"policy_reg": -1.0}, "policy_reg")],
)
def test_invalid_hyperparameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        LearnerConfig.for_method("maddpg", **kwargs)


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        LearnerConfig.for_method("qmix")


# -- the stability options and the compact inputs -------------------------------------------

POSE_OBS = (8, 7, 7)  # four maps, then four constant pose planes (EnvConfig.obs_pose)


def _pose_learner(method="per_cmaddpg", n=3, steps=60, **overrides):
    spec = AgentSpec(n_agents=n, obs_shape=POSE_OBS, act_dim=1, act_high=np.pi / 6, state_shape=STATE,
                     pose_channels=4)
    cfg = LearnerConfig.for_method(method, batch_size=16, buffer_capacity=500, threads=1, episodes=2,
                                   warmup_episodes=0, **overrides)
    learner = MADDPG(cfg, spec, 0)
    rng = np.random.default_rng(0)

    def frame():
        obs = rng.random((n, *POSE_OBS), dtype=np.float32)
        obs[:, 4:] = rng.random((n, 4, 1, 1), dtype=np.float32)  # constant planes
        return obs

    learner.buffer.start_episode(frame(), rng.random(STATE, dtype=np.float32))
    frames = []
    for _ in range(steps):
        frames.append(frame())
        learner.buffer.add(rng.uniform(-0.5, 0.5, (n, 1)), rng.normal(size=n), False, frames[-1],
                           rng.random(STATE, dtype=np.float32))
    return learner, frames


def test_noise_and_learning_rate_fall_linearly_to_their_final_fractions():
    learner = _filled_learner("maddpg", noise_std=0.5, noise_final=0.2, lr_final=0.1, actor_lr=1e-3,
                              critic_lr=2e-3)
    assert learner.noise_std() == pytest.approx(0.5)
    learner.update_seeds(progress=0.5)
    assert learner.noise_std() == pytest.approx(0.5 * 0.6)
    assert learner.actor_opt.param_groups[0]["lr"] == pytest.approx(1e-3 * 0.55)
    assert learner.critic_opt.param_groups[0]["lr"] == pytest.approx(2e-3 * 0.55)
    learner.update_seeds(progress=1.5)  # past the end: held at the final values
    assert learner.noise_std() == pytest.approx(0.1)
    resumed = _filled_learner("maddpg", noise_std=0.5, noise_final=0.2, lr_final=0.1, actor_lr=1e-3, critic_lr=2e-3)
    resumed.load_state_dict(learner.state_dict())
    assert resumed.noise_std() == pytest.approx(0.1)
    assert resumed.actor_opt.param_groups[0]["lr"] == pytest.approx(1e-4)


@pytest.mark.parametrize("option", [{"target_noise": 0.2}, {"critic_loss": "huber"}])
def test_target_smoothing_and_huber_loss_change_the_update_and_stay_finite(option):
    plain, changed = _filled_learner("cmaddpg"), _filled_learner("cmaddpg", **option)
    batch = plain.buffer.sample(np.random.default_rng(3), 16)
    a, td_a = plain.update_on_batch(batch)
    b, td_b = changed.update_on_batch(batch)
    assert np.isfinite(td_b).all() and np.isfinite(b["critic_loss"])
    assert a["critic_loss"] != pytest.approx(b["critic_loss"])


def test_the_replay_stores_pose_planes_as_numbers_and_hands_them_back_as_planes():
    learner, frames = _pose_learner()
    buf = learner.buffer
    assert buf.obs.shape[1:] == (3, 4, 7, 7) and buf.pose.shape[1:] == (3, 4)
    np.testing.assert_array_equal(buf.obs[1], frames[0][:, :4])
    np.testing.assert_array_equal(buf.pose[1], frames[0][:, 4:, 0, 0])
    batch = buf.sample(np.random.default_rng(0), 16)
    assert batch.obs.shape == (3, 16, 3, *POSE_OBS)
    losses, td = learner.update_on_batch(batch)
    assert np.isfinite(td).all()


def _fill_both(pose_channels=4, prioritized=True, steps=40, n=3):
    """Two buffers fed the same frames: one storing whole observations, one the maps and
    the pose values apart, handing the planes back."""
    rng = np.random.default_rng(1)
    whole, apart = (ReplayBuffer(100, n, POSE_OBS, 1, STATE, groups=n, prioritized=prioritized,
                                 pose_channels=k) for k in (0, pose_channels))

    def frame():
        obs = rng.random((n, *POSE_OBS), dtype=np.float32)
        obs[:, 4:] = rng.random((n, 4, 1, 1), dtype=np.float32)  # constant planes
        return obs

    first, state = frame(), rng.random(STATE, dtype=np.float32)
    for buf in (whole, apart):
        buf.start_episode(first, state)
    for t in range(steps):
        args = (rng.uniform(-0.5, 0.5, (n, 1)), rng.normal(size=n), t % 15 == 14, frame(),
                rng.random(STATE, dtype=np.float32))
        for buf in (whole, apart):
            buf.add(*args)
        if t % 15 == 14:
            first, state = frame(), rng.random(STATE, dtype=np.float32)
            for buf in (whole, apart):
                buf.start_episode(first, state)
    return whole, apart


def _assert_equal_batches(a, b, seed=0):
    """Two buffers' minibatches from the same RNG, field by field; returns the second's."""
    x, y = a.sample(np.random.default_rng(seed), 16), b.sample(np.random.default_rng(seed), 16)
    for field in Batch._fields:
        u, v = getattr(x, field), getattr(y, field)
        assert (u is None) == (v is None), field
        if u is not None:
            np.testing.assert_array_equal(u, v, err_msg=field)
    return y


def _assert_same_batches(a, b, seed=0):
    y = _assert_equal_batches(a, b, seed)
    assert y.obs.shape == (3, 16, 3, *POSE_OBS)
    # the rebuilt planes keep the channels-last memory order the grouped convolutions read
    assert y.obs.transpose(0, 1, 4, 5, 2, 3).flags["C_CONTIGUOUS"]


@pytest.mark.parametrize("prioritized, k", [(False, 4), (True, 4), (True, 2)])
def test_pose_stored_apart_hands_out_the_same_minibatches_as_whole_observations(prioritized, k):
    whole, apart = _fill_both(pose_channels=k, prioritized=prioritized)  # k = 4: the 16-byte copy
    # per slot (capacity + 2) and AUV: k numbers instead of k planes of 7 x 7
    assert whole.nbytes() - apart.nbytes() == 102 * 3 * k * (49 - 1) * 4
    assert apart.nbytes() == replay_nbytes(100, 3, POSE_OBS, 1, STATE, 3, prioritized, pose_channels=k)
    _assert_same_batches(whole, apart)
    slots = np.array([0, 5, 17])
    np.testing.assert_array_equal(whole.frames(slots), apart.frames(slots))


def test_a_checkpoint_of_a_buffer_storing_the_pose_apart_loads_back_whole():
    whole, apart = _fill_both()
    again = ReplayBuffer(100, 3, POSE_OBS, 1, STATE, groups=3, prioritized=True, pose_channels=4)
    again.load_state_dict(apart.state_dict())
    _assert_same_batches(whole, again, seed=5)


def test_the_learner_stores_the_pose_apart_and_updates_as_on_whole_observations():
    learner, frames = _pose_learner()
    assert learner.buffer.pose is not None
    # the rebuilt frames are the observations that were stored (slot 0 holds the episode's first)
    np.testing.assert_array_equal(learner.buffer.frames(np.arange(1, 61)), np.stack(frames))
    twin = copy.deepcopy(learner)
    whole = ReplayBuffer(500, 3, POSE_OBS, 1, STATE, groups=3, prioritized=True)
    whole.load_state_dict({**learner.buffer.state_dict(),
                           "obs": learner.buffer.frames(np.arange(learner.buffer.filled))})
    whole.trees.nodes[:] = learner.buffer.trees.nodes
    a = learner.update_on_batch(learner.buffer.sample(np.random.default_rng(2), 16))
    b = twin.update_on_batch(whole.sample(np.random.default_rng(2), 16))
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[1], b[1])
    for p, q in zip(learner.critic.parameters(), twin.critic.parameters()):
        assert torch.equal(p, q)


@pytest.mark.parametrize("keys, width", [({}, 3 * 8 * 49), ({"critic_reads_obs": False}, 0)])
def test_what_the_cnn_critic_reads_beside_the_state(keys, width):
    learner, _ = _pose_learner(**keys)
    assert learner.critic_extra_width() == width
    batch = learner.buffer.sample(np.random.default_rng(0), 16)
    _, td = learner.update_on_batch(batch)  # the critic's input has that width
    assert np.isfinite(td).all()


def test_a_compiled_kernel_that_disagrees_with_eager_is_dropped_for_eager(monkeypatch):
    """Under ATEN_CPU_CAPABILITY=avx2 on an AVX-512 machine inductor's pooling kernels returned
    NaN; every new kernel is now checked once against eager and dropped if it differs."""
    from algorithms import layers

    def fn(x):
        return torch.relu(x)

    wrong = lambda f, **kw: (lambda x: torch.full_like(x, float("nan")))  # noqa: E731 - a miscompiled kernel
    monkeypatch.setattr(torch, "compile", wrong)
    guarded = layers._CompiledOnUse(fn)
    x = torch.randn(4, 3)
    with pytest.warns(RuntimeWarning, match="other numbers than eager"):
        out = guarded(x)
    assert torch.equal(out, torch.relu(x)) and guarded.failed
    assert torch.equal(guarded(x), torch.relu(x))  # eager from then on

    right = lambda f, **kw: f  # noqa: E731 - a kernel that agrees
    monkeypatch.setattr(torch, "compile", right)
    agreeing = layers._CompiledOnUse(fn)
    assert torch.equal(agreeing(x), torch.relu(x)) and not agreeing.failed and len(agreeing.checked) == 1


@pytest.mark.parametrize("prioritized, pose", [(True, 0), (False, 4), (True, 4)])
def test_the_replays_size_is_known_before_it_is_allocated(prioritized, pose):
    """The job-resource estimate (runner.resources) uses replay_nbytes; it must equal what a
    buffer of the same arguments allocates."""
    from algorithms.replay import replay_nbytes

    args = dict(capacity=1000, n_agents=3, obs_shape=(8, 7, 7), act_dim=1, state_shape=STATE, groups=3,
                prioritized=prioritized)
    buf = ReplayBuffer(**args, pose_channels=pose)
    assert replay_nbytes(**args, pose_channels=pose) == buf.nbytes()


# -- the state's position channel stored as bytes ---------------------------------------------

def _fill_state_both(prioritized=True, steps=40, n=3):
    """Two buffers fed the same frames, whose state's last channel holds only 0 and 1 (the
    env's true AUV positions): one storing it as float32, one as bytes."""
    rng = np.random.default_rng(2)
    floats, bytes_ = (ReplayBuffer(100, n, OBS, 1, STATE, groups=n, prioritized=prioritized,
                                   state_binary_channels=m) for m in (0, 1))

    def state():
        s = rng.random(STATE, dtype=np.float32)
        s[-1] = rng.random(STATE[1:]) < 0.1
        return s

    first = rng.random((n, *OBS), dtype=np.float32), state()
    for buf in (floats, bytes_):
        buf.start_episode(*first)
    for t in range(steps):
        args = (rng.uniform(-0.5, 0.5, (n, 1)), rng.normal(size=n), t % 15 == 14,
                rng.random((n, *OBS), dtype=np.float32), state())
        for buf in (floats, bytes_):
            buf.add(*args)
    return floats, bytes_


@pytest.mark.parametrize("prioritized", [False, True])
def test_state_positions_stored_as_bytes_hand_out_the_same_minibatches(prioritized):
    floats, bytes_ = _fill_state_both(prioritized=prioritized)
    # per slot (capacity + 2): one 10 x 10 channel in 1 byte a cell instead of 4
    assert floats.nbytes() - bytes_.nbytes() == 102 * 100 * 3
    assert bytes_.nbytes() == replay_nbytes(100, 3, OBS, 1, STATE, 3, prioritized, state_binary_channels=1)
    for seed in (0, 1):
        y = _assert_equal_batches(floats, bytes_, seed)
        assert y.state.dtype == np.float32 and y.state.shape == (3, 16, *STATE)
    slots = np.arange(floats.filled)
    np.testing.assert_array_equal(floats.states(slots), bytes_.states(slots))


def test_state_bytes_checkpoints_load_both_ways():
    floats, bytes_ = _fill_state_both()
    restored = ReplayBuffer(100, 3, OBS, 1, STATE, groups=3, prioritized=True, state_binary_channels=1)
    restored.load_state_dict(floats.state_dict())  # a checkpoint written before the split
    slots = np.arange(floats.filled)
    np.testing.assert_array_equal(restored.states(slots), floats.states(slots))
    back = ReplayBuffer(100, 3, OBS, 1, STATE, groups=3, prioritized=True)
    back.load_state_dict(bytes_.state_dict())  # the checkpoint keeps the whole float32 state
    np.testing.assert_array_equal(back.states(slots), floats.states(slots))


def test_state_bytes_refuse_a_channel_that_is_not_binary_and_a_state_that_is_not_an_image():
    buf = ReplayBuffer(10, 2, OBS, 1, STATE, groups=2, state_binary_channels=1)
    state = np.zeros(STATE, dtype=np.float32)
    state[-1, 0, 0] = 0.5
    with pytest.raises(ValueError, match="only 0 and 1"):
        buf.start_episode(np.zeros((2, *OBS), np.float32), state)
    with pytest.raises(ValueError, match="state_binary_channels"):
        ReplayBuffer(10, 2, OBS, 1, (12,), groups=2, state_binary_channels=1)


# -- the deployed policy as a moving average of the actor --------------------------------------

def test_policy_average_smooths_the_deployed_policy_and_leaves_learning_unchanged():
    plain, _ = _pose_learner(method="maddpg")
    averaged, _ = _pose_learner(method="maddpg", policy_average=0.1)
    start = {n: t.clone() for n, t in averaged.actor.state_dict().items()}
    expected = {n: t.clone() for n, t in start.items()}
    for _ in range(4):
        plain.update(0.5)
        averaged.update(0.5)
        for name, t in averaged.actor.state_dict().items():
            expected[name] = expected[name] + 0.1 * (t - expected[name])
    # learning is the same, bit for bit: the average is read by nothing that learns
    for a, b in zip(plain.actor.parameters(), averaged.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    for a, b in zip(plain.critic.parameters(), averaged.critic.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    # the deployed policy is the moving average, in the saved policy and in noise-free acting
    deployed = averaged.policy_state_dict()["actor"]
    for name, t in expected.items():
        torch.testing.assert_close(deployed[name], t)
    assert any(not torch.equal(deployed[n], averaged.actor.state_dict()[n]) for n in deployed)
    obs = np.random.default_rng(1).random((3, *POSE_OBS), dtype=np.float32)
    with torch.no_grad():
        own = averaged.policy_actor(torch.as_tensor(obs)[:, None])[:, 0].numpy()
    np.testing.assert_allclose(averaged.act(obs, explore=False), own, rtol=1e-6)
    # without it the actor is the policy
    assert plain.policy_actor is plain.actor


def test_policy_average_survives_a_checkpoint():
    learner, _ = _pose_learner(method="maddpg", policy_average=0.1)
    for _ in range(3):
        learner.update(0.5)
    twin, _ = _pose_learner(method="maddpg", policy_average=0.1)
    twin.load_state_dict(learner.state_dict())
    for a, b in zip(learner.policy_actor.parameters(), twin.policy_actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


# -- the CNN critic's first layer: no gradient for the observations it reads -----------------

def test_the_critic_update_skips_the_observations_gradient_bit_for_bit():
    """The custom backward of the critic's first layer (no gradient for the flattened
    observations beside the CNN features) gives the same parameter gradients, bit for bit,
    as autograd's backward of the same forward (taken by asking a gradient of the input)."""
    from algorithms.networks import BatchedCritic

    torch.manual_seed(0)
    g, b, n = 3, 16, 3
    critic = BatchedCritic(g, "cnn", n, OBS, STATE, 1, 32, extra=n * int(np.prod(OBS)))
    state = torch.rand(g, b, *STATE)
    actions, extra = torch.rand(g, b, n, 1), torch.rand(g, b, n * int(np.prod(OBS)))
    grads = []
    for needs_grad in (False, True):  # False: the update's path; True: plain autograd
        critic.zero_grad(set_to_none=True)
        q = critic(state, actions, extra.clone().requires_grad_(needs_grad))
        q.pow(2).mean().backward()
        grads.append([p.grad.clone() for p in critic.parameters()])
    for fast, plain in zip(*grads, strict=True):
        assert torch.equal(fast, plain)


# -- the update never waits for the device (the GPU path) ---------------------------------------

# What reads a tensor's values on the host, and so waits for a CUDA device to finish.
HOST_READS = ("cpu", "numpy", "item", "tolist", "__float__", "__int__", "__bool__")


def _count_host_reads(monkeypatch, learner) -> list[str]:
    """The host reads of tensors in an update, those of the replay's gather (host tensors,
    in host memory whatever the device) left out."""
    reads: list[str] = []
    gathering = [False]
    for name in HOST_READS:
        original = getattr(torch.Tensor, name)

        def counted(self, *args, _original=original, _name=name, **kwargs):
            if not gathering[0]:
                reads.append(_name)
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(torch.Tensor, name, counted)
    for buf in learner.buffers:
        def sample(*args, _sample=buf.sample, **kwargs):
            gathering[0] = True
            try:
                return _sample(*args, **kwargs)
            finally:
                gathering[0] = False

        monkeypatch.setattr(buf, "sample", sample)
    return reads


@pytest.mark.parametrize("method, expected", [("cmaddpg", []), ("maddpg", []),
                                              ("per_cmaddpg", ["cpu", "numpy"])])
def test_an_update_reads_nothing_back_but_prioritized_replays_td_errors(method, expected, monkeypatch):
    learner = _filled_learner(method, seed=[0, 1] if method == "cmaddpg" else 0)
    if learner.n_seeds > 1:  # every seed's replay
        for buf in learner.buffers[1:]:
            buf.load_state_dict(learner.buffer.state_dict())
    learner.update_seeds(0.5)  # compiled pooling, first allocations
    reads = _count_host_reads(monkeypatch, learner)
    stats = learner.update_seeds(0.5)
    assert reads == expected  # PER's priority trees live in host memory: one copy of the TD errors
    monkeypatch.undo()
    # the diagnostics are read when looked at, once for every seed
    assert set(stats[0]) == {"critic_loss", "actor_loss", "q_abs", "preact_abs", "saturation"}
    assert all(isinstance(v, float) and np.isfinite(v) for s in stats for v in s.values())
    assert dict(stats[-1]) == {k: stats[-1][k] for k in stats[-1]}
    with pytest.raises(KeyError):
        stats[0]["no such statistic"]
