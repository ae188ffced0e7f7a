"""Reading exercise notebooks: which cells are the student's answers, which are the exercise's set-up.

Cells are named by their nbgrader ``grade_id``:
``exN-setup``  locked set-up cell (imports) — taken from the released exercise, not the submission;
``exN-qK-answer``  the student's answer (code), or a manually graded answer (markdown, with points);
``exN-qK-check``  the autograded test cell, holding the question's points.
Only set-up and answer cells run when grading: experiments and plots elsewhere in the notebook do not.
"""

from __future__ import annotations

import ast
import errno
import json
import os
import re
import stat
import threading
from pathlib import Path

MAX_NOTEBOOK_BYTES = 16 * 2**20  # a notebook with its outputs cleared is far smaller
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
_SAVE_AGAIN = "open it in Jupyter and save it again (or paste your answers into a fresh copy of the exercise)"


class NotebookError(ValueError):
    """The notebook itself cannot be graded (missing, not a notebook, another exercise's)."""


def _file_kind(mode: int) -> str:
    kinds = [
        (stat.S_ISFIFO, "a named pipe (FIFO)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ]
    return next((kind for test, kind in kinds if test(mode)), "not a regular file")


def _too_big(name: str, size: int, limit: int) -> NotebookError:
    return NotebookError(
        f"{name} is {size / 2**20:.1f} MB, more than the {limit / 2**20:g} MB a notebook may be; "
        "clear its outputs (Kernel > Restart & Clear Output), save it and submit it again"
    )


def read_regular(
    path: Path | str,
    name: str | None = None,
    *,
    dir_fd: int | None = None,
    limit: int = MAX_NOTEBOOK_BYTES,
    single_name: bool = False,
) -> bytes:
    """The bytes of ``path`` (relative to ``dir_fd`` if given) when it is a regular file of at most ``limit``
    bytes (and, with ``single_name``, not a hard link shared with another name, such as a course file). It never
    follows a symbolic link, never waits on a FIFO and never reads a device; messages call the file ``name``
    (default: the path)."""
    name = name or str(path)
    try:
        fd = os.open(path, _OPEN_FLAGS, dir_fd=dir_fd)
    except FileNotFoundError:
        raise NotebookError(f"there is no notebook at {name}") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise NotebookError(f"{name} is a symbolic link, not a notebook; submit the notebook file itself") from None
        raise NotebookError(f"{name} cannot be read ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise NotebookError(f"{name} is a folder, not a notebook")
        if not stat.S_ISREG(info.st_mode):
            raise NotebookError(
                f"{name} is {_file_kind(info.st_mode)}, not a notebook file; submit the notebook file itself"
            )
        if single_name and info.st_nlink > 1:
            raise NotebookError(
                f"{name} is a hard link ({info.st_nlink} names for one file), not a file of its "
                "own; submit a copy of the notebook"
            )
        if info.st_size > limit:
            raise _too_big(name, info.st_size, limit)
        return _read_at_most(fd, name, limit)
    finally:
        os.close(fd)


def _read_at_most(fd: int, name: str, limit: int) -> bytes:
    chunks, size = [], 0
    while size <= limit:
        chunk = os.read(fd, min(2**20, limit + 1 - size))
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)
        size += len(chunk)
    raise _too_big(name, size, limit)  # it grew while being read


def read_notebook(path: Path | str, name: str | None = None) -> dict:
    """The notebook at ``path``, read as a regular file only and checked to have a notebook's shape."""
    return parse_notebook(read_regular(path, name), name or str(path))


def parse_notebook(raw: bytes, name: str) -> dict:
    """A notebook from its bytes; :class:`NotebookError` (calling the file ``name``) unless it has the shape
    of a Jupyter notebook (format 4) that grading relies on."""
    if not raw.strip():
        raise NotebookError(f"{name} is empty (0 cells); open the exercise notebook and save it again")
    try:
        nb = json.loads(raw)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        reason = exc if isinstance(exc, ValueError) else "nested too deeply"
        raise NotebookError(
            f"{name} is not a valid notebook: it is not JSON ({reason}); "
            "was it saved as a script or damaged in an editor?"
        ) from None
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        raise NotebookError(f"{name} is JSON but not a Jupyter notebook (no list of cells)")
    problem = _shape_problem(nb)
    if problem:
        raise NotebookError(f"{name} is damaged: {problem}; {_SAVE_AGAIN}")
    return nb


def _json_kind(x: object) -> str:
    kinds = [(bool, "true/false"), ((int, float), "a number"), (str, "text"), (list, "a list"), (dict, "a mapping")]
    return next((kind for types, kind in kinds if isinstance(x, types)), "null")


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _shape_problem(nb: dict) -> str:
    """What in ``nb`` is not shaped as the grader reads it (empty when all is well)."""
    version = nb.get("nbformat", 4)
    if not isinstance(version, int) or isinstance(version, bool):
        return f"its nbformat is {version!r}, not a whole number such as 4"
    if version < 4:
        return f"it uses notebook format {version}; save it with Jupyter 4 or later"
    meta = nb.get("metadata", {})
    if not isinstance(meta, dict):
        return f"its metadata is {_json_kind(meta)}, not a mapping"
    own = meta.get("rlcourse", {})
    if not isinstance(own, dict) or not isinstance(own.get("exercise", ""), str):
        return "its metadata 'rlcourse' is not a mapping with an exercise name"
    for number, cell in enumerate(nb["cells"], start=1):
        problem = _cell_problem(cell)
        if problem:
            return f"cell {number} {problem}"
    return ""


def _cell_problem(cell: object) -> str:
    if not isinstance(cell, dict):
        return f"is {_json_kind(cell)}, not a cell"
    if not isinstance(cell.get("cell_type", ""), str):
        return "has a cell_type that is not text"
    source = cell.get("source", "")
    if not isinstance(source, str) and not (isinstance(source, list) and all(isinstance(s, str) for s in source)):
        return "has a source that is neither text nor a list of lines"
    meta = cell.get("metadata", {})
    nbgrader = meta.get("nbgrader", {}) if isinstance(meta, dict) else None
    if not isinstance(nbgrader, dict):
        return "has metadata that is not a mapping"
    if not isinstance(nbgrader.get("grade_id", ""), str):
        return "has an nbgrader grade_id that is not text"
    if not _is_number(nbgrader.get("points", 0)):
        return "has nbgrader points that are not a number"
    return ""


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


def check_belongs(nb: dict, exercise: str, path: Path | str) -> None:
    owner = exercise_of(nb)
    if owner is not None and owner != exercise:
        raise NotebookError(
            f"{path} is the notebook of {owner}, not {exercise}: run `rlcourse check {owner} --notebook {path}`"
        )
    if not any(grade_id(c).startswith(f"{exercise}-") for c in nb["cells"]):
        raise NotebookError(
            f"{path} has none of {exercise}'s answer cells (nbgrader ids like "
            f"{exercise}-q1-answer); is it the {exercise} notebook?"
        )


def answer_cells(nb: dict, exercise: str) -> list[dict]:
    """The student's code answers, in notebook order, as ``{"name": grade_id, "source": code}``."""
    cells = []
    for cell in nb["cells"]:
        gid = grade_id(cell)
        if cell.get("cell_type") == "code" and _nbgrader(cell).get("solution") and gid.startswith(f"{exercise}-"):
            cells.append({"name": gid, "source": _source(cell)})
    return cells


_DEFINITION = re.compile(r"^(?:async\s+def|def|class)\s+([A-Za-z_]\w*)", re.MULTILINE)
_CELL_LINE = re.compile(r'File "<cell [^>]*>", line (\d+)')


def defined_names(source: str) -> list[str]:
    """The functions and classes an answer cell defines at its top level, read as text (the grader does not
    parse or run student code in its own process)."""
    return list(dict.fromkeys(_DEFINITION.findall(source)))


def cell_error(trace: str, source: str) -> str:
    """What stopped an answer cell (``source``) from running, from the traceback the student's process sent:
    its exception line, and where in the cell (``line L, column C`` for a syntax error)."""
    lines = trace.strip().split("\n")
    located = [int(n) for n in _CELL_LINE.findall(trace)]
    if not located:
        return lines[-1]
    number = located[-1]
    if not lines[-1].startswith(("SyntaxError", "IndentationError", "TabError")):
        return f"{lines[-1]} at line {number}"
    # Python shows the line indented by 4 with its own indent removed, then a caret under the column
    code = source.splitlines()[number - 1] if 0 < number <= len(source.splitlines()) else ""
    caret = lines[2] if len(lines) == 4 and set(lines[2].strip()) == {"^"} else " " * 4
    column = len(code) - len(code.lstrip()) + len(caret) - len(caret.lstrip()) - 4 + 1
    return f"{lines[-1]} at line {number}, column {column}"


def setup_cells(nb: dict, exercise: str) -> list[dict]:
    return [
        {"name": grade_id(c), "source": _source(c)}
        for c in nb["cells"]
        if c.get("cell_type") == "code" and grade_id(c).startswith(f"{exercise}-setup")
    ]


_PARSE = threading.Lock()


def parse_python(source: str, filename: str = "<unknown>") -> ast.Module:
    """``ast.parse``, one thread at a time: CPython 3.11's parser keeps its recursion depth in shared state, and
    two threads parsing at once fail with "SystemError: AST constructor recursion depth mismatch"."""
    with _PARSE:
        return ast.parse(source, filename)


def imported_modules(cells: list[dict]) -> list[str]:
    """The absolute imports of (trusted) cells, in order: the student processes' zygote imports them once."""
    from rlcourse.grading.worker import strip_magics  # the worker imports numpy: only when needed

    found: list[str] = []
    for cell in cells:
        try:
            tree = parse_python(strip_magics(cell["source"]))
        except SyntaxError:
            continue
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module]
                if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                else []
            )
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
