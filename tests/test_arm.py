"""The 2-joint arm of the visuomotor thesis: environment, renderer, fitted dynamics, LQR, feature points, GPS."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.arm import model
from rlcourse.arm.render import BACKGROUND, LINK_COLOUR, TARGET_COLOUR, render_arm, world_to_pixel


# -- environment ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("observation", ["state", "image"])
def test_env_passes_gymnasium_checker(observation):
    env = gym.make("rlcourse/Arm2-v0", observation=observation, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unbounded joint angles and a torque (not [-1, 1]) action space, on purpose
        check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.render().shape == (64, 64, 3)


def _episode(seed: int) -> tuple[np.ndarray, float]:
    env = gym.make("rlcourse/Arm2-v0")
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    total, steps, truncated = 0.0, 0, False
    while not truncated:
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-40, 40, 2))
        total, steps = total + reward, steps + 1
    assert steps == model.HORIZON and not terminated
    return obs, total


def test_env_is_deterministic_for_a_seed():
    first, again, other = _episode(1), _episode(1), _episode(2)
    np.testing.assert_array_equal(first[0], again[0])
    assert first[1] == again[1]
    assert not np.allclose(first[0], other[0])


def test_reset_takes_the_thesis_conditions():
    env = gym.make("rlcourse/Arm2-v0")
    obs, info = env.reset(options={"split": "test", "condition": 3})
    np.testing.assert_allclose(obs[:2], np.pi * np.array([-0.4, 0.0]), atol=1e-6)
    np.testing.assert_allclose(obs[6:], model.BASE + [10, -5])
    assert len(model.conditions("train")) == 6 and len(model.conditions("test")) == 4
    with pytest.raises(ValueError, match="condition of split 'train' is 0..5"):
        env.reset(options={"condition": 6})
    with pytest.raises(ValueError, match="both 'angles'"):
        env.reset(options={"angles": (0.0, 0.0)})
    with pytest.raises(ValueError, match="observation is one of"):
        gym.make("rlcourse/Arm2-v0", observation="pixels")


def test_simulator_conserves_energy_without_torque():
    # a free arm (no gravity, no friction) keeps its kinetic energy; a wrong joint anchor or torque sign breaks it
    sim = model.ArmSimulator(np.concatenate([[-1.0, 0.7, 0.8, -1.1], model.end_effector([-1.0, 0.7])]))

    def energy(x):
        elbow, tip = model.joint_positions(x[:2])
        w1, w2 = x[2], x[2] + x[3]
        d1, d2 = (elbow - model.BASE) / model.LINK_LENGTH, (tip - elbow) / model.LINK_LENGTH
        perp = lambda v: np.array([-v[1], v[0]])
        v_centre2 = w1 * model.LINK_LENGTH * perp(d1) + w2 * model.LINK_LENGTH / 2 * perp(d2)
        i_centre = model.LINK_MASS * (model.LINK_LENGTH**2 + model.LINK_WIDTH**2) / 12
        i_base = i_centre + model.LINK_MASS * (model.LINK_LENGTH / 2) ** 2
        return 0.5 * i_base * w1**2 + 0.5 * i_centre * w2**2 + 0.5 * model.LINK_MASS * v_centre2 @ v_centre2

    x = sim.state()
    e0 = energy(x)
    for _ in range(40):
        x = sim.step([0.0, 0.0])
    assert energy(x) == pytest.approx(e0, rel=1e-2)
    np.testing.assert_allclose(x[4:6], model.end_effector(x[:2]))


def test_torque_on_the_elbow_turns_the_links_apart():
    sim = model.ArmSimulator(model.initial_state([0.0, 0.0]))
    x = sim.step([0.0, 20.0])
    assert x[3] > 0 > x[2]  # τ2 > 0 opens the elbow anticlockwise and turns link 1 back (reaction)


# -- renderer ---------------------------------------------------------------------------------------------------
def test_renderer_draws_the_links_where_they_are():
    # a1 = −π/2: link 1 points right from the base (0, 15) to (10, 15); a2 = π/2: link 2 points up to (10, 25)
    target = (-10.0, 5.0)
    image = render_arm([-np.pi / 2, np.pi / 2], target)
    for point in [(5.0, 15.0), (8.0, 15.0), (10.0, 20.0), (10.0, 24.0)]:
        assert tuple(image[world_to_pixel(point)]) == LINK_COLOUR, point
    for point in [(5.0, 20.0), (-5.0, 15.0), (15.0, 15.0), (10.0, 30.0)]:
        assert tuple(image[world_to_pixel(point)]) == BACKGROUND, point
    assert tuple(image[world_to_pixel(target)]) == TARGET_COLOUR
    # the links hide the target they cover
    covered = render_arm([-np.pi / 2, np.pi / 2], (10.0, 20.0))
    assert tuple(covered[world_to_pixel((10.0, 20.0))]) == LINK_COLOUR
    with pytest.raises(ValueError, match="two joint angles"):
        render_arm([0.0], target)
