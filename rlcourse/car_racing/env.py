"""``rlcourse/CarRacingFast-v0``: gymnasium's CarRacing-v3 (its physics, track, rewards and termination), with the
``state_pixels`` observation drawn by :class:`~rlcourse.car_racing.render.StateRenderer` instead of pygame.

``continuous=True``: action (steer ∈ [−1, 1], gas ∈ [0, 1], brake ∈ [0, 1]); ``continuous=False``: gymnasium's
five actions (nothing, right, left, gas 0.2, brake 0.8). ``render_mode="rgb_array"``/``"human"`` are gymnasium's
own (600 × 400 video, slow: for watching); ``"state_pixels"`` is the fast 96 × 96 frame.

Frame skip renders only the frame the agent sees: while ``render_observation`` is False a step skips the drawing
and returns the last drawn frame (:class:`~rlcourse.car_racing.wrappers.FrameSkip` sets it around its inner steps).
"""

from __future__ import annotations

import numpy as np
from gymnasium.envs.box2d.car_racing import CarRacing
from gymnasium.utils import EzPickle

from rlcourse.car_racing.render import StateRenderer


class CarRacingFast(CarRacing):
    def __init__(
        self,
        render_mode: str | None = None,
        verbose: bool = False,
        lap_complete_percent: float = 0.95,
        domain_randomize: bool = False,
        continuous: bool = True,
        supersample: int = 4,
    ):
        super().__init__(render_mode, verbose, lap_complete_percent, domain_randomize, continuous)
        EzPickle.__init__(self, render_mode, verbose, lap_complete_percent, domain_randomize, continuous, supersample)
        self.renderer = StateRenderer(supersample)
        self.render_observation = True
        self._frame: np.ndarray | None = None

    def step(self, action):
        if action is not None and self.continuous:
            action = np.asarray(action, dtype=np.float64)
            if action.shape != (3,):
                raise ValueError(
                    f"CarRacingFast(continuous=True) takes an action of shape (3,) = (steer in [-1, 1], "
                    f"gas in [0, 1], brake in [0, 1]); got shape {action.shape}. For whole-number "
                    "actions use continuous=False or the DiscreteActions wrapper."
                )
        return super().step(action)

    def draw_observation(self) -> np.ndarray:
        """Draw the current ``state_pixels`` frame now (the observation of the step just taken)."""
        self._frame = self.renderer.frame(self)
        return self._frame

    def _render(self, mode: str):
        if mode != "state_pixels":
            return super()._render(mode)
        if "t" not in self.__dict__:
            return None  # reset() not called yet, as gymnasium
        if self.render_observation or self._frame is None:
            return self.draw_observation()
        return self._frame.copy()  # a new array every step, as gymnasium's checker asks
