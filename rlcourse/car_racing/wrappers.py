"""Preprocessing wrappers for CarRacing: grayscale, crop, frame skip, the DQN report's Ch. 7 edge compression and
grass detection, and its Table B.2 action sets on the continuous env. Frame stacking is gymnasium's own
``gymnasium.wrappers.FrameStackObservation`` (it pads with the reset frame).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

GRAY_WEIGHTS = np.array([0.299, 0.587, 0.114])  # report Eq. 7.1 (BT.601; gymnasium's GrayscaleObservation uses BT.709)
GAUSS_3X3 = np.array([[0.0751, 0.1238, 0.0751], [0.1238, 0.2042, 0.1238], [0.0751, 0.1238, 0.0751]])
SOBEL_X = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]], dtype=float)  # report Eq. 7.9
# Table B.2, (steer, gas, brake)
FOUR_ACTIONS = np.array([[-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.8]], dtype=np.float32)
FIVE_ACTIONS = np.array([[-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.8], [0, 0, 0]], dtype=np.float32)
ACTION_NAMES = ("left", "right", "gas", "brake", "no-op")


def grayscale(frame: np.ndarray) -> np.ndarray:
    """Gray = 0.299 R + 0.587 G + 0.114 B (Eq. 7.1), rounded to uint8; frame (..., 3) → (...)."""
    return np.rint(frame @ GRAY_WEIGHTS).astype(np.uint8)


def preprocess(frame: np.ndarray, top: int = 0, left: int = 6, height: int = 84, width: int = 84) -> np.ndarray:
    """A CarRacing frame as the agents see it: grayscale (Eq. 7.1, rounded to uint8), then the 84 × 84 crop of
    :class:`Crop` (rows 0–83 above the indicator bar, columns 6–89); (96, 96, 3) uint8 → (84, 84) uint8, the
    frame :func:`pixel_env` stacks."""
    return grayscale(frame)[top : top + height, left : left + width]


class Grayscale(gym.ObservationWrapper):
    """RGB (H, W, 3) uint8 → gray (H, W) uint8 by Eq. 7.1."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        h, w, _ = env.observation_space.shape
        self.observation_space = spaces.Box(0, 255, (h, w), np.uint8)

    def observation(self, observation):
        return grayscale(observation)


class Crop(gym.ObservationWrapper):
    """Keep rows [top, top + height) and columns [left, left + width) of an image observation.

    The default is the continuous-actions thesis' 84 × 84: the 84 rows above the indicator bar, columns 6–89.
    """

    def __init__(self, env: gym.Env, top: int = 0, left: int = 6, height: int = 84, width: int = 84):
        super().__init__(env)
        shape = env.observation_space.shape
        if top < 0 or left < 0 or top + height > shape[0] or left + width > shape[1]:
            raise ValueError(
                f"crop rows {top}..{top + height - 1}, columns {left}..{left + width - 1} do not fit "
                f"an observation of shape {shape}"
            )
        self.rows, self.cols = slice(top, top + height), slice(left, left + width)
        self.observation_space = spaces.Box(0, 255, (height, width, *shape[2:]), env.observation_space.dtype)

    def observation(self, observation):
        return observation[self.rows, self.cols]


class FrameSkip(gym.Wrapper):
    """Repeat an action ``skip`` times: reward = Σ of the rewards, stopping at the first termination or truncation.

    Only the last frame is drawn when the env supports it (``render_observation``, CarRacingFast); the inner frames
    are never seen by the agent. gymnasium's CarRacing draws every frame regardless.
    """

    def __init__(self, env: gym.Env, skip: int = 4):
        super().__init__(env)
        if skip < 1:
            raise ValueError(f"skip is the number of env steps per action, >= 1; got {skip}")
        self.skip = skip
        self._deferrable = env.has_wrapper_attr("render_observation")

    def _set_rendering(self, on: bool) -> None:
        if self._deferrable:
            self.env.set_wrapper_attr("render_observation", on)

    def step(self, action):
        total = 0.0
        try:
            for i in range(self.skip):
                self._set_rendering(i == self.skip - 1)
                observation, reward, terminated, truncated, info = self.env.step(action)
                total += float(reward)
                if terminated or truncated:
                    break
        finally:
            self._set_rendering(True)
        if i < self.skip - 1 and self._deferrable:  # stopped early: draw the frame the episode ended on
            observation = self.env.get_wrapper_attr("draw_observation")()
        return observation, total, terminated, truncated, info


def _convolve3(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """h(m, n) = Σ_{k,l ∈ {−1,0,1}} f(m − k, n − l) g(k, l) (Eq. 7.4), the border pixels repeated outside (the
    report pads with zeros, which makes the frame's own border an edge)."""
    padded = np.pad(image, 1, mode="edge")
    h, w = image.shape
    out = np.zeros((h, w))
    for k in (-1, 0, 1):
        for m in (-1, 0, 1):
            out += kernel[k + 1, m + 1] * padded[1 - k : 1 - k + h, 1 - m : 1 - m + w]
    return out


def _neighbour_offsets(theta_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Table 7.2's four bins → the (row, column) step to the neighbour along the gradient (the other is its negative).

    W–E: (0, 1); SW–NE (22.5°–67.5° mod 180°): (1, 1); N–S: (1, 0); NW–SE: (1, −1); rows grow downwards.
    """
    bin_ = (np.floor((theta_deg % 180.0 + 22.5) / 45.0) % 4).astype(int)
    return np.array([0, 1, 1, 1])[bin_], np.array([1, 1, 0, -1])[bin_]


def canny_edges(gray: np.ndarray, low: float = 150.0, high: float = 250.0) -> np.ndarray:
    """The report's Canny edge compression (Ch. 7.1) of a gray image → uint8 image of 0/1.

    Gaussian blur (its 3 × 3 kernel), Sobel I_x, I_y (Eqs. 7.9–7.10), I = √(I_x² + I_y²), θ = atan2(I_y, I_x);
    non-maximum suppression: keep I where it is ≥ both neighbours along θ binned as Table 7.2; hysteresis: 1 where
    I > high, and where low ≤ I ≤ high with one of the 8 neighbours > high (one pass, as the report describes it).

    The report defines thresholds a > b (keep above a, drop below b), then uses a = 150, b = 250, which contradicts
    a > b. We read the two values as right and the names as swapped: high = 250, low = 150 (OpenCV's
    ``Canny(img, 150, 250)`` does the same, it takes the larger as the high threshold).
    """
    h = _convolve3(gray.astype(float), GAUSS_3X3)
    ix, iy = _convolve3(h, SOBEL_X[::-1, ::-1]), _convolve3(h, SOBEL_X.T[::-1, ::-1])  # kernel flipped: correlation
    magnitude = np.hypot(ix, iy)
    dr, dc = _neighbour_offsets(np.degrees(np.arctan2(iy, ix)))
    rows, cols = np.indices(gray.shape)
    padded = np.pad(magnitude, 1)
    ahead = padded[rows + 1 + dr, cols + 1 + dc]
    behind = padded[rows + 1 - dr, cols + 1 - dc]
    thin = np.where((magnitude >= ahead) & (magnitude >= behind), magnitude, 0.0)
    strong = thin > high
    s = np.pad(strong, 1)
    near_strong = np.zeros_like(strong)
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            near_strong |= s[1 + a : 1 + a + gray.shape[0], 1 + b : 1 + b + gray.shape[1]]
    return (strong | ((thin >= low) & near_strong)).astype(np.uint8)


class EdgeCompression(gym.ObservationWrapper):
    """RGB or gray frames → the report's binary edge image (:func:`canny_edges`), values 0/1 (8× smaller packed)."""

    def __init__(self, env: gym.Env, low: float = 150.0, high: float = 250.0):
        super().__init__(env)
        self.low, self.high = low, high
        self.observation_space = spaces.Box(0, 1, env.observation_space.shape[:2], np.uint8)

    def observation(self, observation):
        gray = grayscale(observation) if observation.ndim == 3 else observation
        return canny_edges(gray, self.low, self.high)


def is_green(frame: np.ndarray) -> np.ndarray:
    """Grass and background pixels: G exceeds both R and B by more than 50 (road, car, kerbs and bar do not)."""
    f = frame.astype(np.int16)
    return (f[..., 1] - np.maximum(f[..., 0], f[..., 2])) > 50


class GrassPenalty(gym.Wrapper):
    """The report's grass detection (Ch. 7.2): count green pixels in a 13 × 11 box around the car in the RGB
    frame; more than 44 means the car is on grass, and the step's reward gets ``penalty`` (−1) added.

    The report gives "−1 every time the car enters the grass": we add it on every step detected on grass. The box
    is 13 rows × 11 columns centred on the car's pixel (row 72, column 48: CarRacing draws the car at a quarter of the
    height from the bottom, at mid-width). ``info["on_grass"]`` says what was detected. In the first second
    CarRacing zooms in from afar and the box sees grass wherever the car is.
    """

    def __init__(self, env: gym.Env, penalty: float = -1.0, threshold: int = 44, center: tuple[int, int] = (72, 48)):
        super().__init__(env)
        self.penalty, self.threshold = penalty, threshold
        self.rows = slice(center[0] - 6, center[0] + 7)
        self.cols = slice(center[1] - 5, center[1] + 6)

    def on_grass(self, frame: np.ndarray) -> bool:
        return int(is_green(frame[self.rows, self.cols]).sum()) > self.threshold

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        grass = self.on_grass(observation)
        return (
            observation,
            reward + (self.penalty if grass else 0.0),
            terminated,
            truncated,
            {**info, "on_grass": grass},
        )


class DiscreteActions(gym.ActionWrapper):
    """A discrete action index → a row of ``table`` (steer, gas, brake) on the continuous env; Table B.2's five
    actions (left, right, gas, brake 0.8, no-op) by default, ``FOUR_ACTIONS`` for its four."""

    def __init__(self, env: gym.Env, table: np.ndarray = FIVE_ACTIONS):
        super().__init__(env)
        self.table = np.asarray(table, dtype=np.float32)
        if self.table.ndim != 2 or self.table.shape[1] != 3:
            raise ValueError(f"table has one (steer, gas, brake) row per action; got shape {self.table.shape}")
        self.action_space = spaces.Discrete(len(self.table))

    def action(self, action):
        if not isinstance(action, (int, np.integer)) or not 0 <= action < len(self.table):
            names = ", ".join(f"{i} {name}" for i, name in enumerate(ACTION_NAMES[: len(self.table)]))
            raise ValueError(f"action must be an integer index in 0..{len(self.table) - 1} ({names}); got {action!r}")
        return self.table[int(action)]


def pixel_env(max_episode_steps: int = 1000, frame_skip: int = 4, stack: int = 4) -> gym.Env:
    """The DQN report's pixel pipeline on ``rlcourse/CarRacingFast-v0``: its five actions (Table B.2), ``frame_skip``
    (only the last frame drawn), grayscale, the 84 × 84 crop, ``stack`` frames stacked; ``max_episode_steps`` counts
    env frames (1000: gymnasium's episode), so an episode has at most 1000 / ``frame_skip`` agent steps."""
    from gymnasium.wrappers import FrameStackObservation

    env = gym.make("rlcourse/CarRacingFast-v0", max_episode_steps=max_episode_steps)
    return FrameStackObservation(Crop(Grayscale(FrameSkip(DiscreteActions(env), frame_skip))), stack)
