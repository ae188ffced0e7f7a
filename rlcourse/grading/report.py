"""What a student reads: one line per question in the style of Berkeley CS188's autograder."""

from __future__ import annotations

import textwrap
import unicodedata
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from rlcourse.grading.engine import ExerciseResult, Progress, QuestionResult


def printable(text: str) -> str:
    """``text`` with control and format characters other than line breaks and tabs (which could drive a
    terminal or hide text) shown as spaces."""
    return "".join(
        " " if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") and ch not in "\n\t" else ch for ch in text
    )


def one_line(text: str) -> str:
    """``text`` on one line and without control characters: it cannot forge a line of a report or a header."""
    return printable(text).replace("\n", " ⏎ ").replace("\t", " ")


def _num(x: float) -> str:
    return f"{x:g}"


def _points(q: QuestionResult) -> str:
    return "graded by hand" if q.manual else f"{_num(q.points)}/{_num(q.max_points)}"


def question_line(q: QuestionResult, with_traceback: bool = True) -> str:
    if q.manual:
        return f"Question {q.id} ({q.label}): manual — {q.message}"
    line = f"Question {q.id} ({q.label}): {_num(q.points)}/{_num(q.max_points)}  {q.verdict}"
    if q.verdict != "pass":
        first, *more = printable(q.message).split("\n")  # one failing check per line, under the question's
        line += f" — {first}" + "".join(f"\n    {text}" for text in more)
    if with_traceback and q.verdict == "error" and q.traceback:
        line += "\n" + textwrap.indent(printable(q.traceback), "    ")
    return line


def exercise_report(result: ExerciseResult) -> str:
    lines = [question_line(q) for q in result.questions]
    manual = [q for q in result.questions if q.manual]
    total = f"Total: {_num(result.score)}/{_num(result.max_score)}"
    if manual:
        total += f" (plus {_num(sum(q.max_points for q in manual))} points graded by hand)"
    if not result.hidden:
        total += "; public checks only: the hidden checks of the official grading may change it"
    lines.append(total)
    return "\n".join(lines)


@contextmanager
def progress_lines(exercise: str, stream: TextIO) -> Iterator[Progress]:
    """What to tell ``grade_notebook`` as questions finish: a tqdm bar when ``stream`` is a terminal, else one
    line per finished question (a notebook's ``!rlcourse check``, a log)."""
    from tqdm import tqdm

    bars: list[tqdm] = []

    def on_terminal(q: QuestionResult, done: int, total: int) -> None:
        if not bars:
            bars.append(
                tqdm(total=total, desc=f"checking {exercise}", unit="question", file=stream, leave=False, mininterval=0)
            )
        bars[0].set_postfix_str(f"{q.id} {_points(q)}", refresh=False)
        bars[0].update(1)

    def as_lines(q: QuestionResult, done: int, total: int) -> None:
        print(f"checked {q.id} ({done} of {total}): {_points(q)}", file=stream, flush=True)

    try:
        yield on_terminal if stream.isatty() else as_lines
    finally:
        for bar in bars:
            bar.close()
