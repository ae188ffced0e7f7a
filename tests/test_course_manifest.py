"""course.toml is validated with errors that say what is wrong."""

from __future__ import annotations

import json

import pytest
from conftest import ROOT

from rlcourse.course import CourseError, load


def make_course(tmp_path, toml: str, notebook_points: dict | None = None):
    (tmp_path / "course.toml").write_text(toml)
    if notebook_points is not None:
        cells = [
            {
                "cell_type": "code",
                "source": f"check('{q}')",
                "outputs": [],
                "execution_count": None,
                "metadata": {
                    "nbgrader": {
                        "grade": True,
                        "grade_id": f"ex1-{q}-check",
                        "points": p,
                        "solution": False,
                        "locked": True,
                    }
                },
            }
            for q, p in notebook_points.items()
        ]
        path = tmp_path / "solutions" / "ex1" / "ex1.ipynb"
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    return tmp_path


HEAD = '[course]\nname = "t"\n\n[[exercise]]\nid = "ex1"\nnotebook = "ex1.ipynb"\n'
Q = '\n  [[exercise.question]]\n  id = "{id}"\n  points = {p}\n  functions = ["f"]\n'


def test_the_real_course_loads(course):
    assert [e.id for e in course.exercises][0] == "ex1"
    ex1 = course.exercise("ex1")
    assert ex1.max_score == 10 and [q.id for q in ex1.questions] == ["q1", "q2", "q3", "q4", "q5", "q6"]
    assert ex1.question("q6").manual


def test_unknown_exercise(course):
    with pytest.raises(CourseError, match="unknown exercise 'ex9'; the course has ex1"):
        course.exercise("ex9")


def test_missing_notebook(tmp_path):
    make_course(tmp_path, HEAD + Q.format(id="q1", p=1))
    with pytest.raises(CourseError, match="exercise ex1 has no notebook at solutions/ex1/ex1.ipynb"):
        load(tmp_path)


def test_points_disagreeing_with_nbgrader_metadata(tmp_path):
    make_course(tmp_path, HEAD + Q.format(id="q1", p=2), {"q1": 3})
    with pytest.raises(CourseError, match="course.toml gives 2 points but the notebook's nbgrader metadata gives 3"):
        load(tmp_path)


def test_duplicate_question_ids(tmp_path):
    make_course(tmp_path, HEAD + Q.format(id="q1", p=1) + Q.format(id="q1", p=1), {"q1": 1})
    with pytest.raises(CourseError, match="declares question q1 twice"):
        load(tmp_path)


def test_invalid_toml(tmp_path):
    make_course(tmp_path, "[course\nname=")
    with pytest.raises(CourseError, match="not valid TOML"):
        load(tmp_path)


def test_question_graded_in_notebook_but_not_declared(tmp_path):
    make_course(tmp_path, HEAD + Q.format(id="q1", p=1), {"q1": 1, "q2": 1})
    with pytest.raises(CourseError, match="grades q2, which course.toml does not declare"):
        load(tmp_path)


def test_every_exercise_source_agrees_with_the_manifest():
    load(ROOT, check_notebooks=True)  # raises on any disagreement


def test_call_limit_must_be_a_positive_number_of_seconds(tmp_path):
    make_course(tmp_path, HEAD + "call_limit = 0\n" + Q.format(id="q1", p=1), {"q1": 1})
    with pytest.raises(CourseError, match="exercise ex1 has call_limit = 0; it must be a positive number"):
        load(tmp_path)
    (tmp_path / "course.toml").write_text(HEAD + "call_limit = 2\n" + Q.format(id="q1", p=1))
    assert load(tmp_path).exercise("ex1").call_limit == 2.0
