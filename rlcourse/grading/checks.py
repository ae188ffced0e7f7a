"""Declaring checks, and comparisons whose failure messages teach.

A check module (``autograder/exN/public.py`` or ``hidden.py``) declares checks with :func:`check`::

    @check("q1", "one state, two dimensions")
    def single_state(student):
        got = student.rbf_features(s, c, w)          # runs in the student's process
        expect_array(got, rbf_features(s, c, w),     # the reference runs here, in the checker
                     call="rbf_features(s, c, w) with s of shape (2,)",
                     hint="sum the squared, scaled differences over the dimensions")

A check passes by returning, fails by raising :class:`CheckFailed` (the ``expect_*`` helpers do it), and
errors when the student's code raises (see :class:`~rlcourse.grading.sandbox.StudentError`).
Points belong to questions (``course.toml``); a question earns its points in proportion to the weight of
the checks it passes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

import numpy as np


class CheckFailed(AssertionError):
    """The student's answer is wrong; the message says what was expected, what came back, and a hint (also
    kept apart: a hidden check's failure shows the student its hint only)."""

    def __init__(self, message: str, hint: str = ""):
        super().__init__(message)
        self.hint = hint


@dataclass(frozen=True)
class Check:
    question: str
    name: str
    fn: Callable[[Any], None]
    weight: float = 1.0
    hidden: bool = False


@dataclass
class _Collector:
    label: str
    hidden: bool
    checks: list[Check] = field(default_factory=list)
    public: Any = None  # while hidden checks load: the exercise's public check module, loaded for this grading


# The collector of the check module being loaded in this thread (or task): each load has its own list, so
# loads running at the same time in a pool's threads never see each other's checks.
_COLLECTOR: ContextVar[_Collector | None] = ContextVar("rlcourse_check_collector", default=None)


def check(question: str, name: str, weight: float = 1.0) -> Callable:
    """Declare a check of ``question`` in the check module being loaded (see :func:`collecting`)."""

    def register(fn: Callable) -> Callable:
        collector = _COLLECTOR.get()
        if collector is None:
            raise RuntimeError(
                f"check {name!r} of {question} is declared outside a check module being "
                "loaded; checks are declared only while rlcourse loads a check module"
            )
        if any(c.question == question and c.name == name for c in collector.checks):
            raise RuntimeError(
                f"{collector.label} declares the check {name!r} of {question} twice; a check's "
                "name identifies it in feedback, so give each its own"
            )
        collector.checks.append(Check(question, name, fn, weight, collector.hidden))
        return fn

    return register


@contextmanager
def collecting(label: str, hidden: bool, public: Any = None) -> Iterator[list[Check]]:
    """Checks declared inside go to a fresh list (yielded), seen only by this thread; ``public``: the public
    check module, which the hidden checks loading inside reach with :func:`public_checks`."""
    collector = _Collector(label, hidden, public=public)
    token = _COLLECTOR.set(collector)
    try:
        yield collector.checks
    finally:
        _COLLECTOR.reset(token)


def public_checks() -> Any:
    """In a hidden check module, while it loads: the exercise's public check module (its helpers), the one this
    grading loaded (one home for each helper; nothing is loaded twice or by path)."""
    collector = _COLLECTOR.get()
    if collector is None or collector.public is None:
        raise RuntimeError("public_checks() is for a hidden check module while rlcourse loads it")
    return collector.public


# ---------------------------------------------------------------- comparisons


def _fmt(x: Any) -> str:
    if isinstance(x, np.ndarray):
        if x.size <= 8:
            return np.array2string(x, precision=4, separator=", ", suppress_small=True)
        return f"array of shape {x.shape}"
    if isinstance(x, float):
        return f"{x:.6g}"
    return repr(x)


def _fail(what: str, call: str, hint: str) -> None:
    message = f"{what} on input {call}" if call else what
    if hint:
        message += f"; hint: {hint}"
    raise CheckFailed(message, hint)


def expect(condition: bool, message: str, *, call: str = "", hint: str = "") -> None:
    if not condition:
        _fail(message, call, hint)


def expect_array(
    got: Any, expected: np.ndarray, *, call: str, atol: float = 1e-8, rtol: float = 1e-6, hint: str = ""
) -> None:
    """``got`` must be a numeric array of ``expected``'s shape, equal within tolerances."""
    expected = np.asarray(expected)
    if isinstance(got, (list, tuple)):
        try:
            got = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            _fail(f"expected an array of shape {expected.shape}, got a {type(got).__name__}", call, hint)
    if not isinstance(got, np.ndarray):
        if np.ndim(got) == 0 and expected.ndim == 0 and isinstance(got, (int, float, np.number)):
            got = np.asarray(got)
        else:
            _fail(f"expected an array of shape {expected.shape}, got {_fmt(got)}", call, hint)
    if got.shape != expected.shape:
        _fail(f"expected shape {expected.shape}, got shape {got.shape}", call, hint)
    if np.iscomplexobj(got) and not np.iscomplexobj(expected):
        _fail("expected real numbers, got complex ones", call, hint)
    bad = ~np.isclose(got, expected, atol=atol, rtol=rtol, equal_nan=True)
    if bad.any():
        _fail(_values_differ(got, expected, bad, atol, rtol), call, hint)


def _short(x: float) -> str:
    """``x`` in at most 3 significant digits, exponents without padding (1e-8, not 1e-08)."""
    return f"{x:.3g}".replace("e-0", "e-").replace("e+0", "e+")


def _tolerance(atol: float, rtol: float) -> str:
    return f"atol {_short(atol)}, rtol {_short(rtol)}"


def _values_differ(got: np.ndarray, expected: np.ndarray, bad: np.ndarray, atol: float, rtol: float) -> str:
    """Where ``got`` and ``expected`` differ beyond the tolerance: the largest difference, where, and how many;
    "slightly" when even the largest is within ten times the tolerance (rounding, not a wrong formula)."""
    with np.errstate(invalid="ignore", over="ignore"):
        diff = np.abs(got.astype(float) - expected)
    ranked = np.where(bad, np.where(np.isnan(diff), np.inf, diff), -1.0)  # a NaN on one side only ranks first
    index = tuple(int(i) for i in np.unravel_index(np.argmax(ranked), bad.shape))
    allowed = atol + rtol * abs(expected[index]) if np.isfinite(expected[index]) else 0.0
    slightly = "slightly " if np.isfinite(diff[index]) and diff[index] <= 10 * allowed else ""
    where = f" at index {index}" if index else ""
    message = (
        f"values differ {slightly}beyond the tolerance ({_tolerance(atol, rtol)}): largest difference "
        f"{_short(diff[index])}{where} (expected {expected[index]:.6g}, got {got[index]:.6g})"
    )
    if expected.ndim:
        message += f"; {int(bad.sum())} of {bad.size} entries differ"
    if 1 < expected.size <= 8:
        message += f"; expected {_fmt(expected)}, got {_fmt(got)}"
    return message


def expect_close(
    got: Any, expected: float, *, call: str, atol: float = 1e-8, rtol: float = 1e-6, hint: str = ""
) -> None:
    """``got`` must be one real number close to ``expected``."""
    if isinstance(got, np.ndarray) and got.size == 1:
        got = got.reshape(())[()]
    if isinstance(got, bool) or not isinstance(got, (int, float, np.integer, np.floating)):
        _fail(f"expected a number, got {_fmt(got)}", call, hint)
    if not np.isclose(float(got), expected, atol=atol, rtol=rtol):
        difference = abs(float(got) - expected)
        _fail(
            f"expected {expected:.6g}, got {float(got):.6g} (difference {_short(difference)}, beyond the tolerance "
            f"{_tolerance(atol, rtol)})",
            call,
            hint,
        )


def expect_equal(got: Any, expected: Any, *, call: str, hint: str = "") -> None:
    """Exact equality of plain values (ints, strings, tuples, Fractions)."""
    same_type = type(got) is type(expected) or (
        isinstance(got, (int, np.integer)) and not isinstance(got, bool) and isinstance(expected, (int, np.integer))
    )
    if not same_type or got != expected:
        _fail(f"expected {_fmt(expected)}, got {_fmt(got)}", call, hint)


def verified(
    name: str,
    student_fn: Callable,
    reference_fn: Callable,
    *,
    call: str,
    hint: str,
    atol: float = 1e-8,
    rtol: float = 1e-6,
) -> Callable:
    """The student's function as a learning loop in the checker calls it, each answer compared with the reference's
    on the same arguments: the loop then runs as the reference's does, or stops at the first answer that differs.

    A learning check that only judges where the loop ends can be steered: wrong pieces that together point the loop
    at a good answer (a search direction aimed at a published target, a backward pass that ignores its input) pass
    it. Verified, a piece earns the learning question only by computing what it should in every call.
    """
    calls = 0

    def wrapped(*args: Any, **kwargs: Any) -> np.ndarray:
        nonlocal calls
        calls += 1
        got = student_fn(*args, **kwargs)
        expected = np.asarray(reference_fn(*args, **kwargs))
        where = f"{call}: call {calls} of {name} in the loop"
        expect_array(got, expected, call=where, atol=atol, rtol=rtol, hint=hint)
        return np.asarray(got, dtype=float)

    return wrapped
