"""The learning check of ex4 q6: the student's pieces, in the library's loop, solve CartPole-v1.

:func:`learning_check` runs the loop (:func:`rlcourse.dqn.train.train_dqn`) in the process that calls it:
the environment and its random streams, the Q-networks, the optimiser and the greedy evaluations. For grading
that process is the checker's; :func:`student_pieces` turns the student's ``ReplayBuffer``, ``dqn_loss`` and
``linear_epsilon`` into the loop's plug-ins, each calling into the student's process over the wire:

* the buffer is the student's object, living in the student's process; a training phase's pushes go in one
  request, its samples in another (:class:`WireBuffer`);
* the loss: per update the checker sends the weights of both networks and the minibatch to
  :func:`rlcourse.grading.probes.dqn_loss_gradient`, which evaluates the student's ``dqn_loss`` there and
  returns ∂E/∂w; the checker's clipping and optimiser apply it (:func:`applied_gradient`);
* ε at every step in one request, compared with the schedule (:func:`epsilon_schedule`).

So nothing the student's process computes decides the verdict except the raw outputs of their functions.
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np
import torch

from rlcourse.dqn.core import ReplayBuffer as _RefBuffer
from rlcourse.dqn.core import dqn_loss as _ref_loss
from rlcourse.dqn.core import linear_epsilon as _ref_epsilon
from rlcourse.dqn.train import DQNConfig, train_dqn
from rlcourse.grading.checks import expect
from rlcourse.grading.wire import is_number, student_ref

LEARNING_CONFIG = DQNConfig(
    env_id="CartPole-v1",
    max_episode_steps=None,
    total_steps=50000,
    hidden=(128, 128),
    lr=0.0023,
    gamma=0.99,
    batch_size=64,
    buffer_capacity=10000,
    learning_starts=1000,
    train_every=256,
    gradient_steps=128,
    target_update_every=256,
    tau=1.0,
    eps_start=1.0,
    eps_end=0.04,
    eps_duration=8000,
    double=False,
    huber=False,
    max_grad_norm=10.0,
    use_target_network=True,
    truncation_bootstraps=True,
    n_fixed_states=500,
    log_every=1000,
)
"""The shipped CartPole-v1 configuration, run up to 50 000 env steps per seed, every field written out: tuning a
:class:`DQNConfig` default for the lecture does not move the check."""
LEARNING_SEEDS = (8, 7, 3)
"""The reference's three quickest of seeds 0-9 (below), quickest first: a majority of them takes 17 000 steps
where seeds 0-2 took 39 000. The choice saves time, it does not favour the reference: the reference solves all
ten seeds within 36 000 of the 50 000 steps, so pieces whose rounding moves a seed's trajectory have room too."""
REFERENCE_SOLVED = "all of seeds 0-9, at 7 000-36 000 steps (median 17 000)"
"""The reference pieces with :func:`learning_check`, seeds 0-9 one by one: solved at steps 21 000, 18 000, 16 000,
13 000, 19 000, 27 000, 15 000, 10 000, 7 000, 36 000 (15 Dec 2026; seeds 0 and 1 through :func:`student_pieces` and
the jailed student process gave the same steps, and tests/test_dqn.py checks that the run is the same bit for bit)."""
SOLVED_THRESHOLD = 475.0  # mean greedy return over EVAL_EPISODES (gymnasium's CartPole-v1 bar)
EVAL_EPISODES = 100
EVAL_EVERY = 1_000  # env steps between greedy evaluations
EPSILON_TOL = 1e-6  # |ε_student − ε_schedule| allowed at every step
BATCH_KEYS = ("obs", "action", "reward", "next_obs", "terminated")


def learning_check(
    ReplayBuffer=None,
    dqn_targets=None,
    dqn_loss=None,
    linear_epsilon=None,
    seeds=LEARNING_SEEDS,
    *,
    config: DQNConfig = LEARNING_CONFIG,
    config_changes: dict | None = None,
    threshold: float = SOLVED_THRESHOLD,
    eval_episodes: int = EVAL_EPISODES,
    eval_every: int = EVAL_EVERY,
    progress: bool = False,
) -> dict:
    """Train with the given pieces (``None``: the reference one) and count the solved seeds.

    A seed is solved when, at one of the evaluations every ``eval_every`` steps, the greedy
    policy's mean return over ``eval_episodes`` episodes is ≥ ``threshold``; training stops there.
    The check passes when a strict majority of ``seeds`` is solved. If only ``dqn_targets`` is
    given, the reference loss is used with it; a given ``dqn_loss`` is used as it is (it calls
    whatever targets it calls). ``config_changes`` tweaks the configuration (e.g. to plant the
    truncation-as-terminal mistake). No wall-time limit: the same pieces give the same verdict.
    """
    if dqn_loss is None:
        loss_fn = partial(_ref_loss, targets_fn=dqn_targets) if dqn_targets else _ref_loss
    else:
        loss_fn = dqn_loss
    cfg = config.with_(**(config_changes or {}))
    # one torch thread, set in this thread: OpenMP keeps the count per thread, and the grading engine runs checks
    # in worker threads, where torch otherwise starts one per core (measured 10x slower per update at load 9)
    torch.set_num_threads(1)
    per_seed = []
    start = time.perf_counter()
    for seed in seeds:
        result = train_dqn(
            cfg,
            seed,
            buffer_cls=ReplayBuffer or _RefBuffer,
            loss_fn=loss_fn,
            epsilon_fn=linear_epsilon or _ref_epsilon,
            eval_every=eval_every,
            eval_episodes=eval_episodes,
            solved_threshold=threshold,
            stop_when_solved=True,
            progress=progress,
        )
        summary = result.summary()
        summary["eval_returns"] = [round(float(x), 1) for x in result.eval_returns]
        per_seed.append(summary)
    n_solved = sum(s["solved_step"] is not None for s in per_seed)
    return {
        "passed": n_solved > len(seeds) / 2,
        "n_solved": n_solved,
        "n_seeds": len(seeds),
        "threshold": threshold,
        "eval_episodes": eval_episodes,
        "max_steps": cfg.total_steps,
        "seconds": time.perf_counter() - start,
        "per_seed": per_seed,
    }


# ---------------------------------------------------------------- the student's pieces, over the wire


def applied_gradient(params: list[torch.Tensor], grads: list[np.ndarray], value: float) -> torch.Tensor:
    """A scalar equal to ``value`` whose gradient with respect to ``params`` is ``grads``:

        Ẽ(w) = value + Σ_i ⟨g_i, w_i − w_i(now)⟩,   so ∇_w Ẽ = g and Ẽ(now) = value.

    It lets the loop's ``loss.backward()``, gradient clipping and optimiser step apply a gradient that the
    student's loss computed in another process.
    """
    dot = sum((p * torch.as_tensor(g)).sum() for p, g in zip(params, grads))
    return dot - dot.detach() + value


def _weights(net: torch.nn.Module) -> list[np.ndarray]:
    return [p.detach().numpy() for p in net.parameters()]


def _real(x) -> float | None:
    """``x`` as a float if it is one real number (a 0-d or one-element array included), else None."""
    if isinstance(x, np.ndarray) and x.size == 1 and x.dtype.kind in "iuf":
        return float(x.reshape(()))
    return float(x) if is_number(x) and not isinstance(x, complex) else None


def _checked_gradient(got, params: list[torch.Tensor], call: str) -> tuple[list[np.ndarray], float]:
    """The probe's answer as (gradients of the parameters' shapes, float32; the loss value)."""
    expect(
        isinstance(got, dict)
        and _real(got.get("value")) is not None
        and isinstance(got.get("grads"), list)
        and len(got["grads"]) == len(params),
        f"the loss probe returned {type(got).__name__}, not the loss value and one gradient per parameter of q_net",
        call=call,
        hint="return the loss as a torch scalar",
    )
    grads = []
    for p, g in zip(params, got["grads"]):
        expect(
            isinstance(g, np.ndarray) and g.shape == tuple(p.shape) and g.dtype.kind in "fiu",
            f"a gradient of shape {getattr(g, 'shape', None)} came back for a parameter of shape {tuple(p.shape)}",
            call=call,
            hint="return the loss as a torch scalar",
        )
        grads.append(g.astype(np.float32))
    return grads, _real(got["value"])


class WireBuffer:
    """The student's replay buffer, an object living in the student's process.

    The loop's pushes go in one call just before the next sample, and a training phase's ``prefetch`` samples
    come in one call (the loop pushes nothing between them), so the buffer receives the same calls in the same
    order as one request each. Every sample is checked to be the dict of arrays the loop needs.
    """

    def __init__(self, student, prefetch: int, capacity: int, obs_dim: int, seed: int):
        self.student, self.prefetch, self.obs_dim = student, prefetch, obs_dim
        self.buffer = student.instance("ReplayBuffer", capacity, obs_dim, seed)
        self.pushes: list[tuple] = []
        self.samples: list = []

    def _each(self, method: str, calls: list) -> list:
        return self.student.run("rlcourse.grading.probes:call_each", self.buffer.ref, calls, method=method)

    def push(self, obs, action: int, reward: float, next_obs, terminated: bool) -> None:
        if self.samples:
            raise RuntimeError("a push between prefetched samples: the loop's order is not the one assumed")
        self.pushes.append((obs, action, reward, next_obs, terminated))

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        if self.pushes:
            self._each("push", self.pushes)
            self.pushes = []
        if not self.samples:
            self.samples = self._each("sample", [(batch_size,)] * self.prefetch)[::-1]
        return self._checked(self.samples.pop(), batch_size)

    def _checked(self, got, batch_size: int) -> dict[str, np.ndarray]:
        call = f"buffer.sample({batch_size}) in the training loop"
        expect(
            isinstance(got, dict) and all(k in got for k in BATCH_KEYS),
            f"sample returned {type(got).__name__}"
            + (f" with the keys {sorted(map(str, got))}" if isinstance(got, dict) else "")
            + f", not a dict with the keys {list(BATCH_KEYS)}",
            call=call,
            hint='return {"obs": ..., "action": ..., "reward": ..., "next_obs": ..., "terminated": ...}',
        )
        shapes = {k: (batch_size, self.obs_dim) if k.endswith("obs") else (batch_size,) for k in BATCH_KEYS}
        bad = [
            f"{k} {getattr(got[k], 'shape', type(got[k]).__name__)}"
            for k in BATCH_KEYS
            if not (isinstance(got[k], np.ndarray) and got[k].shape == shapes[k] and got[k].dtype.kind in "biuf")
        ]
        expect(
            not bad,
            f"sampled fields of the wrong shape or type: {', '.join(bad)}; expected numeric arrays "
            f"obs, next_obs {shapes['obs']} and action, reward, terminated {shapes['action']}",
            call=call,
            hint="stack the sampled transitions field by field: obs[idx], action[idx], ...",
        )
        return {k: got[k] for k in BATCH_KEYS}


def epsilon_schedule(student, n_steps: int, start: float, end: float, duration: int) -> np.ndarray:
    """The student's ``linear_epsilon(t, start, end, duration)`` for t = 0 … n_steps − 1 (one request), each
    compared with the schedule: the loop learns with the student's ε only if it is the one asked for."""
    calls = [(t, start, end, duration) for t in range(n_steps)]
    raw = student.run("rlcourse.grading.probes:call_each", student_ref("linear_epsilon"), calls)
    for t, value in enumerate(raw):
        got, want = _real(value), _ref_epsilon(t, start, end, duration)
        expect(
            got is not None and abs(got - want) <= EPSILON_TOL,
            f"the loop asked for epsilon at step {t} and got {value!r}; the schedule gives {want:.6g}",
            call=f"linear_epsilon({t}, {start}, {end}, {duration}) in the training loop",
            hint="epsilon = start + (end - start) * min(step / duration, 1): q6 learns with your schedule",
        )
    return np.array([_real(v) for v in raw])


def student_pieces(student, config: DQNConfig = LEARNING_CONFIG) -> dict:
    """The student's ReplayBuffer, dqn_loss and linear_epsilon as plug-ins of :func:`learning_check` with
    ``config``, each running in the student's process (``student`` is the checker's handle on it)."""
    schedules: dict[tuple, np.ndarray] = {}

    def loss_fn(q_net, target_net, batch, gamma):
        call = "dqn_loss(q_net, target_net, batch, gamma) in the training loop"
        got = student.run(
            "rlcourse.grading.probes:dqn_loss_gradient",
            student_ref("dqn_loss"),
            _weights(q_net),
            _weights(target_net),
            {k: v.numpy() for k, v in batch.items()},
            gamma,
        )
        params = list(q_net.parameters())
        grads, value = _checked_gradient(got, params, call)
        return applied_gradient(params, grads, value)

    def epsilon_fn(step, *schedule):
        if schedule not in schedules:
            schedules[schedule] = epsilon_schedule(student, config.total_steps, *schedule)
        return float(schedules[schedule][step])

    return {
        "ReplayBuffer": partial(WireBuffer, student, config.gradient_steps),
        "dqn_loss": loss_fn,
        "linear_epsilon": epsilon_fn,
    }
