"""rlcourse.car_racing: the fast CarRacing env against gymnasium's, its wrappers, action table and features."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pygame
import pytest
from gymnasium.envs.box2d.car_racing import CarRacing
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import FrameStackObservation
from pygame import gfxdraw

import rlcourse  # noqa: F401  (registers the envs)
from rlcourse.car_racing import features, raster, render, wrappers
from rlcourse.car_racing.env import CarRacingFast

# Pixel agreement with gymnasium's state_pixels, measured on this action sequence (seed 3, 120 steps, supersample 4):
# 96.8 % of the values equal, 99.7 % within 8 levels. The rest lie on edges: a sample stands for ~1/16 of the ~87
# source pixels smoothscale averages, and gymnasium adds an anti-aliased outline (gfxdraw.aapolygon) to road and grass.
EXACT_FRACTION, CLOSE_LEVELS, CLOSE_FRACTION, MAX_LEVELS = 0.95, 8, 0.99, 64


def _actions(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(-1, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 0.2, n)].astype(np.float32)


def _frames(env, actions, seed: int) -> np.ndarray:
    frames = [env.reset(seed=seed)[0]]
    frames += [env.step(a)[0] for a in actions]
    return np.stack(frames)


@pytest.fixture(scope="module")
def frame_pair():
    actions = _actions(120)
    return _frames(CarRacing(), actions, 3), _frames(CarRacingFast(), actions, 3)


def test_check_env_both_action_variants():
    check_env(CarRacingFast())
    check_env(CarRacingFast(continuous=False))
    env = gym.make("rlcourse/CarRacingFast-v0", continuous=False)
    assert env.action_space == gym.spaces.Discrete(5) and env.observation_space.shape == (96, 96, 3)


def test_same_seed_same_frames():
    actions = _actions(30, seed=1)
    a, b = _frames(CarRacingFast(), actions, 7), _frames(CarRacingFast(), actions, 7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[-1], _frames(CarRacingFast(), actions, 8)[-1])


def test_frames_close_to_gymnasium(frame_pair):
    ref, ours = frame_pair
    diff = np.abs(ref.astype(int) - ours.astype(int))
    assert (diff == 0).mean() >= EXACT_FRACTION
    assert (diff <= CLOSE_LEVELS).mean() >= CLOSE_FRACTION
    assert diff.max() <= MAX_LEVELS
    # away from edges the frames are equal: the indicator bar's black and the road's inner pixels
    assert np.array_equal(ref[:, 94:, 60:], ours[:, 94:, 60:])


@pytest.mark.parametrize("rule", [raster.GFX, raster.DRAW])
def test_fill_rules_equal_pygame(rule):
    """Every pixel pygame fills, the raster fills, on random polygons of 4-8 vertices (DRAW: on the surface)."""
    rng = np.random.default_rng(rule)
    size = 40
    for _ in range(100):
        n = int(rng.integers(4, 9))
        low = -5 if rule == raster.GFX else 0
        points = rng.uniform(low, size + 5 if rule == raster.GFX else size - 1, (n, 2))
        surface = pygame.Surface((size, size))
        if rule == raster.GFX:
            gfxdraw.filled_polygon(surface, [tuple(p) for p in points], (255, 255, 255))
        else:
            pygame.draw.polygon(surface, (255, 255, 255), [tuple(p) for p in points])
        expected = pygame.surfarray.array3d(surface)[:, :, 0].T > 0
        canvas = np.zeros((size, size), np.uint16)
        xs, ys = np.zeros((1, 8), np.int64), np.zeros((1, 8), np.int64)
        xs[0, :n], ys[0, :n] = np.trunc(points).T.astype(np.int64)
        raster.fill_polygons(
            canvas,
            xs,
            ys,
            np.array([n]),
            np.array([rule]),
            np.array([True]),
            np.arange(size),
            np.arange(size),
            np.arange(size + 1),
        )
        assert np.array_equal(canvas > 0, expected)


def test_smoothscale_levels_match_pygame():
    lut = render.smoothscale_levels()
    surface = pygame.Surface((1000, 800))
    for value in (102, 204, 230, 255):
        surface.fill((value, value, value))
        small = pygame.surfarray.array3d(pygame.transform.smoothscale(surface, (96, 96)))
        assert np.all(small == lut[value])


def test_bad_actions_say_what_to_do():
    env = CarRacingFast()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\).*got shape \(2,\)"):
        env.step(np.zeros(2))
    table = wrappers.DiscreteActions(CarRacingFast())
    table.reset(seed=0)
    with pytest.raises(ValueError, match=r"integer index in 0\.\.4 .*got 7"):
        table.step(7)
    with pytest.raises(ValueError, match="got 1.5"):
        table.step(1.5)


def test_action_table_b2():
    assert wrappers.FIVE_ACTIONS.tolist() == [[-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.800000011920929], [0, 0, 0]]
    assert np.array_equal(wrappers.FOUR_ACTIONS, wrappers.FIVE_ACTIONS[:4])
    env = wrappers.DiscreteActions(CarRacingFast(), wrappers.FOUR_ACTIONS)
    assert env.action_space == gym.spaces.Discrete(4)
    assert env.action(np.int64(2)).tolist() == [0, 1, 0]


def test_grayscale_and_crop_shapes_and_values():
    env = wrappers.Crop(wrappers.Grayscale(CarRacingFast()))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (84, 84) == env.observation_space.shape and obs.dtype == np.uint8
    assert wrappers.grayscale(np.array([[102, 230, 102]], np.uint8)).tolist() == [177]  # 0.299·102+0.587·230+0.114·102
    rgb = CarRacingFast().reset(seed=0)[0]
    assert np.array_equal(obs, wrappers.grayscale(rgb)[:84, 6:90])
    with pytest.raises(ValueError, match="do not fit"):
        wrappers.Crop(CarRacingFast(), top=20)


def test_frame_stack_of_preprocessed_frames():
    env = FrameStackObservation(wrappers.Crop(wrappers.Grayscale(CarRacingFast())), 4)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 84, 84) and np.array_equal(obs[0], obs[3])  # padded with the reset frame
    obs = env.step(np.array([0, 1, 0]))[0]
    assert obs.shape == (4, 84, 84)


def test_frame_skip_sums_rewards_and_renders_last_frame():
    skipped, plain = wrappers.FrameSkip(CarRacingFast(), 4), CarRacingFast()
    skipped.reset(seed=2)
    plain.reset(seed=2)
    action = np.array([0.0, 0.5, 0.0])
    obs, reward, *_ = skipped.step(action)
    rewards = [plain.step(action) for _ in range(4)]
    assert reward == pytest.approx(sum(r[1] for r in rewards))
    assert np.array_equal(obs, rewards[-1][0])
    assert plain.render_observation and skipped.unwrapped.render_observation


def test_frame_skip_stops_at_termination():
    env = wrappers.FrameSkip(gym.make("rlcourse/CarRacingFast-v0", max_episode_steps=6), 4)
    env.reset(seed=0)
    assert not env.step(np.zeros(3))[3]
    obs, reward, terminated, truncated, _ = env.step(np.zeros(3))  # steps 5, 6, then the time limit
    assert truncated and reward == pytest.approx(-0.2)
    ref = CarRacingFast()
    ref.reset(seed=0)
    assert np.array_equal(obs, [ref.step(np.zeros(3)) for _ in range(6)][-1][0])


def test_canny_edges_on_a_step():
    gray = np.full((12, 12), 102, np.uint8)
    gray[:, 6:] = 255  # a vertical step of 153 levels
    edges = wrappers.canny_edges(gray)
    assert edges.dtype == np.uint8 and set(np.unique(edges)) <= {0, 1}
    assert edges[:, 5:7].any(axis=1).all() and edges[:, :4].sum() == 0 and edges[:, 8:].sum() == 0
    assert wrappers.canny_edges(np.full((12, 12), 102, np.uint8)).sum() == 0
    env = wrappers.EdgeCompression(CarRacingFast())
    obs, _ = env.reset(seed=0)
    assert obs.shape == (96, 96) and obs.dtype == np.uint8


def test_grass_penalty_on_a_drawn_frame():
    env = wrappers.GrassPenalty(CarRacingFast())
    frame = np.zeros((96, 96, 3), np.uint8)
    frame[...] = (102, 102, 102)
    assert not env.on_grass(frame)
    frame[66:79, 43:54] = (102, 230, 102)  # the whole 13 × 11 box green: 143 > 44
    assert env.on_grass(frame)
    plain = CarRacingFast()
    env.reset(seed=0)
    plain.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(3))
    assert info["on_grass"] and reward == pytest.approx(plain.step(np.zeros(3))[1] - 1)  # zoomed out: grass seen
    for _ in range(50):
        _, reward, *_, info = env.step(np.zeros(3))
        plain_reward = plain.step(np.zeros(3))[1]
    assert not info["on_grass"] and reward == pytest.approx(plain_reward)  # at rest on the road


def test_features_on_a_known_state():
    env = CarRacingFast()
    env.reset(seed=0)
    car, track = env.car, env.track
    f = features.car_features(env)
    assert f.shape == (len(features.FEATURE_NAMES),) and f.dtype == np.float32
    assert np.allclose(f[[0, 1, 2, 3, 4, 6]], 0, atol=1e-3)  # at rest at the start: no speed, no spin
    assert abs(f[5]) < 0.1  # the steering joint settles within 0.01 rad
    assert abs(f[7]) < 1e-3 and abs(f[8]) < 0.01  # on the centre line, along the track (one step on)
    half_width = features.cr.TRACK_WIDTH
    beta = track[0][1]
    car.hull.position = (track[0][2] + 0.5 * half_width * np.cos(beta), track[0][3] + 0.5 * half_width * np.sin(beta))
    car.hull.angle = beta + 0.3
    car.hull.linearVelocity = (3.0, 4.0)
    f = features.car_features(env)
    assert f[0] == pytest.approx(0.1)  # 0.02·|v| = 0.02·5
    assert f[7] == pytest.approx(0.5, abs=1e-4) and f[8] == pytest.approx(0.3, abs=1e-5)
    expected_turn = np.unwrap([track[i][1] for i in range(11)])[10] - beta
    assert f[10] == pytest.approx(expected_turn, abs=1e-5)
    wrapped = features.CarFeatures(CarRacingFast())
    assert wrapped.reset(seed=0)[0].shape == wrapped.observation_space.shape


def test_200_step_smoke_loop():
    env = FrameStackObservation(
        wrappers.Crop(
            wrappers.Grayscale(wrappers.FrameSkip(wrappers.DiscreteActions(gym.make("rlcourse/CarRacingFast-v0")), 2))
        ),
        4,
    )
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(5)
    for _ in range(200):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(5)))
        assert obs.shape == (4, 84, 84) and np.isfinite(reward)
        if terminated or truncated:
            obs, _ = env.reset()
