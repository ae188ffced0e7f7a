"""Every lecture notebook and every solution notebook executes top to bottom in a real Jupyter kernel;
in the solution, each check cell grades the running notebook at full marks (the in-notebook door)."""

from __future__ import annotations

import pytest
from conftest import ROOT

from rlcourse.course import load
from rlcourse.notebooks import execute

pytestmark = pytest.mark.slow
COURSE = load(ROOT, check_notebooks=False)


def cell_text(cell) -> str:
    parts = []
    for out in cell.get("outputs", []):
        parts.append(out.get("text", "") or out.get("data", {}).get("text/plain", ""))
    return "".join(parts)


@pytest.mark.parametrize("lecture", COURSE.lectures, ids=lambda lec: lec.id)
def test_lecture_executes(lecture):
    path = ROOT / lecture.notebook
    assert path.is_file(), f"course.toml names {lecture.notebook}, which does not exist"
    nb, seconds = execute(path)
    images = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, "a lecture draws figures"


@pytest.mark.parametrize("exercise", COURSE.exercises, ids=lambda ex: ex.id)
def test_solution_executes_and_each_check_cell_gives_full_marks(exercise):
    nb, _ = execute(exercise.source)
    for q in exercise.autograded:
        cell = next(
            c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == f"{exercise.id}-{q.id}-check"
        )
        assert not any(o.get("output_type") == "error" or o.get("name") == "stderr" for o in cell.outputs), cell.outputs
        text = cell_text(cell)
        if q.functions == ("quiz_answers",):  # a quiz earns its points only from the hidden key
            assert f"Question {q.id} " in text and f"0/{q.points:g}  instructor" in text, text
            assert "format ok; graded with the hidden key" in text, text
        else:
            assert f"Question {q.id} " in text and f"{q.points:g}/{q.points:g}  pass" in text, text
