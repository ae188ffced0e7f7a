"""Tests of rlcourse.dqn: the ex4 reference pieces, the loop, evaluation, the toy and the plots."""

from __future__ import annotations

import importlib
from types import SimpleNamespace

import gymnasium as gym
import matplotlib
import numpy as np
import pytest
import torch

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from rlcourse.dqn import (  # noqa: E402
    DQNConfig,
    QNetwork,
    ReplayBuffer,
    batch_to_torch,
    check,
    double_dqn_targets,
    dqn_loss,
    dqn_targets,
    evaluate_greedy,
    hard_update,
    linear_epsilon,
    make_networks,
    polyak_update,
    torch_q_values,
    train_dqn,
)
from rlcourse.dqn.plots import plot_overestimation_toy, plot_q_estimates, plot_return_curves  # noqa: E402
from rlcourse.dqn.toy import expected_overestimation, overestimation_toy  # noqa: E402
from rlcourse.grading import wire  # noqa: E402
from rlcourse.grading.checks import CheckFailed  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")


# Wrong pieces of ex4 that these tests show are caught (the graded catalogue is autograder/ex4/mistakes/).
class BufferStopsWhenFull(ReplayBuffer):
    """Wrong: once full it drops new transitions instead of overwriting the oldest."""

    def push(self, obs, action, reward, next_obs, terminated) -> None:
        if self.size < self.capacity:
            super().push(obs, action, reward, next_obs, terminated)


def loss_full_gradient(q_net, target_net, batch, gamma):
    """Wrong: bootstraps from the online net WITH gradient (residual / full gradient)."""
    b = batch_to_torch(batch)
    q_taken = q_net(b["obs"]).gather(1, b["action"][:, None]).squeeze(1)
    y = b["reward"] + gamma * (1 - b["terminated"]) * q_net(b["next_obs"]).amax(dim=1)
    return 0.5 * torch.nn.functional.mse_loss(q_taken, y)


def epsilon_never_reaching_end(step, start, end, duration):
    """Wrong: ε = start + (end − start)·t/(t + duration) only approaches ``end``."""
    return float(start + (end - start) * step / (step + duration))


def epsilon_stuck_at_start(step, start, end, duration):
    """Wrong: ε never leaves ``start``: a random policy acts."""
    return float(start)


def _push_numbered(buffer, n, start=0):
    for i in range(start, start + n):
        buffer.push(np.full(2, i), i % 2, float(i), np.full(2, i + 0.5), i % 3 == 0)


# ----------------------------------------------------------------------------- replay buffer
def test_buffer_stores_and_counts():
    buf = ReplayBuffer(capacity=5, obs_dim=2, seed=0)
    assert len(buf) == 0
    _push_numbered(buf, 3)
    assert len(buf) == 3
    batch = buf.sample(200)
    assert set(batch) == {"obs", "action", "reward", "next_obs", "terminated"}
    assert batch["obs"].shape == (200, 2) and batch["reward"].shape == (200,)
    assert set(batch["reward"]) <= {0.0, 1.0, 2.0}
    # each sampled row is one consistent transition
    np.testing.assert_array_equal(batch["obs"][:, 0], batch["reward"])
    np.testing.assert_array_equal(batch["next_obs"][:, 0], batch["reward"] + 0.5)
    np.testing.assert_array_equal(batch["action"], batch["reward"].astype(int) % 2)
    np.testing.assert_array_equal(batch["terminated"], (batch["reward"].astype(int) % 3 == 0))


def test_buffer_overwrites_oldest_when_full():
    buf = ReplayBuffer(capacity=3, obs_dim=2, seed=0)
    _push_numbered(buf, 5)  # transitions 0..4; 0 and 1 are overwritten
    assert len(buf) == 3
    assert set(buf.sample(500)["reward"]) == {2.0, 3.0, 4.0}


def test_buffer_sampling_is_seeded_and_uniform():
    a, b = ReplayBuffer(100, 2, seed=7), ReplayBuffer(100, 2, seed=7)
    _push_numbered(a, 10)
    _push_numbered(b, 10)
    np.testing.assert_array_equal(a.sample(32)["reward"], b.sample(32)["reward"])
    counts = np.bincount(a.sample(20_000)["reward"].astype(int), minlength=10)
    # uniform over the 10 stored transitions: chi-square with 9 dof, 0.999 quantile ≈ 27.9
    chi2 = ((counts - 2000.0) ** 2 / 2000.0).sum()
    assert chi2 < 27.9


def test_buffer_that_stops_when_full_is_detectably_wrong():
    buf = BufferStopsWhenFull(3, 2, seed=0)
    _push_numbered(buf, 5)
    assert set(buf.sample(500)["reward"]) == {0.0, 1.0, 2.0}


# ----------------------------------------------------------------------------- targets
REWARDS = np.array([1.0, 1.0, 0.5])
NEXT_Q_TARGET = np.array([[2.0, 3.0], [4.0, 1.0], [10.0, -1.0]])
NEXT_Q_ONLINE = np.array([[5.0, 0.0], [0.0, 5.0], [1.0, 2.0]])
TERMINATED = np.array([0.0, 0.0, 1.0])


def test_dqn_targets_by_hand():
    y = dqn_targets(REWARDS, NEXT_Q_TARGET, TERMINATED, 0.9)
    np.testing.assert_allclose(y, [1 + 0.9 * 3, 1 + 0.9 * 4, 0.5])
    y_t = dqn_targets(torch.tensor(REWARDS), torch.tensor(NEXT_Q_TARGET), torch.tensor(TERMINATED), 0.9)
    np.testing.assert_allclose(y_t.numpy(), y)


def test_double_dqn_targets_select_online_evaluate_target():
    y = double_dqn_targets(REWARDS, NEXT_Q_ONLINE, NEXT_Q_TARGET, TERMINATED, 0.9)
    # online picks a'=0, a'=1, (terminal): target values 2 and 1
    np.testing.assert_allclose(y, [1 + 0.9 * 2, 1 + 0.9 * 1, 0.5])
    y_t = double_dqn_targets(*(torch.tensor(x) for x in (REWARDS, NEXT_Q_ONLINE, NEXT_Q_TARGET, TERMINATED)), 0.9)
    np.testing.assert_allclose(y_t.numpy(), y)
    # double targets never exceed the plain max targets
    assert np.all(y <= dqn_targets(REWARDS, NEXT_Q_TARGET, TERMINATED, 0.9))


# ----------------------------------------------------------------------------- loss
def _small_batch():
    rng = np.random.default_rng(0)
    return {
        "obs": rng.normal(size=(8, 4)).astype(np.float32),
        "action": np.zeros(8, dtype=np.int64),  # only action 0 is ever taken
        "reward": np.ones(8, dtype=np.float32),
        "next_obs": rng.normal(size=(8, 4)).astype(np.float32),
        "terminated": (np.arange(8) % 4 == 0).astype(np.float32),
    }


@pytest.mark.parametrize("huber", [True, False])
def test_dqn_loss_value_and_semi_gradient(huber):
    q_net, _ = make_networks(4, 2, DQNConfig(), seed=1)
    target_net, _ = make_networks(4, 2, DQNConfig(), seed=2)
    target_net.requires_grad_(True)  # the loss itself must stop the gradient
    batch = _small_batch()
    loss = dqn_loss(q_net, target_net, batch_to_torch(batch), 0.99, huber=huber)
    assert loss.ndim == 0
    with torch.no_grad():
        q = q_net(torch.tensor(batch["obs"]))[:, 0]
        y = torch.tensor(
            dqn_targets(batch["reward"], target_net(torch.tensor(batch["next_obs"])).numpy(), batch["terminated"], 0.99)
        )
        delta = q - y
        expected = (
            torch.where(delta.abs() < 1, 0.5 * delta**2, delta.abs() - 0.5).mean() if huber else 0.5 * (delta**2).mean()
        )
    assert loss.item() == pytest.approx(expected.item(), rel=1e-5)
    loss.backward()
    assert all(p.grad is None for p in target_net.parameters())
    out_bias = q_net.net[-1].bias.grad
    assert out_bias[0] != 0 and out_bias[1] == 0  # gradient only through Q(s, a_taken)


def test_dqn_loss_accepts_numpy_batch_and_double():
    q_net, target_net = make_networks(4, 2, DQNConfig(), seed=0)
    batch = _small_batch()
    a = dqn_loss(q_net, target_net, batch, 0.9)
    b = dqn_loss(q_net, target_net, batch_to_torch(batch), 0.9)
    assert a.item() == pytest.approx(b.item())
    # with identical networks double and plain DQN targets coincide
    c = dqn_loss(q_net, target_net, batch, 0.9, double=True)
    assert c.item() == pytest.approx(a.item())


def test_full_gradient_mistake_changes_the_gradient():
    q_net, target_net = make_networks(4, 2, DQNConfig(), seed=0)
    batch = _small_batch()
    loss_full_gradient(q_net, q_net, batch, 0.9).backward()
    g_full = q_net.net[0].weight.grad.clone()
    q_net.zero_grad()
    dqn_loss(q_net, q_net, batch, 0.9).backward()
    # the residual gradient adds −γ ∇Q(s', a*) to the semi-gradient
    assert not torch.allclose(g_full, q_net.net[0].weight.grad)


# ----------------------------------------------------------------------------- epsilon
def test_linear_epsilon():
    assert linear_epsilon(0, 1.0, 0.05, 100) == pytest.approx(1.0)
    assert linear_epsilon(50, 1.0, 0.05, 100) == pytest.approx(0.525)
    assert linear_epsilon(100, 1.0, 0.05, 100) == pytest.approx(0.05)
    assert linear_epsilon(10_000, 1.0, 0.05, 100) == pytest.approx(0.05)
    assert epsilon_never_reaching_end(10_000, 1.0, 0.05, 100) > 0.05


# ----------------------------------------------------------------------------- networks
def test_target_updates():
    q_net, target_net = make_networks(4, 2, DQNConfig(), seed=0)
    other, _ = make_networks(4, 2, DQNConfig(), seed=1)
    w_t, w_o = target_net.net[0].weight.clone(), other.net[0].weight.clone()
    polyak_update(target_net, other, 0.25)
    torch.testing.assert_close(target_net.net[0].weight, 0.75 * w_t + 0.25 * w_o)
    hard_update(target_net, other)
    torch.testing.assert_close(target_net.net[0].weight, w_o)


def test_networks_are_seeded_without_touching_global_rng():
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a, _ = make_networks(4, 2, DQNConfig(), seed=5)
    after = torch.rand(1)
    b, _ = make_networks(4, 2, DQNConfig(), seed=5)
    assert before == after
    torch.testing.assert_close(a.net[0].weight, b.net[0].weight)


def test_numpy_policy_follows_optimizer_updates():
    q_net = QNetwork(4, 2, (16, 16))
    q_values = q_net.numpy_policy()
    opt = torch.optim.Adam(q_net.parameters(), lr=0.1, fused=True)
    x = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    for _ in range(3):
        loss = q_net(torch.tensor(x)).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        np.testing.assert_allclose(q_values(x), torch_q_values(q_net)(x), rtol=1e-5, atol=1e-6)


# ----------------------------------------------------------------------------- evaluation
def _pd_controller(obs: np.ndarray) -> np.ndarray:
    """Q-values of a simple controller: push right when θ + 0.5 θ' > 0 (a known balancer)."""
    s = obs[..., 2] + 0.5 * obs[..., 3]
    return np.stack([-s, s], axis=-1)


def test_vectorised_evaluation_matches_gymnasium_cartpole():
    returns = evaluate_greedy(_pd_controller, "CartPole-v1", n_episodes=6, seed=3)
    # replay the same 6 initial states one by one in gymnasium's own CartPole-v1
    vec = gym.make_vec("CartPole-v1", num_envs=6, vectorization_mode="vector_entry_point")
    vec.reset(seed=3)
    starts = vec.unwrapped.state.T.copy()
    for start, expected in zip(starts, returns):
        env = gym.make("CartPole-v1")
        env.reset(seed=0)
        env.unwrapped.state = start.copy()
        obs, total, done = start.astype(np.float32), 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(int(np.argmax(_pd_controller(obs))))
            total += r
            done = term or trunc
        assert total == expected
    assert returns.max() <= 500


def test_evaluation_of_constant_policy():
    # always pushing left: the pole falls after 8-10 steps from any start state
    returns = evaluate_greedy(lambda o: np.tile([1.0, 0.0], (len(o), 1)), n_episodes=50, seed=0)
    assert 8 <= returns.min() and returns.max() <= 11


# ----------------------------------------------------------------------------- training loop
SHORT = DQNConfig(
    total_steps=3_000,
    hidden=(16, 16),
    learning_starts=500,
    train_every=4,
    gradient_steps=1,
    target_update_every=200,
    eps_duration=2_000,
    n_fixed_states=50,
    log_every=500,
)


def test_training_is_reproducible():
    a = train_dqn(SHORT, seed=3, eval_every=1_500, eval_episodes=5, progress=False)
    b = train_dqn(SHORT, seed=3, eval_every=1_500, eval_episodes=5, progress=False)
    c = train_dqn(SHORT, seed=4, eval_every=1_500, eval_episodes=5, progress=False)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    np.testing.assert_array_equal(a.losses, b.losses)
    np.testing.assert_array_equal(a.mean_max_q, b.mean_max_q)
    assert not np.array_equal(a.episode_returns, c.episode_returns)
    assert a.episode_returns.sum() + 0 <= 3_000
    assert len(a.mean_max_q) == 6 and len(a.eval_returns) == 2


class RecordingBuffer(ReplayBuffer):
    def push(self, obs, action, reward, next_obs, terminated):
        self.__dict__.setdefault("log", []).append(bool(terminated))
        super().push(obs, action, reward, next_obs, terminated)


@pytest.mark.parametrize("bootstraps", [True, False])
def test_truncation_bootstraps_termination_does_not(bootstraps):
    # 5-step time limit: the pole cannot fall that fast, so every episode ends by truncation
    cfg = SHORT.with_(
        total_steps=50, learning_starts=10_000, max_episode_steps=5, truncation_bootstraps=bootstraps, log_every=50
    )
    buffers = []

    def make_buffer(capacity, obs_dim, seed):
        buffers.append(RecordingBuffer(capacity, obs_dim, seed))
        return buffers[-1]

    result = train_dqn(cfg, seed=0, buffer_cls=make_buffer, eval_every=10_000, eval_episodes=2, progress=False)
    assert np.all(result.episode_returns == 5)
    stored = np.array(buffers[0].log)
    expected = np.zeros(50, bool) if bootstraps else (np.arange(1, 51) % 5 == 0)
    np.testing.assert_array_equal(stored, expected)


def test_termination_is_stored_as_terminal():
    cfg = SHORT.with_(total_steps=200, learning_starts=10_000, log_every=100)
    buffers = []

    def make_buffer(capacity, obs_dim, seed):
        buffers.append(RecordingBuffer(capacity, obs_dim, seed))
        return buffers[-1]

    result = train_dqn(cfg, seed=0, buffer_cls=make_buffer, eval_every=10_000, eval_episodes=2, progress=False)
    assert sum(buffers[0].log) == len(result.episode_returns)  # random play: every end is a fall


def test_short_training_learns():
    # 8 000 steps of the shipped configuration: the greedy policy is far above random (≈ 22)
    cfg = DQNConfig(total_steps=8_000, n_fixed_states=100)
    result = train_dqn(cfg, seed=0, eval_every=4_000, eval_episodes=20, progress=False)
    assert result.eval_returns[-1] > 100
    assert result.mean_max_q[-1] > result.mean_max_q[0] + 5  # values grow from ≈ 0 at init


# ----------------------------------------------------------------------------- toy and plots
def test_overestimation_toy_matches_analytic():
    toy = overestimation_toy((2, 4, 16), epsilon=0.5, gamma=0.9, n_samples=40_000, seed=0)
    np.testing.assert_allclose(toy["analytic"], 0.9 * 0.5 * np.array([1 / 3, 3 / 5, 15 / 17]))
    assert np.all(np.abs(toy["single"] - toy["analytic"]) < 4 * toy["se_single"])
    assert np.all(np.abs(toy["double"]) < 4 * toy["se_double"])
    assert expected_overestimation(1, 1.0) == 0.0


def test_plots_return_figures():
    res = [
        train_dqn(
            SHORT.with_(total_steps=1_000, learning_starts=200), seed=s, eval_every=500, eval_episodes=3, progress=False
        )
        for s in (0, 1)
    ]
    for fig in (
        plot_return_curves({"DQN": res}),
        plot_return_curves({"DQN": res}, which="train"),
        plot_q_estimates({"DQN": res, "double": res}, reference=100.0, symlog=True),
        plot_overestimation_toy(overestimation_toy(n_samples=1_000)),
    ):
        assert isinstance(fig, Figure) and fig.axes


# ----------------------------------------------------------------------------- ex4 q6: the pieces over the wire
class InProcessStudent:
    """A stand-in for the checker's handle on a student process (``student.run``, ``student.NAME``,
    ``student.instance``): the given pieces run here, and every value goes through the wire format both ways."""

    def __init__(self, **pieces):
        self.pieces = {"ReplayBuffer": ReplayBuffer, "dqn_loss": dqn_loss, "linear_epsilon": linear_epsilon, **pieces}
        self.objects = []

    def _resolve(self, ref):
        return self.objects[ref["__object__"]] if "__object__" in ref else self.pieces[ref["__student__"]]

    def _call(self, fn, args, kwargs=None):
        args, kwargs = (wire.from_plain(wire.to_plain(x), self._resolve) for x in (list(args), kwargs or {}))
        return wire.from_plain(wire.to_plain(fn(*args, **kwargs)))

    def run(self, target, *args, **kwargs):
        module, name = target.split(":")
        return self._call(getattr(importlib.import_module(module), name), args, kwargs)

    def instance(self, name, *args):
        self.objects.append(self.pieces[name](*args))
        obj = self.objects[-1]
        return SimpleNamespace(
            ref={"__object__": len(self.objects) - 1},
            push=lambda *a: self._call(obj.push, a),
            sample=lambda *a: self._call(obj.sample, a),
        )

    def __getattr__(self, name):
        return lambda *args: self._call(self.pieces[name], args)


def test_student_pieces_over_the_wire_train_exactly_like_the_reference():
    # the loop keeps the networks and the optimiser; the gradient comes from the student's loss in a copy of
    # them (the probe), applied through applied_gradient: the run is the reference run, bit for bit
    cfg = SHORT.with_(total_steps=1_200, learning_starts=400, train_every=32, gradient_steps=8, log_every=400)
    here = check.learning_check(seeds=[3], config=cfg, eval_every=600, eval_episodes=5)
    wired = check.learning_check(
        **check.student_pieces(InProcessStudent(), cfg), seeds=[3], config=cfg, eval_every=600, eval_episodes=5
    )
    assert here["per_seed"][0]["eval_returns"] == wired["per_seed"][0]["eval_returns"]


def test_applied_gradient_has_the_given_value_and_gradient():
    w = [torch.zeros(2, 3, requires_grad=True), torch.ones(3, requires_grad=True)]
    g = [np.arange(6.0).reshape(2, 3), np.array([1.0, -1.0, 0.5])]
    loss = check.applied_gradient(w, g, 7.5)
    loss.backward()
    assert loss.item() == 7.5
    for p, expected in zip(w, g):
        np.testing.assert_array_equal(p.grad.numpy(), expected)


@pytest.mark.parametrize(
    "pieces, message",
    [
        (dict(linear_epsilon=epsilon_stuck_at_start), "epsilon at step 1 "),
        (dict(linear_epsilon=lambda *args: 0.0), "epsilon at step 0 "),
        (dict(ReplayBuffer=lambda *args: SimpleNamespace(push=lambda *a: None, sample=lambda n: n)), "sample returned"),
        (dict(ReplayBuffer=BufferStopsWhenFull, dqn_loss=lambda q, t, b, g: q(b["obs"])), "scalar loss"),
    ],
)
def test_wrong_pieces_stop_the_loop_with_a_message(pieces, message):
    cfg = SHORT.with_(total_steps=600, learning_starts=300, log_every=300)
    with pytest.raises((CheckFailed, TypeError), match=message):
        check.learning_check(
            **check.student_pieces(InProcessStudent(**pieces), cfg),
            seeds=[0],
            config=cfg,
            eval_every=600,
            eval_episodes=2,
        )
