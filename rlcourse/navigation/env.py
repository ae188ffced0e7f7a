"""``rlcourse/PlaceCellArena-v0``: the robot of lecture example 2 as a gymnasium environment.

Observation: the panoramic grey-level image (``observation="image"``, (32, 360) in [0, 1]) or its
Gabor amplitudes (``observation="gabor"``, (45, 200) by default; first axis = azimuth). The view
turns with the robot: after an action the robot faces the direction it moved in.
Action: one of 120 movement directions, θ_a = 2π a / 120. Reward ``goal_reward`` on reaching the
goal disc (the episode terminates), ``step_reward`` otherwise. ``render_mode="rgb_array"`` draws the
arena from above: walls in their grey levels, the goal in green, the robot in red with its heading.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rlcourse.navigation.arena import N_ACTIONS, Arena
from rlcourse.navigation.camera import Camera, panoramic_view
from rlcourse.navigation.gabor import GaborBank, default_bank

RENDER_SCALE = 6  # pixels per cm


class PlaceCellArenaEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        layout: str = "empty",
        observation: str = "gabor",
        fov_deg: float = 360.0,
        render_mode: str | None = None,
        bank: GaborBank | None = None,
        step_reward: float = 0.0,
        goal_reward: float = 1.0,
    ):
        if observation not in ("image", "gabor"):
            raise ValueError("observation is 'image' or 'gabor'")
        self.arena = Arena(layout)
        self.camera = Camera(fov_deg=fov_deg)
        self.observation = observation
        self.bank = bank if bank is not None else default_bank((self.camera.height, self.camera.width))
        self.render_mode, self.step_reward, self.goal_reward = render_mode, step_reward, goal_reward
        self.action_space = spaces.Discrete(N_ACTIONS)
        if observation == "image":
            shape = (self.camera.height, self.camera.width)
            self.observation_space = spaces.Box(0.0, 1.0, shape, np.float32)
        else:
            shape = (len(self.bank.locations), self.bank.n_kernels)
            # |Σ I g| ≤ Σ |g| for grey levels in [0, 1]: the bound of every amplitude
            bound = float(np.abs(self.bank.kernels).sum(axis=(1, 2)).max()) * 1.001
            self.observation_space = spaces.Box(0.0, bound, shape, np.float32)

    # -- observations -----------------------------------------------------------------------------
    def view(self) -> np.ndarray:
        """The camera image at the robot's pose."""
        return panoramic_view(self.arena.layout, self.arena.position, self.arena.heading, self.camera)

    def observe_at(self, position, heading: float) -> np.ndarray:
        """Put the robot at ``position`` (cm) facing ``heading`` (radians) and return what it observes there."""
        self.arena.place(np.asarray(position, dtype=float), float(heading))
        return self._observe()

    def _observe(self) -> np.ndarray:
        image = self.view()
        return image if self.observation == "image" else self.bank.responses(image).astype(np.float32)

    def _info(self) -> dict:
        return {"position": self.arena.position, "heading": self.arena.heading, "in_goal": self.arena.in_goal()}

    # -- gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Random free start outside the goal and a random heading; ``options`` may fix "position"/"heading"."""
        super().reset(seed=seed)
        options = options or {}
        position = options.get("position")
        if position is None:
            position = self.arena.random_free_position(self.np_random)
        heading = options.get("heading")
        if heading is None:
            heading = 2 * np.pi * int(self.np_random.integers(N_ACTIONS)) / N_ACTIONS
        self.arena.place(np.asarray(position, dtype=float), float(heading))
        return self._observe(), self._info()

    def step(self, action):
        self.arena.move(int(action))
        terminated = self.arena.in_goal()
        reward = self.goal_reward if terminated else self.step_reward
        return self._observe(), float(reward), terminated, False, self._info()

    def render(self):
        if self.render_mode == "rgb_array":
            return render_arena(self.arena)
        return None


def render_arena(arena: Arena, scale: int = RENDER_SCALE) -> np.ndarray:
    """Top view of the arena as an RGB uint8 array (rows = y from the top)."""
    width, height = arena.layout.size
    w, h = int(width * scale), int(height * scale)
    ys, xs = np.mgrid[0:h, 0:w]
    world = np.stack([(xs + 0.5) / scale, height - (ys + 0.5) / scale], axis=-1)
    image = np.full((h, w, 3), 235, np.uint8)
    goal = np.linalg.norm(world - arena.layout.goal_center, axis=-1) <= arena.layout.goal_radius
    image[goal] = (120, 200, 120)
    for polygon in arena.layout.obstacles:
        from rlcourse.navigation.arena import _inside_polygon

        inside = _inside_polygon(world.reshape(-1, 2), polygon).reshape(h, w)
        image[inside] = (90, 90, 90)
    for k, (a, b) in enumerate(arena.layout.segments):  # walls in their grey level, 1 cm thick
        ab = b - a
        t = np.clip(((world - a) @ ab) / (ab @ ab), 0, 1)
        near = np.linalg.norm(world - (a + t[..., None] * ab), axis=-1) <= 0.6
        image[near] = int(255 * arena.layout.grey[k])
    robot = np.linalg.norm(world - arena.position, axis=-1) <= arena.robot_radius
    image[robot] = (210, 40, 40)
    tip = arena.position + arena.robot_radius * np.array([np.cos(arena.heading), np.sin(arena.heading)])
    nose = np.linalg.norm(world - tip, axis=-1) <= 0.8
    image[nose] = (20, 20, 20)
    return image
