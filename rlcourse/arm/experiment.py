"""The thesis's two arm experiments, seeded: §5.1 (tgt / img / blind policies, final distance on 6 train and 4 test
conditions) and §5.2 (lowest policy cost on the train conditions of the fp-1/2/3 and tgt-2 vision networks).

Both share one iLQR pre-training of the 6 trajectories and one pre-trained vision network.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from rlcourse.arm.gps import GPSConfig, GPSResult, mdgps, policy_cost, pretrain_trajectories
from rlcourse.arm.model import conditions
from rlcourse.arm.policies import FeaturePointNet, pretrain_vision


@dataclass(frozen=True)
class ArmExperimentConfig:
    gps: GPSConfig = field(default_factory=GPSConfig)
    vision_images: int = 1500
    vision_epochs: int = 6
    seed: int = 0


QUICK = ArmExperimentConfig(GPSConfig(lqr_iterations=2, gps_iterations=1, n_samples=3, epochs=2), 100, 1)


@dataclass
class Shared:
    trajectories: list
    lqr_costs: list[list[float]]
    net: FeaturePointNet
    vision_error: float  # mean target-estimate error on held-out images (world units)
    seconds: float


def shared_pretraining(config: ArmExperimentConfig) -> Shared:
    """iLQR pre-training of the train trajectories and the vision network's pre-training."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    trajectories, lqr_costs = pretrain_trajectories(conditions("train"), config.gps, config.seed)
    net, error = pretrain_vision(config.vision_images, config.vision_epochs, seed=config.seed)
    return Shared(trajectories, lqr_costs, net, error, time.perf_counter() - start)


@dataclass
class PolicyRun:
    kind: str
    hidden: tuple[int, ...]
    result: GPSResult
    train_distance: np.ndarray  # final end-effector distance per train condition
    test_distance: np.ndarray
    seconds: float


def train_policy(kind: str, hidden: tuple[int, ...], shared: Shared, config: ArmExperimentConfig) -> PolicyRun:
    """MDGPS for one policy kind and size from the shared pre-training, evaluated on train and test conditions."""
    start = time.perf_counter()
    gps_config = replace(config.gps, hidden=hidden)
    net = shared.net if kind in ("img", "fp") else None
    result = mdgps(kind, conditions("train"), shared.trajectories, gps_config, config.seed, net)
    train = policy_cost(result.policy, kind, conditions("train"), net)[1]
    test = policy_cost(result.policy, kind, conditions("test"), net)[1]
    return PolicyRun(kind, hidden, result, train, test, time.perf_counter() - start)
