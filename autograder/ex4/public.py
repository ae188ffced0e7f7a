"""Public checks of ex4 (shipped to students). The references run here, in the checker's process."""

import numpy as np

from rlcourse.dqn.check import (
    EVAL_EPISODES,
    LEARNING_CONFIG,
    LEARNING_SEEDS,
    REFERENCE_SOLVED,
    SOLVED_THRESHOLD,
    learning_check,
    student_pieces,
)
from rlcourse.dqn.core import double_dqn_targets, dqn_loss, dqn_targets, linear_epsilon
from rlcourse.grading.checks import check, expect, expect_array, expect_close
from rlcourse.grading.probes import dqn_loss_probe
from rlcourse.grading.wire import student_ref

TORCH_TOL = dict(atol=1e-5, rtol=1e-4)  # float32 networks
KEYS = ["action", "next_obs", "obs", "reward", "terminated"]


# ---------------------------------------------------------------- q1 ReplayBuffer
# The buffer is the student's object in their process; the transitions, the pushes and every comparison are here.


def transition_rows(n: int, obs_dim: int, n_actions: int = 3) -> dict[str, np.ndarray]:
    """Transitions 0 … n−1, each recognisable from any of its fields: obs = k + (0, 0.1, 0.2, …)."""
    k = np.arange(n)
    obs = k[:, None] + 0.1 * np.arange(obs_dim)[None, :]
    return {
        "obs": obs.astype(np.float32),
        "action": (k % n_actions).astype(np.int64),
        "reward": (0.5 * k).astype(np.float32),
        "next_obs": (obs + 1000.0).astype(np.float32),
        "terminated": (k % 3 == 0),
    }


def new_buffer(student, capacity, n_push, seed=0, obs_dim=4):
    """``ReplayBuffer(capacity, obs_dim, seed)`` after ``n_push`` pushes of :func:`transition_rows`, and
    ``len(buffer)`` after each push."""
    rows = transition_rows(n_push, obs_dim)
    buffer = student.instance("ReplayBuffer", capacity, obs_dim, seed)
    lengths = []
    for i in range(n_push):
        buffer.push(
            rows["obs"][i],
            int(rows["action"][i]),
            float(rows["reward"][i]),
            rows["next_obs"][i],
            bool(rows["terminated"][i]),
        )
        lengths.append(buffer.len())
    return buffer, lengths


def _trace(student, capacity, n_push, sample_size, seed=0, obs_dim=4):
    buffer, lengths = new_buffer(student, capacity, n_push, seed, obs_dim)
    return lengths, buffer.sample(sample_size)


def _which(got, n, obs_dim=4):
    """The transition number k of every row of a ``sample(n)``, after checking each row is one genuine transition."""
    call = f"buffer.sample({n})"
    expect(
        isinstance(got, dict),
        f"sample returned {type(got).__name__}, not a dict of arrays",
        call=call,
        hint='return a dict with the keys "obs", "action", "reward", "next_obs", "terminated"',
    )
    missing = [k for k in KEYS if k not in got]
    expect(
        not missing,
        f"the sampled dict has the keys {sorted(map(str, got))}; missing {missing}",
        call=call,
        hint='return a dict with the keys "obs", "action", "reward", "next_obs", "terminated"',
    )
    shapes = {k: (n, obs_dim) if k.endswith("obs") else (n,) for k in KEYS}
    expect(
        all(isinstance(got[k], np.ndarray) and got[k].shape == shapes[k] and got[k].dtype.kind in "biuf" for k in KEYS),
        f"expected numeric arrays obs, next_obs of shape ({n}, {obs_dim}) and action, reward, terminated of "
        f"shape ({n},); got " + ", ".join(f"{k} {getattr(got[k], 'shape', type(got[k]).__name__)}" for k in KEYS),
        call=call,
        hint="stack the sampled transitions field by field: obs[idx], action[idx], ...",
    )
    empty = np.all(got["obs"] == 0, axis=1) & np.all(got["next_obs"] == 0, axis=1)
    expect(
        not empty.any(),
        f"{int(empty.sum())} of {n} sampled transitions are all zeros: slots that were never written",
        call=call,
        hint="draw indices from the filled part only, rng.integers(0, len(self), size=batch_size)",
    )
    k = np.rint(got["obs"][:, 0]).astype(int)
    rows = transition_rows(max(int(k.max()) + 1, 1), obs_dim)
    genuine = bool(k.min() >= 0) and all(np.allclose(got[key], rows[key][k], atol=1e-4) for key in KEYS)
    expect(
        genuine,
        "the sampled fields do not belong together: a row's action, reward, next_obs or terminated is "
        "not the one pushed with its obs",
        call=call,
        hint="use the same indices for every field of a sample",
    )
    return k


@check("q1", "len counts the pushes up to the capacity")
def buffer_len(student):
    _, lengths = new_buffer(student, capacity=5, n_push=8)
    expect_array(
        lengths,
        np.minimum(np.arange(1, 9), 5),
        call="len(buffer) after each of 8 pushes, capacity 5",
        hint="len is the number of stored transitions: it grows by one per push and stops at capacity",
    )


@check("q1", "sampling before the buffer is full: only what was pushed")
def buffer_partial(student):
    k = _which(_trace(student, capacity=10, n_push=3, sample_size=300)[1], 300)
    expect(
        set(k.tolist()) == {0, 1, 2},
        f"after 3 pushes into a buffer of capacity 10, 300 samples should "
        f"contain transitions 0, 1, 2 (and nothing else); they contain {sorted(set(k.tolist()))}",
        call="ReplayBuffer(10, 4, seed=0), 3 pushes, sample(300)",
        hint="draw indices from the filled part only, rng.integers(0, len(self), size=batch_size)",
    )


@check("q1", "a full buffer overwrites the oldest transitions", weight=2)
def buffer_overwrites(student):
    k = set(_which(_trace(student, capacity=5, n_push=12, sample_size=500)[1], 500).tolist())
    expect(
        k == set(range(7, 12)),
        f"after 12 pushes into a buffer of capacity 5 the samples should be the last "
        f"5 transitions 7-11; they are {sorted(k)}",
        call="ReplayBuffer(5, 4, seed=0), 12 pushes, sample(500)",
        hint="write at position (number pushed) % capacity, so that a full buffer replaces the oldest "
        "transition instead of refusing new ones",
    )


@check("q1", "sampling uses the buffer's own seeded Generator")
def buffer_seeded(student):
    """Two buffers with seed 3 built one after the other, then sampled in turn: with their own Generators they
    draw the same transitions; from numpy's global RNG (seeded or not) the second draws the next numbers."""
    (a, _), (b, _), (c, _) = (new_buffer(student, capacity=20, n_push=20, seed=s) for s in (3, 3, 4))
    ka, kb, kc = (_which(buffer.sample(50), 50) for buffer in (a, b, c))
    expect(
        len(set(ka.tolist())) > 5,
        f"50 samples of 20 transitions hold only {sorted(set(ka.tolist()))}",
        call="ReplayBuffer(20, 4, seed=3), 20 pushes, sample(50)",
        hint="draw the indices uniformly: self.rng.integers(0, len(self), size=batch_size)",
    )
    expect(
        np.array_equal(ka, kb),
        "two buffers with the same seed, sampled one after the other, drew different transitions",
        call="a = ReplayBuffer(20, 4, seed=3), b = ReplayBuffer(20, 4, seed=3), 20 pushes each, "
        "a.sample(50), then b.sample(50)",
        hint="create self.rng = np.random.default_rng(seed) in __init__ and sample with self.rng, not np.random.*",
    )
    expect(
        not np.array_equal(ka, kc),
        "buffers with seeds 3 and 4 sampled exactly the same transitions",
        call="ReplayBuffer(20, 4, seed=3) and ReplayBuffer(20, 4, seed=4), sample(50)",
        hint="pass the seed to np.random.default_rng(seed)",
    )


# ---------------------------------------------------------------- q2 dqn_targets


def _targets_case(seed, n=5, m=3, gamma=0.9):
    rng = np.random.default_rng(seed)
    terminated = np.zeros(n)
    terminated[1] = 1.0
    return rng.normal(size=n), rng.normal(size=(n, m)), terminated, gamma


def _tensors(student, name, *args):
    return student.run("rlcourse.grading.probes:call_with_tensors", student_ref(name), *args)


@check("q2", "y = r + gamma max_a' Q_target(s', a'), no bootstrap after termination")
def targets_basic(student):
    args = _targets_case(40)
    expect_array(
        _tensors(student, "dqn_targets", *args),
        dqn_targets(*args),
        call="5 transitions, 3 actions, the second one terminated, gamma 0.9 (torch float64 tensors)",
        hint="y = rewards + gamma * (1 - terminated) * next_q_target.max(dim=1).values: the max over the "
        "actions (dim 1), and a terminal s' has value 0",
    )


@check("q2", "termination switches the bootstrap off: all terminated y = r, none terminated y = r + gamma max")
def targets_terminal(student):
    r, q, _, gamma = _targets_case(41)
    for done, what in ((np.ones(len(r)), "all"), (np.zeros(len(r)), "none")):
        expect_array(
            _tensors(student, "dqn_targets", r, q, done, gamma),
            dqn_targets(r, q, done, gamma),
            call=f"5 transitions, {what} terminated, gamma 0.9 (torch tensors)",
            hint="multiply the bootstrap term gamma * max_a' Q_target(s', a') by (1 - terminated)",
        )


# ---------------------------------------------------------------- q3 double_dqn_targets


def _double_case(seed, n=6, m=4, gamma=0.95):
    rng = np.random.default_rng(seed)
    online, target = rng.normal(size=(n, m)), rng.normal(size=(n, m))
    terminated = (np.arange(n) == 2).astype(float)
    return rng.normal(size=n), online, target, terminated, gamma


@check("q3", "the online network selects a', the target network evaluates it", weight=2)
def double_basic(student):
    args = _double_case(50)
    expect_array(
        _tensors(student, "double_dqn_targets", *args),
        double_dqn_targets(*args),
        call="6 transitions, 4 actions, the third terminated, gamma 0.95 (torch float64 tensors)",
        hint="a' = next_q_online.argmax(dim=1); y = r + gamma (1 - terminated) next_q_target[j, a'_j] "
        "(gather); selecting a' with the target network gives plain DQN again",
    )


@check("q3", "the networks agree: the same y as DQN")
def double_agree(student):
    r, _, target, done, gamma = _double_case(51)
    expect_array(
        _tensors(student, "double_dqn_targets", r, target, target, done, gamma),
        dqn_targets(r, target, done, gamma),
        call="next_q_online = next_q_target (torch tensors)",
        hint="when both networks agree, double DQN is DQN",
    )


# ---------------------------------------------------------------- q4 dqn_loss


def _net_weights(rng, obs_dim=4, hidden=(8,), n_actions=3):
    sizes = [obs_dim, *hidden, n_actions]
    out = []
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        out += [rng.normal(size=(n_out, n_in)) / np.sqrt(n_in), 0.1 * rng.normal(size=n_out)]
    return out


def loss_case(seed, n=8, obs_dim=4, n_actions=3, gamma=0.9, n_terminal=2):
    rng = np.random.default_rng(seed)
    online, target = _net_weights(rng, obs_dim, (8,), n_actions), _net_weights(rng, obs_dim, (8,), n_actions)
    terminated = np.zeros(n, dtype=np.float32)
    terminated[:n_terminal] = 1.0
    batch = {
        "obs": rng.normal(size=(n, obs_dim)).astype(np.float32),
        "action": rng.integers(n_actions, size=n).astype(np.int64),
        "reward": rng.normal(size=n).astype(np.float32),
        "next_obs": rng.normal(size=(n, obs_dim)).astype(np.float32),
        "terminated": terminated,
    }
    return online, target, batch, gamma


def probe(student, case, shared=False):
    return student.run("rlcourse.grading.probes:dqn_loss_probe", student_ref("dqn_loss"), *case, shared=shared)


def reference(case, shared=False):
    return dqn_loss_probe(dqn_loss, *case, shared=shared)


_CALL = "dqn_loss(q_net, target_net, batch, gamma=0.9): MLP 4-8-3, 8 transitions (2 terminated)"


@check("q4", "the loss is 1/2 mean (y - Q(s, a | w))^2")
def loss_value(student):
    case = loss_case(60)
    expect_close(
        probe(student, case)["value"],
        reference(case)["value"],
        call=_CALL,
        hint="E = 0.5 * mean_j (y_j - Q(s_j, a_j | w))^2 with y from your dqn_targets on the target network",
        **TORCH_TOL,
    )


def expect_online_grads(got, want, call, hint=""):
    """One gradient per parameter of the online network, each the reference's (a loss that empties the network's
    parameters leaves fewer gradients: nothing to compare is a failure, not a pass)."""
    expect(
        len(got["online_grads"]) == len(want["online_grads"]),
        f"the online network has {len(got['online_grads'])} parameters after the loss, expected "
        f"{len(want['online_grads'])}",
        call=call,
        hint="compute the loss from the networks; do not change them",
    )
    for i, (g, w) in enumerate(zip(got["online_grads"], want["online_grads"])):
        expect_array(g, w, call=call + f": gradient of online parameter {i}", hint=hint, **TORCH_TOL)


@check("q4", "the gradient of w is the semi-gradient", weight=2)
def loss_gradient(student):
    case = loss_case(61)
    expect_online_grads(
        probe(student, case),
        reference(case),
        _CALL + ", loss.backward()",
        hint="pick Q(s, a | w) of the taken actions with q_net(obs).gather(1, action[:, None]) and "
        "compute the targets under torch.no_grad()",
    )


def expect_same_loss(got, want, call):
    """The student's loss value and online gradients equal the reference's: side properties pay only with them."""
    expect_close(
        got["value"],
        want["value"],
        call=call + ": the loss value",
        hint="E = 0.5 * mean_j (y_j - Q(s_j, a_j | w))^2",
        **TORCH_TOL,
    )
    expect_online_grads(
        got, want, call, hint="the semi-gradient: Q(s, a | w) of the taken actions, targets under torch.no_grad()"
    )


def touches_target(got) -> bool:
    """Whether the loss left a gradient on the target network's parameters."""
    return any(np.any(g != 0) for g in got["target_grads"])


def forward_pass_names(got, batch) -> list[str]:
    """What each forward pass of the online network was fed: "obs", "next_obs" or "other"."""
    return [
        next((k for k in ("obs", "next_obs") if x.shape == batch[k].shape and np.array_equal(x, batch[k])), "other")
        for x in got["forward_inputs"]
    ]


@check("q4", "the right loss, and no gradient reaches the target network")
def loss_target_frozen(student):
    case = loss_case(62)
    got = probe(student, case)
    expect_same_loss(got, reference(case), _CALL + " (target_net with requires_grad=True)")
    expect(
        not touches_target(got),
        "after loss.backward() the target network's parameters have gradients: the "
        "target y was computed with autograd recording",
        call=_CALL + " (target_net with requires_grad=True)",
        hint="compute target_net(next_obs) and y inside `with torch.no_grad():`",
    )


@check("q4", "the right loss, and only Q(s, a) of the taken actions is differentiated")
def loss_taken_only(student):
    case = loss_case(63)
    got = probe(student, case)
    expect_same_loss(got, reference(case), _CALL)
    action = case[2]["action"]
    for name, grad in zip(forward_pass_names(got, case[2]), got["output_grads"]):
        if name == "obs":
            mask = np.zeros_like(grad, dtype=bool)
            mask[np.arange(len(action)), action] = True
            expect(
                bool(np.all(grad[~mask] == 0)),
                "the loss has a gradient with respect to Q(s, a') of actions a' that were not taken",
                call=_CALL + ", dE/dQ(s, .) of q_net(obs)",
                hint="regress only the taken action's Q-value: q_net(obs).gather(1, action[:, None]).squeeze(1), "
                "not the max over actions",
            )
        else:
            expect(
                bool(np.all(grad == 0)),
                f"the loss is differentiated through q_net({name}): the bootstrap target must be a constant",
                call=_CALL,
                hint="evaluate Q(s', .) with target_net under torch.no_grad()",
            )


# ---------------------------------------------------------------- q5 linear_epsilon

_EPS_HINT = "epsilon = start + (end - start) * min(step / duration, 1)"


@check("q5", "linear from start to end over duration steps")
def epsilon_linear(student):
    for step in (0, 250, 500, 999):
        expect_close(
            student.linear_epsilon(step, 1.0, 0.05, 1000),
            linear_epsilon(step, 1.0, 0.05, 1000),
            call=f"linear_epsilon({step}, 1.0, 0.05, 1000)",
            hint=_EPS_HINT,
        )


@check("q5", "equal to end from duration on", weight=2)
def epsilon_end(student):
    for step in (1000, 1500, 10_000):
        expect_close(
            student.linear_epsilon(step, 1.0, 0.05, 1000),
            0.05,
            call=f"linear_epsilon({step}, 1.0, 0.05, 1000)",
            hint="epsilon reaches end exactly at step = duration and stays there (clip the fraction at 1)",
        )


# ---------------------------------------------------------------- q6 learning CartPole


@check("q6", "your pieces solve CartPole-v1 for a majority of seeds")
def learns(student):
    """The loop, CartPole, the networks, the optimiser and the evaluations run here; only the student's
    ReplayBuffer (its object), dqn_loss (its gradient per update) and linear_epsilon run in their process."""
    args = _targets_case(70)
    expect_array(
        _tensors(student, "dqn_targets", *args),
        dqn_targets(*args),
        call="dqn_targets on 5 transitions, 3 actions, the second terminated, gamma 0.9, before training",
        hint="q6 learns with your dqn_loss and the dqn_targets it calls: make q2 pass first",
    )
    # the loop applies whatever gradient dqn_loss gives: it must be the DQN semi-gradient, not another learner's
    case = loss_case(71)
    expect_same_loss(probe(student, case), reference(case), _CALL + ", before training")
    pieces, cfg = student_pieces(student), LEARNING_CONFIG
    solved, failed, lines = 0, 0, []
    need = len(LEARNING_SEEDS) // 2 + 1
    for seed in LEARNING_SEEDS:
        s = learning_check(**pieces, seeds=[seed])["per_seed"][0]
        if s["solved_step"] is not None:
            solved += 1
            lines.append(f"seed {seed}: solved at step {s['solved_step']}")
        else:
            failed += 1
            lines.append(f"seed {seed}: best greedy return {s['best_eval'] or 0:.0f} in {cfg.total_steps} steps")
        if solved >= need or failed >= need:
            break
    expect(
        solved >= need,
        f"solved {solved} of the seeds tried ({'; '.join(lines)}); a seed is solved when the "
        f"greedy policy's mean return over {EVAL_EPISODES} episodes reaches {SOLVED_THRESHOLD:g} (the reference "
        f"solves {REFERENCE_SOLVED})",
        call=f"learning_check(your ReplayBuffer, dqn_loss, linear_epsilon), seeds {list(LEARNING_SEEDS)}, "
        f"up to {cfg.total_steps} steps each",
        hint="if q1-q5 pass, look at what your buffer stores and at the terminal mask of your targets",
    )
