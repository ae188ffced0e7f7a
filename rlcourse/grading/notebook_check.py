"""``check("q2")`` inside a running exercise notebook (``nbgrader autograde`` does not run it: the course's
configuration writes the test cells' outputs from the engine, :mod:`rlcourse.grading.nbgrader_autograde`).

It grades the notebook's saved file with the same engine as ``rlcourse check`` (so both give the same
points for the same notebook), and warns when what ran in the kernel differs from what is saved.
"""
from __future__ import annotations

import contextlib
import inspect
import os
import sys
import warnings
from pathlib import Path

from rlcourse.course import CourseError, find_root
from rlcourse.course import load as load_course
from rlcourse.grading.notebook import NotebookError, answer_cells, exercise_of, read_notebook


def _user_namespace() -> dict:
    try:
        from IPython import get_ipython
    except ImportError:
        return {}
    shell = get_ipython()
    return shell.user_ns if shell is not None else {}


def locate_notebook(course_notebooks: set[str]) -> Path:
    """The file of the running notebook: $RLCOURSE_NOTEBOOK, Jupyter's session name, VS Code's variable,
    or the one exercise notebook in the current folder."""
    candidates = [os.environ.get("RLCOURSE_NOTEBOOK"), os.environ.get("JPY_SESSION_NAME"),
                  _user_namespace().get("__vsc_ipynb_file__")]
    for candidate in candidates:
        if candidate and candidate.endswith(".ipynb") and Path(candidate).is_file():
            return Path(candidate)
    here = [Path(name) for name in sorted(course_notebooks) if Path(name).is_file()]
    if len(here) == 1:
        return here[0]
    raise NotebookError("cannot tell which notebook is running: run check() from the exercise notebook's "
                        "folder, or set RLCOURSE_NOTEBOOK to its path")


def unsaved_functions(functions: tuple[str, ...], saved_answers: list[dict]) -> list[str]:
    """Functions whose code in the kernel is not what the saved notebook holds."""
    saved = "\n".join(cell["source"] for cell in saved_answers)
    stale = []
    for name in functions:
        fn = _user_namespace().get(name)
        if fn is None or not inspect.isfunction(fn):
            continue
        try:
            source = inspect.getsource(fn)
        except (OSError, TypeError):
            continue
        if source.strip() not in saved:
            stale.append(name)
    return stale


def check(question: str, hidden: bool | None = None) -> float:
    """Grade ``question`` of this notebook, print its line, return its points (hidden checks when asked)."""
    from rlcourse.grading.engine import grade_notebook
    from rlcourse.grading.report import question_line

    with warnings.catch_warnings(), contextlib.redirect_stderr(sys.stdout):
        warnings.simplefilter("ignore")  # nbgrader gives 0 to a test cell that writes to stderr
        try:
            course = load_course(find_root(), check_notebooks=False)
            path = locate_notebook({ex.notebook for ex in course.exercises})
            nb = read_notebook(path)
            exercise = course.exercise(exercise_of(nb) or "")
            q = exercise.question(question)
            stale = unsaved_functions(q.functions, answer_cells(nb, exercise.id))
            if stale:
                print(f"Note: {', '.join(stale)} in the saved {path.name} differs from what you ran; "
                      "save the notebook (Ctrl-S) and run check again to grade your latest code.")
            result = grade_notebook(exercise.id, path, hidden=bool(hidden), questions=[question], course=course,
                                    isolation="preferred")  # a preview: jailed where the machine allows
        except (NotebookError, CourseError) as exc:
            print(f"Question {question}: cannot be graded — {exc}")
            return 0.0
        q_result = result.questions[0]
        print(question_line(q_result))
        return q_result.points
