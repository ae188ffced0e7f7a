"""The heavy 2-joint arm of the visuomotor thesis (§5.1), simulated with pymunk.

Geometry and conventions from the thesis: the base is at (0, 15), both links are 10 long, the targets are at
(10, ±5) from the base; joint angle a1 is 0 when link 1 points straight up, a2 is 0 when link 2 is aligned with
link 1, both anticlockwise positive. Control at 20 Hz (100 steps of 0.05 s = one 5 s sample), torque actions.

Where the thesis is silent, the arm copies the Box2D arm world of the public GPS code (cbfinn/gps,
``agent/box2d/arm_world.py``), which the thesis modified: links are 1 × 10 boxes of density 0.5 (mass 5),
no gravity, no joint limits, no friction, links do not collide. Defined here: the end effector is the tip of
link 2 (GPS uses the centre of link 2), torques are clipped to ±``MAX_TORQUE`` (the thesis says "weak motors"),
and one control step is ``SUBSTEPS`` pymunk steps.

State x = (a1, a2, ȧ1, ȧ2, e_x, e_y): joint angles (rad, not wrapped), joint velocities (rad/s) and the
end-effector position — the joint state plus end-effector point that GPS feeds to its dynamics fit and policy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk

BASE = np.array([0.0, 15.0])
LINK_LENGTH = 10.0
LINK_WIDTH = 1.0
LINK_MASS = 5.0  # 1 × 10 box at GPS's density 0.5
MAX_TORQUE = 100.0  # defined here: weak enough that folding the arm takes seconds, strong enough to reach every target
DT = 0.05  # 20 Hz control
SUBSTEPS = 5
HORIZON = 100  # steps of one sample (5 s)
STATE_DIM = 6
ACTION_DIM = 2

TARGETS = BASE + np.array([[10.0, 5.0], [10.0, -5.0]])  # (high, low)
TRAIN_ANGLES = np.pi * np.array([[-0.5, 0.0], [-0.6, 0.4], [-0.4, -0.4]])
# The thesis's Table 5.1 lists (-0.6, 0) twice among the test angles; "2 of the initial positions are changed"
# and 4 test conditions = 2 poses × 2 targets, so the test poses are (-0.6, 0) and (-0.4, 0).
TEST_ANGLES = np.pi * np.array([[-0.6, 0.0], [-0.4, 0.0]])


@dataclass(frozen=True)
class Condition:
    """A start pose (joint angles, rad) and a target (world coordinates)."""

    angles: tuple[float, float]
    target: tuple[float, float]


def conditions(split: str = "train") -> list[Condition]:
    """The thesis's conditions: index = pose + 3 · target for "train" (6), pose + 2 · target for "test" (4).

    Train condition i ∈ {0, 1, 2} reaches the high target and i + 3 the low one from the same pose (Table 5.1).
    """
    poses = {"train": TRAIN_ANGLES, "test": TEST_ANGLES}
    if split not in poses:
        raise ValueError(f"split is 'train' or 'test', got {split!r}")
    return [Condition(tuple(map(float, a)), tuple(map(float, t))) for t in TARGETS for a in poses[split]]


def joint_positions(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow b + L d(a1) and end effector b + L d(a1) + L d(a1 + a2) of joint angles (..., 2); d(φ) = (−sin φ, cos φ)."""
    angles = np.asarray(angles, dtype=float)
    phi1, phi2 = angles[..., 0], angles[..., 0] + angles[..., 1]
    elbow = BASE + LINK_LENGTH * np.stack([-np.sin(phi1), np.cos(phi1)], axis=-1)
    tip = elbow + LINK_LENGTH * np.stack([-np.sin(phi2), np.cos(phi2)], axis=-1)
    return elbow, tip


def end_effector(angles: np.ndarray) -> np.ndarray:
    """The tip of link 2 for joint angles (..., 2)."""
    return joint_positions(angles)[1]


def initial_state(angles) -> np.ndarray:
    """The state x of the arm at rest at joint angles (a1, a2)."""
    angles = np.asarray(angles, dtype=float)
    return np.concatenate([angles, np.zeros(2), end_effector(angles)])


class ArmSimulator:
    """One arm in its own pymunk space: ``reset(x)`` places it, ``step(u)`` applies joint torques for one 0.05 s step.

    A fresh space per reset keeps runs independent of history (pymunk warm-starts its joint impulses), so the
    same state and torques give the same next state.
    """

    def __init__(self, state=None):
        self.reset(initial_state(TRAIN_ANGLES[0]) if state is None else state)

    def reset(self, state) -> np.ndarray:
        state = np.asarray(state, dtype=float)
        if state.shape != (STATE_DIM,) or not np.all(np.isfinite(state)):
            raise ValueError(f"a state is 6 finite numbers (a1, a2, da1, da2, e_x, e_y), got {state!r}")
        moment = LINK_MASS * (LINK_LENGTH**2 + LINK_WIDTH**2) / 12
        self.space = pymunk.Space()
        self.links = [pymunk.Body(LINK_MASS, moment) for _ in range(2)]
        self.space.add(*self.links)
        a1, a2, w1, w2 = state[:4]
        phi = np.array([a1, a1 + a2])  # absolute link angles from "up"
        omega = np.array([w1, w1 + w2])
        d = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)  # link directions
        elbow = BASE + LINK_LENGTH * d[0]
        centres = np.array([BASE + 0.5 * LINK_LENGTH * d[0], elbow + 0.5 * LINK_LENGTH * d[1]])
        perp = lambda w, r: w * np.array([-r[1], r[0]])  # ω × r in 2-D
        v_elbow = perp(omega[0], elbow - BASE)
        velocities = [perp(omega[0], centres[0] - BASE), v_elbow + perp(omega[1], centres[1] - elbow)]
        for body, p, angle, w, v in zip(self.links, centres, phi, omega, velocities):
            body.position, body.angle = tuple(p), float(angle + np.pi / 2)  # body x axis along the link
            body.angular_velocity, body.velocity = float(w), tuple(v)
        # pivots at the base and the elbow (anchored where the bodies now are); links have no shapes: nothing collides
        self.space.add(pymunk.PivotJoint(self.space.static_body, self.links[0], tuple(BASE)))
        self.space.add(pymunk.PivotJoint(self.links[0], self.links[1], tuple(elbow)))
        return self.state()

    def state(self) -> np.ndarray:
        phi = np.array([b.angle for b in self.links]) - np.pi / 2
        omega = np.array([b.angular_velocity for b in self.links])
        angles = np.array([phi[0], phi[1] - phi[0]])
        return np.concatenate([angles, [omega[0], omega[1] - omega[0]], end_effector(angles)])

    def step(self, torque) -> np.ndarray:
        """Hold joint torques (τ1, τ2), clipped to ±MAX_TORQUE, for one control step; return the next state."""
        tau = np.clip(np.asarray(torque, dtype=float), -MAX_TORQUE, MAX_TORQUE)
        for _ in range(SUBSTEPS):
            # τ1 acts between base and link 1, τ2 between the links (equal and opposite); pymunk clears
            # torques after every step
            self.links[0].torque = float(tau[0] - tau[1])
            self.links[1].torque = float(tau[1])
            self.space.step(DT / SUBSTEPS)
        return self.state()
