"""The course manifest, ``course.toml``: lectures, exercises, questions, points, limits.

Loaded with ``tomllib`` and validated with errors that say what is wrong and where to fix it.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

MANIFEST = "course.toml"


class CourseError(ValueError):
    """The course itself is inconsistent (a maintainer's error, not a student's)."""


@dataclass(frozen=True)
class Question:
    id: str
    points: float
    title: str = ""
    functions: tuple[str, ...] = ()
    manual: bool = False
    time_limit: float | None = None

    @property
    def label(self) -> str:
        return self.title or ", ".join(self.functions)


@dataclass(frozen=True)
class Exercise:
    id: str
    title: str
    part: int
    notebook: str
    questions: tuple[Question, ...]
    time_limit: float = 30.0
    memory_mb: int = 3072
    preload: tuple[str, ...] = ()
    withhold: tuple[str, ...] = ()
    root: Path = field(default=Path("."), compare=False)
    call_limit: float | None = None  # seconds one call of the student's code may take (None: the question's)

    @property
    def source(self) -> Path:
        """The one source: the nbgrader source notebook with solutions and hidden tests."""
        return self.root / "solutions" / self.id / self.notebook

    @property
    def release(self) -> Path:
        """The student version generated from :attr:`source`."""
        return self.root / "exercises" / self.id / self.notebook

    @property
    def checks_dir(self) -> Path:
        return self.root / "autograder" / self.id

    @property
    def autograded(self) -> tuple[Question, ...]:
        return tuple(q for q in self.questions if not q.manual)

    @property
    def max_score(self) -> float:
        return sum(q.points for q in self.autograded)

    def question(self, qid: str) -> Question:
        for q in self.questions:
            if q.id == qid:
                return q
        known = ", ".join(q.id for q in self.questions)
        raise CourseError(f"{self.id} has no question {qid!r}; its questions are {known}")

    def time_limit_of(self, q: Question) -> float:
        return q.time_limit if q.time_limit is not None else self.time_limit


@dataclass(frozen=True)
class Lecture:
    id: str
    title: str
    part: int
    notebook: str


@dataclass(frozen=True)
class Course:
    name: str
    seed: int
    root: Path
    lectures: tuple[Lecture, ...]
    exercises: tuple[Exercise, ...]

    def exercise(self, exercise_id: str) -> Exercise:
        for ex in self.exercises:
            if ex.id == exercise_id:
                return ex
        known = ", ".join(e.id for e in self.exercises) or "none"
        raise CourseError(f"unknown exercise {exercise_id!r}; the course has {known} (see `rlcourse list`)")


def find_root(start: Path | None = None) -> Path:
    """The course folder: $RLCOURSE_ROOT, else the nearest folder upwards holding course.toml, else the
    folder this package was installed from."""
    if os.environ.get("RLCOURSE_ROOT"):
        root = Path(os.environ["RLCOURSE_ROOT"])
        if (root / MANIFEST).is_file():
            return root.resolve()
        raise CourseError(f"RLCOURSE_ROOT={root} holds no {MANIFEST}")
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / MANIFEST).is_file():
            return folder
    installed = Path(__file__).resolve().parent.parent
    if (installed / MANIFEST).is_file():
        return installed
    raise CourseError(f"no {MANIFEST} found: run rlcourse inside the course folder or set RLCOURSE_ROOT")


def _require(table: dict, key: str, where: str, kind: type | tuple):
    if key not in table:
        raise CourseError(f"{MANIFEST}: {where} is missing '{key}'")
    value = table[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise CourseError(f"{MANIFEST}: {where}.{key} = {value!r} has the wrong type")
    return value


def _question(table: dict, where: str) -> Question:
    qid = _require(table, "id", where, str)
    points = _require(table, "points", f"{where} ({qid})", (int, float))
    if points <= 0:
        raise CourseError(f"{MANIFEST}: {where} ({qid}) has points = {points}; points must be positive")
    manual = bool(table.get("manual", False))
    functions = tuple(table.get("functions", ()))
    if not manual and not functions:
        raise CourseError(f"{MANIFEST}: {where} ({qid}) is autograded but names no student functions")
    return Question(qid, float(points), table.get("title", ""), functions, manual, table.get("time_limit"))


def _call_limit(table: dict, eid: str) -> float | None:
    if "call_limit" not in table:
        return None
    value = _require(table, "call_limit", f"exercise {eid}", (int, float))
    if value <= 0:
        raise CourseError(
            f"{MANIFEST}: exercise {eid} has call_limit = {value}; it must be a positive number of "
            "seconds (or left out: a call may then take the whole question's time)"
        )
    return float(value)


def load(root: Path | None = None, check_notebooks: bool = True) -> Course:
    """Load and validate ``course.toml`` (by default also against the notebooks' nbgrader metadata)."""
    root = Path(root).resolve() if root else find_root()
    path = root / MANIFEST
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CourseError(f"no {MANIFEST} in {root}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CourseError(f"{path} is not valid TOML: {exc}") from None
    meta = _require(data, "course", "the file", dict)
    lectures = tuple(
        Lecture(
            _require(t, "id", "[[lecture]]", str),
            t.get("title", ""),
            int(t.get("part", 0)),
            _require(t, "notebook", "[[lecture]]", str),
        )
        for t in data.get("lecture", [])
    )
    exercises = []
    seen: set[str] = set()
    for t in data.get("exercise", []):
        eid = _require(t, "id", "[[exercise]]", str)
        if eid in seen:
            raise CourseError(f"{MANIFEST}: exercise {eid!r} is declared twice")
        seen.add(eid)
        questions = tuple(_question(q, f"exercise {eid} question") for q in t.get("question", []))
        ids = [q.id for q in questions]
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        if dupes:
            raise CourseError(f"{MANIFEST}: exercise {eid} declares question {', '.join(dupes)} twice")
        exercises.append(
            Exercise(
                eid,
                t.get("title", ""),
                int(t.get("part", 0)),
                _require(t, "notebook", f"exercise {eid}", str),
                questions,
                float(t.get("time_limit", 30)),
                int(t.get("memory_mb", 3072)),
                tuple(t.get("preload", ())),
                tuple(t.get("withhold", ())),
                root,
                _call_limit(t, eid),
            )
        )
    course = Course(_require(meta, "name", "[course]", str), int(meta.get("seed", 0)), root, lectures, tuple(exercises))
    if check_notebooks:
        validate_notebooks(course)
    return course


def validate_notebooks(course: Course) -> None:
    """Every exercise's source notebook exists and its nbgrader points agree with course.toml.

    (Lecture notebooks are checked by executing them: ``rlcourse build lectures`` and the test suite.)"""
    from rlcourse.grading.notebook import graded_cells, read_notebook

    for ex in course.exercises:
        # The source in the instructor's repository; the released notebook in a student bundle.
        notebook = ex.source if ex.source.is_file() else ex.release
        if not notebook.is_file():
            raise CourseError(f"{MANIFEST}: exercise {ex.id} has no notebook at {ex.source.relative_to(course.root)}")
        cells = graded_cells(read_notebook(notebook), ex.id)
        for q in ex.questions:
            if q.id not in cells:
                raise CourseError(
                    f"{notebook.name}: no graded cell for {ex.id} {q.id} "
                    f"(expected nbgrader grade_id {ex.id}-{q.id}-check or -answer)"
                )
            if abs(cells[q.id] - q.points) > 1e-9:
                raise CourseError(
                    f"{ex.id} {q.id}: {MANIFEST} gives {q.points:g} points but the notebook's "
                    f"nbgrader metadata gives {cells[q.id]:g}; make them agree"
                )
        extra = sorted(set(cells) - {q.id for q in ex.questions})
        if extra:
            raise CourseError(f"{notebook.name} grades {', '.join(extra)}, which {MANIFEST} does not declare")
