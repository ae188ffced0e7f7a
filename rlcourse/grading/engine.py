"""The one grading engine behind ``rlcourse check``, ``rlcourse grade``, ``check("q2")`` and nbgrader.

For each autograded question: start a fresh sandboxed process (:mod:`sandbox`; on Linux forked from a warm
zygote that has imported the exercise's modules, :mod:`forkserver`), run the exercise's set-up
cells and the student's answer cells in it, then run the question's checks, which call into that process
and compare in this one. A question's crash, timeout or memory blow-up costs that question only.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from rlcourse.course import Course, Exercise, Question
from rlcourse.course import load as load_course
from rlcourse.grading import checks as checks_mod
from rlcourse.grading.notebook import (
    answer_cells,
    cell_error,
    check_belongs,
    defined_names,
    imported_modules,
    read_notebook,
    setup_cells,
)
from rlcourse.grading.sandbox import VERDICTS, Limits, LoadRequest, StudentError, StudentProcess
from rlcourse.studentlib import InstructorOnly, student_library


@dataclass
class CheckResult:
    name: str
    verdict: str
    message: str = ""
    weight: float = 1.0
    hidden: bool = False
    traceback: str = ""
    detail: str = ""  # a hidden check's own message and traceback: the instructor's records only


# What a student reads of a hidden check that did not pass: its verdict, never its inputs, the values it expected
# or the text of an exception (which the student's code could fill with its arguments).
HIDDEN_SAYS = {
    "fail": "wrong on a hidden input",
    "error": "your code raised an exception on a hidden input",
    "timeout": "no answer in time on a hidden input",
}


def _student_view(result: CheckResult, hint: str = "") -> CheckResult:
    """A hidden check's result as students may read it (any other's as it is): the message and traceback move
    to ``detail``; the message says the verdict, and the check's hint when it has one."""
    if not result.hidden or result.verdict in ("pass", "instructor"):
        return result
    says = HIDDEN_SAYS.get(result.verdict, f"{result.verdict} on a hidden input")
    detail = "\n".join(part for part in (result.message, result.traceback) if part)
    return replace(result, message=says + (f"; hint: {hint}" if hint else ""), traceback="", detail=detail)


@dataclass
class QuestionResult:
    id: str
    label: str
    points: float
    max_points: float
    verdict: str
    message: str
    manual: bool = False
    checks: list[CheckResult] = field(default_factory=list)
    seconds: float = 0.0  # wall time of the question, its process's start included (not in the results)
    longest_call: float = 0.0  # s, the longest wait for the answer to one call of the student's process

    @property
    def traceback(self) -> str:
        return next((c.traceback for c in self.checks if c.traceback and c.verdict == self.verdict), "")


@dataclass
class ExerciseResult:
    exercise: str
    notebook: str
    questions: list[QuestionResult]
    hidden: bool = False
    isolated: bool = True

    @property
    def graded(self) -> list[QuestionResult]:
        return [q for q in self.questions if not q.manual]

    @property
    def score(self) -> float:
        return round(sum(q.points for q in self.graded), 6)

    @property
    def max_score(self) -> float:
        return sum(q.max_points for q in self.graded)

    def to_dict(self, with_checks: bool = False) -> dict:
        questions = []
        for q in self.questions:
            entry = {
                "id": q.id,
                "points": q.points,
                "max_points": q.max_points,
                "verdict": "manual" if q.manual else q.verdict,
                "message": q.message,
            }
            if with_checks:
                entry["checks"] = [asdict(c) for c in q.checks]
            questions.append(entry)
        return {
            "exercise": self.exercise,
            "score": self.score,
            "max_score": self.max_score,
            "isolated": self.isolated,
            "questions": questions,
        }


def load_checks(exercise: Exercise, hidden: bool) -> list[checks_mod.Check]:
    """The exercise's public checks, and its hidden ones when asked (and present: not in a student bundle).

    Each call executes the check modules afresh into a list of its own: calls from several threads at once
    (``rlcourse grade --jobs``) share no checks and no module state."""
    found, public = [], None
    for kind in ("public", "hidden") if hidden else ("public",):
        path = exercise.checks_dir / f"{kind}.py"
        if not path.is_file():
            if kind == "public":
                raise FileNotFoundError(f"{exercise.id} has no public checks at {path}")
            continue
        key = f"rlcourse_checks.{exercise.id}.{kind}"
        spec = importlib.util.spec_from_file_location(key, path)
        module = importlib.util.module_from_spec(spec)
        with checks_mod.collecting(key, hidden=kind == "hidden", public=public) as declared:
            spec.loader.exec_module(module)
        found.extend(declared)
        public = module
    return found


def _worst(verdicts: list[str]) -> str:
    return max(verdicts, key=VERDICTS.index) if verdicts else "pass"


def _describe(group: list[CheckResult]) -> str:
    """Checks with one outcome on one line: their names, then the message (a hidden check's: its verdict and
    hint, see :func:`_student_view`)."""
    first = group[0]
    if first.hidden:
        return f"[hidden] {first.name}: {first.message}"
    # one line: a student's exception text with line breaks could otherwise forge a report line
    return f"{', '.join(r.name for r in group)}: {first.message}".replace("\r", " ").replace("\n", " ⏎ ")


def question_message(results: list[CheckResult]) -> str:
    """Every check not passed, worst verdict first; public checks that failed alike (the stub's "not
    implemented yet", a timeout that ended the process) share a line."""
    if not results:
        return "no checks are declared for this question (a course error)"
    bad = sorted((r for r in results if r.verdict != "pass"), key=lambda r: -VERDICTS.index(r.verdict))
    if not bad:
        return "its check passed" if len(results) == 1 else f"all {len(results)} checks passed"
    groups: dict[tuple, list[CheckResult]] = {}
    for r in bad:
        key = (r.name,) if r.hidden else (r.verdict, r.message)
        groups.setdefault(key, []).append(r)
    lines = [_describe(group) for group in groups.values()]
    if len(lines) == 1:
        return lines[0]
    return "\n".join([f"{len(bad)} of {len(results)} checks not passed:", *lines])


def undefined_message(message: str, exercise: Exercise, answers: list[dict], cell_errors: dict[str, str]) -> str:
    """``NAME is not defined`` explained from the answer cell that should define NAME (the cell of the first
    question whose ``functions`` list it): missing, broken (where), or defining another name."""
    found = re.match(r"(\w+) is not defined", message)
    owner = next((q for q in exercise.questions if found and found[1] in q.functions), None)
    if owner is None:
        return message
    name, cell = found[1], f"{exercise.id}-{owner.id}-answer"
    sources = {a["name"]: a["source"] for a in answers}
    if cell not in sources:
        return (
            f"{name} is not defined: your notebook has no answer cell {cell} (deleted, or no longer a code "
            f"cell); hint: copy that cell from a fresh copy of the exercise notebook and write {name} in it"
        )
    if cell in cell_errors:
        broken = cell_error(cell_errors[cell], sources[cell])
        return f"{name} is not defined: the answer cell {cell} did not run: {broken}"
    defined = defined_names(sources[cell])
    if name in defined:
        return message
    instead = f"defines {', '.join(defined)} instead" if defined else "defines no function or class"
    return (
        f"{name} is not defined: the answer cell {cell} {instead}; hint: keep the name the exercise gives "
        f"(the checks call {name})"
    )


def grade_question(
    course: Course,
    exercise: Exercise,
    question: Question,
    answers: list[dict],
    setup: list[dict],
    question_checks: list[checks_mod.Check],
    library: str,
    isolate: bool = True,
) -> QuestionResult:
    started = time.perf_counter()
    results: list[CheckResult] = []
    hints: dict[int, str] = {}  # result index -> the failed check's hint (a hidden check shows students only that)
    fatal: StudentError | None = None
    limits = Limits(
        seconds=exercise.time_limit_of(question), call_seconds=exercise.call_limit, memory_mb=exercise.memory_mb
    )
    # the zygote imports the preloads and whatever the set-up cells import, once for every question
    warm = list(dict.fromkeys([*exercise.preload, *imported_modules(setup)]))
    with StudentProcess(limits, preload=warm, library=library, isolate=isolate) as student:
        try:
            student.load(LoadRequest(cells=answers, trusted_cells=setup, preload=list(exercise.preload)))
        except StudentError as err:
            if err.kind == "isolation":
                raise IsolationUnavailable(err.message) from None
            fatal = err
        for chk in question_checks:
            if fatal is not None:
                results.append(
                    CheckResult(chk.name, fatal.verdict, fatal.message, chk.weight, chk.hidden, fatal.traceback)
                )
                continue
            try:
                chk.fn(student)
                results.append(CheckResult(chk.name, "pass", "", chk.weight, chk.hidden))
            except checks_mod.CheckFailed as failed:
                hints[len(results)] = failed.hint
                results.append(CheckResult(chk.name, "fail", str(failed), chk.weight, chk.hidden))
            except StudentError as err:
                message = err.message
                trace = err.traceback
                if err.kind == "not_implemented" and message == "not implemented yet":
                    message, trace = "not implemented yet: replace `raise NotImplementedError()` with your code", ""
                elif err.kind == "undefined":
                    message = undefined_message(message, exercise, answers, student.cell_errors)
                results.append(CheckResult(chk.name, err.verdict, message, chk.weight, chk.hidden, trace))
                if err.fatal:
                    fatal = err
            except InstructorOnly as exc:  # the student bundle's preview: not decidable here, counted neither way
                results.append(CheckResult(chk.name, "instructor", str(exc), chk.weight, chk.hidden))
            except Exception as exc:  # a bug in the check itself: say so rather than blame the student
                results.append(
                    CheckResult(
                        chk.name,
                        "error",
                        f"the check itself failed ({exc!r}); please tell the course staff",
                        chk.weight,
                        chk.hidden,
                    )
                )
        longest_call = student.longest_call
    results = [_student_view(r, hints.get(k, "")) for k, r in enumerate(results)]
    total = sum(r.weight for r in results if r.verdict != "instructor")
    earned = sum(r.weight for r in results if r.verdict == "pass")
    points = round(question.points * earned / total, 4) if total else 0.0
    verdict = _worst([r.verdict for r in results]) if results else "error"
    message = question_message(results)
    return QuestionResult(
        question.id,
        question.label,
        points,
        question.points,
        verdict,
        message,
        checks=results,
        seconds=time.perf_counter() - started,
        longest_call=longest_call,
    )


def _one_thread_per_pool_thread() -> None:
    """torch keeps its thread count per thread: a check run in a pool thread would use every core (and run
    ~10x slower on a shared machine than with one) unless the thread says so itself."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


class IsolationUnavailable(RuntimeError):
    """Student code cannot be jailed on this machine; the message names what is missing."""


def isolation_problem(course: Course | None = None) -> str | None:
    """Why student code cannot be jailed here (None when it can): a jailed process is started and asked."""
    if sys.platform != "linux":
        return f"the grading jail needs Linux namespaces; this is {sys.platform}"
    course = course or load_course(check_notebooks=False)
    try:
        with StudentProcess(Limits(seconds=30), preload=[], library=str(student_library(course))) as student:
            student.load(LoadRequest(cells=[]))
    except StudentError as err:
        return err.message
    return None


def check_jobs() -> int:
    """Questions `rlcourse check` grades at once: two where there are two cores, so that a learning question
    (minutes of one core) runs beside the quick ones."""
    return min(2, os.cpu_count() or 1)


Progress = Callable[[QuestionResult, int, int], None]  # a finished question, how many are done, of how many


def _grade_each(
    one: Callable[[Question], QuestionResult], wanted: list[Question], jobs: int, progress: Progress | None
) -> list[QuestionResult]:
    """``one`` of each question, in order, ``jobs`` at a time; ``progress`` hears of each as it finishes."""
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(one, q) for q in wanted]
        for done, future in enumerate(as_completed(futures), start=1):
            if progress is not None:
                progress(future.result(), done, len(futures))
        return [future.result() for future in futures]


def grade_notebook(
    exercise_id: str,
    notebook: Path | None = None,
    *,
    hidden: bool = False,
    questions: list[str] | None = None,
    jobs: int = 1,
    course: Course | None = None,
    isolation: str = "required",
    progress: Progress | None = None,
) -> ExerciseResult:
    """Grade a notebook of ``exercise_id`` (default: the released student notebook).

    ``isolation``: ``"required"`` (the grade of record: refuse with :class:`IsolationUnavailable` where
    student code cannot be jailed), ``"preferred"`` (a student's preview: jail where possible, else run
    unjailed and say so in the result) or ``"off"`` (the instructor's explicit ``--no-isolation``).
    ``progress`` is called with each question's result as it finishes.
    Raises :class:`~rlcourse.grading.notebook.NotebookError` when the notebook cannot be graded at all.
    """
    if isolation not in ("required", "preferred", "off"):
        raise ValueError(f"isolation must be required, preferred or off, not {isolation!r}")
    course = course or load_course(check_notebooks=False)
    isolate = isolation != "off" and sys.platform == "linux"
    if isolation == "required" and not isolate:
        raise IsolationUnavailable(f"the grading jail needs Linux namespaces; this is {sys.platform}")
    library = str(student_library(course))
    exercise = course.exercise(exercise_id)
    path = Path(notebook) if notebook else exercise.release
    nb = read_notebook(path)
    check_belongs(nb, exercise.id, path)
    answers = answer_cells(nb, exercise.id)
    trusted_source = exercise.release if exercise.release.is_file() else path
    setup = setup_cells(read_notebook(trusted_source), exercise.id)
    all_checks = load_checks(exercise, hidden)
    wanted = [exercise.question(q) for q in questions] if questions else list(exercise.questions)

    def one(q: Question) -> QuestionResult:
        _one_thread_per_pool_thread()
        if q.manual:
            return QuestionResult(
                q.id, q.label, 0.0, q.points, "manual", "graded by hand (not counted here)", manual=True
            )
        return grade_question(
            course, exercise, q, answers, setup, [c for c in all_checks if c.question == q.id], library, isolate
        )

    try:
        results = _grade_each(one, wanted, jobs, progress)
    except IsolationUnavailable:
        if isolation == "required":
            raise
        isolate = False
        results = _grade_each(one, wanted, jobs, progress)
    return ExerciseResult(exercise.id, str(path), results, hidden, isolated=isolate)
