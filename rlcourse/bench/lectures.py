"""How long each lecture notebook takes to execute top to bottom (goal: at most 60 s each on a quiet machine,
so that a lecturer can rerun a lecture's figures in class)."""

from __future__ import annotations

import os

from rlcourse.bench import Figure
from rlcourse.course import load as load_course
from rlcourse.notebooks import execute

GOAL_SECONDS = 60.0


def _code_cells(path) -> int:
    import json

    return sum(c["cell_type"] == "code" for c in json.loads(path.read_text())["cells"])


def run(quick: bool = False) -> list[Figure]:
    course = load_course()
    figures = []
    # quick: the lecture with the fewest code cells, as a smoke test of the benchmark itself
    lectures = (
        [min(course.lectures, key=lambda lec: _code_cells(course.root / lec.notebook))] if quick else course.lectures
    )
    for lecture in lectures:
        _, seconds = execute(course.root / lecture.notebook)
        figures.append(
            Figure(
                f"executing lectures/{lecture.id} (load {os.getloadavg()[0]:.1f})",
                seconds,
                "s",
                f"<= {GOAL_SECONDS:g}",
                "issue 14 goal",
                seconds <= GOAL_SECONDS,
            )
        )
    return figures
