"""Mountain Car: batch dynamics = gymnasium's, the pluggable SARSA loop, the learning check, SARSA(λ) curves."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from conftest import ROOT
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv

import rlcourse  # noqa: F401  (registers the course envs)
from rlcourse.grading.harness_ex1 import LocalStudent, student_steps
from rlcourse.input_space import features as F
from rlcourse.input_space import linear as L
from rlcourse.input_space import mountain_car as mc
from rlcourse.policies import epsilon_greedy


def test_constants_are_gymnasiums():
    env = MountainCarEnv()
    assert (mc.MIN_POSITION, mc.MAX_POSITION, mc.MAX_SPEED) == (env.min_position, env.max_position, env.max_speed)
    assert (mc.GOAL_POSITION, mc.FORCE, mc.GRAVITY) == (env.goal_position, env.force, env.gravity)
    np.testing.assert_array_equal(mc.LOW, env.observation_space.low)
    assert mc.N_ACTIONS == env.action_space.n == 3


def test_reset_interval_is_gymnasiums():
    env = MountainCarEnv()
    env.reset(seed=0)
    starts = np.array([env.reset()[0] for _ in range(3000)])
    assert np.all(starts[:, 1] == 0)
    assert mc.RESET_LOW <= starts[:, 0].min() < mc.RESET_LOW + 0.002
    assert mc.RESET_HIGH - 0.002 < starts[:, 0].max() < mc.RESET_HIGH
    batch = mc.BatchMountainCar(3000, 0).reset()
    assert np.all((batch[:, 0] >= mc.RESET_LOW) & (batch[:, 0] < mc.RESET_HIGH)) and np.all(batch[:, 1] == 0)


def test_batch_dynamics_agree_step_for_step_with_gymnasium():
    """Random actions from gymnasium's own start states, including walls, the left bound and the goal."""
    n_envs, n_steps = 16, 400
    rng = np.random.default_rng(0)
    envs = [MountainCarEnv() for _ in range(n_envs)]
    batch = mc.BatchMountainCar(n_envs, 1)
    starts = [env.reset(seed=i)[0] for i, env in enumerate(envs)]
    batch.state = np.array([env.state for env in envs], dtype=float)
    np.testing.assert_array_equal(batch.state.astype(np.float32), np.array(starts))
    # random actions, biased so that every branch is exercised: half the cars pump energy (push along v,
    # which reaches the goal), the other half mostly push left (which hits the left wall)
    pumping = np.arange(n_envs) < n_envs // 2
    alive = np.ones(n_envs, bool)
    hit_wall = reached = 0
    for _ in range(n_steps):
        policy = np.where(pumping, np.where(batch.state[:, 1] >= 0, 2, 0), 0)
        actions = np.where(rng.random(n_envs) < 0.3, rng.integers(0, 3, n_envs), policy)
        states, rewards, terminated = batch.step(actions)
        for i, env in enumerate(envs):
            if not alive[i]:
                continue
            obs, reward, term, trunc, _ = env.step(int(actions[i]))
            assert tuple(states[i]) == tuple(np.asarray(env.state, dtype=float))  # exactly, float64
            np.testing.assert_array_equal(states[i].astype(np.float32), obs)
            assert rewards[i] == reward and terminated[i] == term and not trunc
            hit_wall += states[i, 0] == mc.MIN_POSITION
            if term:
                alive[i] = False
                reached += 1
    assert hit_wall > 0 and reached > 0


def test_batch_reset_only_touches_masked_runs():
    env = mc.BatchMountainCar(4, 0)
    env.reset()
    env.step(np.array([2, 2, 0, 0]))
    before = env.state.copy()
    after = env.reset(np.array([True, False, False, True]))
    np.testing.assert_array_equal(after[1:3], before[1:3])
    assert np.all(after[[0, 3], 1] == 0)


# ---------------------------------------------------------------------------------------------- training loops


def _pump_features(obs):
    """φ(s) = (v < 0, ½, v ≥ 0): with w = I the greedy action pushes along the velocity (energy pumping)."""
    v = np.asarray(obs)[..., 1]
    return np.stack([(v < 0) * 1.0, np.full_like(v, 0.5), (v >= 0) * 1.0], axis=-1)


def test_greedy_evaluation_equals_a_direct_gymnasium_rollout():
    returns = mc.greedy_evaluation(np.eye(3), _pump_features, episodes=5, seed=3)
    env = gym.make("MountainCar-v0")
    expected = []
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(2 if obs[1] >= 0 else 0)
            total += r
            done = term or trunc
        expected.append(total)
        obs, _ = env.reset()
    np.testing.assert_array_equal(returns, expected)
    assert np.all((returns > -200) & (returns < -80))  # energy pumping reaches the goal in ~100-120 steps


REFERENCES = dict(
    rbf_features=F.rbf_features, q_values=L.q_values, epsilon_greedy=epsilon_greedy, sarsa_update=L.sarsa_update
)


def _run(calls, seeds=(4,), episodes=15, **kwargs):
    centers, widths = mc.learning_check_features()
    return mc.run_sarsa(
        calls, seeds=seeds, episodes=episodes, centers=centers, widths=widths, alpha=0.5, max_steps=1000, **kwargs
    )


def test_run_sarsa_with_references_learns_and_is_reproducible():
    steps = _run(mc.local_steps(**REFERENCES))
    assert steps.shape == (1, 15) and steps[0, 0] > 300 and steps[0, -5:].mean() < 250
    np.testing.assert_array_equal(_run(mc.local_steps(**REFERENCES)), steps)


def test_runs_stepped_together_are_the_runs_alone():
    together = _run(mc.local_steps(**REFERENCES), seeds=(4, 5), episodes=6)
    alone = np.concatenate([_run(mc.local_steps(**REFERENCES), seeds=(seed,), episodes=6) for seed in (4, 5)])
    np.testing.assert_array_equal(together, alone)


def test_the_graders_run_through_the_wire_is_the_local_one():
    """The check's numbers (loop here, functions behind the wire, Generators built there) = the preview's."""
    student = LocalStudent(REFERENCES)
    remote = mc.learning_check_run(student_steps(student), seeds=(0, 1), episodes=4)
    np.testing.assert_array_equal(remote, mc.learning_check(*REFERENCES.values(), seeds=(0, 1), episodes=4))


def _last_tie(q, epsilon, rng):  # a correct greedy choice that breaks ties differently from the reference
    return int(np.flatnonzero(q == q.max())[-1])


@pytest.mark.parametrize("epsilon_greedy", [epsilon_greedy, _last_tie])
def test_a_verified_run_is_the_lockstep_run_of_a_correct_student(epsilon_greedy):
    """The grader's run (the references' steps, the student's values compared, the student's choice at ties)
    gives the steps the student's own functions give in lock step, in far fewer round trips."""
    functions = {**REFERENCES, "epsilon_greedy": epsilon_greedy}
    batches = []

    def counted(*batch):
        follows, weights = batch[4], batch[6]
        batches.append(len(follows))
        # the reference's weights go only with each run's first step of a batch: the others chain the student's
        assert len(weights) == np.count_nonzero(~follows) <= 2
        return mc.local_steps(**functions)(*batch)

    lockstep = _run(mc.local_steps(**functions), seeds=(0, 1), episodes=6)
    verified = _run(counted, seeds=(0, 1), episodes=6, verify=True)
    np.testing.assert_array_equal(verified, lockstep)
    assert len(batches) < sum(batches) / 20  # most steps travel in batches of many


def test_a_verified_run_stops_at_the_first_value_that_differs():
    steps = _run(mc.local_steps(**REFERENCES), seeds=(0,), episodes=3)[0]
    goal = int(np.flatnonzero(steps < 1000)[0])  # the first episode that reaches the goal (not cut at 1000)

    def bootstraps_terminal(w, phi, a, r, phi_next, a_next, terminated, alpha, gamma):
        return L.sarsa_update(w, phi, a, r, phi_next, a_next, False, alpha, gamma)

    with pytest.raises(
        mc.LearningCheckError, match=rf"sarsa_update differs .* at episode {goal + 1}, step {steps[goal] + 1}$"
    ):
        _run(mc.local_steps(**{**REFERENCES, "sarsa_update": bootstraps_terminal}), seeds=(0,), verify=True)
    with pytest.raises(mc.LearningCheckError, match=r"epsilon_greedy with epsilon = 0 chose action 1, not a greedy"):
        _run(mc.local_steps(**{**REFERENCES, "epsilon_greedy": lambda q, e, rng: 1}), seeds=(0,), verify=True)
    with pytest.raises(mc.LearningCheckError, match=r"q_values differs from the reference .* at episode 1, step 1$"):
        _run(mc.local_steps(**{**REFERENCES, "q_values": lambda w, phi: w @ phi + 1e-3}), seeds=(0,), verify=True)
    with pytest.raises(ValueError, match="epsilon = 0"):
        _run(mc.local_steps(**REFERENCES), verify=True, epsilon=0.1)


def test_run_sarsa_uses_the_plugged_functions_and_stops_on_divergence():
    calls = {"rbf": 0, "q": 0, "eps": 0, "update": 0}

    def rbf(s, c, w):
        calls["rbf"] += 1
        return F.rbf_features(s, c, w)

    def q(w, phi):
        calls["q"] += 1
        return L.q_values(w, phi)

    def eps(qv, e, rng):
        calls["eps"] += 1
        return epsilon_greedy(qv, e, rng)

    def exploding_update(w, phi, a, r, phi_next, a_next, term, alpha, gamma):
        calls["update"] += 1
        return w * 1e300 + 1.0  # 1, then 1e300, then inf on the third step

    steps = _run(mc.local_steps(rbf, q, eps, exploding_update), seeds=(0,), episodes=4)
    np.testing.assert_array_equal(steps, [[1000] * 4])  # diverged: every episode counts max_steps
    assert calls["update"] == 3 and calls["rbf"] == calls["q"] == calls["eps"] == 4


def test_a_run_stops_at_its_step_budget():
    calls = []

    def stay(q, epsilon, rng):  # no push: never reaches the goal
        calls.append(1)
        return 1

    steps = _run(
        mc.local_steps(F.rbf_features, L.q_values, stay, L.sarsa_update), seeds=(0,), episodes=5, max_total_steps=1500
    )
    np.testing.assert_array_equal(steps, [[1000] * 5])
    assert len(calls) == 1 + 1000 + 1 + 500  # episode 1 (1000 steps and its last action), episode 2 cut at 500


@pytest.mark.parametrize("update", [lambda w, *args: w, lambda w, *args: np.zeros_like(w)])
def test_a_run_whose_weights_do_not_change_stops_after_its_first_episode(update):
    steps = _run(mc.local_steps(F.rbf_features, L.q_values, epsilon_greedy, update), seeds=(0,), episodes=5)
    assert steps[0, 0] <= 1000 and np.all(steps[0, 1:] == 1000)


@pytest.mark.parametrize(
    "wrong, message",
    [
        (
            dict(rbf_features=lambda s, c, w: np.zeros(3), q_values=lambda w, phi: np.zeros(3)),
            r"rbf_features returned.*expected shape \(64,\), got shape \(3,\)",
        ),
        (
            dict(q_values=lambda w, phi: None, epsilon_greedy=lambda q, e, rng: 0),
            r"q_values returned.*expected a real array of shape \(3,\), got None",
        ),
        (
            dict(epsilon_greedy=lambda q, e, rng: 1.0),
            r"epsilon_greedy returned.*expected an int action in 0..2, got 1.0",
        ),
        (dict(epsilon_greedy=lambda q, e, rng: 3), r"expected an int action in 0..2, got 3"),
        (
            dict(sarsa_update=lambda w, *args: w[0]),
            r"sarsa_update returned.*expected shape \(3, 64\), got shape \(64,\)",
        ),
    ],
)
def test_a_value_of_the_wrong_kind_says_which_function_returned_it(wrong, message):
    with pytest.raises(mc.LearningCheckError, match=message):
        _run(mc.local_steps(**{**REFERENCES, **wrong}), seeds=(0,), episodes=2)


def test_learning_check_passes_with_references_and_fails_with_one_width_for_both_dimensions():
    cfg = mc.LEARNING_CHECK
    steps = mc.learning_check(F.rbf_features, L.q_values, epsilon_greedy, L.sarsa_update)
    assert steps.shape == (len(cfg.seeds), cfg.episodes)
    committed = json.loads((ROOT / "data" / "bench" / "input_space.json").read_text())["figures"]
    recorded = next(f["value"] for f in committed if f["name"].startswith("ex1 q5 learning check, references: mean"))
    assert mc.learning_statistic(steps) == pytest.approx(recorded, abs=0.05)  # `rlcourse bench input_space`'s figure
    assert np.all(steps[:, -cfg.last :].mean(axis=1) < 0.8 * cfg.threshold)  # every seed, with margin
    assert steps.sum(axis=1).max() < 0.6 * cfg.max_total_steps

    def one_width(states, centers, widths):  # a catalogued mistake: σ of the position for both dimensions
        d = np.asarray(states)[..., None, :] - centers
        return np.exp(-0.5 * np.sum(d**2, axis=-1) / widths[0] ** 2)

    wrong = mc.learning_check(one_width, L.q_values, epsilon_greedy, L.sarsa_update, seeds=(0,), episodes=10)
    assert mc.learning_statistic(wrong) > cfg.threshold


def test_batch_training_learns_and_is_reproducible():
    result = mc.train_sarsa_lambda(6, 30, seed=0)
    steps = result.steps
    assert steps.shape == (6, 30) and result.weights.shape == (6, 3, 436)
    assert steps[:, 0].mean() > 300 and steps[:, -10:].mean() < 160
    np.testing.assert_array_equal(mc.learning_curves(6, 30, 0), steps)
    assert not np.array_equal(mc.learning_curves(6, 30, 1), steps)


def test_learning_curves_blocks_do_not_depend_on_processes(monkeypatch):
    monkeypatch.setattr(mc, "BLOCK_RUNS", 2)
    one = mc.learning_curves(5, 4, 0)
    assert one.shape == (5, 4)
    np.testing.assert_array_equal(mc.learning_curves(5, 4, 0, n_jobs=2), one)


def test_tabular_three_by_three_learns_far_worse_than_rbf():
    table = F.FeatureMap.grid(mc.LOW, mc.HIGH, 3, kind="tabular")
    tab = mc.learning_curves(4, 10, 0, features=table, max_steps=3000)
    rbf = mc.learning_curves(4, 10, 0)
    assert tab[:, -5:].mean() > 3 * rbf[:, -5:].mean()


def test_plain_sarsa_lambda_loop_learns_like_the_batch():
    env = mc.make_env(max_episode_steps=10_000)
    plain = mc.train_sarsa_lambda_plain(env, episodes=30, seed=0)
    assert plain.steps.shape == (1, 30) and plain.steps[0, 0] > 300 and plain.steps[0, -10:].mean() < 160


def test_greedy_policy_after_training_reaches_the_goal():
    result = mc.train_sarsa_lambda(2, 60, seed=0)
    returns = mc.greedy_evaluation(result.weights[0], result.features, episodes=10, seed=100)
    assert returns.mean() > -150


# ---------------------------------------------------------------------------------------------- plots


def test_plots_return_figures_with_the_right_content():
    from matplotlib.figure import Figure

    from rlcourse.input_space import plots

    fmap = F.FeatureMap.grid(mc.LOW, mc.HIGH, 4, 0.8)
    fig = plots.plot_basis_functions(fmap, mc.LOW, mc.HIGH)
    assert isinstance(fig, Figure) and len(fig.axes) == 3  # map, its colour bar, the cut
    assert len(fig.axes[0].patches) == fmap.n_features  # one 1σ ellipse per basis function

    pump = (np.eye(3), _pump_features)
    fig = plots.plot_greedy_policy({"pump": pump}, mc.LOW, mc.HIGH, resolution=20)
    greedy = np.asarray(fig.axes[0].collections[0].get_array()).reshape(20, 20)
    v = np.linspace(mc.LOW[1], mc.HIGH[1], 20)
    np.testing.assert_array_equal(greedy, np.where(v >= 0, 2, 0)[:, None].repeat(20, axis=1))

    w = np.array([[-3.0, -1.0, -2.0, -5.0]] * 3)
    fig = plots.plot_cost_to_go(
        {"a": (w, fmap.__class__(fmap.centers[:4], fmap.widths, "tabular"))},
        mc.LOW,
        mc.HIGH,
        three_d=False,
        resolution=10,
    )
    cost = np.asarray(fig.axes[0].collections[0].get_array())
    assert set(np.unique(cost)) <= {1.0, 2.0, 3.0, 5.0}

    steps = np.array([[300, 200, 150], [500, 250, 120]])
    fig = plots.plot_learning_curves({"x": steps}, band="std", reference=(140, "S&B"))
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), steps.mean(axis=0))


def test_a_hopeless_pace_gives_up_early_with_the_numbers():
    from rlcourse.input_space.mountain_car import LearningCheckError, _keep_pace

    _keep_pace(4.9, 1, 1.0)  # the first 5 s are never judged
    _keep_pace(6.0, 6_000, 80.0)  # 1 ms a step: a passing run fits
    with pytest.raises(
        LearningCheckError,
        match=r"2 steps of the runs took 6 s; at this pace the 7000 steps a "
        r"passing run takes would need 21000 s \(the check has 80 s",
    ):
        _keep_pace(6.0, 2, 80.0)


def test_ex1_q5_tells_a_flooding_learner_it_is_too_slow_long_before_its_time_limit(course, ex1_solution, tmp_path):
    # q_values that prints a million lines a call answers right, at ~1 s a call: the check stops it within seconds
    from conftest import with_answer, write_nb

    from rlcourse.grading.engine import grade_notebook

    flood = "def q_values(weights, phi):\n    for i in range(10**6):\n        print(i)\n    return weights @ phi"
    nb = write_nb(tmp_path / "ex1.ipynb", with_answer(ex1_solution, "ex1-q2-answer", flood))
    result = grade_notebook("ex1", nb, questions=["q5"], course=course, isolation="preferred")
    q5 = result.questions[0]
    assert q5.points == 0 and "far too slow to learn in time" in q5.message, q5.message


def test_a_batch_chains_each_runs_own_values_after_its_first_step():
    """probes.sarsa_steps: a step that follows gets the previous step's own weights, features and action."""
    from rlcourse.grading.probes import sarsa_steps

    seen = []

    def update(w, phi, a, r, phi_next, a_next, terminated, alpha, gamma):
        seen.append((w.copy(), phi.copy(), a))
        w += 1.0  # written in place: the value already given for the previous step must not change
        return w

    centers, widths = mc.learning_check_features()
    obs = np.array([[-0.5, 0.0], [-0.49, 0.001], [-0.48, 0.002]], dtype=np.float32)
    w0, phi0 = np.zeros((3, 64)), np.full(64, 0.5)
    values = sarsa_steps(
        F.rbf_features,
        L.q_values,
        lambda q, e, rng: 2,
        update,
        obs,
        np.full(3, -1.0),
        np.zeros(3, bool),
        np.ones(3, bool),
        np.array([False, True, True]),
        np.arange(3),
        w0[None],
        phi0[None],
        np.array([1]),
        centers,
        widths,
        0.0,
        0.5,
        1.0,
    )
    assert [float(v[3][0, 0]) for v in values] == [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(seen[1][0], values[0][3])  # step 1 starts from step 0's own update
    np.testing.assert_array_equal(seen[1][1], values[0][0])  # ... and its own features
    assert seen[0][2] == 1 and seen[1][2] == 2  # the given action, then step 0's own
