"""ex1's checks, the checker's side: the student's functions are called over the wire, everything else is here.

* :func:`student_steps` — :data:`rlcourse.input_space.mountain_car.Steps` that send a batch of steps to the student's process
  as one request (``probes.sarsa_steps``), returning the raw values for the checker to judge.
* :func:`learning_steps` — ex1 q5: :func:`rlcourse.input_space.mountain_car.learning_check_run` in the checker's process,
  gymnasium's Mountain Car, its random streams and the steps per episode included; each ``epsilon_greedy``
  call gets a Generator built in the student's process from a seed drawn from the checker's stream.
* :func:`sampled_actions` — ex1 q3: successive actions of the student's ``epsilon_greedy`` from one Generator
  (which can only live in the student's process: ``probes.sample_actions`` draws them there and returns them
  raw), checked to be ``n`` valid actions before the checker counts them.
"""

from __future__ import annotations

import numpy as np

from rlcourse.grading import wire
from rlcourse.grading.checks import CheckFailed
from rlcourse.input_space import mountain_car as mc


def student_steps(student) -> mc.Steps:
    """:data:`rlcourse.input_space.mountain_car.Steps` computed in the student's process, one request a batch; the values
    come back raw."""
    functions = [wire.student_ref(name) for name in ("rbf_features", "q_values", "epsilon_greedy", "sarsa_update")]
    return lambda *batch: student.run("rlcourse.grading.probes:sarsa_steps", *functions, *batch)


def references_answer() -> bool:
    """Whether the library's references answer here: always in the instructor's course, where the grade of record
    verifies every value; not in the student bundle's preview, whose stubs know only the public checks' calls."""
    from rlcourse.input_space.features import rbf_features

    try:
        rbf_features(np.full(2, 0.123457), np.full((1, 2), 0.5), np.ones(2))
        return True
    except Exception:  # the bundle's stub: no recorded answer for this call
        return False


def learning_steps(
    student, seeds: tuple[int, ...] = mc.LEARNING_CHECK.seeds, episodes: int = mc.LEARNING_CHECK.episodes
) -> np.ndarray:
    """Steps per episode (len(seeds), episodes) of ex1 q5's training runs with the student's four functions.

    A value the loop cannot use (wrong shape, not an action) fails the check with what came back."""
    try:
        return mc.learning_check_run(
            student_steps(student), seeds, episodes, verify=references_answer(), time_budget=student.seconds_left()
        )
    except mc.LearningCheckError as err:
        raise CheckFailed(f"the training loop stopped: {err}") from None


def sampled_actions(student, q, epsilon: float, n: int, seed: int) -> np.ndarray:
    """``n`` successive actions of the student's ``epsilon_greedy(q, epsilon, rng)``, one Generator seeded
    ``seed`` for all of them; shape (n,) int64, each in 0..len(q)-1 (else the check fails)."""
    q = np.asarray(q, dtype=float)
    got = student.run("rlcourse.grading.probes:sample_actions", wire.student_ref("epsilon_greedy"), q, epsilon, n, seed)
    if not (
        isinstance(got, np.ndarray)
        and got.shape == (n,)
        and got.dtype.kind in "iu"
        and bool(np.all((got >= 0) & (got < len(q))))
    ):
        raise CheckFailed(f"expected {n} actions in 0..{len(q) - 1}, got {got!r:.200}")
    return got.astype(np.int64)


class LocalStudent:
    """A stand-in for :class:`~rlcourse.grading.sandbox.StudentProcess` that runs ``functions`` (name →
    callable) in this process, every argument and value through the wire's encoding as in grading: the checks'
    harnesses can be tested, and their numbers compared with the library's, without a student process."""

    def __init__(self, functions: dict) -> None:
        self.functions = dict(functions)
        self.last_mutated: list[int] = []

    def _resolve(self, token: dict):
        if "__rng__" in token:
            return np.random.default_rng(token["__rng__"])
        return self.functions[token["__student__"]]

    def _call(self, fn, args: tuple, kwargs: dict):
        args = wire.from_plain(wire.to_plain(list(args)), self._resolve)
        kwargs = wire.from_plain(wire.to_plain(kwargs), self._resolve)
        before = [np.array(a) if isinstance(a, np.ndarray) else None for a in args]
        value = fn(*args, **kwargs)
        self.last_mutated = [
            i
            for i, (a, b) in enumerate(zip(args, before))
            if b is not None and not (a.shape == b.shape and np.array_equal(a, b, equal_nan=True))
        ]
        return wire.from_plain(wire.to_plain(value))

    def seconds_left(self) -> float | None:
        return None  # no time limit here

    def run(self, target: str, *args, **kwargs):
        import importlib

        module, name = target.split(":")
        return self._call(getattr(importlib.import_module(module), name), args, kwargs)

    def call(self, name: str, *args, **kwargs):
        return self._call(self.functions[name], args, kwargs)

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args, **kwargs: self.call(name, *args, **kwargs)
