"""Mirror-descent guided policy search (MDGPS, Montgomery & Levine 2016), the variant the thesis ran.

Per condition i a linear-Gaussian trajectory p_i (pre-trained by iLQR, :func:`~rlcourse.arm.ilqr.optimise_trajectory`);
one neural policy π_θ for all conditions. Each GPS iteration:

1. sample p_i (``n_samples`` runs per condition);
2. C-step: fit the dynamics on the samples, linearise the policy on them, π̄_i(u | x) = N(G_t x + g_t, Σ_π), and
   take the LQR step min E_p[ℓ] + η KL(p ‖ π̄_i) (a fixed KL weight η instead of MDGPS's dual search for a KL bound);
3. S-step: train π_θ by regression on the samples' policy inputs, labelled with the new p_i's mean torques.

The thesis trained its vision network end to end after pre-training; here the pre-trained convolutions stay frozen and
only the policy on top is trained (the thesis's *tgt, n* and *fp, n* networks differ only in what it sees).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rlcourse.arm.cost import DEFAULT_WEIGHTS, CostWeights, quadratic_cost, step_costs
from rlcourse.arm.ilqr import (
    LinearGaussianController,
    fit_local_linear,
    lqr_step,
    optimise_trajectory,
    sample_controller,
)
from rlcourse.arm.model import HORIZON, ArmSimulator, Condition, initial_state
from rlcourse.arm.policies import FeaturePointNet, MLPPolicy, policy_inputs


@dataclass(frozen=True)
class GPSConfig:
    lqr_iterations: int = 20  # iLQR pre-training of each trajectory (the thesis: 5, with a tuned GMM dynamics prior)
    gps_iterations: int = 4  # the thesis's 4 MDGPS iterations
    n_samples: int = 5  # runs per condition and iteration (the thesis: 3)
    eta: float = 10.0  # KL weight of the first step of the iLQR pre-training
    gps_eta: float = 100.0  # KL weight of the C-step: a large one keeps the trajectories near what the policy does
    std: float = 20.0  # initial exploration noise of the trajectories (N·m)
    epochs: int = 30  # S-step regression epochs per GPS iteration (warm-started)
    hidden: tuple[int, ...] = (20, 20)
    weights: CostWeights = field(default_factory=lambda: DEFAULT_WEIGHTS)


@dataclass
class GPSResult:
    policy: MLPPolicy
    trajectories: list[LinearGaussianController]
    policy_costs: list[float]  # mean cost of the policy on the train conditions after each S-step
    trajectory_costs: list[float]  # mean cost of the trajectories' samples at each GPS iteration


def pretrain_trajectories(
    conditions: list[Condition], config: GPSConfig, seed: int
) -> tuple[list[LinearGaussianController], list[list[float]]]:
    """iLQR for every condition (seeded per condition); the controllers and their cost curves."""
    runs = [
        optimise_trajectory(
            c,
            config.lqr_iterations,
            config.n_samples,
            np.random.default_rng([seed, i]),
            config.weights,
            config.eta,
            config.std,
        )
        for i, c in enumerate(conditions)
    ]
    return [r[0] for r in runs], [r[1] for r in runs]


def run_policy(
    policy: MLPPolicy, kind: str, conditions: list[Condition], net: FeaturePointNet | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The policy's mean torques from every condition, all arms stepped together (one network call per step for
    all of them): states X (n, T, 6), torques U (n, T, 2)."""
    sims = [ArmSimulator(initial_state(c.angles)) for c in conditions]
    targets = np.array([c.target for c in conditions])
    X, U = np.zeros((len(sims), HORIZON, 6)), np.zeros((len(sims), HORIZON, 2))
    x = np.array([s.state() for s in sims])
    for t in range(HORIZON):
        X[:, t] = x
        U[:, t] = policy.act(policy_inputs(kind, x, targets, net))
        x = np.array([s.step(u) for s, u in zip(sims, U[:, t])])
    return X, U


def policy_cost(
    policy: MLPPolicy,
    kind: str,
    conditions: list[Condition],
    net: FeaturePointNet | None = None,
    weights: CostWeights = DEFAULT_WEIGHTS,
) -> tuple[float, np.ndarray]:
    """Mean cost Σ_t ℓ_t of the policy's runs over the conditions, and each run's final end-effector distance."""
    X, U = run_policy(policy, kind, conditions, net)
    targets = np.array([c.target for c in conditions])
    costs = [step_costs(X[i], U[i], targets[i], weights).sum() for i in range(len(conditions))]
    return float(np.mean(costs)), np.linalg.norm(X[:, -1, 4:6] - targets, axis=1)


def linearise_policy(inputs_of, X: np.ndarray, policy: MLPPolicy, cov: np.ndarray) -> LinearGaussianController:
    """π̄(u | x) = N(G_t x + g_t, Σ_π): the policy's mean torques at the samples X (n, T, 6), regressed on x."""
    n, T, dx = X.shape
    actions = policy.act(inputs_of(X.reshape(-1, dx))).reshape(n, T, -1)
    G, g = fit_local_linear(X, actions)
    return LinearGaussianController(G, g, np.tile(cov, (T, 1, 1)))


def mdgps(
    kind: str,
    conditions: list[Condition],
    trajectories: list[LinearGaussianController],
    config: GPSConfig,
    seed: int,
    net: FeaturePointNet | None = None,
) -> GPSResult:
    """Train a policy of ``kind`` by MDGPS from pre-trained trajectories (they are not modified)."""
    rng = np.random.default_rng(seed)
    trajectories = list(trajectories)
    targets = [np.asarray(c.target) for c in conditions]
    inputs_for = [lambda S, g=g: policy_inputs(kind, S, np.tile(g, (len(S), 1)), net) for g in targets]
    costs = [quadratic_cost(c.target, config.weights) for c in conditions]
    policy = None
    policy_costs, trajectory_costs, inputs, actions = [], [], [], []
    for iteration in range(config.gps_iterations):
        samples = [sample_controller(p, c, config.n_samples, rng) for p, c in zip(trajectories, conditions)]
        trajectory_costs.append(
            float(np.mean([step_costs(X, U, g, config.weights).sum(1).mean() for (X, U), g in zip(samples, targets)]))
        )
        if policy is not None:  # C-step: pull each trajectory towards the policy
            # Σ_π = (mean precision of the trajectories)⁻¹, as GPS sets the policy's covariance
            cov = np.linalg.inv(np.mean([np.linalg.inv(p.cov) for p in trajectories], axis=(0, 1)))
            trajectories = [
                lqr_step(X, U, C, c, linearise_policy(inputs_for[i], X, policy, cov), config.gps_eta)
                for i, ((X, U), (C, c)) in enumerate(zip(samples, costs))
            ]
        # S-step: regress the policy on the (new) trajectories' mean torques at the sampled states, and at the
        # states of earlier iterations (labelled when they were sampled): more states, better generalisation
        inputs.extend(inputs_for[i](X.reshape(-1, 6)) for i, (X, _) in enumerate(samples))
        actions.extend(
            (np.einsum("tij,ntj->nti", p.K, X) + p.k).reshape(-1, 2) for p, (X, _) in zip(trajectories, samples)
        )
        if policy is None:
            policy = MLPPolicy(inputs[0].shape[1], config.hidden, seed=seed)
        policy.fit(np.concatenate(inputs), np.concatenate(actions), config.epochs, seed=seed + iteration)
        policy_costs.append(policy_cost(policy, kind, conditions, net, config.weights)[0])
    return GPSResult(policy, trajectories, policy_costs, trajectory_costs)
