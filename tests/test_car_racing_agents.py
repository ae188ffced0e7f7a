"""Tests of the CarRacing agents: DDPG (ddpg.py), the pixel DQN (pixel_dqn.py) and the genetic algorithm (genetic.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import rlcourse.envs  # noqa: F401  (registers rlcourse/CarRacingFast-v0)
from rlcourse.car_racing.ddpg import (
    ContinuousReplayBuffer,
    DDPGConfig,
    OrnsteinUhlenbeckNoise,
    actor_loss,
    critic_target,
    ddpg_update,
    make_agent,
    train_ddpg,
)
from rlcourse.car_racing.genetic import (
    GAConfig,
    evaluate_population,
    mutate,
    n_weights,
    next_generation,
    policy_actions,
    select_parents,
    train_genetic,
    uniform_crossover,
)
from rlcourse.car_racing.pixel_dqn import FrameReplay, PixelDQNConfig, PixelQNetwork, train_pixel_dqn, training_log
from rlcourse.car_racing.wrappers import pixel_env
from rlcourse.dqn.core import dqn_loss, polyak_update

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def t(*values) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.float32)


# --------------------------------------------------------------------------------------------
# DDPG
# --------------------------------------------------------------------------------------------
def test_critic_target_on_hand_computed_values():
    # μ'(s') = 2 s', Q'(s', a) = s' a: y = r + γ (1 − d) · 2 s'²
    y = critic_target(lambda s: 2 * s, lambda s, a: (s * a).sum(-1), t(1.0, 2.0), t([1.0], [3.0]), t(0.0, 1.0), 0.5)
    torch.testing.assert_close(y, t(2.0, 2.0))  # 1 + 0.5·2; 2 + 0 (terminal: no bootstrap; 2 + 9 if it did)


def test_critic_target_carries_no_gradient():
    target_actor = torch.nn.Linear(1, 1)
    y = critic_target(target_actor, lambda s, a: (s + a).sum(-1), t(0.0), t([1.0]), t(0.0), 1.0)
    assert not y.requires_grad  # a regression target: no gradient into μ' (or Q')


def test_actor_loss_on_hand_computed_values_and_gradient_direction():
    # μ(s) = s + 1, Q(s, a) = a² − s: Q(1, 2) = 3, Q(2, 3) = 7, loss = −5 (a sign error gives +5)
    loss = actor_loss(lambda s: s + 1, lambda s, a: (a**2 - s).sum(-1), t([1.0], [2.0]))
    torch.testing.assert_close(loss, torch.tensor(-5.0))
    # descent on the loss moves μ uphill on Q: here Q(s, a) = −(a − 3)², so μ's bias must move towards 3
    actor = torch.nn.Linear(1, 1)
    with torch.no_grad():
        actor.weight.zero_()
        actor.bias.zero_()
    actor_loss(actor, lambda s, a: -((a - 3) ** 2).sum(-1), t([1.0])).backward()
    assert actor.bias.grad.item() < 0  # −∂Q/∂b = 2 (b − 3) = −6


def test_soft_update_moves_the_target_by_tau():
    target, online = torch.nn.Linear(2, 1), torch.nn.Linear(2, 1)
    with torch.no_grad():
        for p in target.parameters():
            p.fill_(1.0)
        for p in online.parameters():
            p.fill_(3.0)
    polyak_update(target, online, 0.25)
    for p in target.parameters():
        torch.testing.assert_close(p, torch.full_like(p, 1.5))  # (1 − τ) 1 + τ 3; the thesis' reading gives 2.5


def test_ornstein_uhlenbeck_noise_follows_its_recursion_and_resets():
    noise = OrnsteinUhlenbeckNoise(np.array([0.2, 0.4]), 0.15, np.random.default_rng(3))
    eps = np.random.default_rng(3).standard_normal((3, 2))
    x = np.zeros(2)
    for e in eps:
        x = x - 0.15 * x + np.array([0.2, 0.4]) * e
        np.testing.assert_allclose(noise(), x)
    noise.reset()
    np.testing.assert_array_equal(noise.state, 0.0)


def test_continuous_replay_holds_action_vectors():
    buffer = ContinuousReplayBuffer(4, 3, 2, seed=0)
    for i in range(6):
        buffer.push(np.full(3, i), np.array([i + 0.25, -i]), float(i), np.full(3, i + 1), False)
    assert len(buffer) == 4
    batch = buffer.sample(16)
    np.testing.assert_array_equal(batch["action"][:, 0], batch["reward"] + 0.25)  # the vector, not an index
    np.testing.assert_array_equal(batch["action"][:, 1], -batch["reward"])
    assert batch["action"].dtype == np.float32


def _ddpg_batch(rng: np.random.Generator, n: int = 32) -> dict[str, torch.Tensor]:
    arrays = {
        "obs": rng.normal(size=(n, 3)),
        "action": rng.uniform(-2, 2, (n, 1)),
        "reward": rng.normal(size=n),
        "next_obs": rng.normal(size=(n, 3)),
        "terminated": (rng.random(n) < 0.2).astype(float),
    }
    return {k: torch.as_tensor(v, dtype=torch.float32) for k, v in arrays.items()}


def test_ddpg_update_steps_both_networks_and_soft_updates_both_targets():
    agent = make_agent(3, np.array([-2.0]), np.array([2.0]), DDPGConfig(), seed=0)
    before = {
        name: [p.detach().clone() for p in getattr(agent, name).parameters()]
        for name in ("actor", "critic", "target_actor", "target_critic")
    }
    ddpg_update(agent, _ddpg_batch(np.random.default_rng(0)), gamma=0.9, tau=0.1)
    for net in ("actor", "critic"):
        new = list(getattr(agent, net).parameters())
        assert all(not torch.equal(a, b) for a, b in zip(before[net], new)), f"{net} did not step"
        for old_t, t_new, p in zip(before[f"target_{net}"], getattr(agent, f"target_{net}").parameters(), new):
            torch.testing.assert_close(t_new, 0.9 * old_t + 0.1 * p)


def test_ddpg_update_fits_the_critic_to_its_target():
    agent = make_agent(3, np.array([-2.0]), np.array([2.0]), DDPGConfig(critic_lr=1e-2), seed=1)
    batch = _ddpg_batch(np.random.default_rng(1))
    losses = [ddpg_update(agent, batch, gamma=0.0, tau=0.0)[0] for _ in range(100)]  # γ = 0: y = r, fixed
    assert losses[-1] < 0.2 * losses[0]


TINY_DDPG = DDPGConfig(total_steps=300, learning_starts=100, eval_every=300, eval_episodes=2, batch_size=32)


def test_train_ddpg_is_reproducible_from_its_seed():
    a, b, c = (train_ddpg(TINY_DDPG, seed, progress=False) for seed in (0, 0, 1))
    np.testing.assert_array_equal(a.eval_returns, b.eval_returns)
    np.testing.assert_array_equal(a.episode_returns, b.episode_returns)
    for p, q in zip(a.agent.actor.parameters(), b.agent.actor.parameters()):
        assert torch.equal(p, q)
    assert not np.array_equal(a.episode_returns, c.episode_returns)
    assert len(a.episode_returns) == 1 and a.eval_steps.tolist() == [300]  # Pendulum's episodes are 200 steps


# --------------------------------------------------------------------------------------------
# Pixel DQN
# --------------------------------------------------------------------------------------------
def car_racing_pixels(max_episode_steps: int = 100) -> gym.Env:
    """The report's pixel pipeline with 100-frame episodes (25 agent steps), for short runs."""
    return pixel_env(max_episode_steps)


@pytest.mark.parametrize("convs", ["two", "three"])
def test_pixel_q_network_output_shape(convs):
    net = PixelQNetwork(5, (4, 84, 84), convs)
    obs = torch.randint(0, 256, (3, 4, 84, 84), dtype=torch.uint8)
    assert net(obs).shape == (3, 5)


def test_dropout_drops_units_in_training_only():
    torch.manual_seed(0)
    net = PixelQNetwork(5, (4, 84, 84), "two", dropout=0.5)
    plain = PixelQNetwork(5, (4, 84, 84), "two", dropout=0.0)
    plain.load_state_dict(net.state_dict())
    obs = torch.randint(0, 256, (8, 4, 84, 84), dtype=torch.uint8)
    net.eval()
    torch.testing.assert_close(net(obs), plain(obs))  # eval: no unit dropped, no rescaling
    net.train()
    assert not torch.allclose(net(obs), net(obs))  # a new mask per call
    units = net.features[:5](obs.float() / 255)  # conv, relu, conv, relu, dropout
    kept = net.features[:4](obs.float() / 255)
    alive = kept > 0
    dropped = (units[alive] == 0).float().mean().item()
    assert 0.45 < dropped < 0.55
    torch.testing.assert_close(units[alive & (units > 0)], 2 * kept[alive & (units > 0)])  # inverted dropout 1/(1−p)


def _stacks(frames: np.ndarray, k: int) -> list[np.ndarray]:
    """FrameStackObservation's stacks over a frame sequence, padded with the first frame."""
    padded = np.concatenate([np.repeat(frames[:1], k - 1, axis=0), frames])
    return [padded[i : i + k] for i in range(len(frames))]


def test_frame_replay_gives_back_the_stacks_it_was_given():
    rng = np.random.default_rng(0)
    buffer, pushed = FrameReplay(capacity=40, frame_shape=(2, 3), stack=4, seed=1), []
    for length in (7, 12, 5, 9, 11):  # episodes; capacity < all frames: the oldest are overwritten
        stacks = _stacks(rng.integers(0, 256, (length + 1, 2, 3), dtype=np.uint8), 4)
        for i in range(length):
            transition = (stacks[i], int(rng.integers(5)), float(rng.normal()), stacks[i + 1], i == length - 1)
            buffer.push(*transition)
            pushed.append(transition)
    assert len(buffer) <= 40 - 4
    batch = buffer.sample(200)
    held = pushed[-len(buffer) :]
    for j in range(200):
        match = [p for p in held if np.float32(p[2]) == batch["reward"][j]]
        assert len(match) == 1
        obs, action, _, next_obs, terminated = match[0]
        np.testing.assert_array_equal(batch["obs"][j], obs)
        np.testing.assert_array_equal(batch["next_obs"][j], next_obs)
        assert batch["action"][j] == action and batch["terminated"][j] == terminated
    assert len({float(r) for r in batch["reward"]}) > len(held) // 2  # the sample spreads over what is held


def test_frame_replay_refuses_observations_that_are_not_frame_stacks():
    buffer = FrameReplay(10, (2, 2), 2, seed=0)
    obs = np.zeros((2, 2, 2), np.uint8)
    with pytest.raises(ValueError, match="shifted by one frame"):
        buffer.push(obs, 0, 0.0, np.ones((2, 2, 2), np.uint8), False)


def test_a_network_step_on_real_frames_lowers_the_loss_on_its_batch():
    env, rng = car_racing_pixels(), np.random.default_rng(0)
    buffer = FrameReplay(500, (84, 84), 4, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(64):
        action = int(rng.integers(5))
        next_obs, reward, terminated, truncated, _ = env.step(action)
        buffer.push(obs, action, float(reward), next_obs, terminated)
        obs = next_obs
    env.close()
    torch.manual_seed(0)
    q_net, target_net = PixelQNetwork(5, convs="two"), PixelQNetwork(5, convs="two")
    target_net.load_state_dict(q_net.state_dict())
    batch = {k: torch.from_numpy(v) for k, v in buffer.sample(32).items()}
    assert batch["obs"].dtype == torch.uint8
    optimizer = torch.optim.Adam(q_net.parameters(), lr=1e-3)
    before = dqn_loss(q_net, target_net, batch, 0.99, double=True, huber=True)
    optimizer.zero_grad()
    before.backward()
    optimizer.step()
    assert dqn_loss(q_net, target_net, batch, 0.99, double=True, huber=True) < before


SMOKE = PixelDQNConfig(
    total_steps=200,
    convs="two",
    dropout=0.3,
    learning_starts=50,
    eps_duration=150,
    buffer_capacity=300,
    double=True,
    log_every=50,
)


def test_pixel_dqn_smoke_loop_on_car_racing():
    result = train_pixel_dqn(SMOKE, 0, car_racing_pixels, progress=False)
    assert result.steps == 200
    assert len(result.episode_returns) >= 7 and np.isfinite(result.episode_returns).all()  # 25-step episodes
    # the first update is at step 52 (learning_starts 50, every 4 steps): the first average is logged at 100
    assert result.loss_steps.tolist() == [100, 150, 200] and np.isfinite(result.losses).all()
    record = training_log(result, "train_pixel_dqn(SMOKE, 0, car_racing_pixels)", "CarRacingFast-v0", frame_skip=4)
    assert "800 env frames" in record and "| 180–200 |" in record


def test_pixel_dqn_resumed_run_equals_the_run_never_stopped(tmp_path):
    config = SMOKE.with_(total_steps=150, tau=1.0, target_update_every=40, double=False)
    whole = train_pixel_dqn(config, 3, car_racing_pixels, progress=False)
    again = train_pixel_dqn(config, 3, car_racing_pixels, progress=False)
    path = tmp_path / "run.pt"
    first = train_pixel_dqn(
        config, 3, car_racing_pixels, checkpoint=path, checkpoint_every=50, pause_at=60, progress=False
    )
    assert first.steps < config.total_steps
    resumed = train_pixel_dqn(
        config, 3, car_racing_pixels, checkpoint=path, checkpoint_every=50, resume=True, progress=False
    )
    other_seed = train_pixel_dqn(config, 4, car_racing_pixels, progress=False)
    for run in (again, resumed):
        assert run.steps == whole.steps
        np.testing.assert_array_equal(run.episode_returns, whole.episode_returns)
        np.testing.assert_array_equal(run.losses, whole.losses)
        for p, q in zip(run.q_net.state_dict().values(), whole.q_net.state_dict().values()):
            assert torch.equal(p, q)
    assert not np.array_equal(other_seed.episode_returns, whole.episode_returns)
    with pytest.raises(ValueError, match="another run"):
        train_pixel_dqn(config.with_(lr=1e-3), 3, car_racing_pixels, checkpoint=path, resume=True, progress=False)


# --------------------------------------------------------------------------------------------
# Genetic algorithm
# --------------------------------------------------------------------------------------------
def test_select_parents_takes_the_fittest_first():
    np.testing.assert_array_equal(select_parents(np.array([3.0, 9.0, 1.0, 9.0, 5.0]), 3), [1, 3, 4])  # tie: index


def test_next_generation_keeps_the_elites_and_breeds_only_from_the_parents():
    # individual i has weights 10 i + k at position k: every child weight tells which individual it came from
    population = 10.0 * np.arange(12)[:, None] + np.arange(6)
    fitness = np.array([5, 1, 7, 3, 9, 0, 2, 8, 4, 6, 1, 2], dtype=float)  # the best four: 4, 7, 2, 9
    config = GAConfig(n_elite=2, n_parents=4, mutation_rate=0.0, crossover_rate=1.0)
    new = next_generation(population, fitness, config, np.random.default_rng(0))
    assert new.shape == population.shape
    np.testing.assert_array_equal(new[:2], population[[4, 7]])  # elitism: the best two, unchanged, best first
    origin = (new[2:] - np.arange(6)) / 10
    assert set(np.unique(origin)) <= {4, 7, 2, 9}
    assert len(np.unique(origin)) == 4 and any(len(set(row)) > 1 for row in origin)  # crossover mixes parents


def test_uniform_crossover_and_mutation_rates():
    rng = np.random.default_rng(0)
    a, b = np.zeros(10_000), np.ones(10_000)
    np.testing.assert_array_equal(uniform_crossover(a, b, 1.0, rng), a)
    assert abs(uniform_crossover(a, b, 0.8, rng).mean() - 0.2) < 0.02  # 80 % from the first parent
    np.testing.assert_array_equal(mutate(a, 0.0, 1.0, rng), a)
    mutated = mutate(a, 0.4, 0.5, rng)
    assert abs((mutated != 0).mean() - 0.4) < 0.02 and abs(mutated[mutated != 0].std() - 0.5) < 0.03


def test_policy_actions_on_hand_computed_weights():
    # obs_dim 2, hidden 1, 2 actions: h = tanh(s_0 − s_1), logits (h, −h)
    theta = np.array([[1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 0.0]] * 2)
    assert n_weights(2, 1, 2) == theta.shape[1]
    np.testing.assert_array_equal(policy_actions(theta, np.array([[2.0, 1.0], [1.0, 2.0]]), 1, 2), [0, 1])


def test_fitness_compares_individuals_on_the_same_episodes():
    same = np.repeat(np.random.default_rng(0).normal(size=(1, n_weights(4, 8, 2))), 3, axis=0)
    fitness = evaluate_population(same, GAConfig(episodes=2), seed=5)
    assert fitness[0] == fitness[1] == fitness[2]


def test_train_genetic_is_reproducible_and_solves_cartpole():
    quick = GAConfig(generations=3)
    a, b, c = (train_genetic(quick, seed, progress=False) for seed in (0, 0, 1))
    np.testing.assert_array_equal(a.best_fitness, b.best_fitness)
    np.testing.assert_array_equal(a.best_theta, b.best_theta)
    assert not np.array_equal(a.best_theta, c.best_theta)
    solved = train_genetic(GAConfig(generations=12), 3, progress=False)  # first scores 500 in its 11th generation
    assert solved.best_fitness.max() == 500.0


def test_a_training_stage_resumes_its_checkpoint_and_ships_the_agent_and_its_log(tmp_path, monkeypatch):
    from rlcourse.car_racing import train

    monkeypatch.setattr(train, "DATA", tmp_path / "data")
    monkeypatch.setattr(train, "CHECKPOINTS", tmp_path / "checkpoints")
    config = train.SHIPPED.with_(total_steps=80, learning_starts=20, buffer_capacity=300, eps_duration=80)
    first = train.train_stage(3, 40, config, progress=False)  # stops at the end of the run (no episode ends before)
    assert first.steps == 80 and train.weights_path(3).is_file()
    log = (tmp_path / "data" / "training_seed3.md").read_text()
    assert "rlcourse train car-racing --seed 3 --steps 40" in log and "| agent steps | 80 (320 env frames" in log
    net = train.load_agent(3)
    assert not net.training and net(torch.zeros((1, 4, 84, 84), dtype=torch.uint8)).shape == (1, 5)
    with pytest.raises(FileNotFoundError, match="rlcourse train car-racing --seed 4"):
        train.load_agent(4)


def test_a_greedy_episode_is_reproducible_and_written_as_a_gif(tmp_path):
    from PIL import Image

    from rlcourse.car_racing.evaluate import episode, write_gif

    torch.manual_seed(0)
    net = PixelQNetwork(5, (4, 84, 84), "two", dropout=0.5)
    frames: list = []
    total = episode(net, 2, frames)
    assert len(frames) == 250 and frames[0].shape == (96, 96, 3)  # 1000 frames at frame skip 4
    assert write_gif(net, 2, tmp_path / "e.gif", scale=2) == total  # greedy and eval mode: the same episode
    gif = Image.open(tmp_path / "e.gif")
    assert 1 < gif.n_frames <= 250 and gif.size == (192, 192)  # PIL merges repeated frames into one


def test_play_car_racing_refuses_what_it_cannot_write(tmp_path):
    from conftest import rlcourse_cli

    out = rlcourse_cli("play", "car-racing", "--out", str(tmp_path / "episode.mp4"))
    assert out.returncode == 2 and "--out must end in .gif" in out.stderr
    out = rlcourse_cli("play", "car-racing", "--out", str(tmp_path / "missing" / "e.gif"))
    assert out.returncode == 2 and "does not exist" in out.stderr


def test_the_shipped_agent_figures_say_what_was_evaluated(tmp_path, monkeypatch):
    from dataclasses import asdict

    from rlcourse.car_racing import train
    from rlcourse.car_racing.bench import shipped_agent_figures

    monkeypatch.setattr(train, "DATA", tmp_path)
    (missing,) = shipped_agent_figures(range(1))
    assert "not trained yet" in missing.name and np.isnan(missing.value)
    net = PixelQNetwork(5, (4, 84, 84), train.SHIPPED.convs, train.SHIPPED.dropout)
    torch.save({"config": asdict(train.SHIPPED), "seed": 0, "steps": 1234, "q_net": net.state_dict()},
               train.weights_path(0))  # fmt: skip
    mean, std, solved = shipped_agent_figures(range(1))
    assert "after 1,234 agent steps, greedy on 1 fixed tracks" in mean.name and mean.goal == ">= 900"
    assert std.value == 0.0 and solved.value in (0.0, 1.0) and mean.ok == (mean.value >= 900)
