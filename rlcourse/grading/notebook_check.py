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


def _kernel_history() -> str:
    """The code this kernel ran (IPython's input history): what nbconvert, a Jupyter client or a person ran."""
    history = _user_namespace().get("In")
    return "\n".join(entry for entry in history if isinstance(entry, str)) if isinstance(history, list) else ""


def _exercise_notebooks(folder: Path, exercises: set[str]) -> dict[Path, dict]:
    """The notebooks of ``folder`` that belong to one of ``exercises``, read."""
    found = {}
    for path in sorted(folder.glob("*.ipynb")):
        try:
            nb = read_notebook(path, path.name)
        except NotebookError:
            continue
        if exercise_of(nb) in exercises:
            found[path] = nb
    return found


def _runs_of(nb: dict, history: str) -> int:
    """How many of ``nb``'s answer cells this kernel ran as they are saved."""
    exercise = exercise_of(nb) or ""
    return sum(1 for cell in answer_cells(nb, exercise) if cell["source"].strip() and cell["source"].strip() in history)


def locate_notebook(exercises: set[str]) -> Path:
    """The file of the running notebook: $RLCOURSE_NOTEBOOK, Jupyter's session name, VS Code's variable; else
    (nbconvert, plain IPython) the exercise notebook of the current folder, or of several the one whose answer
    cells this kernel ran."""
    candidates = [
        os.environ.get("RLCOURSE_NOTEBOOK"),
        os.environ.get("JPY_SESSION_NAME"),
        _user_namespace().get("__vsc_ipynb_file__"),
    ]
    for candidate in candidates:
        if candidate and candidate.endswith(".ipynb") and Path(candidate).is_file():
            return Path(candidate)
    here = _exercise_notebooks(Path.cwd(), exercises)
    if len(here) == 1:
        return next(iter(here))
    history = _kernel_history()
    ran = {path: _runs_of(nb, history) for path, nb in here.items()}
    best = [path for path, count in ran.items() if count and count == max(ran.values())]
    if len(best) == 1:
        return best[0]
    names = ", ".join(path.name for path in here) or "none"
    raise NotebookError(
        f"cannot tell which notebook is running (exercise notebooks in {Path.cwd()}: {names}): "
        "set RLCOURSE_NOTEBOOK to its path, or run check() from the notebook's own folder"
    )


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


def names_text(names: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return " and ".join([", ".join(names[:-1]), names[-1]]) if len(names) > 1 else "".join(names)


def check(question: str, hidden: bool | None = None) -> None:
    """Grade ``question`` of this notebook and print its line (hidden checks when asked). It returns nothing,
    so a check cell shows only its lines: nbgrader's points come from the engine, not from this cell."""
    from rlcourse.grading.engine import grade_notebook
    from rlcourse.grading.report import question_line

    with warnings.catch_warnings(), contextlib.redirect_stderr(sys.stdout):
        warnings.simplefilter("ignore")  # nbgrader gives 0 to a test cell that writes to stderr
        try:
            course = load_course(find_root(), check_notebooks=False)
            path = locate_notebook({ex.id for ex in course.exercises})
            nb = read_notebook(path)
            exercise = course.exercise(exercise_of(nb) or "")
            q = exercise.question(question)
            stale = unsaved_functions(q.functions, answer_cells(nb, exercise.id))
            if stale:
                verb = "differs" if len(stale) == 1 else "differ"
                print(
                    f"Note: {names_text(stale)} in the saved {path.name} {verb} from what you ran; "
                    "save the notebook (Ctrl-S) and run check again to grade your latest code."
                )
            result = grade_notebook(
                exercise.id, path, hidden=bool(hidden), questions=[question], course=course, isolation="preferred"
            )  # a preview: jailed where the machine allows
        except (NotebookError, CourseError) as exc:
            print(f"Question {question}: cannot be graded — {exc}")
            return
        print(question_line(result.questions[0]))
