"""``rlcourse validate``: per exercise, the solution scores full marks, the student stub scores zero without
crashing the grader, and every catalogued mistake (``autograder/exN/mistakes/*.ipynb``) loses at least the
points it declares; and the standard mistakes (:func:`standard_mistakes`: constant, zero and input-echoing
answers for every graded function or class) earn 0 on every question that grades them.

A mistake notebook holds only the answer cells it changes (same nbgrader ``grade_id`` as in the solution)
and declares in its metadata ``{"rlcourse": {"mistake": "what is wrong", "loses": {"q4": 1.5}}}``; it is
graded as the solution with those cells replaced.
"""

from __future__ import annotations

import ast
import copy
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rlcourse.course import Course, Exercise
from rlcourse.course import load as load_course
from rlcourse.grading.engine import ExerciseResult, grade_notebook
from rlcourse.grading.notebook import answer_cells, grade_id, parse_python, read_notebook

MIN_MISTAKES = 5
STANDARD_KINDS = ("constant", "zeros", "echo")
NOT_STANDARD = frozenset({"quiz_answers"})  # a quiz's answers are choices, not a computation to fake
_RETURNS = {  # what every function (or method) of a standard mistake returns, from its positional arguments
    "constant": "return 0.0",
    "zeros": "return _np.zeros_like(_np.asarray(args[0], dtype=float)) if args else 0.0",
    "echo": "return args[0] if args else None",
}


@dataclass(frozen=True)
class StandardMistake:
    """The solution with graded functions redefined as ``kind`` says; it must earn 0 on ``questions``."""

    name: str  # "<kind>:<function>" or "<kind>:all"
    notebook: dict
    questions: tuple[str, ...]


def mistake_notebook(solution: dict, mistake: dict, path: Path) -> dict:
    """The solution notebook with the mistake's cells put in place of the cells of the same grade_id."""
    replacements = {grade_id(c): c for c in mistake["cells"] if grade_id(c)}
    merged = copy.deepcopy(solution)
    ids = {grade_id(c) for c in merged["cells"]}
    unknown = sorted(set(replacements) - ids)
    if unknown:
        raise ValueError(f"{path.name} replaces cells {unknown} that the solution does not have")
    merged["cells"] = [copy.deepcopy(replacements.get(grade_id(c), c)) for c in merged["cells"]]
    return merged


def declared_losses(mistake: dict, path: Path) -> tuple[str, dict[str, float]]:
    meta = mistake.get("metadata", {}).get("rlcourse", {})
    if not meta.get("loses"):
        raise ValueError(f"{path.name} declares no points it must lose (metadata rlcourse.loses)")
    return meta.get("mistake", path.stem), {q: float(p) for q, p in meta["loses"].items()}


def graded_functions(ex: Exercise) -> list[str]:
    """The functions and classes the autograded questions grade, in question order (quiz answers excluded)."""
    names = [f for q in ex.autograded for f in q.functions if f not in NOT_STANDARD]
    return list(dict.fromkeys(names))


def _definitions(solution: dict, ex: Exercise) -> dict[str, tuple[str, ast.stmt]]:
    """Each top-level function or class of the solution's answer cells: (its cell's grade_id, its definition)."""
    from rlcourse.grading.worker import strip_magics

    found: dict[str, tuple[str, ast.stmt]] = {}
    for cell in answer_cells(solution, ex.id):
        for node in parse_python(strip_magics(cell["source"])).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                found[node.name] = (cell["name"], node)
    return found


def _body(kind: str, indent: str) -> str:
    return f"{indent}import numpy as _np\n{indent}{_RETURNS[kind]}\n"


def _redefinition(kind: str, definition: ast.stmt) -> str:
    """Source that, appended to the answer cell, redefines the function or class as the kind says."""
    head = f"\n\n# standard mistake: {kind}\n"
    if isinstance(definition, ast.FunctionDef):
        return f"{head}def {definition.name}(*args, **kwargs):\n{_body(kind, '    ')}"
    methods = [m.name for m in definition.body if isinstance(m, ast.FunctionDef) and m.name != "__init__"]
    return f"{head}class {definition.name}:\n    def __init__(self, *args, **kwargs):\n        pass\n" + "".join(
        f"\n    def {m}(self, *args, **kwargs):\n{_body(kind, '        ')}" for m in methods
    )


def _with_redefinitions(solution: dict, code: dict[str, list[str]]) -> dict:
    """A copy of the solution with ``code[grade_id]`` appended to those answer cells."""
    nb = copy.deepcopy(solution)
    for cell in nb["cells"]:
        extra = code.get(grade_id(cell))
        if extra and cell.get("cell_type") == "code":
            source = cell.get("source", "")
            cell["source"] = ("".join(source) if isinstance(source, list) else source) + "".join(extra)
    return nb


def standard_mistakes(course: Course, ex: Exercise) -> list[StandardMistake]:
    """Per kind (constant, zeros, echo): each graded function F alone replaced (0 on every question grading F),
    and all of them replaced (0 on every question that grades any of them)."""
    solution = read_notebook(ex.source)
    definitions = _definitions(solution, ex)
    functions = graded_functions(ex)
    missing = [f for f in functions if f not in definitions]
    if missing:
        raise ValueError(
            f"{course.root.name}/course.toml grades {', '.join(missing)} in {ex.id}, but no answer "
            f"cell of {ex.source.name} defines it at top level"
        )
    mistakes = []
    for kind in STANDARD_KINDS:
        code = {f: _redefinition(kind, definitions[f][1]) for f in functions}
        for f in functions:
            questions = tuple(q.id for q in ex.autograded if f in q.functions)
            mistakes.append(
                StandardMistake(f"{kind}:{f}", _with_redefinitions(solution, {definitions[f][0]: [code[f]]}), questions)
            )
        cells: dict[str, list[str]] = {}
        for f in functions:
            cells.setdefault(definitions[f][0], []).append(code[f])
        every = tuple(q.id for q in ex.autograded if set(q.functions) - NOT_STANDARD)
        mistakes.append(StandardMistake(f"{kind}:all", _with_redefinitions(solution, cells), every))
    return mistakes


def paid(result: ExerciseResult) -> dict[str, list[str]]:
    """The questions of a result that earned points, each with the names of its checks that passed."""
    return {q.id: [c.name for c in q.checks if c.verdict == "pass"] for q in result.graded if q.points > 0}


def validate_standard(course: Course, ex: Exercise) -> list[str]:
    """Grade every standard mistake of ``ex`` on the questions it must lose; a problem per one that earns points."""
    problems = []
    for mistake in standard_mistakes(course, ex):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / ex.notebook
            path.write_text(json.dumps(mistake.notebook))
            result = grade_notebook(ex.id, path, hidden=True, course=course, jobs=2, questions=list(mistake.questions))
        earned = paid(result)
        points = {q.id: q.points for q in result.graded}
        detail = "; ".join(
            f"{q} earns {points[q]:g} (checks passed: {', '.join(names) or 'none'})" for q, names in earned.items()
        )
        verdict = f"{detail} PAYS" if earned else f"0 on {', '.join(mistake.questions)} ok"
        print(f"{ex.id} standard {mistake.name}: {verdict}", flush=True)
        if earned:
            problems.append(f"{ex.id} standard mistake {mistake.name} must earn 0: {detail}")
    return problems


def _scores(result: ExerciseResult) -> dict[str, float]:
    return {q.id: q.points for q in result.graded}


def validate_exercise(course: Course, ex: Exercise, solutions_only: bool = False) -> tuple[list[str], ExerciseResult]:
    """Problems found (empty when the exercise is sound) and the solution's grade; prints a line per item."""
    problems = []
    solution = grade_notebook(ex.id, ex.source, hidden=True, course=course, jobs=2)
    ok = solution.score == solution.max_score
    print(f"{ex.id} solution: {solution.score:g}/{solution.max_score:g} {'ok' if ok else 'NOT FULL MARKS'}")
    if not ok:
        problems += [
            f"{ex.id} solution {q.id}: {q.verdict} — {q.message}" for q in solution.graded if q.points < q.max_points
        ]
    if solutions_only:
        return problems, solution
    stub = grade_notebook(ex.id, ex.release, hidden=True, course=course, jobs=2)
    ok = stub.score == 0
    print(f"{ex.id} stub: {stub.score:g}/{stub.max_score:g} {'ok' if ok else 'NOT ZERO'}")
    if not ok:
        problems += [f"{ex.id} stub {q.id} scores {q.points:g}" for q in stub.graded if q.points > 0]
    full = _scores(solution)
    source = read_notebook(ex.source)
    mistakes = sorted((ex.checks_dir / "mistakes").glob("*.ipynb"))
    if len(mistakes) < MIN_MISTAKES:
        problems.append(
            f"{ex.id} catalogues {len(mistakes)} mistakes in {ex.checks_dir / 'mistakes'}; "
            f"every exercise needs at least {MIN_MISTAKES}"
        )
    for path in mistakes:
        mistake = read_notebook(path)
        what, loses = declared_losses(mistake, path)
        with tempfile.TemporaryDirectory() as tmp:
            merged = Path(tmp) / ex.notebook
            merged.write_text(json.dumps(mistake_notebook(source, mistake, path)))
            # only the questions it must lose points on: the rest of the notebook is the solution
            got = _scores(grade_notebook(ex.id, merged, hidden=True, course=course, jobs=2, questions=sorted(loses)))
        lost = {q: full[q] - got[q] for q in loses}
        caught = all(lost[q] >= loses[q] - 1e-9 for q in loses)
        detail = ", ".join(f"{q} lost {lost[q]:g} (needs {loses[q]:g})" for q in loses)
        print(f"{ex.id} mistake {path.stem}: {detail} {'ok' if caught else 'NOT CAUGHT'}")
        if not caught:
            problems.append(f"{ex.id} mistake {path.stem} ({what}): {detail}")
    return problems, solution


def validate(exercise_ids: list[str] | None = None, solutions_only: bool = False, standard_only: bool = False) -> int:
    """Validate the exercises (all by default); ``standard_only``: only their standard mistakes."""
    course = load_course()
    exercises = [course.exercise(e) for e in exercise_ids] if exercise_ids else list(course.exercises)
    problems = []
    rows = []
    for ex in exercises:
        if standard_only:
            found = validate_standard(course, ex)
            rows.append((ex.id, "standard mistakes", "ok" if not found else f"{len(found)} pay points"))
        else:
            found, solution = validate_exercise(course, ex, solutions_only)
            if not solutions_only:
                found += validate_standard(course, ex)
            rows.append(
                (
                    ex.id,
                    f"solution {solution.score:g}/{solution.max_score:g}",
                    "ok" if not found else f"{len(found)} problem(s)",
                )
            )
        problems += found
    print(f"\n{'exercise':<10}{'graded':<22}  validation")
    for eid, graded, status in rows:
        print(f"{eid:<10}{graded:<22}  {status}")
    for p in problems:
        print(f"PROBLEM: {p}")
    return 1 if problems else 0
