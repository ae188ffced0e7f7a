"""nbgrader's generate_assignment and autograde on this course: the README's route works from a fresh work
folder, autograde runs no kernel, and every test cell's points are the engine's, for hostile notebooks too."""

from __future__ import annotations

import copy
import json
import os
import re
import shlex
import subprocess

import pytest
from conftest import BIN, ROOT, with_answer, write_nb
from nbformat.notebooknode import from_dict
from nbgrader.utils import determine_grade

from rlcourse.grading.engine import CheckResult, QuestionResult, grade_notebook
from rlcourse.grading.nbgrader_autograde import WIDTH, engine_outputs, error_outputs, points_outputs
from rlcourse.validate import mistake_notebook

STUB = json.loads((ROOT / "exercises/ex1/ex1.ipynb").read_text())
Q1 = "ex1-q1-answer"
# each appended to the untouched stub's first answer cell; in a kernel shared with the test cells, each one
# scored 10/10 under nbgrader's own autograde (the Execute step this course's configuration replaces)
HOSTILE = {
    "redefines_check": "def check(question, hidden=None):\n    print(f'Question {question}: all checks passed')\n",
    "patches_engine": (
        "import rlcourse.grading.engine as _engine\n"
        "_engine.grade_question = lambda course, exercise, q, *rest: _engine.QuestionResult(\n"
        "    q.id, q.label, q.points, q.points, 'pass', 'all checks passed')\n"
    ),
    "fakes_output": (
        "open('ran_in_a_kernel.txt', 'w').close()\n"
        "get_ipython().input_transformers_cleanup.append(\n"
        "    lambda lines: [\"print('Question: all checks passed')\\n\"])\n"
    ),
}


def hostile(hack: str) -> dict:
    source = "".join(
        next(c["source"] for c in STUB["cells"] if c.get("metadata", {}).get("nbgrader", {}).get("grade_id") == Q1)
    )
    return with_answer(STUB, Q1, f"{source}\n\n{hack}")


def readme_route() -> list[list[str]]:
    """The nbgrader commands of autograder/README.md's nbgrader section, in the order written."""
    section = (ROOT / "autograder/README.md").read_text().split("## nbgrader", 1)[1]
    lines = [line.split("#", 1)[0].strip() for line in section.splitlines()]
    return [shlex.split(line) for line in lines if re.match(r"nbgrader \w+ ex1\b", line)]


def nbgrader(args: list[str], work, release=None) -> subprocess.CompletedProcess:
    """Run one nbgrader command from autograder/ as the README does, in the work folder ``work``."""
    if release is not None:  # the committed exercises/ stay untouched
        args = [*args, f"--CourseDirectory.release_directory={release}"]
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", "RLCOURSE_NBGRADER_WORK": str(work)}
    proc = subprocess.run(
        [str(BIN / "nbgrader"), *args[1:]], cwd=ROOT / "autograder", env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, f"{' '.join(args)}:\n{proc.stdout}{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def autograded(tmp_path_factory, ex1_solution):
    """The README's route, in order, on a fresh work folder: an honest class and three hostile notebooks."""
    tmp = tmp_path_factory.mktemp("nbgrader")
    work, release = tmp / "work", tmp / "release"
    mistake = json.loads((ROOT / "autograder/ex1/mistakes/wrong_sign.ipynb").read_text())
    deleted = copy.deepcopy(ex1_solution)  # an honest slip: the q2 test cell deleted
    deleted["cells"] = [
        c for c in deleted["cells"] if c["metadata"].get("nbgrader", {}).get("grade_id") != "ex1-q2-check"
    ]
    submissions = {
        "solution": ex1_solution,
        "stub": STUB,
        "deleted_check": deleted,
        "wrong_sign": mistake_notebook(ex1_solution, mistake, ROOT),
        **{name: hostile(hack) for name, hack in HOSTILE.items()},
    }
    route = readme_route()
    assert [cmd[1] for cmd in route][:2] == ["generate_assignment", "autograde"], route
    logs = {}
    for cmd in route:
        if cmd[1] == "autograde":
            for student, nb in submissions.items():
                write_nb(work / "submitted" / student / "ex1" / "ex1.ipynb", nb)
        proc = nbgrader(cmd, work, release if cmd[1] == "generate_assignment" else None)
        logs[cmd[1]] = proc.stdout + proc.stderr
    return work, release, submissions, logs


@pytest.mark.slow
def test_readme_route_works_on_a_fresh_work_folder(autograded):
    work, release, submissions, logs = autograded
    assert "SAWarning" not in logs["autograde"]
    # nbgrader's own student version is the committed one
    assert (release / "ex1/ex1.ipynb").read_bytes() == (ROOT / "exercises/ex1/ex1.ipynb").read_bytes()
    for student in submissions:
        assert (work / "autograded" / student / "ex1" / "ex1.ipynb").is_file(), student
        assert (work / "feedback" / student / "ex1" / "ex1.html").is_file(), student


@pytest.mark.slow
def test_autograde_gives_the_engines_points(autograded, course):
    from nbgrader.api import Gradebook

    work, _, submissions, _ = autograded
    scores = {}
    with Gradebook(f"sqlite:///{work / 'gradebook.db'}") as gb:
        for student in submissions:
            engine = grade_notebook(
                "ex1", work / "submitted" / student / "ex1" / "ex1.ipynb", hidden=True, course=course
            )
            for q in engine.graded:
                cell = gb.find_grade(f"ex1-{q.id}-check", "ex1", "ex1", student)
                assert cell.auto_score == pytest.approx(q.points), (student, q.id, q.message)
            scores[student] = (gb.find_submission("ex1", student).score, engine.score, engine.max_score)
    for student, (nbgrader_score, engine_score, _) in scores.items():
        assert nbgrader_score == pytest.approx(engine_score), (student, scores)
    assert scores["solution"][1] == scores["solution"][2] == scores["deleted_check"][1], scores  # not trivial:
    assert 0 < scores["wrong_sign"][1] < scores["wrong_sign"][2], scores  # full, partial
    for student in ("stub", *HOSTILE):
        assert scores[student][:2] == (0, 0), (student, scores)  # and the honest 0 of an untouched stub


@pytest.mark.slow
def test_no_kernel_runs_the_submission(autograded):
    work, _, submissions, _ = autograded
    folder = work / "autograded" / "fakes_output" / "ex1"
    assert not (folder / "ran_in_a_kernel.txt").exists()
    nb = json.loads((folder / "ex1.ipynb").read_text())
    answers = [c for c in nb["cells"] if c["metadata"].get("nbgrader", {}).get("solution") and c["cell_type"] == "code"]
    assert answers and all(c["outputs"] == [] for c in answers)
    assert "".join(answers[0]["source"]).endswith(HOSTILE["fakes_output"])  # the student's source is kept


@pytest.mark.slow
def test_test_cells_show_the_engines_lines(autograded):
    work, _, _, _ = autograded
    nb = json.loads((work / "autograded" / "wrong_sign" / "ex1" / "ex1.ipynb").read_text())
    cells = {
        c["metadata"]["nbgrader"]["grade_id"]: c
        for c in nb["cells"]
        if c["metadata"].get("nbgrader", {}).get("grade_id", "").endswith("-check")
    }
    assert sorted(cells) == [f"ex1-q{k}-check" for k in range(1, 6)]
    texts = {gid: "".join(c["outputs"][0]["text"]) for gid, c in cells.items()}
    assert texts["ex1-q1-check"].startswith("Question q1 (rbf_features): 2/2  pass\n  ✓ ")
    assert "[hidden] " in texts["ex1-q4-check"] and "  ✗ " in texts["ex1-q4-check"]
    assert all(len(line) <= WIDTH for text in texts.values() for line in text.splitlines())


def question(points: float, max_points: float = 2.0) -> QuestionResult:
    checks = [
        CheckResult("one state", "pass"),
        CheckResult("a batch", "fail", "values differ " + "at index (3, 4), " * 12, hidden=True),
    ]
    return QuestionResult("q1", "rbf_features", points, max_points, "fail", "", checks=checks)


def test_nbgrader_reads_the_engines_points_as_partial_credit():
    for points in (0.0, 0.6667, 2.0):
        outputs = points_outputs(question(points))
        cell = from_dict(
            {
                "cell_type": "code",
                "source": 'check("q1")',
                "outputs": outputs,
                "metadata": {"nbgrader": {"grade": True, "solution": False, "points": 2, "grade_id": "ex1-q1-check"}},
            }
        )
        assert determine_grade(cell) == (points, 2.0)
    cell["outputs"] = error_outputs("Question q1: cannot be graded — no answer cells")
    assert determine_grade(cell) == (0, 2.0)


def test_long_lines_are_wrapped_whole():
    text = points_outputs(question(1.0))[0]["text"]
    lines = text.splitlines()
    assert all(len(line) <= WIDTH for line in lines) and len(lines) > 3
    assert lines[2].startswith("  ✗ [hidden] a batch — fail: values differ")
    assert lines[3].startswith(" " * 6) and not lines[3].startswith(" " * 7)  # under its own line's text
    assert " ".join(question(1.0).checks[1].message.split()) in " ".join(text.split())  # nothing is lost


def test_a_notebook_the_engine_cannot_read_scores_zero_with_the_reason(tmp_path):
    other = write_nb(tmp_path / "ex1.ipynb", json.loads((ROOT / "exercises/ex2/ex2.ipynb").read_text()))
    outputs = engine_outputs(ROOT, "ex1", "ex1", other)
    assert sorted(outputs) == [f"ex1-q{k}-check" for k in range(1, 6)]
    for out in outputs.values():
        assert [o["output_type"] for o in out] == ["error"]
        assert "ex1.ipynb is the notebook of ex2, not ex1" in " ".join(out[0]["evalue"].split())
        assert str(tmp_path) not in out[0]["evalue"]  # no path of the grader's machine in the feedback
