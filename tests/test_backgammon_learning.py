"""Backgammon: Tesauro's encoding, the V-network, TD(λ), self-play training, opponents, the env."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.backgammon import board as B
from rlcourse.backgammon import rules as R
from rlcourse.backgammon.agents import NetAgent, PubevalAgent, RandomAgent, is_race, pubeval_inputs
from rlcourse.backgammon.board import make_board
from rlcourse.backgammon.encoding import encode, encode_batch
from rlcourse.backgammon.evaluate import evaluate, play_game, wilson_interval
from rlcourse.backgammon.fast import encode_into, forward_into, td_lambda_step
from rlcourse.backgammon.train import train_self_play
from rlcourse.backgammon.vnet import VNet, choose_move, td_delta, td_lambda_update


# ---------------------------------------------------------------- encoding
def test_encoding_of_the_start():
    x = encode(B.initial_board(), 0)
    assert x.shape == (198,) and x.dtype == np.float32
    expect = np.zeros(198, dtype=np.float32)
    for p, units in {6: [1, 1, 1, 1], 8: [1, 1, 1, 0], 13: [1, 1, 1, 1], 24: [1, 1, 0, 0]}.items():
        expect[4 * (p - 1) : 4 * p] = units  # player 0
        expect[98 + 4 * (24 - p) : 98 + 4 * (25 - p)] = units  # player 1's mirror point 25 - p
    expect[196] = 1
    np.testing.assert_array_equal(x, expect)
    assert encode(B.initial_board(), 1)[196:].tolist() == [0, 1]


def test_encoding_of_bar_off_blots_and_stacks():
    b = make_board({3: 15}, {7: 1, 20: 4}, bar1=2)  # player 1: 2 on bar, 8 off
    x = encode(b, 1)
    np.testing.assert_array_equal(x[8:12], [1, 1, 1, 6.0])  # 15 checkers: (15-3)/2 = 6
    np.testing.assert_array_equal(x[98 + 24 : 98 + 28], [1, 0, 0, 0])  # a blot on point 7
    np.testing.assert_array_equal(x[98 + 76 : 98 + 80], [1, 1, 1, 0.5])  # 4 on point 20
    assert x[96] == 0 and x[97] == 0 and x[194] == 1.0 and x[195] == pytest.approx(8 / 15)
    b = make_board({1: 2}, {24: 1}, bar0=1)
    x = encode(b, 0)
    assert x[96] == 0.5 and x[97] == pytest.approx(12 / 15) and x[195] == pytest.approx(14 / 15)
    assert x.sum() == pytest.approx(2 + 0.5 + 12 / 15 + 1 + 14 / 15 + 1)


def test_compiled_encoding_equals_the_reference():
    boards = np.array([s for s, _ in R.random_positions(500, np.random.default_rng(0))], dtype=np.int8)
    for player in (0, 1):
        ref = encode_batch(boards, player)
        np.testing.assert_array_equal(encode_into(boards, player, np.empty_like(ref)), ref)


# ---------------------------------------------------------------- network and TD(λ)
def _value64(params, x):
    W1, b1, w2, b2 = (np.asarray(p, dtype=np.float64) for p in params)
    h = 1 / (1 + np.exp(-(W1 @ x + b1)))
    return 1 / (1 + np.exp(-(w2 @ h + b2[0])))


def test_gradient_matches_finite_differences():
    net = VNet(seed=3, scale=0.5)
    x = encode(R.random_positions(30, np.random.default_rng(1))[-1][0], 1).astype(np.float64)
    grads = net.grads(x)
    params = [p.astype(np.float64) for p in net.params]
    rng = np.random.default_rng(0)
    for k, p in enumerate(params):
        for idx in [tuple(rng.integers(s) for s in p.shape) for _ in range(5)]:
            plus = [q.copy() for q in params]
            minus = [q.copy() for q in params]
            plus[k][idx] += 1e-6
            minus[k][idx] -= 1e-6
            numeric = (_value64(plus, x) - _value64(minus, x)) / 2e-6
            assert grads[k][idx] == pytest.approx(numeric, rel=1e-3, abs=1e-7)


def test_compiled_forward_equals_numpy():
    net = VNet(seed=1, scale=0.5)
    X = encode_batch(np.array([s for s, _ in R.random_positions(64, np.random.default_rng(2))]), 0)
    h, v = net.forward(X)
    h2, v2 = np.empty_like(h), np.empty_like(v)
    forward_into(net.theta, X, net.n_hidden, h2, v2)
    np.testing.assert_allclose(h2, h, atol=1e-6)
    np.testing.assert_allclose(v2, v, atol=1e-6)
    assert np.all((v > 0) & (v < 1))


def test_td_lambda_update_by_hand_and_pure():
    params = [np.array([1.0, 2.0]), np.array([[0.5]])]
    traces = [np.array([0.1, -0.2]), np.array([[1.0]])]
    grads = [np.array([1.0, 0.0]), np.array([[2.0]])]
    keep = [a.copy() for a in params + traces + grads]
    new_p, new_e = td_lambda_update(params, traces, grads, delta=0.5, alpha=0.1, gamma=0.9, lam=0.5)
    np.testing.assert_allclose(new_e[0], [0.45 * 0.1 + 1.0, 0.45 * -0.2])  # γλ e + ∇V
    np.testing.assert_allclose(new_e[1], [[0.45 + 2.0]])
    np.testing.assert_allclose(new_p[0], [1.0 + 0.05 * 1.045, 2.0 + 0.05 * -0.09])  # θ + α δ e
    np.testing.assert_allclose(new_p[1], [[0.5 + 0.05 * 2.45]])
    for a, b in zip(params + traces + grads, keep):
        np.testing.assert_array_equal(a, b)  # inputs untouched


def test_compiled_td_step_equals_the_list_update():
    net = VNet(seed=4, scale=0.5)
    x = encode(B.initial_board(), 0)
    h, v = net.forward(x[None])
    traces = [np.random.default_rng(0).normal(size=p.shape).astype(np.float32) for p in net.params]
    new_p, new_e = td_lambda_update(net.params, traces, net.grads(x), 0.3, 0.1, 1.0, 0.7)
    e = np.concatenate([t.ravel() for t in traces])
    theta = net.theta.copy()
    td_lambda_step(theta, e, x, h[0], float(v[0]), 0.3, 0.1, 0.7, net.n_hidden)
    np.testing.assert_allclose(theta, np.concatenate([p.ravel() for p in new_p]), atol=1e-6)
    np.testing.assert_allclose(e, np.concatenate([t.ravel() for t in new_e]), atol=1e-6)


def test_td_delta_and_choose_move():
    assert td_delta(0.4, 0.7, 1.0, False) == pytest.approx(0.3)
    assert td_delta(0.4, 0.7, 1.0, True) == pytest.approx(0.6)
    assert td_delta(0.4, 0.7, 0.0, True) == pytest.approx(-0.4)
    assert choose_move(np.array([0.2, 0.9, 0.5]), 0) == 1
    assert choose_move(np.array([0.2, 0.9, 0.5]), 1) == 0


# ---------------------------------------------------------------- self-play training
def test_training_is_seeded_and_checkpointed(tmp_path):
    a, b = VNet(seed=0), VNet(seed=0)
    log = train_self_play(a, 30, seed=5, progress=False, checkpoint_every=10, checkpoint_dir=tmp_path)
    train_self_play(b, 30, seed=5, progress=False)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert log.games == 30 and log.plies > 30 * 20 and len(log.checkpoints) == 3
    np.testing.assert_array_equal(VNet.load(log.checkpoints[-1]).theta, a.theta)
    assert not np.array_equal(a.theta, VNet(seed=0).theta)


def test_pluggable_functions_reproduce_the_fast_path():
    """The list-based reference functions drive the same loop to the same weights."""
    a, b = VNet(seed=1), VNet(seed=1)
    train_self_play(a, 3, seed=9, progress=False)
    train_self_play(
        b,
        3,
        seed=9,
        progress=False,
        encode_fn=encode,
        update_fn=td_lambda_update,
        delta_fn=td_delta,
        choose_fn=choose_move,
    )
    np.testing.assert_allclose(a.theta, b.theta, atol=2e-5)


def test_a_short_self_play_run_beats_random():
    net = VNet(seed=0)
    before = evaluate(NetAgent(net.copy()), RandomAgent(), 200, seed=1)
    train_self_play(net, 2000, seed=0, progress=False)  # ~10 s; 85.5 % after these 2000 games
    after = evaluate(NetAgent(net), RandomAgent(), 200, seed=1)
    assert before.win_rate < 0.65 and after.win_rate >= 0.80, (before, after)


# ---------------------------------------------------------------- opponents and evaluation
def test_pubeval_inputs_by_hand():
    b = make_board({25 - 1: 1, 6: 5, 5: 3}, {3: 1, 20: 2}, bar1=1)  # mover = player 0 (relative = absolute)
    x = pubeval_inputs(b[None])[0]
    j = lambda point: 5 * (25 - point - 1)  # noqa: E731  group of the mover's point
    np.testing.assert_array_equal(x[j(24) : j(24) + 5], [0, 1, 0, 0, 0])
    np.testing.assert_array_equal(x[j(6) : j(6) + 5], [0, 0, 1, 0, 1.0])
    np.testing.assert_array_equal(x[j(5) : j(5) + 5], [0, 0, 1, 1, 0])
    np.testing.assert_array_equal(x[j(3) : j(3) + 5], [1, 0, 0, 0, 0])
    np.testing.assert_array_equal(x[j(20) : j(20) + 5], [0, 0, 0, 0, 0])  # -2: no unit in pubeval
    assert x[120] == 0.5 and x[121] == pytest.approx(6 / 15) and x.sum() == pytest.approx(6.9)


def test_race_detection():
    assert not is_race(B.initial_board())
    assert is_race(make_board({3: 15}, {20: 15}))
    assert not is_race(make_board({3: 14}, {20: 15}, bar0=1))
    assert not is_race(make_board({3: 15}, {2: 1, 20: 14}))


def test_pubeval_beats_random_and_evaluation_is_seeded():
    r1 = evaluate(PubevalAgent(), RandomAgent(), 200, seed=3)
    r2 = evaluate(PubevalAgent(), RandomAgent(), 200, seed=3)
    assert r1 == r2 and r1.win_rate >= 0.95 and r1.points_per_game > 1.5
    assert r1.ci95[0] < r1.win_rate < r1.ci95[1]


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.2775, abs=1e-4)


def test_gnubg_agent_plays_gnubgs_best_move():
    pytest.importorskip("gnubg")
    import gnubg

    from rlcourse.backgammon.agents import GnubgAgent
    from rlcourse.backgammon.gnubg_ref import apply_gnubg_move

    agent, ci, ec = GnubgAgent("expert"), gnubg.cube_info(), gnubg.eval_context(0, 0, 1, 0, 0.0)
    rng = np.random.default_rng(8)
    checked = 0
    for state, player in R.random_positions(120, rng)[::2]:
        dice = R.roll(rng)
        board = np.array(state, dtype=np.int8)
        options = R.afterstates(board, dice, player)
        best = gnubg.find_best_moves(B.to_gnubg(board, player), ci, ec, dice)
        if len(options) < 2 or len(best[0]["move"]) % 2 or best[0]["score"] - best[1]["score"] < 1e-3:
            continue  # bear-off tuples, near ties
        pos, _, _ = apply_gnubg_move(B.relative(board, player), best[0]["move"])
        assert np.array_equal(options[agent(board, dice, player, options)], B.relative(np.array(pos), player))
        checked += 1
    assert checked >= 30


def test_play_game_records_a_legal_history():
    winner, points, history = play_game(RandomAgent(1), RandomAgent(2), np.random.default_rng(0), record=True)
    assert winner in (0, 1) and points in (1, 2, 3) and len(history) > 10
    for (board, player, dice, k), nxt in zip(history, history[1:]):
        assert np.array_equal(R.afterstates(board, dice, player)[k], nxt[0])


# ---------------------------------------------------------------- the environment
def test_env_passes_the_checker_and_plays_to_the_end():
    env = gym.make("rlcourse/Backgammon-v0")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=0)
    assert obs.shape == (198,) and info["action_mask"].sum() == len(info["afterstates"])
    rewards, steps, done = 0.0, 0, False
    while not done:
        obs, r, done, truncated, info = env.step(int(np.flatnonzero(info["action_mask"])[-1]))
        rewards += r
        steps += 1
    assert rewards in (0.0, 1.0) and steps > 5 and info["points"] in (1, 2, 3)


def test_env_against_named_opponents(tmp_path):
    path = tmp_path / "net.npz"
    VNet(seed=2).save(path)
    for opponent in ("pubeval", str(path)):
        env = gym.make("rlcourse/Backgammon-v0", opponent=opponent)
        obs, info = env.reset(seed=1)
        done = False
        while not done:
            obs, r, done, _, info = env.step(0)
        assert r in (0.0, 1.0)
    with pytest.raises(ValueError):
        gym.make("rlcourse/Backgammon-v0", opponent="nobody")
