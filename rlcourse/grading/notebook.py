"""Reading exercise notebooks: which cells are the student's answers, which are the exercise's set-up.

Cells are named by their nbgrader ``grade_id``:
``exN-setup``  locked set-up cell (imports) — taken from the released exercise, not the submission;
``exN-qK-answer``  the student's answer (code), or a manually graded answer (markdown, with points);
``exN-qK-check``  the autograded test cell, holding the question's points.
Only set-up and answer cells run when grading: experiments and plots elsewhere in the notebook do not.
"""
from __future__ import annotations

import ast
import json
from pathlib import Path


class NotebookError(ValueError):
    """The notebook itself cannot be graded (missing, not a notebook, another exercise's)."""


def read_notebook(path: Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise NotebookError(f"there is no notebook at {path}")
    if path.is_dir():
        raise NotebookError(f"{path} is a folder, not a notebook")
    raw = path.read_bytes()
    if not raw.strip():
        raise NotebookError(f"{path} is empty (0 cells); open the exercise notebook and save it again")
    try:
        nb = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise NotebookError(f"{path} is not a valid notebook: it is not JSON ({exc}); "
                            "was it saved as a script or damaged in an editor?") from None
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        raise NotebookError(f"{path} is JSON but not a Jupyter notebook (no list of cells)")
    if nb.get("nbformat", 4) < 4:
        raise NotebookError(f"{path} uses notebook format {nb.get('nbformat')}; save it with Jupyter 4 or later")
    return nb


def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else str(src)


def _nbgrader(cell: dict) -> dict:
    meta = cell.get("metadata", {})
    nbg = meta.get("nbgrader", {}) if isinstance(meta, dict) else {}
    return nbg if isinstance(nbg, dict) else {}


def grade_id(cell: dict) -> str:
    return str(_nbgrader(cell).get("grade_id", ""))


def exercise_of(nb: dict) -> str | None:
    """The exercise a notebook belongs to, from its metadata or its cells' grade ids."""
    declared = nb.get("metadata", {}).get("rlcourse", {}).get("exercise")
    if declared:
        return str(declared)
    prefixes = {grade_id(c).split("-")[0] for c in nb["cells"] if grade_id(c).count("-") >= 1}
    return prefixes.pop() if len(prefixes) == 1 else None


def check_belongs(nb: dict, exercise: str, path: Path) -> None:
    owner = exercise_of(nb)
    if owner is not None and owner != exercise:
        raise NotebookError(f"{path} is the notebook of {owner}, not {exercise}: "
                            f"run `rlcourse check {owner} --notebook {path}`")
    if not any(grade_id(c).startswith(f"{exercise}-") for c in nb["cells"]):
        raise NotebookError(f"{path} has none of {exercise}'s answer cells (nbgrader ids like "
                            f"{exercise}-q1-answer); is it the {exercise} notebook?")


def answer_cells(nb: dict, exercise: str) -> list[dict]:
    """The student's code answers, in notebook order, as ``{"name": grade_id, "source": code}``."""
    cells = []
    for cell in nb["cells"]:
        gid = grade_id(cell)
        if cell.get("cell_type") == "code" and _nbgrader(cell).get("solution") and gid.startswith(f"{exercise}-"):
            cells.append({"name": gid, "source": _source(cell)})
    return cells


def setup_cells(nb: dict, exercise: str) -> list[dict]:
    return [{"name": grade_id(c), "source": _source(c)} for c in nb["cells"]
            if c.get("cell_type") == "code" and grade_id(c).startswith(f"{exercise}-setup")]


def imported_modules(cells: list[dict]) -> list[str]:
    """The absolute imports of (trusted) cells, in order: the student processes' zygote imports them once."""
    from rlcourse.grading.worker import strip_magics  # the worker imports numpy: only when needed

    found: list[str] = []
    for cell in cells:
        try:
            tree = ast.parse(strip_magics(cell["source"]))
        except SyntaxError:
            continue
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
            found += [n for n in names if n not in found]
    return found


def graded_cells(nb: dict, exercise: str) -> dict[str, float]:
    """Points per question from the nbgrader metadata of the check cells and manual answer cells."""
    points = {}
    for cell in nb["cells"]:
        nbg = _nbgrader(cell)
        gid = grade_id(cell)
        parts = gid.split("-")
        if nbg.get("grade") and len(parts) == 3 and parts[0] == exercise and parts[2] in ("check", "answer"):
            points[parts[1]] = points.get(parts[1], 0.0) + float(nbg.get("points", 0))
    return points
