"""``rlcourse build exercises | solutions | lectures | release``.

exercises  solutions/ -> exercises/ through ``nbgrader generate_assignment`` (deterministic; ``--check``
           fails when the committed copy is out of date)
solutions  executed solution notebooks and their HTML, for release after the deadline (build/solutions/)
lectures   executed lecture notebooks (build/lectures/)
release    the student bundle: the student library (rlcourse.studentlib: no reference answers), exercises, public
           checks answering from the references' recorded answers, executed lectures; no solutions (unless
           ``--with-solutions exN`` after a deadline), no hidden checks, no mistakes catalogue
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.course import Course
from rlcourse.course import load as load_course

if TYPE_CHECKING:
    from rlcourse.studentlib import Withheld

BIN = Path(sys.executable).parent

STUDENT_README = """# {name} — student bundle

Set up once (Python >= 3.10), in this folder:

    python3 -m venv .venv
    .venv/bin/pip install -c constraints.txt -e .
    .venv/bin/jupyter labextension disable --level=sys_prefix @jupyter/nbgrader:validate-assignment
    .venv/bin/jupyter labextension lock --level=sys_prefix @jupyter/nbgrader:validate-assignment

(The last two lines hide nbgrader's Validate button: it cannot run the course's checks and would report
"partial credit" for any notebook. Use `check("q1")` in the notebook, or `rlcourse check` below.)
In a folder holding your `exN.ipynb`, `rlcourse check exN` grades that copy.

Where things are:

- `exercises/exN/exN.ipynb` — your exercises: open them with `.venv/bin/jupyter lab` and write your answers in the
  answer cells; `check("q1")` in the notebook runs the public checks of a question.
- `lectures/` — the lectures, already executed (their outputs are kept: read them without running anything).
- `rlcourse/` — the course library, without the answers to the exercises (those functions raise
  NotImplementedError and say so); `autograder/exN/public.py` — the public checks.
- `solutions/` — the solutions of the exercises whose deadline has passed, when there are any.

Check a saved notebook from a terminal (`rlcourse list` shows every exercise and its points):

    .venv/bin/rlcourse check ex1

These are the public checks only: your grade is computed by the instructor, with hidden checks too. A check
that needs an answer the bundle does not hold says that only the instructor's grader can decide it.
"""


def _nbgrader_env(work: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"  # nbgrader runs its `alembic` through PATH
    env["RLCOURSE_NBGRADER_WORK"] = work
    return env


def generate(course: Course, exercise_id: str, release_dir: Path, work: Path | None = None) -> Path:
    """Run nbgrader generate_assignment for one exercise into ``release_dir``; returns the notebook.

    ``work`` holds nbgrader's gradebook (which this fills with the assignment); a temporary one by default."""
    with tempfile.TemporaryDirectory(prefix="rlcourse-nbgrader-") as tmp:
        proc = subprocess.run(
            [
                str(BIN / "nbgrader"),
                "generate_assignment",
                exercise_id,
                "--force",
                f"--CourseDirectory.release_directory={release_dir}",
            ],
            cwd=course.root / "autograder",
            env=_nbgrader_env(str(work or tmp)),
            capture_output=True,
            text=True,
        )
    if proc.returncode != 0:
        raise RuntimeError(f"nbgrader generate_assignment {exercise_id} failed:\n{proc.stdout}{proc.stderr}")
    return release_dir / exercise_id / course.exercise(exercise_id).notebook


def build_exercises(course: Course, check: bool = False) -> int:
    stale = []
    with tempfile.TemporaryDirectory(prefix="rlcourse-release-") as tmp:
        for ex in course.exercises:
            built = generate(course, ex.id, Path(tmp))
            if check:
                if not ex.release.is_file() or ex.release.read_bytes() != built.read_bytes():
                    stale.append(ex)
            else:
                ex.release.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(built, ex.release)
                print(f"built {ex.release.relative_to(course.root)}")
    for ex in stale:
        print(
            f"{ex.release.relative_to(course.root)} is out of date with "
            f"{ex.source.relative_to(course.root)}: run `rlcourse build exercises` and commit",
            file=sys.stderr,
        )
    if check and not stale:
        print("exercises/ is current")
    return 1 if stale else 0


def build_executed(course: Course, what: str, out: Path) -> int:
    import nbformat

    from rlcourse.notebooks import execute, write_html

    sources = (
        [ex.source for ex in course.exercises]
        if what == "solutions"
        else [course.root / lec.notebook for lec in course.lectures]
    )
    for src in sources:
        target = out / src.relative_to(course.root / ("solutions" if what == "solutions" else "lectures"))
        target.parent.mkdir(parents=True, exist_ok=True)
        nb, seconds = execute(src)
        nbformat.write(nb, target)
        write_html(nb, target.with_suffix(".html"))
        print(f"executed {src.relative_to(course.root)} in {seconds:.1f} s -> {target}")
    return 0


MARKER = ".rlcourse-bundle"  # in a folder `rlcourse build release` made: the only kind it replaces unasked
RECORDED = "recorded.json"  # autograder/exN/: the references' answers to the calls of the public checks
RECORDED_PROLOGUE = (
    "from pathlib import Path as _Path\n\nfrom rlcourse.studentlib import use_recorded_answers\n\n"
    f"use_recorded_answers(_Path(__file__).with_name({RECORDED!r}))  # the checker's side only\n"
)


def prepare_out(out: Path, force: bool) -> None:
    """Empty ``out`` for a new bundle; a non-empty folder this command did not make is refused unless ``force``."""
    if out.exists() and any(out.iterdir()):
        if not (out / MARKER).is_file() and not force:
            raise SystemExit(
                f"--out {out} is not empty and was not made by `rlcourse build release` (no {MARKER} "
                "in it): choose a new or empty folder, or pass --force to replace its contents"
            )
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def _code_cells(nb: dict) -> list[str]:
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


def executed_lectures(course: Course, source: Path | None) -> dict[str, Path | None]:
    """For each lecture, an executed copy whose code is the lecture's own (from ``source``, else build/lectures/),
    or None where there is none and it must be executed now."""
    from rlcourse.notebooks import has_outputs

    folder = source or course.root / "build" / "lectures"
    found: dict[str, Path | None] = {}
    for lec in course.lectures:
        own = course.root / lec.notebook
        copy = folder / own.name
        current = copy.is_file() and _code_cells(json.loads(copy.read_text())) == _code_cells(
            json.loads(own.read_text())
        )
        if source is not None and not current:
            raise SystemExit(
                f"--lectures-from {source}: {own.name} is missing or its code differs from "
                f"{lec.notebook}: run `rlcourse build lectures --out {source}` again"
            )
        if current and not has_outputs(json.loads(copy.read_text())):
            raise SystemExit(f"{copy} has no outputs: it was not executed (run `rlcourse build lectures`)")
        found[lec.notebook] = copy if current else None
    return found


def record_public_answers(course: Course, exercise_id: str, targets: list[Withheld]) -> dict[str, dict]:
    """Grade the solution with the public checks while recording every call of a withheld reference made here,
    in the checker: the table the bundle's stubs answer from."""
    from rlcourse.grading.engine import grade_notebook
    from rlcourse.studentlib import CallRecorder

    with CallRecorder(targets, callers={str(course.exercise(exercise_id).checks_dir / "public.py")}) as recorder:
        result = grade_notebook(exercise_id, course.exercise(exercise_id).source, course=course, isolation="preferred")
    print(
        f"recorded {len(recorder.table)} answers of the references for {exercise_id}'s public checks "
        f"(the solution scores {result.score:g}/{result.max_score:g} on them; left to the instructor's grader: "
        f"{recorder.unplain} calls with objects, exceptions or changes in place; {recorder.failed} failed; "
        f"{recorder.dropped} made inside library code for {len(recorder.closed)} checks, dropped past "
        f"{recorder.budget // 2**20} MB a check)"
    )
    if result.score < result.max_score:
        print(
            f"warning: the solution of {exercise_id} does not pass all its public checks here, so the bundle "
            "lacks their answers: its checks may tell a finished notebook that only the instructor's grader "
            "can decide them",
            file=sys.stderr,
        )
    return recorder.table


def _manifest_for(course: Course, exercise_ids: list[str]) -> str:
    """course.toml with only the [[exercise]] blocks of ``exercise_ids`` (the exercises released so far)."""
    text = (course.root / "course.toml").read_text()
    head, *blocks = re.split(r"(?m)^(?=\[\[exercise\]\])", text)
    kept = [b for b in blocks if re.search(r'(?m)^id = "([^"]+)"', b).group(1) in exercise_ids]
    return head + "".join(kept)


def build_release(
    course: Course,
    out: Path,
    *,
    exercises: list[str] | None = None,
    with_solutions: list[str] = (),
    lectures_from: Path | None = None,
    force: bool = False,
) -> int:
    """The student bundle: the student library, the exercises, their public checks (answering from recorded
    calls), the lectures executed, a student README; ``with_solutions`` adds those exercises' solutions."""
    import nbformat

    from rlcourse.notebooks import execute
    from rlcourse.studentlib import IGNORED, content_hash, withheld, write_library

    released = exercises or [ex.id for ex in course.exercises]
    for eid in [*released, *with_solutions]:
        course.exercise(eid)  # an unknown id: a clear error before anything is written
    if set(with_solutions) - set(released):
        raise SystemExit(
            f"--with-solutions {' '.join(sorted(set(with_solutions) - set(released)))}: "
            "not among the released exercises"
        )
    prepare_out(out, force)
    lectures = executed_lectures(course, lectures_from)
    root = course.root
    items = withheld(course)
    owners = {item.target: {ex.id for ex in course.exercises if item.target in ex.withhold} for item in items}
    keep = frozenset(t for t, ids in owners.items() if ids <= set(with_solutions))  # answered by every owner
    write_library(out, items, answering=True, keep=keep)
    for name in ("pyproject.toml", "constraints.txt"):
        shutil.copyfile(root / name, out / name)
    (out / "course.toml").write_text(_manifest_for(course, released))
    if (root / "data").is_dir():
        shutil.copytree(root / "data", out / "data", ignore=IGNORED)
    for eid in released:
        ex = course.exercise(eid)
        shutil.copytree(ex.release.parent, out / "exercises" / eid, ignore=IGNORED)
        checks = out / "autograder" / eid
        checks.mkdir(parents=True)
        table = record_public_answers(course, eid, [i for i in items if i.target not in keep])
        (checks / RECORDED).write_text(json.dumps(table, sort_keys=True))
        (checks / "public.py").write_text(_with_prologue((ex.checks_dir / "public.py").read_text()))
        if eid in with_solutions:
            shutil.copytree(ex.source.parent, out / "solutions" / eid, ignore=IGNORED)
    for lec in course.lectures:
        target = out / lec.notebook
        target.parent.mkdir(parents=True, exist_ok=True)
        if lectures[lec.notebook] is not None:
            shutil.copyfile(lectures[lec.notebook], target)
        else:
            nb, seconds = execute(root / lec.notebook)
            nbformat.write(nb, target)
            print(f"executed {lec.notebook} in {seconds:.1f} s")
    (out / "README.md").write_text(STUDENT_README.format(name=course.name))
    (out / MARKER).write_text(
        json.dumps({"exercises": released, "with_solutions": list(with_solutions), "library": content_hash(items)})
        + "\n"
    )
    print(f"student bundle in {out}")
    return 0


def _with_prologue(source: str) -> str:
    """The public checks with the recorded answers loaded first (after the docstring and __future__ imports)."""
    tree = ast.parse(source)
    after = 0
    for node in tree.body:
        docstring = isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and node is tree.body[0]
        if docstring or (isinstance(node, ast.ImportFrom) and node.module == "__future__"):
            after = node.end_lineno
    lines = source.splitlines(keepends=True)
    return "".join(lines[:after]) + RECORDED_PROLOGUE + "".join(lines[after:])


def main(
    what: str,
    check: bool = False,
    out: Path | None = None,
    *,
    exercises: list[str] | None = None,
    with_solutions: list[str] = (),
    lectures_from: Path | None = None,
    force: bool = False,
) -> int:
    course = load_course()
    if what == "exercises":
        return build_exercises(course, check=check)
    if what in ("solutions", "lectures"):
        return build_executed(course, what, out or course.root / "build" / what)
    return build_release(
        course,
        out or course.root / "build" / "release",
        exercises=exercises,
        with_solutions=with_solutions,
        lectures_from=lectures_from,
        force=force,
    )
