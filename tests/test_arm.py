"""The 2-joint arm of the visuomotor thesis: environment, renderer, fitted dynamics, LQR, feature points, GPS."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.arm import gps, ilqr, model, policies
from rlcourse.arm.cost import step_costs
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


# -- fitted dynamics and LQR ------------------------------------------------------------------------------------
def test_fit_linear_dynamics_recovers_a_known_linear_system():
    rng = np.random.default_rng(0)
    F_true, f_true = rng.normal(size=(3, 5)), rng.normal(size=3)
    x, u = rng.normal(size=(40, 3)), rng.normal(size=(40, 2))
    F, f = ilqr.fit_linear_dynamics(x, u, np.concatenate([x, u], 1) @ F_true.T + f_true)
    np.testing.assert_allclose(F, F_true, atol=1e-10)
    np.testing.assert_allclose(f, f_true, atol=1e-10)
    with pytest.raises(ValueError, match="samples are x"):
        ilqr.fit_linear_dynamics(x, u[:5], x)


def test_time_varying_fit_follows_changing_dynamics():
    # x_{t+1} = a_t x_t + u_t with a_t changing in time: each F_t recovers its own a_t
    rng = np.random.default_rng(1)
    a = np.linspace(0.5, 1.5, 10)
    X, U = np.zeros((30, 11, 1)), rng.normal(size=(30, 11, 1))
    X[:, 0] = rng.normal(size=(30, 1))
    for t in range(10):
        X[:, t + 1] = a[t] * X[:, t] + U[:, t]
    F, _ = ilqr.fit_local_linear(np.concatenate([X[:, :-1], U[:, :-1]], 2), X[:, 1:], window=0, ridge=0.0)
    np.testing.assert_allclose(F[:, 0, 0], a, atol=1e-8)


def _scalar_problem(a, b, q, r, T):
    F = np.tile([[a, b]], (T - 1, 1, 1))
    C = np.tile(np.diag([q, r]), (T, 1, 1))
    return F, np.zeros((T - 1, 1)), C, np.zeros((T, 2))


def test_lqr_backward_solves_a_two_step_problem_by_hand():
    # x' = x + u, cost ½ q x² + ½ r u² at t = 0, 1: V_1 = q, so K_0 = −q / (r + q) and Q_uu,0 = r + q
    q, r = 2.0, 0.5
    K, k, Quu = ilqr.lqr_backward(*_scalar_problem(1.0, 1.0, q, r, 2))
    assert K[0, 0, 0] == pytest.approx(-q / (r + q))
    assert K[1, 0, 0] == 0.0 and Quu[0, 0, 0] == pytest.approx(r + q)
    np.testing.assert_allclose(k, 0.0)


def test_lqr_backward_tends_to_the_discrete_riccati_gain():
    # the first gain of a long horizon is the infinite-horizon gain K = −(R + BᵀPB)⁻¹BᵀPA, with P from the
    # discrete algebraic Riccati equation, found here independently by Newton–Hewer policy iteration
    rng = np.random.default_rng(2)
    A = np.array([[1.0, 0.1], [0.0, 1.0]]) + 0.05 * rng.normal(size=(2, 2))
    B = np.array([[0.0], [0.1]])
    Qx, R = np.diag([1.0, 0.5]), np.array([[0.1]])
    T = 400
    F = np.tile(np.concatenate([A, B], 1), (T - 1, 1, 1))
    C = np.tile(np.block([[Qx, np.zeros((2, 1))], [np.zeros((1, 2)), R]]), (T, 1, 1))
    K, _, _ = ilqr.lqr_backward(F, np.zeros((T - 1, 2)), C, np.zeros((T, 3)))
    gain = np.array([[-5.0, -5.0]])  # a stabilising start
    for _ in range(50):
        Acl = A + B @ gain
        # P = Qx + gᵀRg + Aclᵀ P Acl as a linear system in vec(P)
        P = np.linalg.solve(np.eye(4) - np.kron(Acl.T, Acl.T), (Qx + gain.T @ R @ gain).reshape(-1)).reshape(2, 2)
        gain = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(K[0], gain, rtol=1e-6)


def test_lqr_backward_says_what_is_wrong():
    F, f, C, c = _scalar_problem(1.0, 1.0, 1.0, 1.0, 3)
    with pytest.raises(ValueError, match="T cost terms and T - 1 transitions"):
        ilqr.lqr_backward(F, f, C[:2], c[:2])
    C[:, 1, 1] = 0.0
    C[:, 0, 0] = 0.0
    with pytest.raises(ValueError, match="not positive definite"):
        ilqr.lqr_backward(F, f, C, c)


def test_kl_penalty_pulls_the_controller_to_the_reference():
    # with a huge KL weight the LQR solution is the reference controller itself
    F, f, C, c = _scalar_problem(1.0, 1.0, 1.0, 0.1, 5)
    reference = ilqr.LinearGaussianController(np.full((5, 1, 1), -0.3), np.full((5, 1), 0.7), np.full((5, 1, 1), 0.2))
    K, k, Quu = ilqr.lqr_backward(F, f, *ilqr.kl_penalised_cost(C, c, reference, eta=1e9))
    np.testing.assert_allclose(K, reference.K, atol=1e-6)
    np.testing.assert_allclose(k, reference.k, atol=1e-6)
    np.testing.assert_allclose(1 / Quu, reference.cov, rtol=1e-6)


def test_ilqr_brings_the_arm_to_the_target():
    condition = model.conditions("train")[1]
    controller, costs = ilqr.optimise_trajectory(condition, 6, 4, np.random.default_rng(0))
    X, _ = ilqr.sample_controller(controller, condition, 2, np.random.default_rng(1))
    assert costs[-1] < 0.2 * costs[0] or costs[-1] < 50
    assert np.linalg.norm(X[:, -1, 4:6] - condition.target, axis=1).max() < 1.0


# -- feature points and GPS -------------------------------------------------------------------------------------
def test_spatial_softmax_finds_the_bright_spot():
    maps = torch.zeros(1, 2, 5, 9)
    maps[0, 0, 1, 6] = 50.0  # row 1 of 5, column 6 of 9
    maps[0, 1] = 0.0  # a flat map: the centre
    s = policies.spatial_softmax(maps)
    np.testing.assert_allclose(s.sum(dim=(2, 3)).numpy(), 1.0, rtol=1e-6)
    points = policies.feature_points(maps)[0].numpy()
    np.testing.assert_allclose(points[0], [-1 + 2 * 6 / 8, -1 + 2 * 1 / 4], atol=1e-6)
    np.testing.assert_allclose(points[1], [0.0, 0.0], atol=1e-6)


def test_policy_inputs_say_what_each_kind_sees():
    states = np.zeros((3, 6))
    targets = np.ones((3, 2))
    assert policies.policy_inputs("tgt", states, targets).shape == (3, 8)
    assert policies.policy_inputs("blind", states, targets).shape == (3, 6)
    with pytest.raises(ValueError, match="pass net="):
        policies.policy_inputs("fp", states, targets)
    with pytest.raises(ValueError, match="a policy kind is one of"):
        policies.policy_inputs("vision", states, targets)


def test_gps_smoke_loop_trains_a_policy_that_beats_doing_nothing():
    torch.set_num_threads(1)
    conditions = model.conditions("train")[:2]
    config = gps.GPSConfig(lqr_iterations=4, gps_iterations=2, n_samples=3, epochs=20)
    trajectories, _ = gps.pretrain_trajectories(conditions, config, seed=0)
    result = gps.mdgps("tgt", conditions, trajectories, config, seed=0)
    assert len(result.policy_costs) == 2 and len(result.trajectory_costs) == 2
    idle = ilqr.LinearGaussianController.initial(1e-6)
    idle_cost = np.mean(
        [step_costs(*ilqr.sample_controller(idle, c, 1, np.random.default_rng(0)), c.target).sum() for c in conditions]
    )
    assert result.policy_costs[-1] < idle_cost
    again = gps.mdgps("tgt", conditions, trajectories, config, seed=0)
    assert again.policy_costs == result.policy_costs  # seeded: the same run twice


def test_plots_return_figures():
    from rlcourse.arm import plots

    conditions = model.conditions("test")
    X = np.stack([np.tile(model.initial_state(c.angles), (model.HORIZON, 1)) for c in conditions])
    fig = plots.plot_reaches({"tgt": X, "blind": X}, conditions)
    assert len(fig.axes) == 2
    assert len(plots.plot_gps_costs({"tgt": [3.0, 2.0]}, {"tgt": [4.0, 1.0]}).axes) == 1
