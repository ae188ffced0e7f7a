"""Handcrafted state features of CarRacing, read from the car and the track instead of the pixels.

The continuous-actions thesis (after Luc Prieur) crops the indicator bar: true speed, the four ABS sensors (wheel
angular speeds), steering wheel position and gyroscope. :func:`indicator_features` reads those seven values from
the physics state, in the bar's own units (the bar heights/lengths gymnasium draws: 0.02·|v|, 0.01·ω_wheel,
−10·steering joint angle, −0.8·ω_hull). The thesis also feeds "the car and the field immediately in front of it" as
pixels; :func:`track_features` gives that information from the track's centre line instead: lateral offset and
heading error relative to the nearest centre-line point, and the track's turn over the next few tiles (these are
ours, not the thesis').
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.box2d import car_racing as cr

LOOKAHEAD = (5, 10, 20)  # tiles ahead for the curvature features
FEATURE_NAMES = (
    "speed",
    "abs_0",
    "abs_1",
    "abs_2",
    "abs_3",
    "steering",
    "gyroscope",
    "offset",
    "heading_error",
    *(f"turn_{n}" for n in LOOKAHEAD),
    "on_road",
)


def indicator_features(car) -> np.ndarray:
    """The seven indicator-bar values (speed, 4 × ABS, steering, gyroscope) as gymnasium draws them."""
    speed = math.hypot(*car.hull.linearVelocity)
    wheels = [0.01 * w.omega for w in car.wheels]
    return np.array([0.02 * speed, *wheels, -10.0 * car.wheels[0].joint.angle, -0.8 * car.hull.angularVelocity])


def _wrap(angle):
    """Angle → (−π, π]."""
    return np.pi - (np.pi - angle) % (2 * np.pi)


def track_features(car, track) -> np.ndarray:
    """Position of the car relative to the centre line of ``track`` (gymnasium's list of (α, β, x, y)).

    Point i of the centre line runs in direction (−sin β_i, cos β_i); (cos β_i, sin β_i) points to its right.
    offset = (p − c_i)·(cos β_i, sin β_i) / half-width (> 0: right of centre, ±1: road edge);
    heading error = wrap(θ_car − β_i) (the car's nose is body +y, so θ = β drives along the track);
    turn_n = β_{i+n} − β_i unwrapped (> 0: the track turns left); on_road = the car touches a tile.
    """
    points = np.asarray(track)
    beta, centre = points[:, 1], points[:, 2:4]
    p = np.asarray(car.hull.position)
    i = int(np.argmin(((centre - p) ** 2).sum(axis=1)))
    right = np.array([math.cos(beta[i]), math.sin(beta[i])])
    offset = float((p - centre[i]) @ right) / cr.TRACK_WIDTH
    heading = _wrap(car.hull.angle - beta[i])
    unwrapped = np.unwrap(beta[np.arange(i, i + max(LOOKAHEAD) + 1) % len(beta)])
    turns = [unwrapped[n] - unwrapped[0] for n in LOOKAHEAD]
    on_road = float(any(len(w.tiles) > 0 for w in car.wheels))
    return np.array([offset, heading, *turns, on_road])


def car_features(env: gym.Env) -> np.ndarray:
    """All features of the env's current state: indicators then track (``FEATURE_NAMES``), float32."""
    base = env.unwrapped
    return np.concatenate([indicator_features(base.car), track_features(base.car, base.track)]).astype(np.float32)


class CarFeatures(gym.ObservationWrapper):
    """Observation → the 13 handcrafted features of :func:`car_features` (the frame is dropped)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(FEATURE_NAMES),), np.float32)

    def observation(self, observation):
        return car_features(self.env)
