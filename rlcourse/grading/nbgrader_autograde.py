"""nbgrader's autograde without a kernel: every test cell's points come from the grading engine.

nbgrader's own autograde runs the submission in a kernel and reads each test cell's points from that
cell's output, so a submission's cells could rewrite what its test cells print (redefine ``check``,
patch the engine, transform later cells' source). ``autograder/nbgrader_config.py`` puts
:class:`EngineGrades` in place of nbgrader's Execute step: it executes nothing, grades the submitted
file with the engine (hidden checks included, the student's code in the engine's isolated processes),
and writes each test cell's output, which nbgrader's SaveAutoGrades then reads:

- an ``execute_result`` holding the engine's points for the question (nbgrader's partial credit), after
  the engine's lines for the question and each of its checks, wrapped to stay readable in feedback HTML;
- an ``error`` output (0 points) when the submission cannot be graded at all, saying why.

So ``nbgrader autograde`` gives the points of ``rlcourse grade`` and ``rlcourse check --hidden``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

from nbformat.notebooknode import NotebookNode, from_dict
from nbgrader import utils
from nbgrader.preprocessors import NbGraderPreprocessor
from traitlets import Integer

if TYPE_CHECKING:
    from rlcourse.course import Exercise
    from rlcourse.grading.engine import QuestionResult

WIDTH = 88  # characters per line of a test cell's text: nbgrader's feedback HTML does not wrap <pre>


def _num(x: float) -> str:
    return f"{x:g}"


def wrap(text: str, width: int = WIDTH) -> str:
    """Each line of ``text`` cut at ``width``, continuation lines indented under the line's own indent."""
    out = []
    for line in text.splitlines():
        indent = " " * (len(line) - len(line.lstrip(" ")) + 4)
        out += textwrap.wrap(line, width, subsequent_indent=indent, break_on_hyphens=False) or [""]
    return "\n".join(out) + "\n"


def question_text(q) -> str:
    """The engine's verdict on one question: a header line, then one line per check."""
    lines = [f"Question {q.id} ({q.label}): {_num(q.points)}/{_num(q.max_points)}  {q.verdict}"]
    for c in q.checks:
        name = f"[hidden] {c.name}" if c.hidden else c.name
        lines.append(f"  ✓ {name}" if c.verdict == "pass" else f"  ✗ {name} — {c.verdict}: {c.message}")
    return wrap("\n".join(lines))


def points_outputs(q) -> list[NotebookNode]:
    """A test cell's outputs for an engine-graded question: its lines, then its points as the cell's value."""
    return [
        from_dict({"output_type": "stream", "name": "stdout", "text": question_text(q)}),
        from_dict(
            {
                "output_type": "execute_result",
                "execution_count": None,
                "metadata": {},
                "data": {"text/plain": repr(float(q.points))},
            }
        ),
    ]


def error_outputs(message: str) -> list[NotebookNode]:
    """A test cell's outputs when it gets no points from the engine (nbgrader scores an error as 0)."""
    text = wrap(message).rstrip("\n")
    return [from_dict({"output_type": "error", "ename": "NotGraded", "evalue": text, "traceback": [text]})]


def engine_outputs(
    course_root: Path, assignment: str, notebook_id: str, submitted: Path, jobs: int = 1
) -> dict[str, list[NotebookNode]]:
    """The outputs of each test cell (by grade_id) of ``submitted`` as graded by the engine, hidden checks
    included; a submission the engine cannot read gets an error output in every test cell."""
    # imported here: every nbgrader command loads this module with its configuration, only autograde grades
    from rlcourse.course import CourseError
    from rlcourse.course import load as load_course
    from rlcourse.grading.engine import grade_notebook
    from rlcourse.grading.notebook import NotebookError

    course = load_course(course_root)
    exercise = course.exercise(assignment)
    if Path(exercise.notebook).stem != notebook_id:
        raise CourseError(
            f"nbgrader notebook {notebook_id!r} of {assignment} is not the exercise's notebook {exercise.notebook}"
        )
    try:
        result = grade_notebook(exercise.id, submitted, hidden=True, jobs=jobs, course=course)
    except NotebookError as exc:  # the student reads this: their file's name, not the grader's path to it
        return check_outputs(exercise, str(exc).replace(str(submitted), submitted.name))
    return check_outputs(exercise, result.graded)


def check_outputs(exercise: Exercise, graded: list[QuestionResult] | str) -> dict[str, list[NotebookNode]]:
    """The outputs of each of ``exercise``'s test cells (by grade_id): the engine's results of its autograded
    questions, or, given why the notebook could not be graded, an error output saying so in every one."""
    check_ids = {f"{exercise.id}-{q.id}-check": q for q in exercise.autograded}
    if isinstance(graded, str):
        return {gid: error_outputs(f"Question {q.id}: cannot be graded — {graded}") for gid, q in check_ids.items()}
    by_id = {q.id: q for q in graded}
    return {gid: points_outputs(by_id[q.id]) for gid, q in check_ids.items()}


def fill_test_cells(nb: NotebookNode, outputs: dict[str, list[NotebookNode]]) -> None:
    """Give each test cell of ``nb`` its outputs from ``outputs``; one that is no question's check cell gets an
    error output (0 points) saying so."""
    for cell in nb.cells:
        if cell.cell_type == "code" and utils.is_grade(cell) and not utils.is_solution(cell):
            gid = cell.metadata.nbgrader["grade_id"]
            cell.outputs = outputs.get(gid) or error_outputs(
                f"test cell {gid} is not a question's check cell: the grading engine gives it no points"
            )


def _coursedir(node):
    """nbgrader's CourseDirectory, held by the converter that runs this preprocessor (the exporter's parent)."""
    while node is not None and not hasattr(node, "coursedir"):
        node = node.parent
    if node is None:
        raise RuntimeError("EngineGrades runs only inside nbgrader autograde (no course directory found)")
    return node.coursedir


class EngineGrades(NbGraderPreprocessor):
    """nbgrader autograde's execute step, replaced: test cells get the engine's points; nothing runs here.

    Grades the file in nbgrader's submitted folder (the one ``rlcourse grade`` would read), not the
    sanitized copy; answer cells keep the student's source, without outputs. A test cell that is not a
    question's ``exN-qK-check`` cell gets 0 points and says so.
    """

    jobs = Integer(1, help="questions graded at the same time for one notebook").tag(config=True)

    def preprocess(self, nb: NotebookNode, resources: dict) -> tuple[NotebookNode, dict]:
        ids = resources["nbgrader"]
        coursedir = _coursedir(self)
        folder = coursedir.format_path(coursedir.submitted_directory, ids["student"], ids["assignment"])
        fill_test_cells(
            nb,
            engine_outputs(
                Path(coursedir.root),
                ids["assignment"],
                ids["notebook"],
                Path(folder) / f"{ids['notebook']}.ipynb",
                jobs=self.jobs,
            ),
        )
        return nb, resources
