"""ex7: the library pieces it adds (preprocess, elites, train_ddpg's update hook), its probes, and the q6 learning
check's wiring: the student's pieces over the wire give the reference's run, and what the loop cannot use fails."""

from __future__ import annotations

import importlib
from dataclasses import replace

import numpy as np
import pytest
import torch
from conftest import public_checks

from rlcourse.car_racing.ddpg import (
    DDPGConfig,
    actor_loss,
    critic_target,
    ddpg_update_with,
    make_agent,
    network_weights,
    train_ddpg,
)
from rlcourse.car_racing.genetic import GAConfig, elites, next_generation, select_parents
from rlcourse.car_racing.wrappers import Crop, Grayscale, preprocess
from rlcourse.dqn.core import polyak_update
from rlcourse.grading import probes, wire
from rlcourse.grading.checks import CheckFailed

pytestmark = pytest.mark.usefixtures("one_torch_thread")
SPEC = {"obs_dim": 3, "low": [-2.0], "high": [2.0]}


@pytest.fixture(scope="module")
def public():
    return public_checks("ex7")


def test_preprocess_is_the_pixel_pipelines_grayscale_and_crop():
    frame = np.random.default_rng(0).integers(0, 256, size=(96, 96, 3), dtype=np.uint8)
    got = preprocess(frame)
    assert got.shape == (84, 84) and got.dtype == np.uint8
    crop = Crop.__new__(Crop)
    crop.rows, crop.cols = slice(0, 84), slice(6, 90)  # Crop's defaults, without an env
    np.testing.assert_array_equal(got, crop.observation(Grayscale.observation(None, frame)))


def test_elites_are_the_first_rows_of_the_next_generation():
    rng = np.random.default_rng(1)
    population, fitness = rng.normal(size=(12, 6)), np.round(rng.normal(size=12))
    config = GAConfig(n_elite=3, n_parents=4)
    children = next_generation(population, fitness, config, np.random.default_rng(2))
    got = elites(population, fitness, 3)
    np.testing.assert_array_equal(children[:3], got)
    np.testing.assert_array_equal(got, population[select_parents(fitness, 3)])
    got[0] += 1.0
    assert not np.shares_memory(got, population)


def _agent(seed=0, hidden=(8, 8)):
    return make_agent(3, np.array([-2.0]), np.array([2.0]), DDPGConfig(hidden=hidden), seed)


def _batch(seed=0, n=16):
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.normal(size=(n, 3)).astype(np.float32),
        "action": rng.uniform(-2, 2, size=(n, 1)).astype(np.float32),
        "reward": rng.normal(size=n).astype(np.float32),
        "next_obs": rng.normal(size=(n, 3)).astype(np.float32),
        "terminated": (np.arange(n) % 5 == 0).astype(np.float32),
    }


def test_the_pieces_step_soft_updates_the_targets_then_gives_y_and_the_policy_gradient():
    agent = _agent()
    with torch.no_grad():  # online networks away from their targets, so that the soft update shows
        for p in [*agent.actor.parameters(), *agent.critic.parameters()]:
            p.add_(0.5)
    weights = {n: network_weights(getattr(agent, n)) for n in ("actor", "critic", "target_actor", "target_critic")}
    batch = _batch()
    got = probes.ddpg_pieces_step(critic_target, actor_loss, polyak_update, weights, batch, 0.9, 0.1, SPEC)

    polyak_update(agent.target_actor, agent.actor, 0.1)
    polyak_update(agent.target_critic, agent.critic, 0.1)
    for name in ("target_actor", "target_critic"):
        for g, w in zip(got[name], network_weights(getattr(agent, name)), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-6, atol=1e-7)
    t = {k: torch.as_tensor(v) for k, v in batch.items()}
    y = critic_target(agent.target_actor, agent.target_critic, t["reward"], t["next_obs"], t["terminated"], 0.9)
    np.testing.assert_allclose(got["y"], y.numpy(), rtol=1e-6, atol=1e-6)
    loss = actor_loss(agent.actor, agent.critic, t["obs"])
    loss.backward()
    assert got["actor_value"] == pytest.approx(float(loss.detach()), rel=1e-6)
    for g, p in zip(got["actor_grads"], agent.actor.parameters(), strict=True):
        np.testing.assert_allclose(g, p.grad.numpy(), rtol=1e-5, atol=1e-7)


def test_update_with_steps_both_networks_from_the_pieces():
    agent = _agent(1)
    before = {n: network_weights(getattr(agent, n)) for n in ("actor", "critic")}
    calls = []

    def step(weights, batch, gamma, tau):
        calls.append((gamma, tau, sorted(batch)))
        return probes.ddpg_pieces_step(critic_target, actor_loss, polyak_update, weights, batch, gamma, tau, SPEC)

    batch = {k: torch.as_tensor(v) for k, v in _batch(1).items()}
    q_loss, mu_loss = ddpg_update_with(step)(agent, batch, 0.98, 0.005)
    assert calls == [(0.98, 0.005, ["action", "next_obs", "obs", "reward", "terminated"])]
    assert np.isfinite(q_loss) and np.isfinite(mu_loss)
    for name in ("actor", "critic"):
        moved = [not np.array_equal(a, b) for a, b in zip(before[name], network_weights(getattr(agent, name)))]
        assert all(moved), name


TINY = DDPGConfig(total_steps=300, hidden=(8, 8), batch_size=16, learning_starts=100, eval_every=100, eval_episodes=2)


def test_train_ddpg_default_update_is_unchanged_and_stops_when_solved():
    a = train_ddpg(TINY, 3, progress=False)
    b = train_ddpg(TINY, 3, progress=False, update=None, solved_threshold=None)
    np.testing.assert_array_equal(a.eval_returns, b.eval_returns)
    stopped = train_ddpg(TINY, 3, progress=False, solved_threshold=-1e9)  # the first evaluation "solves"
    assert stopped.eval_steps.tolist() == [100]


class InProcessStudent:
    """The checker's handle on a student process, in this one: ``student.run`` with the pieces given (the
    library's by default), every value through the wire format both ways."""

    def __init__(self, **pieces):
        self.pieces = {"critic_target": critic_target, "actor_loss": actor_loss, "soft_update": polyak_update, **pieces}

    def run(self, target, *args, **kwargs):
        module, name = target.split(":")
        fn = getattr(importlib.import_module(module), name)
        args, kwargs = (
            wire.from_plain(wire.to_plain(x), lambda ref: self.pieces[ref["__student__"]]) for x in (list(args), kwargs)
        )
        return wire.from_plain(wire.to_plain(fn(*args, **kwargs)))


def test_the_wired_pieces_give_the_reference_run_bit_for_bit(public):
    config = replace(public.LEARNING_CONFIG, total_steps=1_300, eval_every=650)
    here = public.learning_run(public.reference_step, 0, config)
    wired = public.learning_run(public.wire_step(InProcessStudent()), 0, config)
    assert here == wired and len(here["returns"]) == 2


def test_the_wire_step_refuses_what_the_loop_cannot_use(public):
    def scalar_target(ta, tc, r, s, d, g):
        return critic_target(ta, tc, r, s, d, g).mean()

    agent = _agent(2, hidden=(32, 32))
    weights = {n: network_weights(getattr(agent, n)) for n in ("actor", "critic", "target_actor", "target_critic")}
    step = public.wire_step(InProcessStudent(critic_target=scalar_target))
    with pytest.raises(CheckFailed, match=r"critic_target returned \(\) for a minibatch of 16"):
        step(weights, _batch(2), 0.98, 0.005)


def test_the_learning_config_is_the_one_the_notebook_and_its_calibration_describe(public):
    cfg = public.LEARNING_CONFIG
    assert (cfg.hidden, cfg.batch_size, cfg.eval_every, cfg.eval_episodes) == ((32, 32), 64, 500, 5)
    assert cfg.total_steps == 7_000 and public.SOLVED_RETURN == -200.0 and public.LEARNING_SEEDS == (0, 1, 2)


def test_every_update_is_verified_so_pieces_right_only_on_the_pre_checks_fail_in_the_loop(public):
    def steering_loss(actor, critic, obs):  # right on the pre-checks' 8-8 networks, something else on the loop's
        loss = actor_loss(actor, critic, obs)
        return loss if actor.body.net[0].out_features == 8 else 2.0 * loss

    student = InProcessStudent(actor_loss=steering_loss)
    public.pieces_ready(student, "before training")  # passes: the steering is not visible there
    agent = _agent(3, hidden=(32, 32))
    weights = {n: network_weights(getattr(agent, n)) for n in ("actor", "critic", "target_actor", "target_critic")}
    with pytest.raises(CheckFailed, match="update 1, the gradient of actor_loss"):
        public.wire_step(student)(weights, _batch(3), 0.98, 0.005)
