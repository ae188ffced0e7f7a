"""Public checks of ex7 (shipped to students). The references run here, in the checker's process."""

from __future__ import annotations

import numpy as np

from rlcourse.car_racing.ddpg import DDPGConfig, actor_loss, critic_target, ddpg_update_with, train_ddpg
from rlcourse.car_racing.genetic import elites, select_parents
from rlcourse.car_racing.wrappers import preprocess
from rlcourse.dqn.core import polyak_update
from rlcourse.grading.checks import check, expect, expect_array, expect_close
from rlcourse.grading.probes import actor_loss_probe, critic_target_probe, ddpg_pieces_step, soft_update_probe
from rlcourse.grading.wire import student_ref

TORCH_TOL = dict(atol=1e-5, rtol=1e-4)  # float32 networks
SPEC = {"obs_dim": 3, "low": [-2.0], "high": [2.0]}  # Pendulum-v1's state and torque box


# ---------------------------------------------------------------- q1 preprocess


def random_frame(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=(96, 96, 3), dtype=np.uint8)


def expect_frame(student, frame: np.ndarray, call: str, hint: str) -> np.ndarray:
    """The student's preprocess(frame), after checking it is a (84, 84) uint8 array."""
    got = student.preprocess(frame)
    expect(
        isinstance(got, np.ndarray) and got.shape == (84, 84),
        f"expected an array of shape (84, 84), got {getattr(got, 'shape', type(got).__name__)}",
        call=call,
        hint="grayscale first (96, 96, 3) -> (96, 96), then keep rows 0-83 and columns 6-89",
    )
    expect(
        got.dtype == np.uint8,
        f"expected dtype uint8, got {got.dtype}",
        call=call,
        hint="round, then .astype(np.uint8): the network's input (and the replay memory) holds bytes",
    )
    return got


def expect_gray(got: np.ndarray, want: np.ndarray, call: str, hint: str) -> None:
    """Equal to the reference, allowing a difference of 1 on at most 1 % of the pixels (an x.5 rounded the other
    way by another order of the sums); a plain mean, truncation or other weights differ on far more."""
    diff = np.abs(got.astype(int) - want.astype(int))
    off = int((diff > 0).sum())
    expect(
        diff.max() <= 1 and off <= 0.01 * diff.size,
        f"{off} of {diff.size} pixels differ from Eq. 7.1 rounded (by up to {diff.max()}); e.g. pixel (row 0, col 0) "
        f"is {got[0, 0]}, expected {want[0, 0]}",
        call=call,
        hint=hint,
    )


_GRAY_HINT = "Gray = 0.299 R + 0.587 G + 0.114 B (frame @ GRAY_WEIGHTS), rounded with np.rint, then astype(np.uint8)"


@check("q1", "a (84, 84) uint8 image")
def preprocess_shape(student):
    expect_frame(student, random_frame(1), "preprocess(a random (96, 96, 3) uint8 frame, seed 1)", "")


@check("q1", "pure colours: the weights of Eq. 7.1")
def preprocess_colours(student):
    for channel, name in enumerate(("red", "green", "blue")):
        frame = np.zeros((96, 96, 3), dtype=np.uint8)
        frame[..., channel] = 255
        want = preprocess(frame)
        got = expect_frame(student, frame, f"preprocess(a pure {name} frame, 255)", _GRAY_HINT)
        expect(
            bool(np.all(got == want)),
            f"a pure {name} frame (255) should be gray {want[0, 0]} everywhere; got values "
            f"{sorted(set(np.unique(got).tolist()))[:5]}",
            call=f"preprocess(a pure {name} frame, 255)",
            hint="Eq. 7.1 weighs the channels 0.299, 0.587, 0.114 (255 -> 76, 150, 29): the mean of the channels "
            "(85 for each) or gymnasium's BT.709 weights give another image",
        )


@check("q1", "the crop: rows 0-83 above the indicator bar, columns 6-89")
def preprocess_crop(student):
    rows, cols = np.indices((96, 96))
    for what, coordinate, first, hint in (
        ("row", rows, 0, "keep rows 0-83: the indicator bar is rows 84-95, at the bottom of the frame"),
        ("column", cols, 6, "keep columns 6-89 (84 columns, 6 cut on the left and on the right)"),
    ):
        frame = np.repeat((2 * coordinate).astype(np.uint8)[..., None], 3, axis=2)  # gray 2 x (row or column)
        call = f"preprocess(a frame whose gray value is 2 x its {what} number)"
        got = expect_frame(student, frame, call, hint)
        line = got[:, 0] if what == "row" else got[0, :]
        kept = [int(v) // 2 for v in line[[0, -1]]]
        expect(
            np.array_equal(got, preprocess(frame)),
            f"the image should show {what}s {first}-{first + 83} of the frame; it starts at {what} {kept[0]} "
            f"and ends at {what} {kept[1]}",
            call=call,
            hint=hint,
        )


@check("q1", "random frames: Eq. 7.1 rounded to the nearest integer", weight=2)
def preprocess_values(student):
    for seed in (2, 3):
        frame = random_frame(seed)
        call = f"preprocess(a random (96, 96, 3) uint8 frame, seed {seed})"
        expect_gray(expect_frame(student, frame, call, _GRAY_HINT), preprocess(frame), call, _GRAY_HINT)


# ---------------------------------------------------------------- networks for q2-q4


def net_weights(rng: np.random.Generator, n_in: int, hidden: tuple[int, ...], n_out: int) -> list[np.ndarray]:
    sizes = [n_in, *hidden, n_out]
    out = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        out += [
            (rng.normal(size=(b, a)) / np.sqrt(a)).astype(np.float32),
            (0.1 * rng.normal(size=b)).astype(np.float32),
        ]
    return out


def actor_weights(rng, hidden=(8, 8), spec=SPEC):
    return net_weights(rng, spec["obs_dim"], hidden, len(spec["low"]))


def critic_weights(rng, hidden=(8, 8), spec=SPEC):
    return net_weights(rng, spec["obs_dim"] + len(spec["low"]), hidden, 1)


def batch_case(seed: int, n: int = 8, n_terminal: int = 2, spec=SPEC) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    terminated = np.zeros(n, dtype=np.float32)
    terminated[:n_terminal] = 1.0
    obs_dim = spec["obs_dim"]
    return {
        "obs": rng.normal(size=(n, obs_dim)).astype(np.float32),
        "reward": rng.normal(size=n).astype(np.float32),
        "next_obs": rng.normal(size=(n, obs_dim)).astype(np.float32),
        "terminated": terminated,
    }


# ---------------------------------------------------------------- q2 soft_update


def soft_case(seed: int, kind: str = "critic", hidden=(8, 8)):
    rng = np.random.default_rng(seed)
    make = actor_weights if kind == "actor" else critic_weights
    return make(rng, hidden), make(rng, hidden)


def soft_probe(student, target, online, tau, kind="critic", requires_grad=False):
    return student.run(
        "rlcourse.grading.probes:soft_update_probe",
        student_ref("soft_update"),
        target,
        online,
        tau,
        SPEC,
        kind=kind,
        target_requires_grad=requires_grad,
    )


def soft_reference(target, online, tau, kind="critic"):
    return soft_update_probe(polyak_update, target, online, tau, SPEC, kind=kind)


def expect_soft(got, want, online, call, hint=""):
    expect(
        isinstance(got, dict) and len(got.get("target", ())) == len(want["target"]),
        "the probe got no parameters back",
        call=call,
        hint=hint,
    )
    for i, (g, w) in enumerate(zip(got["target"], want["target"])):
        expect_array(
            g,
            w,
            call=call + f": target parameter {i} after the call",
            hint=hint,
            atol=1e-6,
            rtol=1e-5,
        )
    for i, (g, o) in enumerate(zip(got["online"], online)):
        expect_array(
            g,
            np.asarray(o, dtype=np.float64),
            call=call + f": online parameter {i} after the call",
            hint="soft_update(target, online, tau) writes into target only: online is read, not changed "
            "(are the arguments swapped?)",
            atol=0,
            rtol=0,
        )


_SOFT_HINT = (
    "for t, p in zip(target.parameters(), online.parameters()): t.mul_(1 - tau).add_(p, alpha=tau), inside "
    "torch.no_grad(): tau is the weight of the online network"
)


@check("q2", "theta' <- (1 - tau) theta' + tau theta, in place", weight=2)
def soft_basic(student):
    target, online = soft_case(10)
    call = "soft_update(target, online, tau=0.25): two critics 4-8-8-1"
    got = soft_probe(student, target, online, 0.25)
    want = soft_reference(target, online, 0.25)
    unchanged = all(np.allclose(g, t) for g, t in zip(got["target"], target))
    expect(
        not unchanged,
        "the target's parameters did not change",
        call=call,
        hint="update the target's own tensors in place (t.mul_(...).add_(...) or t.copy_(...)); assigning "
        "to the loop variable, `t = (1 - tau) * t + tau * p`, or building a new module changes nothing the "
        "caller holds",
    )
    copied = all(np.allclose(g, o) for g, o in zip(got["target"], online))
    expect(
        not copied,
        "the target became a copy of the online network (the hard update, tau = 1)",
        call=call,
        hint=_SOFT_HINT,
    )
    expect_soft(got, want, online, call, hint=_SOFT_HINT)


@check("q2", "tau small and tau = 1 (the hard copy); an actor")
def soft_taus(student):
    for tau, kind in ((0.005, "actor"), (1.0, "critic"), (0.9, "critic")):
        target, online = soft_case(11, kind)
        call = f"soft_update(target, online, tau={tau}): two {kind}s"
        expect_soft(
            soft_probe(student, target, online, tau, kind),
            soft_reference(target, online, tau, kind),
            online,
            call,
            hint=_SOFT_HINT + " (with tau and 1 - tau swapped, tau = 0.005 keeps 0.5 % of the target)",
        )


@check("q2", "no gradient: a target whose parameters require gradients")
def soft_no_grad(student):
    target, online = soft_case(12)
    call = "soft_update(target, online, 0.25) with target's parameters requiring gradients"
    got = soft_probe(student, target, online, 0.25, requires_grad=True)
    expect_soft(got, soft_reference(target, online, 0.25), online, call, hint=_SOFT_HINT)
    expect(
        not any(got["grad_fn"]),
        "after the update the target's parameters are results of autograd operations",
        call=call,
        hint="do the update inside `with torch.no_grad():`",
    )


# ---------------------------------------------------------------- q3 critic_target


def target_case(seed: int, n: int = 8, n_terminal: int = 2, gamma: float = 0.9, hidden=(8, 8)):
    rng = np.random.default_rng(seed)
    b = batch_case(seed + 1000, n, n_terminal)
    return actor_weights(rng, hidden), critic_weights(rng, hidden), b["reward"], b["next_obs"], b["terminated"], gamma


def target_probe(student, case, requires_grad=True):
    return student.run(
        "rlcourse.grading.probes:critic_target_probe",
        student_ref("critic_target"),
        *case,
        SPEC,
        requires_grad=requires_grad,
    )


def target_reference(case):
    return critic_target_probe(critic_target, *case, SPEC)


_TARGET_CALL = (
    "critic_target(target_actor, target_critic, reward, next_obs, terminated, gamma=0.9): actor 3-8-8-1, "
    "critic 4-8-8-1, 8 transitions (2 terminated)"
)
_TARGET_HINT = (
    "y = reward + gamma * (1 - terminated) * target_critic(next_obs, target_actor(next_obs)): the target "
    "networks, the next state, and no bootstrap after a termination"
)


@check("q3", "y = r + gamma (1 - d) Q'(s', mu'(s'))", weight=2)
def target_basic(student):
    case = target_case(20)
    expect_array(
        target_probe(student, case)["y"], target_reference(case)["y"], call=_TARGET_CALL, hint=_TARGET_HINT, **TORCH_TOL
    )


@check("q3", "termination: all terminated y = r; none terminated y = r + gamma Q'")
def target_terminal(student):
    for n_terminal, what in ((8, "all"), (0, "none")):
        case = target_case(21, n_terminal=n_terminal)
        expect_array(
            target_probe(student, case)["y"],
            target_reference(case)["y"],
            call=_TARGET_CALL.replace("(2 terminated)", f"({what} terminated)"),
            hint="multiply the bootstrap term gamma * Q'(s', mu'(s')) by (1 - terminated)",
            **TORCH_TOL,
        )


@check("q3", "the right y, and no gradient: a fixed regression target")
def target_no_grad(student):
    case = target_case(22)
    got = target_probe(student, case)
    expect_array(got["y"], target_reference(case)["y"], call=_TARGET_CALL, hint=_TARGET_HINT, **TORCH_TOL)
    expect(
        not got["requires_grad"],
        "y carries an autograd graph: a loss built on it would send gradients into the target networks",
        call=_TARGET_CALL + " (target networks with requires_grad=True)",
        hint="compute y inside `with torch.no_grad():` (or return it .detach()ed)",
    )


# ---------------------------------------------------------------- q4 actor_loss


def loss_case(seed: int, n: int = 16, hidden=(8, 8)):
    rng = np.random.default_rng(seed)
    return actor_weights(rng, hidden), critic_weights(rng, hidden), batch_case(seed + 2000, n)["obs"]


def loss_probe(student, case):
    return student.run("rlcourse.grading.probes:actor_loss_probe", student_ref("actor_loss"), *case, SPEC)


def loss_reference(case):
    return actor_loss_probe(actor_loss, *case, SPEC)


_LOSS_CALL = "actor_loss(actor, critic, obs): actor 3-8-8-1, critic 4-8-8-1, 16 states"


def expect_policy_gradient(got, want, call):
    expect(
        len(got["actor_grads"]) == len(want["actor_grads"]),
        f"the actor has {len(got['actor_grads'])} parameters after the loss, expected {len(want['actor_grads'])}",
        call=call,
        hint="compute the loss from the networks; do not change them",
    )
    if all(not np.any(g) for g in got["actor_grads"]):
        expect(
            False,
            "loss.backward() left no gradient on the actor's parameters",
            call=call + ", loss.backward()",
            hint="the action must come from actor(obs) with its graph: critic(obs, actor(obs)), not actor(obs).detach() "
            "or torch.no_grad()",
        )
    for i, (g, w) in enumerate(zip(got["actor_grads"], want["actor_grads"])):
        expect_array(
            g,
            w,
            call=call + f", loss.backward(): gradient of actor parameter {i}",
            hint="L = -critic(obs, actor(obs)).mean(): the minus sign (descent must raise Q) and the mean over the batch",
            **TORCH_TOL,
        )


@check("q4", "the loss is -mean Q(s, mu(s))")
def loss_value(student):
    case = loss_case(30)
    expect_close(
        loss_probe(student, case)["value"],
        loss_reference(case)["value"],
        call=_LOSS_CALL,
        hint="L = -critic(obs, actor(obs)).mean(): minus (descent raises Q), the mean (not the sum) over the batch",
        **TORCH_TOL,
    )


@check("q4", "the actor's gradient is the deterministic policy gradient", weight=2)
def loss_gradient(student):
    case = loss_case(31)
    expect_policy_gradient(loss_probe(student, case), loss_reference(case), _LOSS_CALL)


@check("q4", "the right gradient, and the critic left trainable")
def loss_critic_untouched(student):
    case = loss_case(32)
    got = loss_probe(student, case)
    expect_policy_gradient(got, loss_reference(case), _LOSS_CALL)
    expect(
        all(got["critic_trainable"]),
        "after actor_loss the critic's parameters no longer require gradients: its next update would not train it",
        call=_LOSS_CALL,
        hint="leave the critic as it is (the loop discards the critic's gradient of this loss); if you switch "
        "critic.requires_grad_(False) off for the actor's loss, switch it back on",
    )


# ---------------------------------------------------------------- q5 select_parents, elites


def _indices(got, n, call):
    expect(
        isinstance(got, np.ndarray) and got.shape == (n,) and got.dtype.kind in "iu",
        f"expected an integer array of shape ({n},), got {getattr(got, 'dtype', type(got).__name__)} "
        f"{getattr(got, 'shape', '')}",
        call=call,
        hint="return indices (np.argsort gives them), not fitness values or individuals",
    )
    return got


_SELECT_HINT = "np.argsort(-fitness, kind='stable')[:n_parents]: descending fitness (the fittest first)"


def expect_elites(student, population, fitness, n, call):
    """The student's elites(population, fitness, n): the reference's rows, fittest first, unchanged."""
    got = student.elites(population, fitness, n)
    want = elites(population, fitness, n)
    expect(
        isinstance(got, np.ndarray) and got.shape == want.shape,
        f"expected an array of shape {want.shape} (n_elite rows of population), got "
        f"{getattr(got, 'shape', type(got).__name__)}",
        call=call,
        hint="return population[select_parents(fitness, n_elite)]: rows, not indices",
    )
    rows = [next((k for k in range(len(population)) if np.array_equal(r, population[k])), None) for r in got]
    expect(
        None not in rows,
        "a returned row is not an individual of the population (elites must pass unchanged)",
        call=call,
        hint="copy the elites as they are: no crossover or mutation",
    )
    expect_array(
        np.array(rows),
        select_parents(fitness, n),
        call=call + ": the population rows returned",
        hint="the n_elite fittest (the best individual must survive), fittest first",
        atol=0,
        rtol=0,
    )


@check("q5", "the indices of the fittest, fittest first; the elites agree", weight=2)
def select_basic(student):
    fitness = np.array([3.0, 9.0, 1.0, 7.0, 5.0, -2.0])
    call = f"select_parents({fitness.tolist()}, 3)"
    got = _indices(student.select_parents(fitness, 3), 3, call)
    expect_array(got, select_parents(fitness, 3), call=call, hint=_SELECT_HINT, atol=0, rtol=0)
    population = np.arange(12.0).reshape(6, 2)
    expect_elites(student, population, fitness, 3, f"elites(np.arange(12.0).reshape(6, 2), {fitness.tolist()}, 3)")


@check("q5", "ties: the lower index first, in selection and elitism")
def select_ties(student):
    fitness = np.array([500.0, 12.0, 500.0, 500.0, 30.0])
    call = f"select_parents({fitness.tolist()}, 4)"
    got = _indices(student.select_parents(fitness, 4), 4, call)
    expect_array(
        got,
        select_parents(fitness, 4),
        call=call,
        hint="sort by -fitness with kind='stable' (np.argsort(fitness)[::-1] puts equal fitness in reverse order)",
        atol=0,
        rtol=0,
    )
    population = np.arange(10.0).reshape(5, 2)
    expect_elites(student, population, fitness, 2, f"elites(np.arange(10.0).reshape(5, 2), {fitness.tolist()}, 2)")


def _elite_case(seed, n=8, size=5):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, size)), rng.normal(size=n) * 100


@check("q5", "elites: the fittest rows, fittest first, unchanged", weight=2)
def elites_basic(student):
    population, fitness = _elite_case(50)
    call = f"elites(population (8, 5), fitness {np.round(fitness, 1).tolist()}, 3)"
    expect_elites(student, population, fitness, 3, call)


# ---------------------------------------------------------------- q6 learning: DDPG on Pendulum-v1

LEARNING_CONFIG = DDPGConfig(
    env_id="Pendulum-v1",
    total_steps=7_000,
    hidden=(32, 32),
    actor_lr=2e-3,
    critic_lr=2e-3,
    gamma=0.98,
    tau=0.005,
    batch_size=64,
    buffer_capacity=200_000,
    learning_starts=1_000,
    noise="gaussian",
    noise_sigma=0.1,
    ou_theta=0.15,
    eval_every=500,
    eval_episodes=5,
)
"""The benchmark's Pendulum-v1 DDPG (rlcourse.car_racing.ddpg.DDPGConfig) made smaller to grade: 32-32 networks,
minibatches of 64, at most 8 000 steps; every field written out, so that tuning a default does not move the check."""
LEARNING_SEEDS = (0, 1, 2)
SOLVED_RETURN = -200.0  # mean return of the noise-free actor over eval_episodes episodes (the benchmark's bar)
REFERENCE_RUNS = "all of seeds 0-9, at 4 000-5 500 steps (median 4 000)"
"""The reference pieces (:func:`reference_step`, in the checker's process), seeds 0-9 one by one with LEARNING_CONFIG:
the first evaluation at >= -200 came at steps 4 000, 4 000, 5 500, 4 000, 4 000, 4 000, 4 500, 4 000, 4 000, 4 500
(15 Dec 2026): every seed with 1 500 of the 7 000 steps to spare. The same pieces over the wire give the same run bit
for bit (tests/test_ex7.py); the solution notebook's pieces (another rounding of the soft update) pass.
Wrong pieces, trained without the pre-checks on seeds 0 and 1 (none reached -200 in 7 000 steps; best evaluation):
tau and 1 - tau swapped -240 and -887; no soft update (frozen targets) -1299, -1235; actor loss +Q -1296, -1256;
the action detached in the actor loss -1200, -1227. A target without gamma (gamma = 1) does reach -200 (at 4 500 and
4 000): Pendulum forgives it, so the pre-checks of :func:`pieces_ready`, not the returns, fail it (and a target without
1 - d is the same as the right one here: Pendulum never terminates)."""


def reference_step(weights, batch, gamma, tau):
    """The library's three pieces in this process, as the student's are called in theirs."""
    return ddpg_pieces_step(critic_target, actor_loss, polyak_update, weights, batch, gamma, tau, SPEC)


def wire_step(student):
    """The student's three pieces in their process, one request per update; what comes back is checked to be
    what the loop can use (shapes, finite numbers), then compared with the reference pieces on the same weights and
    minibatch (:func:`rlcourse.grading.checks.verified`'s rule: the loop runs as the reference's or stops at the
    first answer that differs, so pieces that steer it elsewhere, e.g. towards a hand-made swing-up controller,
    cannot pass on the returns alone)."""
    calls = 0

    def step(weights, batch, gamma, tau):
        nonlocal calls
        calls += 1
        call = "one DDPG update with your soft_update, critic_target and actor_loss, in the training loop"
        got = student.run(
            "rlcourse.grading.probes:ddpg_pieces_step",
            student_ref("critic_target"),
            student_ref("actor_loss"),
            student_ref("soft_update"),
            weights,
            batch,
            gamma,
            tau,
            SPEC,
        )
        n = len(batch["reward"])
        y = got.get("y") if isinstance(got, dict) else None
        expect(
            isinstance(y, np.ndarray) and y.shape == (n,) and bool(np.isfinite(y).all()),
            f"critic_target returned {getattr(y, 'shape', type(y).__name__)} for a minibatch of {n}; expected "
            f"({n},) finite values",
            call=call,
            hint="y has one value per transition: target_critic(next_obs, target_actor(next_obs)) has shape (B,)",
        )
        for name in ("actor_grads", "target_actor", "target_critic"):
            ref = weights["actor" if name == "actor_grads" else name]
            expect(
                len(got[name]) == len(ref)
                and all(np.shape(g) == np.shape(w) and np.isfinite(g).all() for g, w in zip(got[name], ref)),
                f"{name.replace('_', ' ')}: not one finite array per parameter",
                call=call,
                hint="make q2-q4 pass first",
            )
        want = reference_step(weights, batch, gamma, tau)
        where = f"{call}: update {calls}"
        for name, what, tol in (
            ("target_actor", "soft_update of the target actor", dict(atol=1e-6, rtol=1e-5)),
            ("target_critic", "soft_update of the target critic", dict(atol=1e-6, rtol=1e-5)),
            ("actor_grads", "the gradient of actor_loss", TORCH_TOL),
        ):
            for i, (g, w) in enumerate(zip(got[name], want[name])):
                expect_array(g, w, call=f"{where}, {what}, parameter {i}", hint="q6 trains with your q2-q4", **tol)
        expect_array(got["y"], want["y"], call=f"{where}, critic_target", hint="q6 trains with your q3", **TORCH_TOL)
        return got

    return step


def learning_run(step, seed: int, config: DDPGConfig = LEARNING_CONFIG) -> dict:
    """DDPG in this process with the pieces of ``step``, until the actor's evaluation reaches SOLVED_RETURN."""
    import torch

    torch.set_num_threads(1)  # in this thread: the grading engine runs checks in worker threads
    result = train_ddpg(config, seed, progress=False, update=ddpg_update_with(step), solved_threshold=SOLVED_RETURN)
    returns = result.eval_returns.tolist()
    solved = [int(s) for s, r in zip(result.eval_steps, returns) if r >= SOLVED_RETURN]
    return {
        "seed": seed,
        "steps": result.eval_steps.tolist(),
        "returns": returns,
        "solved_step": solved[0] if solved else None,
    }


def pieces_ready(student, when: str) -> None:
    """Each piece right once on a small case before the loop trains with them (the loop learns with whatever
    comes back; a wrong piece would make it a different algorithm, not a slower DDPG)."""
    target, online = soft_case(60)
    expect_soft(
        soft_probe(student, target, online, 0.25),
        soft_reference(target, online, 0.25),
        online,
        f"soft_update(target, online, 0.25) {when}",
        hint="q6 trains with your soft_update: make q2 pass first",
    )
    case = target_case(61)
    expect_array(
        target_probe(student, case)["y"],
        target_reference(case)["y"],
        call=f"critic_target {when}",
        hint="q6 trains with your critic_target: make q3 pass first",
        **TORCH_TOL,
    )
    case = loss_case(62)
    expect_policy_gradient(loss_probe(student, case), loss_reference(case), f"actor_loss {when}")


@check("q6", "DDPG with your pieces swings Pendulum-v1 up for a majority of seeds")
def learns(student):
    pieces_ready(student, "before training")
    need = len(LEARNING_SEEDS) // 2 + 1
    solved, failed, lines = 0, 0, []
    step = wire_step(student)
    for seed in LEARNING_SEEDS:
        run = learning_run(step, seed)
        if run["solved_step"] is not None:
            solved += 1
            lines.append(f"seed {seed}: {run['returns'][-1]:.0f} at step {run['solved_step']}")
        else:
            failed += 1
            lines.append(f"seed {seed}: best {max(run['returns']):.0f} in {LEARNING_CONFIG.total_steps} steps")
        if solved >= need or failed >= need:
            break
    expect(
        solved >= need,
        f"reached a mean return of {SOLVED_RETURN:g} for {solved} of the seeds tried ({'; '.join(lines)}); "
        f"the reference pieces: {REFERENCE_RUNS}",
        call=f"DDPG on Pendulum-v1, seeds {list(LEARNING_SEEDS)}, up to {LEARNING_CONFIG.total_steps} steps each, "
        f"{LEARNING_CONFIG}",
        hint="if q2-q4 pass, look at tau in your soft_update (the weight of the online network) and at the "
        "sign of your actor loss",
    )
