"""Grading speed: what the jail costs per question, a wire call, and `rlcourse check exN` of each solution.

Goals (issue 13): isolation costs at most 50 ms per question; `rlcourse check exN` of each reference solution
takes at most 60 s on a quiet machine. The jail's cost is measured as the time to start a student process and
load a trivial answer, jailed minus unjailed, both forked from the same warm zygote. Beside each exercise:
each question's time and the longest call, against the limits of course.toml (``LIMIT_MARGIN``).
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from rlcourse.bench import Figure
from rlcourse.course import load as load_course
from rlcourse.grading.engine import check_jobs, grade_notebook
from rlcourse.grading.sandbox import Limits, LoadRequest, StudentProcess
from rlcourse.studentlib import student_library

CHECK_GOAL_SECONDS = 60.0
ISOLATION_GOAL_MS = 50.0
LIMIT_MARGIN = 3.0  # a question's time limit and an exercise's call limit over the solution's measured figure
ANSWER = "def double(x):\n    return x * 2\n"


def _start_ms(library: str, isolate: bool, repeats: int) -> float:
    """Median milliseconds to start a student process from a warm zygote and load one answer cell."""
    times = []
    for i in range(repeats + 1):
        start = time.perf_counter()
        with StudentProcess(Limits(seconds=30), preload=["numpy"], library=library, isolate=isolate) as student:
            student.load(LoadRequest(cells=[{"name": "answer", "source": ANSWER}]))
        if i:  # the first start also starts the zygote
            times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def _call_us(library: str, calls: int, shape: tuple[int, ...]) -> float:
    """Mean microseconds of one wire call ``double(x)`` with ``x`` of ``shape`` in a jailed process."""
    x = np.zeros(shape)
    with StudentProcess(Limits(seconds=120), preload=["numpy"], library=library) as student:
        student.load(LoadRequest(cells=[{"name": "answer", "source": ANSWER}]))
        start = time.perf_counter()
        for _ in range(calls):
            student.double(x)
        return (time.perf_counter() - start) / calls * 1e6


def isolation_figures(quick: bool = False) -> list[Figure]:
    library = str(student_library())
    repeats = 5 if quick else 30
    jailed, unjailed = _start_ms(library, True, repeats), _start_ms(library, False, repeats)
    cost = jailed - unjailed
    load = f"load {os.getloadavg()[0]:.1f}"
    return [
        Figure(f"start + load of a jailed student process (median of {repeats}, {load})", jailed, "ms"),
        Figure(f"the same unjailed (median of {repeats})", unjailed, "ms"),
        Figure(
            "cost of the jail per question (jailed - unjailed)",
            cost,
            "ms",
            f"<= {ISOLATION_GOAL_MS:g}",
            "issue 13 goal",
            cost <= ISOLATION_GOAL_MS,
        ),
        Figure("one wire call, an array of 10 floats", _call_us(library, 200 if quick else 3000, (10,)), "us"),
        Figure(
            "one wire call, a 100 x 198 batch (encoded boards)",
            _call_us(library, 50 if quick else 500, (100, 198)),
            "us",
        ),
    ]


def run(quick: bool = False) -> list[Figure]:
    course = load_course()
    figures = isolation_figures(quick)
    for ex in course.exercises[:1] if quick else course.exercises:
        start = time.perf_counter()
        result = grade_notebook(
            ex.id, ex.source, course=course, jobs=check_jobs(), questions=[ex.autograded[0].id] if quick else None
        )
        seconds = time.perf_counter() - start
        figures.append(
            Figure(
                f"rlcourse check {ex.id} on the solution ({result.score:g}/{result.max_score:g}, "
                f"load {os.getloadavg()[0]:.1f})",
                seconds,
                "s",
                f"<= {CHECK_GOAL_SECONDS:g}",
                f"issue 13 goal; --jobs {check_jobs()}, rlcourse check's default here",
                seconds <= CHECK_GOAL_SECONDS,
            )
        )
        figures += margin_figures(ex, result.graded)
    return figures


def margin_figures(ex, graded: list) -> list[Figure]:
    """Each question's wall time and the exercise's longest call, beside the limits of course.toml: a limit
    leaves at least :data:`LIMIT_MARGIN` times the solution's figure (tests/test_quoted_figures.py reads the
    committed figures against the limits)."""
    figures = []
    for q in graded:
        limit = ex.time_limit_of(ex.question(q.id))
        figures.append(
            Figure(
                f"{ex.id} {q.id} on the solution, wall time",
                q.seconds,
                "s",
                f"<= {limit / LIMIT_MARGIN:.3g}",
                f"time limit {limit:g} s",
                q.seconds * LIMIT_MARGIN <= limit,
            )
        )
    longest = max((q.longest_call for q in graded), default=0.0)
    if ex.call_limit is not None:
        figures.append(
            Figure(
                f"{ex.id} on the solution, longest call",
                longest,
                "s",
                f"<= {ex.call_limit / LIMIT_MARGIN:.3g}",
                f"call limit {ex.call_limit:g} s",
                longest * LIMIT_MARGIN <= ex.call_limit,
            )
        )
    return figures
