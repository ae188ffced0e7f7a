"""``rlcourse grade exN SUBMISSIONS``: grade a class, laid out as nbgrader's ``submitted/<student>/exN.ipynb``
(or ``submitted/<student>/exN/exN.ipynb``), with public and hidden checks.

Writes, under ``--out`` (default ``build/grades/exN``), each file atomically (a temporary file, then a rename):
  ``<student>.json``      the full result, keyed by the submission's SHA-256 and the grader's, signed (the
                          instructor's: it keeps what each hidden check saw, under ``detail``)
  ``grades.csv``          student, q1 … qk, total — ready for an LMS upload
  ``feedback/<student>.md``  per-question points, verdicts and messages (a hidden check by name, verdict and hint
                          only), addressed to the student: what the student's code produced is quoted, never rendered
and, with ``--gradebook WORK``, nbgrader's gradebook ready for formgrader (:func:`write_gradebook`): the engine's
points, the manual questions to grade by hand, the notebooks to grade them from, the names of a ``--roster``.

Submissions are only read, as regular files (never through a symbolic link, never a FIFO or a device, at most
:data:`~rlcourse.grading.notebook.MAX_NOTEBOOK_BYTES`), and graded from a private copy of the bytes read.
A second run grades only new or changed submissions (or all of them after the checks changed); a cached
``<student>.json`` is reused only when its HMAC verifies under the key in ``OUT/.grader-key`` (made 0600 by the
grader), so a result nobody but the grader wrote is never kept; ``--force`` regrades everything.
One submission that cannot be graded costs that submission only; the summary says which need a look.
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import html
import io
import json
import os
import re
import secrets
import stat
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.course import Course, Exercise
from rlcourse.course import load as load_course
from rlcourse.grading.engine import CheckResult, QuestionResult, grade_notebook, isolation_problem
from rlcourse.grading.notebook import NotebookError, check_belongs, grade_id, parse_notebook, read_regular
from rlcourse.grading.report import one_line

if TYPE_CHECKING:
    from nbformat import NotebookNode

LOOK_VERDICTS = ("error", "timeout", "memory")
KEY_FILE = ".grader-key"
KEY_BYTES = 32
STUDENT_NAME = re.compile(r"\w[\w.@+-]{0,99}")  # a safe file name: no separator, no leading dot or sign
TEXT_CAP = 400  # characters of a message quoted in feedback
LISTED = 8  # names listed when a folder does not hold the notebook
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_ABSOLUTE_PATH = re.compile(r"(?<![\w.~/:])(?:/[^\s/'\"`:]+)+/([^\s/'\"`:]+)")
GRADER_FAULT = (
    "the grader could not grade this notebook (a fault on the course's side, not in your work); "
    "your instructor has been told and will grade it again"
)


# ---------------------------------------------------------------- reading the class


@dataclass(frozen=True)
class Submission:
    """One student's notebook as read: a private copy of its bytes, or why it cannot be graded."""

    student: str
    copy: Path | None
    sha256: str
    problem: str = ""


def layout_problem(submissions: Path, ex: Exercise) -> str:
    """Why ``submissions`` is not a folder of student folders (empty when it is one)."""
    expected = (
        f"rlcourse grade expects one folder per student: {submissions}/<student>/{ex.notebook} "
        f"(or {submissions}/<student>/{ex.id}/{ex.notebook})"
    )
    with os.scandir(submissions) as entries:
        names = sorted(e.name for e in entries if not e.name.startswith("."))
    if any((submissions / n).is_dir() for n in names):
        return ""
    notebooks = [n for n in names if n.endswith(".ipynb")]
    if notebooks:
        shown = ", ".join(repr(n) for n in notebooks[:LISTED]) + (", …" if len(notebooks) > LISTED else "")
        return (
            f"{submissions} holds notebooks at its top level ({shown}) and no student folder; {expected}: "
            f"move each notebook into a folder named after its student"
        )
    return f"{submissions} holds no student folder; {expected}"


def student_folders(submissions: Path) -> tuple[list[str], list[str]]:
    """The student folders' names (sorted), and a message for each folder whose name cannot be a student's."""
    students, refused = [], []
    with os.scandir(submissions) as entries:
        for entry in sorted(entries, key=lambda e: e.name):
            if entry.name.startswith(".") or not entry.is_dir():  # hidden folders and stray files
                continue
            if STUDENT_NAME.fullmatch(entry.name):
                students.append(entry.name)
            else:
                refused.append(
                    f"folder {entry.name!r}: a student's folder name is the student's id and must be a "
                    "safe file name (letters, digits, '_', '.', '-', '@', '+'; no "
                    "leading '.', '-' or '+'); rename it and run again"
                )
    return students, refused


def _is_link(name: str, dir_fd: int | None) -> bool:
    try:
        return stat.S_ISLNK(os.lstat(name, dir_fd=dir_fd).st_mode)
    except OSError:
        return False


def _open_folder(name: str, dir_fd: int | None, shown: str) -> int:
    try:
        return os.open(name, _DIR_FLAGS, dir_fd=dir_fd)
    except OSError as exc:
        what = "a symbolic link" if _is_link(name, dir_fd) else f"not a folder ({exc.strerror})"
        raise NotebookError(f"{shown} is {what}; submit a folder holding the notebook file itself") from None


def _not_found(folder: str, ex: Exercise, names: list[str]) -> NotebookError:
    if not names:
        return NotebookError(f"your submission folder {folder}/ is empty: no {ex.notebook} was submitted")
    shown = ", ".join(repr(n) for n in sorted(names)[:LISTED]) + (", …" if len(names) > LISTED else "")
    return NotebookError(
        f"there is no {ex.notebook} in your submission folder {folder}/; it holds {shown}. "
        f"Submit the notebook under the name {ex.notebook}"
    )


def _read_in(folder: int, shown: str, ex: Exercise) -> tuple[bytes, str]:
    """The notebook in the open ``folder`` (or in its ``exN/`` sub-folder) and its name in the class folder."""
    names = os.listdir(folder)
    if ex.notebook in names:
        return read_regular(
            ex.notebook, f"{shown}/{ex.notebook}", dir_fd=folder, single_name=True
        ), f"{shown}/{ex.notebook}"
    if ex.id not in names or "/" in shown:
        raise _not_found(shown, ex, names)
    inner = _open_folder(ex.id, folder, f"{shown}/{ex.id}/")
    try:
        return _read_in(inner, f"{shown}/{ex.id}", ex)
    finally:
        os.close(inner)


def read_submission(submissions: Path, student: str, ex: Exercise) -> tuple[bytes, str]:
    """The bytes of ``student``'s notebook and its name inside the class folder; :class:`NotebookError` when
    the folder or the notebook is a link, not a regular file, too big, or absent (naming what was found)."""
    folder = _open_folder(str(submissions / student), None, f"{student}/")
    try:
        return _read_in(folder, student, ex)
    finally:
        os.close(folder)


def take_submission(submissions: Path, student: str, ex: Exercise, private: Path) -> Submission:
    """Read and check ``student``'s notebook once; grading works on a private copy of exactly these bytes."""
    try:
        raw, shown = read_submission(submissions, student, ex)
    except NotebookError as exc:
        return Submission(student, None, "unreadable", str(exc))
    digest = hashlib.sha256(raw).hexdigest()
    try:
        check_belongs(parse_notebook(raw, shown), ex.id, shown)
    except NotebookError as exc:
        return Submission(student, None, digest, str(exc))
    copy = private / student / ex.notebook
    copy.parent.mkdir(mode=0o700)
    copy.write_bytes(raw)
    return Submission(student, copy, digest)


# ---------------------------------------------------------------- the grader's own files


def write_atomic(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` through a temporary file in the same folder and a rename: a reader
    sees the old file or the new one, never a part; a link planted at ``path`` is replaced, not followed."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") if isinstance(text, bytes) else os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _own_key(path: Path) -> bytes | None:
    """The key at ``path`` if it is the grader's: a regular file of this user, readable by nobody else."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        private = stat.S_ISREG(info.st_mode) and info.st_uid == os.geteuid() and info.st_mode & 0o077 == 0
        key = os.read(fd, KEY_BYTES + 1) if private else b""
    finally:
        os.close(fd)
    return key if len(key) == KEY_BYTES else None


def grader_secret(out: Path) -> tuple[bytes, str]:
    """The HMAC key of this output folder (made on first use, mode 0600), and a note when the key found there
    was not the grader's own and a new one replaced it (every cached result is then regraded)."""
    path = out / KEY_FILE
    key = _own_key(path)
    if key is not None:
        return key, ""
    note = (
        ""
        if not os.path.lexists(path)
        else (
            f"{path.name} in the results folder was not the grader's own (a link, another owner, readable by others "
            "or the wrong size): a new key replaces it, so every cached result is regraded"
        )
    )
    key = secrets.token_bytes(KEY_BYTES)
    fd, tmp = tempfile.mkstemp(dir=out, prefix=f"{KEY_FILE}.", suffix=".tmp")  # mkstemp makes it 0600
    with os.fdopen(fd, "wb") as fh:
        fh.write(key)
    os.replace(tmp, path)
    return key, note


def signature(record: dict, key: bytes) -> str:
    body = json.dumps({k: v for k, v in record.items() if k != "signature"}, sort_keys=True, separators=(",", ":"))
    return hmac.new(key, body.encode(), hashlib.sha256).hexdigest()


def cached_record(out: Path, student: str, key: bytes, submission_sha: str, grader_sha: str) -> tuple[dict | None, str]:
    """The cached result of ``student`` when it is provably the grader's own and still current, else None and
    a note when a result was there that this grader did not sign."""
    path = out / f"{student}.json"
    if not os.path.lexists(path):
        return None, ""
    try:
        record = json.loads(read_regular(path, path.name))
    except (NotebookError, ValueError, RecursionError):
        record = None
    if not isinstance(record, dict) or not hmac.compare_digest(
        str(record.get("signature", "")), signature(record, key)
    ):
        return None, f"{path.name} was not signed by this grader (edited, or written by something else): regraded"
    current = (
        record.get("student") == student
        and record.get("submission_sha256") == submission_sha != "unreadable"
        and record.get("grader_sha256") == grader_sha
    )  # a classmate's record, copied, is not
    return (record, "") if current else (None, "")


PACKAGE = Path(__file__).resolve().parents[1]


def grader_key(course: Course, ex: Exercise, package: Path = PACKAGE) -> str:
    """Changes whenever anything that decides the points changes: checks, manifest, released set-up, and the
    library (references, learning harnesses, the engine and its jail: a fix there must regrade the class)."""
    library = sorted(p for p in package.rglob("*.py") if "__pycache__" not in p.parts)
    h = hashlib.sha256()
    for path in sorted(ex.checks_dir.glob("*.py")) + [course.root / "course.toml", ex.release] + library:
        h.update(
            str(path.relative_to(package.parent) if path.is_relative_to(package) else path.name).encode()
            + b"\0"
            + (path.read_bytes() if path.is_file() else b"")
        )
    return h.hexdigest()


# ---------------------------------------------------------------- grading and feedback


def grade_one(course: Course, ex: Exercise, sub: Submission, grader_sha: str, isolation: str = "required") -> dict:
    """The result record of one submission; a problem with it (or a fault of the grader) costs it alone."""
    record = {"student": sub.student, "exercise": ex.id, "submission_sha256": sub.sha256, "grader_sha256": grader_sha}
    failed = {"score": 0.0, "max_score": ex.max_score, "questions": []}
    if sub.problem:
        return {**record, **failed, "error": sub.problem}
    try:
        result = grade_notebook(ex.id, sub.copy, hidden=True, course=course, isolation=isolation)
    except NotebookError as exc:
        return {**record, **failed, "error": str(exc)}
    except Exception as exc:  # a grader bug must not cost the rest of the class their grades
        return {**record, **failed, "error": GRADER_FAULT, "grader_error": repr(exc)}
    return {**record, **result.to_dict(with_checks=True)}


def needs_a_look(record: dict) -> str:
    if "error" in record:
        return record.get("grader_error", record["error"])
    odd = [
        f"{q['id']} {q['verdict']}"
        for q in record["questions"]
        if q["verdict"] in LOOK_VERDICTS and "not implemented yet" not in q["message"]
    ]
    return ", ".join(odd)


def without_paths(text: str) -> str:
    """``text`` without the grader's absolute paths: ``/a/b/c.py`` becomes ``…/c.py``."""
    return _ABSOLUTE_PATH.sub(r"…/\1", text)


def quoted(text: str, cap: int = TEXT_CAP) -> str:
    """``text`` (which may hold what a student's code produced) as one markdown code span: on one line, so it
    cannot start a header; literal, so no markdown in it takes effect; ``&``, ``<`` and ``>`` escaped, so no HTML
    in it takes effect even where the file is shown as HTML; at most ``cap`` characters; without the grader's
    absolute paths (``/a/b/c.py`` becomes ``…/c.py``)."""
    flat = one_line(without_paths(text))
    if len(flat) > cap:
        flat = f"{flat[:cap]} … ({len(flat) - cap} more characters)"
    flat = html.escape(flat, quote=False)
    fence = "`" * (max((len(run) for run in re.findall(r"`+", flat)), default=0) + 1)
    pad = " " if flat.startswith("`") or flat.endswith("`") or not flat.strip() else ""
    return f"{fence}{pad}{flat}{pad}{fence}"


def feedback_markdown(record: dict) -> str:
    lines = [
        f"# {record['exercise']} — feedback for {quoted(record['student'])}",
        "",
        f"**Score: {record['score']:g} / {record['max_score']:g}** (autograded)",
        "",
    ]
    if "error" in record:
        lines += [f"Your notebook could not be graded: {quoted(record['error'])}", ""]
    for q in record["questions"]:
        if q["verdict"] == "manual":
            lines += [f"## {q['id']}: graded by hand", ""]
            continue
        lines += [f"## {q['id']}: {q['points']:g} / {q['max_points']:g} — {q['verdict']}", ""]
        for c in q.get("checks", []):
            tag = " (hidden)" if c["hidden"] else ""
            mark = "✓" if c["verdict"] == "pass" else "✗"
            text = f": {quoted(c['message'])}" if c["message"] else ""
            lines.append(f"- {mark} {quoted(c['name'])}{tag} — {c['verdict']}{text}")
        lines.append("")
    return "\n".join(lines) + "\n"


def grades_csv(ex: Exercise, records: list[dict]) -> str:
    questions = [q.id for q in ex.autograded]
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["student", *questions, "total"])
    for r in records:
        points = {q["id"]: q["points"] for q in r["questions"]}
        writer.writerow([r["student"], *(points.get(q, 0.0) for q in questions), r["score"]])
    return buffer.getvalue()


ROSTER_COLUMNS = ("id", "first_name", "last_name")  # and, optionally, "email"


class RosterError(ValueError):
    """A roster CSV that cannot be used, with what is wrong in it and where."""


def read_roster(path: Path) -> dict[str, dict[str, str | None]]:
    """The students of a roster CSV (columns ``id,first_name,last_name[,email]``, in any order): id -> the
    names and email nbgrader's gradebook keeps. :class:`RosterError` names the line and what to change."""
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet's export may start with a byte-order mark
    except (OSError, UnicodeDecodeError) as exc:
        raise RosterError(f"--roster {path}: cannot read it ({exc})") from None
    rows = csv.reader(io.StringIO(text, newline=""))
    header = [name.strip() for name in next(rows, [])]
    allowed = (*ROSTER_COLUMNS, "email")
    unknown = [name for name in header if name not in allowed]
    missing = [name for name in ROSTER_COLUMNS if name not in header]
    if unknown or missing or len(set(header)) < len(header):
        raise RosterError(
            f"--roster {path}: its first line must name the columns {','.join(ROSTER_COLUMNS)}"
            f"[,email]; it reads {','.join(header) or '(nothing)'}"
            + (f" (unknown: {', '.join(unknown)})" if unknown else "")
            + (f" (missing: {', '.join(missing)})" if missing else "")
        )
    students: dict[str, dict[str, str | None]] = {}
    first_line: dict[str, int] = {}
    for row in rows:
        line = rows.line_num
        if not any(field.strip() for field in row):
            continue
        if len(row) != len(header):
            raise RosterError(
                f"--roster {path} line {line}: {len(row)} fields where the header names "
                f"{len(header)} ({','.join(header)})"
            )
        entry = {name: field.strip() or None for name, field in zip(header, row)}
        sid = entry.pop("id")
        if sid is None:
            raise RosterError(f"--roster {path} line {line}: no id (the id is the name of the student's folder)")
        if sid in students:
            raise RosterError(
                f"--roster {path} line {line}: id {sid!r} again (first on line {first_line[sid]}); "
                "give each student one line"
            )
        students[sid], first_line[sid] = entry, line
    return students


def _grade_ids(ex: Exercise) -> dict[str, str]:
    """question id -> the grade_id of its graded cell: the test cell, or a manual question's answer cell."""
    return {q.id: f"{ex.id}-{q.id}-{'answer' if q.manual else 'check'}" for q in ex.questions}


def _manual_answers(nb: dict, ex: Exercise) -> dict[str, str]:
    """The source of each manual question's answer cell in ``nb`` (grade_id -> source)."""
    wanted = {_grade_ids(ex)[q.id] for q in ex.questions if q.manual}
    return {grade_id(c): "".join(c.get("source", "")) for c in nb.get("cells", []) if grade_id(c) in wanted}


def _question_results(ex: Exercise, record: dict) -> list[QuestionResult]:
    """The engine's results of the autograded questions, back from a result record."""
    return [
        QuestionResult(
            q["id"],
            ex.question(q["id"]).label,
            q["points"],
            q["max_points"],
            q["verdict"],
            q["message"],
            checks=[CheckResult(**c) for c in q.get("checks", [])],
        )
        for q in record["questions"]
        if q["verdict"] != "manual"
    ]


def autograded_notebook(db_url: str, ex: Exercise, record: dict, submitted: Path) -> NotebookNode:
    """What formgrader shows of one submission: the submitted notebook through nbgrader's own sanitizing steps
    (as ``nbgrader autograde`` makes it: outputs cleared, so nothing the student's code printed is rendered in
    the instructor's session; locked cells and the metadata of graded cells from the gradebook; deleted graded
    cells put back), answer cells as submitted, each test cell showing the engine's lines and points."""
    import nbformat
    from nbgrader.preprocessors import (
        CheckCellMetadata,
        ClearOutput,
        DeduplicateIds,
        OverwriteCells,
        OverwriteKernelspec,
    )

    from rlcourse.grading.nbgrader_autograde import check_outputs, fill_test_cells

    nb = nbformat.reads(submitted.read_text(encoding="utf-8"), as_version=nbformat.NO_CONVERT)
    resources = {
        "nbgrader": {
            "db_url": db_url,
            "assignment": ex.id,
            "notebook": Path(ex.notebook).stem,
            "student": record["student"],
        }
    }
    for step in (
        ClearOutput(),
        DeduplicateIds(),
        OverwriteKernelspec(),
        OverwriteCells(add_missing_cells=True),
        CheckCellMetadata(),
    ):
        nb, resources = step.preprocess(nb, resources)
    graded = without_paths(record["error"]) if "error" in record else _question_results(ex, record)
    fill_test_cells(nb, check_outputs(ex, graded))
    return nb


def _place_notebooks(
    work: Path, ex: Exercise, record: dict, copy: Path | None, db_url: str, notes: list[str]
) -> tuple[dict[str, str] | None, dict[str, str] | None]:
    """The bytes graded (``copy``) into nbgrader's ``work/submitted/<student>/<exercise>/`` (formgrader counts
    these), what formgrader shows into ``work/autograded/…``; the manual answers shown before and now (None:
    no notebook shown), a note in ``notes`` when formgrader cannot show this one."""
    import nbformat

    kept, shown = (work / step / record["student"] / ex.id / ex.notebook for step in ("submitted", "autograded"))
    before = _manual_answers(json.loads(shown.read_text()), ex) if shown.is_file() else None
    now = None
    if copy is not None:
        kept.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(kept, copy.read_bytes())
        try:
            nb = autograded_notebook(db_url, ex, record, copy)
        except Exception as exc:  # one odd notebook must not cost the class its gradebook
            notes.append(
                f"{record['student']}: formgrader cannot show this notebook ({one_line(repr(exc))}); "
                "its points are in the gradebook"
            )
        else:
            shown.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(shown, nbformat.writes(nb))
            now = _manual_answers(nb, ex)
    # what was kept of an earlier submission must not stand for one that cannot be read or shown now
    if copy is None:
        kept.unlink(missing_ok=True)
    if now is None:
        shown.unlink(missing_ok=True)
    return before, now


def write_gradebook(
    course: Course,
    ex: Exercise,
    records: list[dict],
    work: Path,
    submitted: dict[str, Path],
    roster: dict[str, dict[str, str | None]] | None = None,
) -> tuple[Path, list[str]]:
    """The results into nbgrader's gradebook (``work/gradebook.db``, the assignment created by nbgrader), ready
    for formgrader: each submission with the engine's points on its test cells, its manual questions to grade
    by hand, the bytes graded (``submitted``: student -> a private copy) in nbgrader's
    ``work/submitted/<student>/<exercise>/`` and, as formgrader shows them, in ``work/autograded/…``, the
    students' names from ``roster``. Grades entered by hand are kept; a manual question whose answer changed
    is marked for grading again. Returns the gradebook and a note for each
    notebook formgrader cannot show."""
    from nbgrader.api import Gradebook

    from rlcourse.build import generate

    work.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as release:
        generate(course, ex.id, Path(release), work=work)
    db_url = f"sqlite:///{work / 'gradebook.db'}"
    notebook, gids, notes = Path(ex.notebook).stem, _grade_ids(ex), []
    with Gradebook(db_url) as gb:
        for sid, names in (roster or {}).items():
            gb.update_or_create_student(sid, **names)
        for r in records:
            student = r["student"]
            if roster is None:
                gb.update_or_create_student(student)  # names an instructor gave before are kept
            with gb.db.no_autoflush:  # nbgrader builds the submission's rows before adding them: no half flush
                gb.update_or_create_submission(ex.id, student)
            before, now = _place_notebooks(work, ex, r, submitted.get(student), db_url, notes)
            points = {q["id"]: q["points"] for q in r["questions"]}
            for q in ex.questions:
                grade = gb.find_grade(gids[q.id], notebook, ex.id, student)
                if q.manual:
                    changed = before is not None and before.get(gids[q.id]) != (now or {}).get(gids[q.id])
                    grade.needs_manual_grade = grade.manual_score is None or changed
                elif grade.auto_score != points.get(q.id, 0.0):
                    grade.auto_score = points.get(q.id, 0.0)
                    grade.needs_manual_grade = grade.manual_score is not None  # a hand override: look again
        gb.db.commit()
    return work / "gradebook.db", notes


# ---------------------------------------------------------------- the command


def _results_folder(out: Path) -> str:
    """Make ``out`` and ``out/feedback``; why they cannot be the grader's results folder (empty when they can)."""
    for folder in (out, out / "feedback"):
        if folder.is_symlink():
            return f"{folder} is a symbolic link; the grader writes its results only into a folder of its own"
        folder.mkdir(parents=True, exist_ok=True)
    return ""


def _isolation_refusal(course: Course, isolation: str) -> str:
    """Grades of record are computed only in the jail: say what is missing, and the way out."""
    if isolation != "required":
        return ""
    missing = isolation_problem(course)
    return (
        (
            f"student code cannot be jailed on this machine ({missing}); grade on a Linux machine with "
            "namespaces (root, or user namespaces enabled), or pass --no-isolation to grade without the jail "
            '(every result then records "isolated": false)'
        )
        if missing
        else ""
    )


def _roster_problem(
    roster: Path | None, gradebook: Path | None, students: list[str]
) -> tuple[dict[str, dict[str, str | None]] | None, str]:
    """The roster's students, or why it cannot be used (empty when it can): every submitter must be in it."""
    if roster is None:
        return None, ""
    if gradebook is None:
        return None, "--roster gives the students' names in nbgrader's gradebook: pass --gradebook WORK too"
    try:
        known = read_roster(roster)
    except RosterError as exc:
        return None, str(exc)
    strangers = [s for s in students if s not in known]
    if strangers:
        return None, (
            f"--roster {roster} has no line for {len(strangers)} student(s) with a submission: "
            f"{', '.join(strangers)}; "
            "add them (id = the name of the student's folder), or correct the folder names"
        )
    return known, ""


def grade_folder(
    exercise_id: str,
    submissions: Path,
    out: Path | None = None,
    jobs: int = 1,
    force: bool = False,
    gradebook: Path | None = None,
    progress: bool = True,
    isolation: str = "required",
    roster: Path | None = None,
) -> int:
    """Grade every student folder of ``submissions``. 0: all graded; 1: some folders could not be taken (their
    names); 2: ``submissions`` is not laid out as a class, or ``roster`` cannot be used (nothing graded)."""
    from tqdm.auto import tqdm

    course = load_course(check_notebooks=False)
    ex = course.exercise(exercise_id)
    if not submissions.is_dir():
        print(
            f"error: {submissions} is not a folder of submissions (expected SUBMISSIONS/<student>/{ex.notebook})",
            file=sys.stderr,
        )
        return 2
    problem = layout_problem(submissions, ex)
    students, refused = student_folders(submissions)
    names, roster_problem = _roster_problem(roster, gradebook, students)
    out = out or course.root / "build" / "grades" / ex.id
    problem = problem or roster_problem or _results_folder(out) or _isolation_refusal(course, isolation)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    key, key_note = grader_secret(out)
    # a result graded without the jail is never reused for a grade of record, nor the other way round
    grader_sha = grader_key(course, ex) + ("" if isolation == "required" else "+no-isolation")
    records: dict[str, dict] = {}
    unsigned: list[str] = []
    with tempfile.TemporaryDirectory(prefix="rlcourse-grade-") as private:
        todo, copies = [], {}
        for student in students:
            sub = take_submission(submissions, student, ex, Path(private))
            if sub.copy is not None:
                copies[student] = sub.copy
            old, note = (None, "") if force else cached_record(out, student, key, sub.sha256, grader_sha)
            if note:
                unsigned.append(student)
            if old is not None:
                records[student] = old
            else:
                todo.append(sub)
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            futures = [pool.submit(grade_one, course, ex, sub, grader_sha, isolation) for sub in todo]
            for future in tqdm(
                as_completed(futures), total=len(futures), desc=f"grading {ex.id}", disable=not progress or not futures
            ):
                record = future.result()
                if record["student"] in unsigned:
                    record["note"] = "the cached result was not signed by this grader: regraded"
                record["signature"] = signature(record, key)
                records[record["student"]] = record
                write_atomic(out / f"{record['student']}.json", json.dumps(record, indent=1))
                write_atomic(out / "feedback" / f"{record['student']}.md", feedback_markdown(record))
        ordered = [records[s] for s in students]
        write_atomic(out / "grades.csv", grades_csv(ex, ordered))
        if gradebook is not None:  # while the private copies exist: formgrader shows the bytes graded
            db, notes = write_gradebook(course, ex, ordered, gradebook, copies, names)
            print(f"gradebook: {db}")
            for note in notes:
                print(f"gradebook: {note}")
    print(
        f"{len(ordered)} submissions: {len(todo)} graded, {len(ordered) - len(todo)} unchanged since the last "
        f"run; results in {out}"
    )
    if key_note:
        print(f"note: {key_note}")
    elif unsigned:
        print(
            f"note: {len(unsigned)} cached result(s) were not signed by this grader (edited, or written by "
            f"something else) and were regraded: {', '.join(unsigned)}"
        )
    for student, why in [(r["student"], needs_a_look(r)) for r in ordered if needs_a_look(r)]:
        print(f"needs a look: {student}: {one_line(why)[: 2 * TEXT_CAP]}")
    for message in refused:
        print(f"not graded: {message}", file=sys.stderr)
    return 1 if refused else 0
