"""``rlcourse/Arm2-v0``: the heavy 2-joint arm reaching a target, as a gymnasium environment.

Observation (``observation=``):

* ``"state"``: Box (8,) float32 — joint angles, joint velocities, end effector, target (what the *tgt* policy sees);
* ``"image"``: Dict with ``"joints"``, Box (6,) (the state without the target), and ``"image"``, the 64 × 64 RGB
  camera image in which the target is a blue star (what the *img* policy sees).

Action: joint torques (τ1, τ2) in ±MAX_TORQUE. Reward: −ℓ_t of :mod:`rlcourse.arm.cost`. An episode is one 5 s
sample, 100 steps at 20 Hz (truncated after the last; it never terminates).

A condition is a start pose and a target: ``reset(options={"split": "train", "condition": i})`` takes the thesis's
train (6) or test (4) conditions, ``options={"angles": (a1, a2), "target": (x, y)}`` any one; without options the
seeded generator draws one of the two targets and a start pose in the range of the train poses.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rlcourse.arm.cost import DEFAULT_WEIGHTS, CostWeights, step_costs
from rlcourse.arm.model import (
    ACTION_DIM,
    BASE,
    HORIZON,
    LINK_LENGTH,
    MAX_TORQUE,
    TARGETS,
    ArmSimulator,
    conditions,
    initial_state,
)
from rlcourse.arm.render import HALF_EXTENT, IMAGE_SIZE, render_arm

OBSERVATIONS = ("state", "image")
START_RANGE = np.pi * np.array([[-0.6, -0.4], [-0.4, 0.4]])  # (low, high) of a1 and a2 for unseeded starts


class ArmEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self, observation: str = "state", render_mode: str | None = None, weights: CostWeights = DEFAULT_WEIGHTS
    ):
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation is one of {OBSERVATIONS}, got {observation!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode is None or 'rgb_array', got {render_mode!r}")
        self.observation, self.render_mode, self.weights = observation, render_mode, weights
        self.action_space = spaces.Box(-MAX_TORQUE, MAX_TORQUE, (ACTION_DIM,), np.float32)
        reach = 2 * LINK_LENGTH
        joints_low = np.array([-np.inf] * 4 + list(BASE - reach), np.float32)
        joints_high = np.array([np.inf] * 4 + list(BASE + reach), np.float32)
        if observation == "state":
            low = np.concatenate([joints_low, BASE - HALF_EXTENT]).astype(np.float32)
            high = np.concatenate([joints_high, BASE + HALF_EXTENT]).astype(np.float32)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        else:
            self.observation_space = spaces.Dict(
                {
                    "joints": spaces.Box(joints_low, joints_high, dtype=np.float32),
                    "image": spaces.Box(0, 255, (IMAGE_SIZE, IMAGE_SIZE, 3), np.uint8),
                }
            )
        self.sim = ArmSimulator()
        self.x, self.target, self.t = self.sim.state(), TARGETS[0], 0

    def _observe(self):
        if self.observation == "state":
            return np.concatenate([self.x, self.target]).astype(np.float32)
        return {"joints": self.x.astype(np.float32), "image": render_arm(self.x[:2], self.target)}

    def _info(self) -> dict:
        return {"target": self.target.copy(), "distance": float(np.linalg.norm(self.x[4:6] - self.target))}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "condition" in options:
            split = options.get("split", "train")
            chosen = conditions(split)
            i = options["condition"]
            if not 0 <= i < len(chosen):
                raise ValueError(f"condition of split {split!r} is 0..{len(chosen) - 1}, got {i!r}")
            angles, target = chosen[i].angles, chosen[i].target
        elif "angles" in options or "target" in options:
            if not ("angles" in options and "target" in options):
                raise ValueError("options give a condition as both 'angles' (a1, a2) and 'target' (x, y)")
            angles, target = options["angles"], options["target"]
        else:
            angles = self.np_random.uniform(START_RANGE[:, 0], START_RANGE[:, 1])
            target = TARGETS[self.np_random.integers(len(TARGETS))]
        self.target = np.asarray(target, dtype=float)
        if self.target.shape != (2,):
            raise ValueError(f"a target is a point (x, y), got {target!r}")
        self.x, self.t = self.sim.reset(initial_state(angles)), 0
        return self._observe(), self._info()

    def step(self, action):
        action = np.asarray(action, dtype=float)
        if action.shape != (ACTION_DIM,):
            raise ValueError(f"an action is two joint torques (τ1, τ2), got shape {action.shape}")
        u = np.clip(action, -MAX_TORQUE, MAX_TORQUE)
        cost = step_costs(self.x[None], u[None], self.target, self.weights, times=[self.t])[0]  # ℓ_t(x_t, u_t)
        self.x = self.sim.step(u)
        self.t += 1
        return self._observe(), -float(cost), False, self.t >= HORIZON, self._info()

    def render(self):
        if self.render_mode == "rgb_array":
            return render_arm(self.x[:2], self.target)
        return None
